"""Wilson score intervals for success rates (ERRATA: Wald intervals are wrong near 0 % and 100 %).

It lives in world_model, the one package the policy, the logs and the trial runner may all import.
"""

from __future__ import annotations


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of `successes` out of `n` (scipy's binomtest); (0, 1) when n is 0."""
    if n <= 0:
        return 0.0, 1.0
    from scipy.stats import binomtest  # scipy.stats costs ~0.5 s to import; only pay it when asked

    ci = binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)
