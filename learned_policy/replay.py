"""Proportional prioritized replay (Schaul et al. 2016) over named numpy columns.

Transitions are stored compactly (occupancy bits, remaining-piece bits, current piece, action, ...):
observations and legal masks are pure functions of those, rebuilt per batch, so a 100k buffer is a few MB.
Demonstrations (DQfD) are stored first and never overwritten. Sampling is O(capacity) via cumsum +
searchsorted: at these sizes it costs less than one network update, so no sum tree is needed.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


class PrioritizedReplay:
    """A ring buffer of transitions with priorities p_i^alpha and importance weights (N p_i)^-beta."""

    def __init__(self, capacity: int, columns: Mapping[str, np.dtype], alpha: float = 0.6,
                 eps: float = 1e-3, demo_eps: float = 1.0, seed: int = 0) -> None:
        self.capacity = int(capacity)
        self.data = {name: np.zeros(self.capacity, dtype=dtype) for name, dtype in columns.items()}
        self.priority = np.zeros(self.capacity, dtype=np.float64)
        self.is_demo = np.zeros(self.capacity, dtype=bool)
        self.alpha, self.eps, self.demo_eps = alpha, eps, demo_eps
        self.size = 0
        self.n_demo = 0
        self._next = 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, as_demo: bool = False, **values: np.ndarray) -> None:
        """Append a batch of transitions (each column a 1-D array of equal length) at max priority."""
        n = len(next(iter(values.values())))
        if as_demo and self.size != self.n_demo:
            raise ValueError("demonstrations must be added before any agent transition")
        top = self.priority[: self.size].max() if self.size else 1.0
        for i in range(n):
            if as_demo:
                if self.n_demo >= self.capacity:
                    raise ValueError("demonstrations exceed the replay capacity")
                slot = self.n_demo
                self.n_demo += 1
                self._next = self.n_demo
            else:
                slot = self._next
                self._next = self._next + 1 if self._next + 1 < self.capacity else self.n_demo
            for name, column in values.items():
                self.data[name][slot] = column[i]
            self.priority[slot] = top
            self.is_demo[slot] = as_demo
            self.size = max(self.size, slot + 1)

    def sample(self, batch_size: int, beta: float,
               demo_only: bool = False) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """Indices, the columns at those indices, and normalised importance-sampling weights.

        demo_only: sample among the demonstrations only (DQfD's pre-training phase).
        """
        size = self.n_demo if demo_only else self.size
        if size == 0:
            raise ValueError("cannot sample from an empty replay" + (" (no demonstrations)" if demo_only else ""))
        p = self.priority[:size] ** self.alpha
        cum = np.cumsum(p)
        idx = np.searchsorted(cum, self.rng.random(batch_size) * cum[-1], side="right")
        idx = np.minimum(idx, size - 1)
        prob = p[idx] / cum[-1]
        weights = (size * prob) ** (-beta)
        weights /= weights.max()
        return idx, {name: col[idx] for name, col in self.data.items()}, weights.astype(np.float32)

    def update_priorities(self, idx: np.ndarray, td_error: np.ndarray) -> None:
        """New priorities |td| + eps (+ demo bonus for demonstrations)."""
        self.priority[idx] = np.abs(td_error) + self.eps + self.demo_eps * self.is_demo[idx]
