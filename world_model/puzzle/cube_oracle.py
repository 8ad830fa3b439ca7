"""Bitset-level oracle for the 3x3x3 cube in the `action_space` indexing, for the learned policy:
legal actions, "can this state still be completed", and one completion.

A state is (occupancy bits, remaining pieces mask): bit x + 3y + 9z is cell (x, y, z); bit i of the
pieces mask is PIECES[i] (V L T Z A B P). "Legal" means the action lies inside the cube, its piece
remains, and (when buildable) it can be lowered straight down and rests on the floor or on cubes.
Answers are memoised per state for the life of the process.
"""

from __future__ import annotations

import random

import numpy as np

from world_model.puzzle.action_space import (
    ACTION_BITS,
    ACTION_INSIDE,
    ACTION_PIECE,
    CUBE_CELLS,
    INSIDE_ACTIONS,
    N_ACTIONS,
)
from world_model.puzzle.board import board_of
from world_model.puzzle.completion import Completer

CUBE_BOARD = board_of(CUBE_CELLS)

# Board ids are the inside actions in ascending order (both are piece, orientation, anchor-index major).
PLACEMENT_ACTION: np.ndarray = INSIDE_ACTIONS
ACTION_PLACEMENT: np.ndarray = np.full(N_ACTIONS, -1, dtype=np.int64)
ACTION_PLACEMENT[INSIDE_ACTIONS] = np.arange(len(INSIDE_ACTIONS))
ACTION_ABOVE: np.ndarray = np.zeros(N_ACTIONS, dtype=np.uint32)
ACTION_SUPPORT: np.ndarray = np.zeros(N_ACTIONS, dtype=np.uint32)
ACTION_ABOVE[INSIDE_ACTIONS] = CUBE_BOARD.above
ACTION_SUPPORT[INSIDE_ACTIONS] = CUBE_BOARD.support
ACTION_PIECE_BIT: np.ndarray = (np.uint32(1) << ACTION_PIECE.astype(np.uint32)).astype(np.uint32)
for _table in (ACTION_PLACEMENT, ACTION_ABOVE, ACTION_SUPPORT, ACTION_PIECE_BIT):
    _table.setflags(write=False)
if not (ACTION_BITS[INSIDE_ACTIONS] == np.array(CUBE_BOARD.masks, dtype=np.uint32)).all():
    raise AssertionError("cube board ids and inside actions disagree")

_COMPLETERS = {True: Completer(CUBE_BOARD, buildable=True), False: Completer(CUBE_BOARD, buildable=False)}


def legal_actions(occupancy_bits: int, remaining_pieces_mask: int, buildable: bool = True) -> np.ndarray:
    """Bool mask over the 2,484 actions that can be taken now (see the module docstring)."""
    occ = np.uint32(occupancy_bits)
    legal = (
        ACTION_INSIDE & (ACTION_PIECE_BIT & np.uint32(remaining_pieces_mask) != 0) & (ACTION_BITS & occ == 0)
    )
    if buildable:
        legal &= (ACTION_ABOVE & occ == 0) & (ACTION_SUPPORT & occ == ACTION_SUPPORT)
    return legal


def after(occupancy_bits: int, remaining_pieces_mask: int, action: int) -> tuple[int, int]:
    """The state after taking an action (no legality check)."""
    return occupancy_bits | int(ACTION_BITS[action]), remaining_pieces_mask & ~int(ACTION_PIECE_BIT[action])


def random_played_state(rng: random.Random, max_pieces: int = 6) -> tuple[int, int]:
    """A state reached by placing random legal (buildable) actions for 1..max_pieces pieces of a random order;
    stops early at a dead end, so the state may be unfinishable (what random play really reaches)."""
    occ, rem = 0, (1 << len(np.unique(ACTION_PIECE))) - 1
    order = list(range(len(np.unique(ACTION_PIECE))))
    rng.shuffle(order)
    for piece in order[: rng.randint(1, max_pieces)]:
        legal = np.flatnonzero(legal_actions(occ, rem) & (ACTION_PIECE == piece))
        if len(legal) == 0:
            break
        occ, rem = after(occ, rem, int(rng.choice(legal)))
    return occ, rem


def completable(occupancy_bits: int, remaining_pieces_mask: int, buildable: bool = True) -> bool:
    """Whether the remaining pieces can still fill the cube (in an executable order when buildable)."""
    return _COMPLETERS[buildable].completable(occupancy_bits, remaining_pieces_mask)


def completion(
    occupancy_bits: int, remaining_pieces_mask: int, buildable: bool = True
) -> tuple[int, ...] | None:
    """Action indices that fill the cube from this state (an executable order when buildable), or None."""
    found = _COMPLETERS[buildable].completion(occupancy_bits, remaining_pieces_mask)
    return None if found is None else tuple(int(PLACEMENT_ACTION[i]) for i in found)


def completable_actions(
    occupancy_bits: int, remaining_pieces_mask: int, buildable: bool = True
) -> np.ndarray:
    """Bool mask of the legal actions after which the cube can still be completed."""
    mask = legal_actions(occupancy_bits, remaining_pieces_mask, buildable)
    for action in np.flatnonzero(mask):
        if not completable(*after(occupancy_bits, remaining_pieces_mask, int(action)), buildable=buildable):
            mask[action] = False
    return mask


def clear_memo() -> None:
    """Forget every memoised answer (for timing cold queries)."""
    for completer in _COMPLETERS.values():
        completer.memo.clear()
