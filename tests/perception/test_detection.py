"""Detection on MuJoCo-rendered frames with 2 mm depth noise: each stage, then whole scenes with touching
pieces, a missing piece, pieces on their side and a partly hidden piece."""

import numpy as np
import pytest
from scene_render import PALETTE, PlacedPiece, Scene, SceneRenderer, look_at, random_layout, resting_pose

from skills.perception import detection
from skills.perception.identification import match_pieces, observe_grid, table_raster
from skills.perception.piece_models import all_piece_models, piece_model, symmetric_rotation_error
from skills.perception.segmentation import segment_objects
from skills.perception.table_plane import Plane
from world_model.cell_layout import DEFAULT_LAYOUT

CENTRE = np.array([*DEFAULT_LAYOUT.staging.center, 0.0])


def camera_poses(centre=CENTRE, count=5, distance=0.5, tilt=30.0):
    poses = [look_at(centre + [0, 0, distance], centre)]
    for k in range(count - 1):
        a = 2 * np.pi * k / (count - 1) + 0.3
        d = distance * np.sin(np.radians(tilt))
        poses.append(look_at(centre + [d * np.cos(a), d * np.sin(a), distance * np.cos(np.radians(tilt))], centre))
    return poses


def render_views(pieces, seed, count=5, boxes=(), centre=CENTRE):
    rng = np.random.default_rng(seed)
    renderer = SceneRenderer(Scene(list(pieces), list(boxes)))
    try:
        return [renderer.view(pose, rng) for pose in camera_poses(centre, count)]
    finally:
        renderer.close()


def errors(detected, truth):
    model = piece_model(detected.letter)
    return (
        float(np.linalg.norm(detected.pose[:3, 3] - truth[:3, 3])),
        float(np.degrees(symmetric_rotation_error(model, truth[:3, :3], detected.pose[:3, :3]))),
    )


def assert_all_found(result, pieces, position_mm=1.5, rotation_deg=3.0):
    found = {d.letter: d for d in result.detections}
    assert sorted(found) == sorted(p.letter for p in pieces)
    for piece in pieces:
        position, rotation = errors(found[piece.letter], piece.pose)
        assert position < position_mm / 1000 and rotation < rotation_deg, (piece.letter, position, rotation)


@pytest.fixture(scope="module")
def apart_scene():
    pieces = random_layout(np.random.default_rng(11))
    return pieces, render_views(pieces, 11)


def test_stages_table_segments_and_grids(apart_scene):
    pieces, views = apart_scene
    points, colors, _ = detection.fuse_views(views[:1], 3)
    plane = detection.fit_table_plane(points)
    assert abs(plane.offset) < 0.001 and plane.normal[2] > 0.9999
    on_table, above = detection.split_table(points, plane, 0.004)
    segments = segment_objects(points[above], colors[above])
    assert len(segments) == 7
    table = table_raster(points[on_table], plane)
    models = all_piece_models()
    for segment in segments:
        grid = observe_grid(segment.points, plane, 0.025, table)
        nearest = min(pieces, key=lambda p: np.linalg.norm(p.pose[:2, 3] - segment.points[:, :2].mean(axis=0)))
        letters = [h.letter for h in match_pieces(grid, models)]
        assert nearest.letter in letters


def test_seven_pieces_apart_are_all_identified_and_localised(apart_scene):
    pieces, views = apart_scene
    result = detection.detect_pieces(views)
    assert_all_found(result, pieces, position_mm=1.0, rotation_deg=2.0)
    assert not result.unexplained
    for d in result.detections:
        sigma = np.sqrt(np.diag(d.covariance))
        assert np.all(sigma[:3] < 0.001) and np.all(sigma[3:] < np.radians(2))
        assert np.all(np.linalg.eigvalsh(d.covariance) > 0)


@pytest.mark.parametrize("same_colour", [False, True])
def test_touching_pieces_are_separated_and_identified(same_colour):
    # L and T flat, P standing, pushed together face to face: one voxel component. Distinct colours are
    # split by colour; same-coloured pieces by an exact cover of the merged footprint.
    s = DEFAULT_LAYOUT.cube_size
    x, y = 0.25, 0.30
    grey = (0.6, 0.6, 0.62)
    pieces = [
        PlacedPiece("L", resting_pose("L", 0, 0.0, (x, y)), grey if same_colour else PALETTE["L"]),
        PlacedPiece("T", resting_pose("T", 0, 0.0, (x, y + 2 * s + 0.0002)), grey if same_colour else PALETTE["T"]),
        PlacedPiece("P", resting_pose("P", 0, 0.0, (x + 3 * s + 0.0002, y + s)), grey if same_colour else PALETTE["P"]),
    ]
    views = render_views(pieces, 3, centre=np.array([x + 2 * s, y + 1.5 * s, 0.0]))
    points, colors, _ = detection.fuse_views(views, 4)
    plane = detection.fit_table_plane(points)
    assert len(segment_objects(points[detection.split_table(points, plane, 0.004)[1]], None)) == 1
    result = detection.detect_pieces(views)
    assert_all_found(result, pieces)


def test_missing_piece_is_not_invented():
    pieces = [p for p in random_layout(np.random.default_rng(5)) if p.letter != "Z"]
    result = detection.detect_pieces(render_views(pieces, 5))
    assert "Z" not in {d.letter for d in result.detections}
    assert_all_found(result, pieces)


@pytest.mark.parametrize("letter", ["L", "T", "P", "A"])
def test_piece_on_its_side(letter):
    # The orientation of the piece that stands tallest: on its end or on its side.
    model = piece_model(letter)
    tallest = max(range(len(model.footprints)), key=lambda k: model.footprints[k].heights.max())
    pieces = [PlacedPiece(letter, resting_pose(letter, tallest, 0.7, (0.29, 0.31)), PALETTE[letter])]
    result = detection.detect_pieces(render_views(pieces, 7, centre=np.array([0.30, 0.32, 0.0])))
    assert_all_found(result, pieces)


def test_partly_hidden_piece_behind_a_tall_block():
    # The 10 cm block hides a corner of the Z from the oblique views on its side.
    pieces = [PlacedPiece("Z", resting_pose("Z", 0, 0.4, (0.28, 0.30)), PALETTE["Z"])]
    block = ((0.372, 0.30, 0.05), (0.012, 0.04, 0.05), (0.5, 0.5, 0.5))
    views = render_views(pieces, 9, boxes=[block])
    for subset in (views, *([v] for v in views[1:3])):
        result = detection.detect_pieces(subset)
        assert [d.letter for d in result.detections] == ["Z"]
        position, rotation = errors(result.detections[0], pieces[0].pose)
        assert position < 0.0015 and rotation < 3.0
        assert len(result.unexplained) == 1  # the block


def test_perception_pass_updates_tracks_and_map(apart_scene):
    from skills.perception.pipeline import perceive_scene
    from world_model.point_map import PointMap
    from world_model.tracking import PieceTracker

    pieces, views = apart_scene
    tracker, point_map = PieceTracker(), PointMap(voxel_size=0.002)
    first = perceive_scene(views[:3], 0.0, tracker, point_map, letters="VLTZABP")
    second = perceive_scene(views[2:], 1.0, tracker, point_map, letters="VLTZABP")
    assert not first.rejected and not second.rejected
    assert not second.too_uncertain
    for piece in pieces:
        estimate = tracker.estimate(piece.letter)
        assert estimate.updates == 2
        assert np.linalg.norm(estimate.position - piece.pose[:3, 3]) < 0.001
    assert len(point_map.views) == 6 and len(point_map) > 20000


def tipped(letter: str, tilt_deg: float, xy, yaw: float = 0.5) -> np.ndarray:
    """A flat-lying piece turned by `tilt_deg` about a horizontal axis and lowered until its lowest surface
    point touches the table: a piece knocked onto an edge or leaning on something."""
    model = piece_model(letter)
    flat = resting_pose(letter, 0, yaw, xy)
    c, s = np.cos(np.radians(tilt_deg)), np.sin(np.radians(tilt_deg))
    turn = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    pose = flat.copy()
    pose[:3, :3] = turn @ flat[:3, :3]
    lowest = np.min((model.surface @ pose[:3, :3].T)[:, 2])
    pose[2, 3] = -lowest
    return pose


@pytest.mark.parametrize(("letter", "tilt"), [("L", 30.0), ("T", 35.0)])
def test_piece_tipped_onto_an_edge_is_found_in_any_orientation(letter, tilt):
    # No cube axis is vertical, so the column grid cannot match it: the free-orientation fit finds it.
    pieces = [PlacedPiece(letter, tipped(letter, tilt, (0.29, 0.31)), PALETTE[letter]),
              PlacedPiece("Z", resting_pose("Z", 0, 0.2, (0.20, 0.36)), PALETTE["Z"])]
    result = detection.detect_pieces(render_views(pieces, 8, centre=np.array([0.28, 0.32, 0.0])))
    assert_all_found(result, pieces, position_mm=2.5, rotation_deg=4.0)


def test_a_blank_view_is_no_data_not_a_crash():
    """A camera blackout during a look gives all-zero depth: RuntimeError, which Perceive reports as no data."""
    from skills.perception.detection import detect_pieces
    from skills.perception.views import DepthView
    from world_model.robot.tooling import D435I

    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])  # looking straight down
    pose[:3, 3] = (0.4, 0.2, 0.5)
    blank = DepthView(np.zeros((D435I.intrinsics.height, D435I.intrinsics.width), np.float32), None,
                      D435I.intrinsics, pose)
    with pytest.raises(RuntimeError, match="blank or blocked"):
        detect_pieces([blank])


def test_detection_depends_on_its_views_and_seed_not_on_opencvs_global_rng(monkeypatch):
    # cv2.kmeans (the colour splits) draws from OpenCV's global RNG: trial seed 10090's five views missed the
    # T on the stand in one call and found it in the next. The same views and seed must give the same splits.
    import cv2

    s = DEFAULT_LAYOUT.cube_size
    x, y = 0.25, 0.30
    pieces = [PlacedPiece("L", resting_pose("L", 0, 0.0, (x, y)), PALETTE["L"]),
              PlacedPiece("T", resting_pose("T", 0, 0.0, (x, y + 2 * s + 0.0002)), PALETTE["T"])]
    views = render_views(pieces, 3, count=3, centre=np.array([x + s, y + 1.5 * s, 0.0]))
    labels: list[list[np.ndarray]] = []
    kmeans = cv2.kmeans

    def recording_kmeans(*args, **kwargs):
        # What the k-means++ initialisation would draw from the global RNG here (the draw advances it alike in
        # both calls), and the labels.
        draw = np.zeros(4)
        cv2.randu(draw, 0.0, 1.0)
        result = kmeans(*args, **kwargs)
        labels[-1].append(np.concatenate([draw, result[1].ravel()]))
        return result

    monkeypatch.setattr(cv2, "kmeans", recording_kmeans)
    poses = []
    for global_seed in (1, 987654):
        cv2.setRNGSeed(global_seed)
        labels.append([])
        poses.append({d.letter: d.pose for d in detection.detect_pieces(views, seed=4).detections})
    assert labels[0], "the scene must need a colour split"
    assert len(labels[0]) == len(labels[1])
    assert all(np.array_equal(a, b) for a, b in zip(*labels, strict=True))
    assert poses[0].keys() == poses[1].keys() and all(np.array_equal(poses[0][k], poses[1][k]) for k in poses[0])


def test_free_fits_are_assigned_with_the_free_coverage_bar(monkeypatch):
    # A piece fitted in any orientation is accepted at 85 % inliers and 70 % coverage; assigning its letter
    # with the column grid's 75 % dropped trial seed 10090's upright T (90 % / 74.7 %, 0.6 mm off).
    settings = detection.DetectionSettings()
    assert settings.min_free_coverage < 0.72 < settings.min_coverage
    model = piece_model("T")
    pose = np.eye(4)
    fit = detection.ModelFit(pose, np.eye(6) * 1e-8, 0.001, 0.9, 300)
    monkeypatch.setattr(detection, "free_hypotheses", lambda *args, **kwargs: [("T", fit)])
    monkeypatch.setattr(detection, "_judge", lambda *args, **kwargs: (0.72, 1.0))
    segment = detection.Segment(model.surface[:200] + [0.3, -0.3, 0.12], None)
    table = Plane(np.array([0.0, 0.0, 1.0]), -0.1)
    found, left = detection._explain_tilted([segment], {"T": model}, [], settings, np.random.default_rng(0), table)
    assert [d.letter for d in found] == ["T"] and left == []
    monkeypatch.setattr(detection, "_judge", lambda *args, **kwargs: (0.69, 1.0))
    found, left = detection._explain_tilted([segment], {"T": model}, [], settings, np.random.default_rng(0), table)
    assert found == [] and len(left) == 1


def test_a_free_fit_with_a_cube_below_the_table_is_refused(monkeypatch):
    # Seed 70224: an upright T fitted as a column of three standing 12 mm into the table (coverage 0.82: no
    # camera sees below the table); the pick's fingers met the T.
    model = piece_model("T")
    fit = detection.ModelFit(np.eye(4), np.eye(6) * 1e-8, 0.001, 0.9, 300)
    monkeypatch.setattr(detection, "free_hypotheses", lambda *args, **kwargs: [("T", fit)])
    monkeypatch.setattr(detection, "_judge", lambda *args, **kwargs: (0.82, 1.0))
    segment = detection.Segment(model.surface[:200], None)
    lowest = float(model.cell_centers()[:, 2].min())
    for table_z, seen in ((lowest - model.cube_size / 2, True), (lowest - model.cube_size / 2 + 0.004, True),
                          (lowest, False)):
        found, _ = detection._explain_tilted([segment], {"T": model}, [], detection.DetectionSettings(),
                                             np.random.default_rng(0), Plane(np.array([0.0, 0.0, 1.0]), table_z))
        assert bool(found) is seen, table_z


def test_of_two_fits_that_share_space_the_smaller_segment_loses_its_letter():
    # Seed 70121: a one-cube fragment of an upright Z (78 points) took the V, whose other cubes lay inside the Z
    # fitted to the rest (323 points); the true V was left unexplained.
    from skills.perception.identification import Hypothesis
    from skills.perception.rigid import make_transform

    models = all_piece_models(DEFAULT_LAYOUT.cube_size)
    s = DEFAULT_LAYOUT.cube_size

    def chosen_at(letter, offset):
        fit = detection.ModelFit(make_transform(np.eye(3), offset), np.eye(6), 0.001, 0.9, 100)
        return detection._Candidate(Hypothesis(letter, 0, fit.pose, 0, 0), fit, 0.9)

    def segment(n):
        return (detection.Segment(np.zeros((n, 3)), None), [])

    entries = [segment(323), segment(78)]
    inside = {0: chosen_at("Z", [0.3, 0.3, 0.05]), 1: chosen_at("V", [0.3 + 0.2 * s, 0.3, 0.05])}
    assert set(detection._drop_interpenetrating(inside, entries, models)) == {0}
    entries = [segment(78), segment(323)]
    assert set(detection._drop_interpenetrating(inside, entries, models)) == {1}
    apart = {0: chosen_at("Z", [0.3, 0.3, 0.05]), 1: chosen_at("V", [0.3, 0.3, 0.05 + 2 * s])}
    assert set(detection._drop_interpenetrating(apart, [segment(323), segment(78)], models)) == {0, 1}


def test_free_fits_judge_grazing_faces_first_and_skip_them_only_as_a_second_chance(monkeypatch):
    # No-fault trial 100040: with grazing faces skipped from the start, an upright V took the P it is part of
    # (coverage 1.0) and the P the V's segment; fault trial 101118's flat V, at 0.685 with its grazing faces,
    # was only found without them (0.90). So the first pass judges every face, and a segment left unexplained
    # is judged again without the grazing ones, at the higher second-chance bar, for the letters still free.
    from skills.perception.rigid import make_transform

    settings = detection.DetectionSettings()
    models = {"V": piece_model("V"), "P": piece_model("P")}
    places = (0.3, 0.5)  # x of the P's segment and of the V's
    segments = [detection.Segment(models["P"].surface[:200] + [places[0], -0.3, 0.12], None),
                detection.Segment(models["V"].surface[:200] + [places[1], -0.3, 0.12], None)]

    def hypotheses(points, *args, **kwargs):
        pose = make_transform(np.eye(3), [round(float(points[:, 0].mean()), 1), -0.3, 0.12])
        fit = detection.ModelFit(pose, np.eye(6) * 1e-8, 0.001, 0.9, 300)
        return [("V", fit), ("P", fit)]

    # (segment, letter) -> coverage judged with grazing faces, without them.
    coverage = {(0, "V"): (0.60, 1.00), (0, "P"): (0.93, 0.93), (1, "V"): (0.76, 0.80), (1, "P"): (0.20, 0.77)}
    incidences = []

    def judge(model, pose, views, min_incidence=0.0):
        incidences.append(min_incidence)
        return coverage[(places.index(round(float(pose[0, 3]), 1)), model.letter)][min_incidence > 0], 1.0

    monkeypatch.setattr(detection, "free_hypotheses", hypotheses)
    monkeypatch.setattr(detection, "_judge", judge)
    table = Plane(np.array([0.0, 0.0, 1.0]), -0.1)

    def explained():
        found, left = detection._explain_tilted(segments, models, [], settings, np.random.default_rng(0), table)
        return sorted((d.letter, round(float(d.pose[0, 3]), 1)) for d in found), len(left)

    assert explained() == ([("P", 0.3), ("V", 0.5)], 0)
    assert set(incidences) == {0.0}  # both explained in the first pass: no second chance
    coverage[(1, "V")] = (0.65, 0.90)  # the V unexplained with its grazing faces: found without them
    assert explained() == ([("P", 0.3), ("V", 0.5)], 0)
    coverage[(1, "V")] = (0.65, 0.80)  # under the second chance's bar
    assert explained() == ([("P", 0.3)], 1)
