"""The regrasp stand's bookkeeping: which piece PlanGrasp sees as occupying the stand before a flip, through the
same estimate transitions a run makes (a flip's dead reckoning, a look that finds or misses the piece)."""

from __future__ import annotations

import numpy as np

from skills.nodes.cell import PieceObservation
from skills.nodes.look import update_estimates
from skills.nodes.place import stand_occupant
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import piece_by_name
from world_model.state import AssemblySection, PieceEstimate, PieceLocation, PiecesSection

S = DEFAULT_LAYOUT.cube_size
STAND_TOP = DEFAULT_LAYOUT.regrasp_stand.top_z(DEFAULT_LAYOUT.table_height)


def _cubes(letter: str, at: np.ndarray) -> np.ndarray:
    """The piece's model cubes resting with their lowest layer's first cube centred at `at`."""
    cells = np.array(piece_by_name(letter).cells, dtype=float)
    cells -= cells.min(axis=0)
    return at + S * cells


def _on_stand() -> np.ndarray:
    x, y = DEFAULT_LAYOUT.regrasp_stand.center
    return _cubes("V", np.array([x - S / 2, y - S / 2, STAND_TOP + S / 2]))


def _on_table(x: float) -> np.ndarray:
    return _cubes("L", np.array([x, DEFAULT_LAYOUT.staging.center[1], S / 2]))


def _flipped_world() -> PiecesSection:
    """V just flipped onto the stand at t = 10 s (dead reckoning), L resting on the table, seen at t = 5 s."""
    cov = np.eye(6) * 1e-6
    return PiecesSection({"V": PieceEstimate("V", _on_stand(), cov, 10.0, PieceLocation.ON_STAND),
                          "L": PieceEstimate("L", _on_table(0.25), cov, 5.0, PieceLocation.ON_TABLE)})


def _look(pieces: PiecesSection, now: float, seen: dict[str, np.ndarray]) -> None:
    observations = [PieceObservation(k, c, np.eye(6) * 1e-6, S) for k, c in seen.items()]
    update_estimates(pieces, observations, now, ("L", "V"), DEFAULT_LAYOUT)


def test_a_piece_flipped_onto_the_stand_occupies_it_until_a_look():
    pieces = _flipped_world()
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "L") == "V"
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "V") is None


def test_a_look_that_sees_it_on_the_stand_keeps_it_there():
    pieces = _flipped_world()
    _look(pieces, 20.0, {"L": _on_table(0.25), "V": _on_stand()})
    assert pieces.estimates["V"].location is PieceLocation.ON_STAND
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "L") == "V"


def test_a_look_that_misses_it_frees_the_stand():
    # Seed 5038 / make run seed 7: the flipped piece was never seen again and PlanGrasp reported the stand as
    # taken until the run's budget ended.
    pieces = _flipped_world()
    _look(pieces, 20.0, {"L": _on_table(0.25)})
    assert pieces.estimates["V"].location is PieceLocation.UNKNOWN
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "L") is None


def test_a_piece_lost_while_picked_from_the_stand_blocks_it_until_the_next_look():
    # A grasp that closed on nothing at the stand leaves the piece UNKNOWN where it was: nothing has looked yet.
    pieces = _flipped_world()
    _look(pieces, 20.0, {"L": _on_table(0.25), "V": _on_stand()})
    pieces.set_location("V", PieceLocation.UNKNOWN)
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "L") == "V"
    _look(pieces, 30.0, {"L": _on_table(0.25)})
    assert stand_occupant(pieces, AssemblySection(), DEFAULT_LAYOUT, "L") is None


def test_placed_and_held_pieces_never_occupy_the_stand():
    pieces = _flipped_world()
    assembly = AssemblySection(placed=[])
    pieces.set_location("V", PieceLocation.IN_GRIPPER)
    assert stand_occupant(pieces, assembly, DEFAULT_LAYOUT, "L") is None
    pieces.set_location("V", PieceLocation.ON_TABLE)
    pieces.estimates["V"].cube_centres = _cubes("V", np.array([0.35, DEFAULT_LAYOUT.staging.center[1], S / 2]))
    assert stand_occupant(pieces, assembly, DEFAULT_LAYOUT, "L") is None
