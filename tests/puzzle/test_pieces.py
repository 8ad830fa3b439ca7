"""The seven pieces and the 24 rotations: counts are facts (see shared/seed/ERRATA.md)."""

import numpy as np
import pytest

from world_model.puzzle.pieces import PIECES, piece_by_name
from world_model.puzzle.rotations import ROTATIONS, normalize, orientations


def test_24_distinct_proper_rotations():
    assert len(ROTATIONS) == 24
    assert len({m.tobytes() for m in ROTATIONS}) == 24
    for m in ROTATIONS:
        assert round(np.linalg.det(m)) == 1
        assert (m @ m.T == np.eye(3, dtype=int)).all()
    assert (ROTATIONS[0] == np.eye(3, dtype=int)).all()


@pytest.mark.parametrize(
    "letter,count", [("V", 12), ("L", 24), ("T", 12), ("Z", 12), ("A", 12), ("B", 12), ("P", 8)]
)
def test_orientation_counts(letter, count):
    assert len(orientations(piece_by_name(letter).cells)) == count


def test_total_orientations_is_92_and_cells_sum_to_27():
    assert sum(len(orientations(p.cells)) for p in PIECES) == 92
    assert sum(p.size for p in PIECES) == 27


def test_screw_pieces_are_mirror_images_not_rotations():
    a, b = piece_by_name("positive"), piece_by_name("negative")
    mirrored = normalize([(y, x, z) for x, y, z in a.cells])
    assert mirrored in orientations(b.cells)
    assert mirrored not in orientations(a.cells)


def test_unknown_piece_name_lists_known_names():
    with pytest.raises(KeyError, match="expected one of"):
        piece_by_name("Q")
