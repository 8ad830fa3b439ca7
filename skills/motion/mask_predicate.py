"""The robot's `graspable` check in the batched form the policy's action mask takes
(learned_policy.masks.MaskConfig.grasp_predicate): cube occupancy masks (B,) int64 -> (B, 2484) bool over
world_model.puzzle.action_space's actions. The runner wires it in (skills may not be imported by the policy)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from skills.motion.insertion import graspable
from world_model.puzzle.action_space import INSIDE_ACTIONS, N_ACTIONS, action_placement, mask_cells


@lru_cache(maxsize=65_536)
def graspable_row(occupancy: int) -> np.ndarray:
    """For one occupancy mask, which actions a top-down grasp can insert without touching placed cubes or the
    fixture; actions outside the cube or overlapping occupied cells are False. Read-only, cached."""
    placed = mask_cells(occupancy)
    row = np.zeros(N_ACTIONS, dtype=bool)
    for action in INSIDE_ACTIONS:
        placement = action_placement(int(action))
        bits = sum(1 << (x + 3 * y + 9 * z) for x, y, z in placement.cells)
        if bits & occupancy:
            continue
        row[action] = graspable(placement, placed)
    row.setflags(write=False)
    return row


def robot_grasp_predicate(occupancy) -> np.ndarray:
    """Batched predicate: occupancy masks (B,) -> (B, N_ACTIONS) bool (see `graspable_row`)."""
    occ = np.atleast_1d(np.asarray(occupancy, dtype=np.int64))
    return np.stack([graspable_row(int(m)) for m in occ])
