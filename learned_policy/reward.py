"""The paper's robot-friendly shaped reward (eq. reward_base ... reward_structure), coefficients in one place.

R = R_base + R_ground + R_access + R_height + R_logic + R_structure per placement, + R_complete on the last.
Where the paper is vague we chose (one line each):
- R_ground: `ground_first` if the piece touches z = 0 and every earlier piece did too (a ground-first
  streak); `ground_later` if it touches z = 0 after the streak broke and at most `ground_limit` pieces
  were on the ground before; else 0.
- R_access: `access_clear` if the column above the piece is empty, else `access_blocked` (with the
  vertical-access mask on it is always clear; the term matters for the unmasked ablation).
- R_height: `height_per_layer` * max z of the whole assembly after the placement (z in cells, 0..2).
- R_logic: `logic_ok` if the piece's mean z <= the previous piece's mean z (the first piece counts as ok).
- R_structure: `structure_per_contact` * number of occupied cells face-adjacent to the new piece.
Illegal actions (only reachable with the mask off) end the episode with `invalid`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from learned_policy.action_tables import FULL, action_tables, popcount

REWARD_TERMS: tuple[str, ...] = ("base", "ground", "access", "height", "logic", "structure", "complete")


@dataclass(frozen=True)
class RewardConfig:
    """Shaped-reward coefficients; the defaults are the paper's values."""

    base: float = 10.0
    ground_first: float = 30.0
    ground_later: float = 25.0
    ground_limit: int = 6
    access_clear: float = 8.0
    access_blocked: float = -30.0
    height_per_layer: float = -8.0
    logic_ok: float = 15.0
    logic_bad: float = -15.0
    structure_per_contact: float = 2.0
    complete: float = 100.0
    invalid: float = -8.0

    def to_dict(self) -> dict[str, float]:
        """Plain dict (for checkpoints and metrics files)."""
        return asdict(self)


PAPER_REWARD = RewardConfig()


@dataclass(frozen=True)
class PlacementHistory:
    """What the reward needs to know about earlier placements."""

    ground_streak: bool = True
    ground_count: int = 0
    previous_mean_z: float | None = None


def reward_terms(occupancy: int, action: int, history: PlacementHistory,
                 config: RewardConfig = PAPER_REWARD) -> dict[str, float]:
    """Each term of the reward for placing `action` on `occupancy` (a legal, overlap-free action)."""
    t = action_tables()
    on_ground = bool(t.on_ground[action])
    if on_ground and history.ground_streak:
        ground = config.ground_first
    elif on_ground and history.ground_count <= config.ground_limit:
        ground = config.ground_later
    else:
        ground = 0.0
    after = occupancy | int(t.bits[action])
    top = max((z for z in range(3) if after >> (9 * z) & 0x1FF), default=0)
    mean_z = float(t.mean_z[action])
    logic_ok = history.previous_mean_z is None or mean_z <= history.previous_mean_z
    contacts = int(popcount(np.int64(occupancy) & t.neighbours[action]))
    return {
        "base": config.base,
        "ground": ground,
        "access": config.access_clear if (occupancy & int(t.above[action])) == 0 else config.access_blocked,
        "height": config.height_per_layer * top,
        "logic": config.logic_ok if logic_ok else config.logic_bad,
        "structure": config.structure_per_contact * contacts,
        "complete": config.complete if after == FULL else 0.0,
    }


def advance_history(history: PlacementHistory, action: int) -> PlacementHistory:
    """The history after placing `action`."""
    t = action_tables()
    on_ground = bool(t.on_ground[action])
    return PlacementHistory(
        ground_streak=history.ground_streak and on_ground,
        ground_count=history.ground_count + int(on_ground),
        previous_mean_z=float(t.mean_z[action]),
    )
