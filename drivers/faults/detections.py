"""Perception faults applied to a list of detections: missed, swapped (wrong class) and pose-noise bursts.

A detection is anything with a piece `letter` and a 4x4 `pose`: a dataclass (copied with
dataclasses.replace) or a mapping with those keys (copied as a dict). The perceive skill passes its
detections through `filter_detections` when a fault plan is active.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from drivers.faults.injector import FaultInjector


def _get(det: Any, key: str) -> Any:
    return det[key] if isinstance(det, dict) else getattr(det, key)


def _with(det: Any, **changes: Any) -> Any:
    if isinstance(det, dict):
        return {**det, **changes}
    return dataclasses.replace(det, **changes)


def _noisy(pose: np.ndarray, rng: np.random.Generator, sigma_pos: float, sigma_angle: float) -> np.ndarray:
    out = np.array(pose, dtype=float, copy=True)
    out[:3, 3] += rng.normal(0.0, sigma_pos, 3)
    out[:3, :3] = Rotation.from_rotvec(rng.normal(0.0, sigma_angle, 3)).as_matrix() @ out[:3, :3]
    return out


def filter_detections(injector: FaultInjector, detections: Sequence[Any]) -> list[Any]:
    """The detections as perception would see them under the active faults (emits the `detect` event)."""
    injector.notify("detect")
    out = list(detections)
    letters = [_get(d, "letter") for d in out]
    missed = injector.consume("missed_detection")
    if missed is not None and out:
        target = missed.spec.params.get("piece") or letters[int(injector.rng.integers(len(out)))]
        out = [d for d in out if _get(d, "letter") != target]
        letters = [_get(d, "letter") for d in out]
    swapped = injector.consume("swapped_detection")
    if swapped is not None and len(out) >= 2:
        pair = swapped.spec.params.get("pieces")
        if not pair:
            picks = injector.rng.choice(len(out), 2, replace=False)
            pair = [letters[int(picks[0])], letters[int(picks[1])]]
        a, b = pair
        swap = {a: b, b: a}
        out = [_with(d, letter=swap.get(_get(d, "letter"), _get(d, "letter"))) for d in out]
    noise = injector.active("pose_noise")
    if noise is not None:
        p = noise.spec.params
        out = [_with(d, pose=_noisy(_get(d, "pose"), injector.rng, float(p["sigma_position"]),
                                    float(p["sigma_angle"]))) for d in out]
    return out
