"""The Verify skill on the camera checks the whole assembly: a piece placed earlier and knocked out of its
cells after its own check is reported `misplaced` with its letter, while the pieces still in place are not.
Ground truth only sets the scene up."""

import numpy as np
import pytest
from assembly_scene import build_assembly as build_scene

from skills.perception.rigid import make_transform
from trees.wiring import execute


def build_assembly(knocked: int | None):
    """A run whose world model holds a 4-piece partial cube, set into the simulator where planned, except the
    piece `knocked` (an index; nothing rests on the third one), which lies on the table 20 cm away."""

    def move(k, pose, targets, table_z, size):
        if k != knocked:
            return pose
        return make_transform(pose[:3, :3], [0.30, 0.12, pose[2, 3] - targets[:, 2].min() + table_z + size / 2])

    run, plan, _ = build_scene(move)
    return run, plan


@pytest.mark.parametrize("knocked", [None, 2])
def test_verify_reports_an_earlier_piece_knocked_out_of_the_assembly(knocked):
    run, plan = build_assembly(knocked)
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    if knocked is None:
        assert report.success, [f.message for f in misplaced]
        return
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", plan[knocked][0])]
    assert "placed earlier" in misplaced[0].message and "see through" in misplaced[0].message
    assert run.world.failures.pending is misplaced[0]


def test_a_piece_in_cells_planned_empty_fails_the_last_placement():
    # The fourth piece is in the simulator but not in the world model: its cubes are matter where no placed piece
    # should be (as the fourth cube of a P placed as a V, trial seed 30246), blamed on the last placement.
    run, plan, _ = build_scene()
    run.world.assembly.placed.pop()
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", plan[2][0])]
    assert "should be empty" in misplaced[0].message


def test_a_piece_off_its_cells_is_one_symptom_not_two(monkeypatch):
    # A last piece off its cells leaves stray matter in cells planned empty too (trial seed 30124's Z on its
    # neighbours' tops: 9.2 mm off and 875 stray points): one `misplaced`, or it would spend its take-out budget
    # twice. Here the observer finds no fit of the last piece and reports stray points.
    run, plan = build_assembly(None)
    observer = type(run.cell.observer)
    monkeypatch.setattr(observer, "observe_placed", lambda self, views, letter, planned, others: None)
    monkeypatch.setattr(observer, "stray_points", lambda self, views, filled, empty: np.zeros((500, 3)))
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", plan[3][0])]
    assert "not seen" in misplaced[0].message


@pytest.mark.parametrize("swapped", [False, True])
def test_another_piece_inside_the_last_pieces_cells_fails_it_although_the_fit_passes(monkeypatch, swapped):
    # Seed 40179: a V picked as B went into B's cells, its three cubes inside B's four; the fit passed and no
    # point was stray. Here the last piece (Z) is swapped for V in three of its cells, and the fit is made to pass
    # (it returns the planned cubes): only the seen-through check of the last piece can tell, as it must.
    from skills.nodes.cell import PieceObservation
    from skills.nodes.geometry import assembly_point
    from skills.nodes.observers import planned_pose
    from skills.perception.piece_models import piece_model

    def move(k, pose, targets, table_z, size):
        if not swapped or k != 3:
            return pose
        return make_transform(pose[:3, :3], [0.30, 0.12, pose[2, 3] - targets[:, 2].min() + table_z + size / 2])

    run, plan, sim = build_scene(move)
    last = run.world.assembly.placed[-1]
    assert last.letter == "Z"
    truth = run.backend.ground_truth()
    expected = np.array([assembly_point(run.cell.layout, c, truth.table_z) for c in last.cells])
    if swapped:
        inside = [c for c in last.cells if c != (0, 1, 2)]  # V's L-tromino; the top cube missing shows
        size = truth.domain.pieces["V"].cube_size
        targets = np.array([assembly_point(run.cell.layout, c, truth.table_z) for c in inside])
        model = piece_model("V")
        sim.set_piece_pose("V", planned_pose(model.cell_centers() * size / model.cube_size, targets))
    observer = type(run.cell.observer)
    monkeypatch.setattr(observer, "observe_placed", lambda self, views, letter, planned, others: PieceObservation(
        letter, expected, np.eye(6) * 1e-6, 0.025))
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    if not swapped:
        assert report.success, [f.message for f in misplaced]
        return
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", "Z")]
    assert "another piece than the planned one" in misplaced[0].message and "see through" in misplaced[0].message


def test_a_last_piece_off_its_cells_leaves_neighbours_without_a_fit_for_the_next_verify(monkeypatch):
    # Seed 50104: T landed 12 mm high on its neighbours; B, P and Z, all within 5 mm of their cells, read "nothing
    # of it is left" (their checks saw T instead) and taking them out knocked A. With the last piece off, only a
    # neighbour whose own fit is off is reported; one without a fit waits for the next Verify.
    from skills.nodes.cell import PieceObservation
    from skills.perception.verification import PieceInPlace

    run, plan = build_assembly(None)
    observer = type(run.cell.observer)
    real_placed = observer.observe_placed

    def last_off(self, views, letter, planned, others):
        seen = real_placed(self, views, letter, planned, others)
        return PieceObservation(letter, np.asarray(seen.cube_centres) + [0.0, 0.0, 0.012], seen.covariance,
                                seen.cube_size)

    def checks(self, views, placed):
        # The first earlier piece shows no fit (as B, P and Z did), the second a fit 9 mm off; both see-through.
        letters = [letter for letter, _ in placed]
        out = [PieceInPlace(letters[0], None, None, 100, 100), PieceInPlace(letters[1], None, 0.009, 100, 100)]
        return out + [PieceInPlace(k, None, 0.001, 400, 0) for k in letters[2:]]

    monkeypatch.setattr(observer, "observe_placed", last_off)
    monkeypatch.setattr(observer, "check_assembly", checks)
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    assert not report.success
    assert [(f.kind, f.piece) for f in misplaced] == [("misaligned", plan[3][0]), ("misaligned", plan[1][0])]
    assert "mm off its cells" in misplaced[0].message and "fit is 9.0 mm off" in misplaced[1].message


def test_a_last_piece_missed_by_one_capture_is_looked_at_again_and_passes(monkeypatch):
    # Seed 71287: a missed detection at Verify's capture (an injected fault) read the placed L "not seen in the
    # assembly"; taking it out cascaded into 14 collision refusals and a failed run. Verify looks again first.
    run, plan = build_assembly(None)
    observer = type(run.cell.observer)
    real = observer.observe_placed
    calls = []

    def first_misses(self, views, letter, planned, others):
        calls.append(letter)
        return None if len(calls) == 1 else real(self, views, letter, planned, others)

    monkeypatch.setattr(observer, "observe_placed", first_misses)
    report = execute(run)
    misplaced = [f for f in run.world.failures.history if f.source.endswith("verify")]
    assert report.success and misplaced == []
    assert calls == [plan[3][0], plan[3][0]]
