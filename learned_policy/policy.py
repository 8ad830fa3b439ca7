"""The trained placement policy as the choose-placement leaf uses it: load a checkpoint, decide in ~20 us.

Decisions use a numpy copy of the network (batch 1, no torch dispatch) plus the vectorised mask.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from learned_policy.action_tables import action_tables
from learned_policy.checkpoint import load_checkpoint, shipped_checkpoint
from learned_policy.masks import MaskConfig, legal_masks_compact
from learned_policy.networks import NumpyAfterstatePolicy, NumpyPolicy, numpy_policy
from learned_policy.observation import encode_observation


@dataclass
class PlacementPolicy:
    """A greedy masked policy: `decide(occupancy, remaining, current)` -> action index or None."""

    network: NumpyPolicy | NumpyAfterstatePolicy
    mask: MaskConfig
    order: str
    meta: dict

    @classmethod
    def load(cls, path: str | Path | None = None, order: str = "agent",
             mask: MaskConfig | None = None) -> PlacementPolicy:
        """Load a checkpoint (default: the shipped one for `order`); `mask` overrides the stored switches."""
        net, _config, stored_mask, stored_order, meta = load_checkpoint(path or shipped_checkpoint(order))
        return cls(numpy_policy(net), mask or stored_mask, stored_order, meta)

    def q_values(self, occupancy: int, remaining: int, current: int = -1) -> np.ndarray:
        """Q for the 688 inside actions of a state (`action_tables().compact` order, unmasked)."""
        return self.network.q_values(encode_observation(occupancy, remaining, current))

    def _inside_legal(self, occupancy: int, remaining: int, current: int, legal: np.ndarray | None) -> np.ndarray:
        if legal is None:
            return legal_masks_compact(np.array([occupancy]), np.array([remaining]), np.array([current]),
                                       self.mask)[0]
        return legal[action_tables().compact]

    def decide(self, occupancy: int, remaining: int, current: int = -1,
               legal: np.ndarray | None = None) -> int | None:
        """The legal action with the highest Q, or None when no action is legal."""
        compact = action_tables().compact
        inside_legal = self._inside_legal(occupancy, remaining, current, legal)
        if not inside_legal.any():
            return None
        return int(compact[self.network.best(encode_observation(occupancy, remaining, current), inside_legal)])

    def ranked(self, occupancy: int, remaining: int, current: int = -1,
               legal: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The legal actions (cube action indices) and their Q values, best first (what the log records)."""
        compact = action_tables().compact
        inside_legal = self._inside_legal(occupancy, remaining, current, legal)
        q = self.network.q_masked(encode_observation(occupancy, remaining, current), inside_legal)
        idx = np.flatnonzero(inside_legal)
        order = idx[np.argsort(-q[idx], kind="stable")]
        return compact[order].astype(np.int64), q[order].astype(float)
