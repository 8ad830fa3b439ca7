"""A piece only part of which the view sees must not take the letter of the piece its visible part looks like:
trial seed 30246's first look (one top view), where a P showing two of its three columns took the V, and the
true V was given the P by a free fit 190 mm off; the first pick then carried the P into the V's cells."""

import itertools
from types import SimpleNamespace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scene_render import PALETTE, PlacedPiece, Scene, SceneRenderer
from scipy.spatial.transform import Rotation

from skills.perception import detection
from skills.perception.identification import Hypothesis
from skills.perception.registration import ModelFit
from skills.perception.rigid import make_transform

# Model -> base (rotation vector, translation m) of the seven pieces as the simulator laid them out on seed 30246,
# moved onto the renderer's table at z = 0; the camera pose of the first look, moved the same way.
SEED_30246_LAYOUT = {
    "V": ((2.9349, 1.1205, 0.0), (0.3464, 0.3835, 0.0126)),
    "L": ((0.0001, -0.0001, -1.981), (0.4336, 0.2685, 0.0125)),
    "T": ((-1.414, 0.8116, -0.8116), (0.1821, 0.3671, 0.0309)),
    "Z": ((-0.6125, 1.8556, -1.8557), (0.3359, 0.2575, 0.0246)),
    "A": ((1.172, -1.2654, -1.2654), (0.4441, 0.3737, 0.0187)),
    "B": ((0.977, -1.3405, 0.977), (0.2481, 0.283, 0.019)),
    "P": ((0.0001, 0.0001, 2.067), (0.1557, 0.268, 0.0188)),
}
FIRST_LOOK = np.array([[1.0, 0.0009, -0.0005, 0.3], [0.0009, -1.0, -0.0001, 0.32],
                       [-0.0005, 0.0001, -1.0, 0.4907], [0.0, 0.0, 0.0, 1.0]])


def test_a_half_seen_p_does_not_take_the_v():
    pieces = [PlacedPiece(letter, make_transform(Rotation.from_rotvec(rotvec).as_matrix(), position), PALETTE[letter])
              for letter, (rotvec, position) in SEED_30246_LAYOUT.items()]
    renderer = SceneRenderer(Scene(pieces))
    try:
        views = [renderer.view(FIRST_LOOK, np.random.default_rng(0))]
    finally:
        renderer.close()
    result = detection.detect_pieces(views, detection.DetectionSettings(), seed=0)
    truth = {p.letter: p.pose[:3, 3] for p in pieces}
    found = {d.letter: d.pose[:3, 3] for d in result.detections}
    assert set(found) == set(truth)
    for letter, position in found.items():
        assert np.linalg.norm(position - truth[letter]) < 0.003, (letter, np.round(1000 * (position - truth[letter])))


def _hypothesis(letter: str, matched: int, mismatched: int = 0) -> Hypothesis:
    return Hypothesis(letter, 0, np.eye(4), matched, mismatched)


def test_the_best_covered_of_every_letter_is_registered_then_the_next_best():
    ordered = [_hypothesis(k, 2) for k in "VLTZAABBPP"]
    coverage = [0.63, 0.50, 0.49, 0.50, 0.57, 0.52, 0.50, 0.46, 0.49, 0.68]
    chosen = detection.hypotheses_to_fit(ordered, coverage, 0.48, 6)
    # Seed 30249's merged fragments: the second P, best covered, first; one of each letter even past `count`.
    assert [next(i for i, o in enumerate(ordered) if o is h) for h in chosen] == [9, 0, 4, 1, 3, 6, 2]
    clear = [_hypothesis("L", 3), _hypothesis("L", 3), _hypothesis("V", 2), _hypothesis("T", 2)]
    assert detection.hypotheses_to_fit(clear, [0.9, 0.95, 0.5, 0.8], 0.8, 2) == [clear[1], clear[3]]
    assert detection.hypotheses_to_fit(clear, [0.9, 0.95, 0.5, 0.8], 0.8, 4) == [clear[1], clear[3], clear[0]]


def _candidate(letter: str, score: float) -> detection._Candidate:
    # inlier fraction 1, rms 0: the score is 1 + coverage.
    fit = ModelFit(np.eye(4), np.eye(6), 0.0, 1.0, 100)
    return detection._Candidate(_hypothesis(letter, 1), fit, score - 1.0)


def _segment(points: int) -> SimpleNamespace:
    return SimpleNamespace(points=np.zeros((points, 3)))


def test_the_assignment_explains_the_segment_with_no_other_letter():
    settings = detection.DetectionSettings()
    half_seen_p = [_candidate("V", 1.78), _candidate("P", 1.76)]
    true_v = [_candidate("V", 1.75)]
    chosen = detection._assign_letters([(_segment(197), half_seen_p), (_segment(221), true_v)], settings)
    assert {i: c.hypothesis.letter for i, c in chosen.items()} == {0: "P", 1: "V"}


def test_a_fragment_does_not_take_the_letter_of_a_whole_piece():
    # Benchmark scene 122: an A split in two; its larger part fits V and A, its fragment fits V a little better
    # than the whole V does. The fragment stays unexplained (to be merged back into the A).
    settings = detection.DetectionSettings()
    entries = [(_segment(661), [_candidate("V", 1.941), _candidate("A", 1.925)]),
               (_segment(683), [_candidate("V", 1.891)]),
               (_segment(143), [_candidate("V", 1.911)])]
    chosen = detection._assign_letters(entries, settings)
    assert {i: c.hypothesis.letter for i, c in chosen.items()} == {0: "A", 1: "V"}


def test_a_segment_does_not_give_up_a_good_fit_for_a_poor_one():
    # Seed 70053: an upright V (V 1.770, A 1.598) and the upper half of an A split in two (V 1.562). Switching
    # the V to A to give the half its V lost 0.17; the half stays unexplained (to be merged with the A's rest).
    settings = detection.DetectionSettings()
    entries = [(_segment(153), [_candidate("V", 1.770), _candidate("A", 1.598)]),
               (_segment(146), [_candidate("V", 1.562)])]
    chosen = detection._assign_letters(entries, settings)
    assert {i: c.hypothesis.letter for i, c in chosen.items()} == {0: "V"}


# Scores within SWITCH_MARGIN of each other: every switch an augmenting path needs is allowed.
@given(st.lists(st.tuples(st.integers(60, 1000),
                          st.lists(st.tuples(st.sampled_from("VLTZ"), st.floats(1.76, 1.85)), max_size=3)),
                max_size=4))
def test_the_assignment_explains_as_many_segments_as_any_assignment(table):
    settings = detection.DetectionSettings()
    entries = [(_segment(points), [_candidate(letter, score) for letter, score in row]) for points, row in table]
    chosen = detection._assign_letters(entries, settings)
    letters = [c.hypothesis.letter for c in chosen.values()]
    assert len(letters) == len(set(letters))
    for index, candidate in chosen.items():
        assert any(c is candidate for c in entries[index][1])
    options = [{letter for letter, _ in row} | {None} for _, row in table]
    most = max((sum(x is not None for x in pick) for pick in itertools.product(*options)
                if len([x for x in pick if x]) == len({x for x in pick if x})), default=0)
    assert len(chosen) == most
