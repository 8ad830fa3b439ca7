"""Piece detection on the table from one or several filtered views: table removal, segmentation,
identification by geometry, and registration of each piece model to its points, with a covariance."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from scipy.spatial import cKDTree

from skills.perception.cloud import view_points
from skills.perception.free_fit import free_hypotheses, surface_normals
from skills.perception.identification import (
    Hypothesis,
    TableRaster,
    decompose,
    match_pieces,
    observe_grid,
    table_raster,
)
from skills.perception.piece_models import PieceModel, all_piece_models
from skills.perception.registration import ModelFit, RegistrationSettings, register_to_model
from skills.perception.rigid import apply, invert
from skills.perception.segmentation import (
    Segment,
    segment_objects,
    split_by_color,
    split_level_faces_by_color,
)
from skills.perception.table_plane import Plane, fit_table_plane, split_table
from skills.perception.verification import judge_surface
from skills.perception.views import DepthView
from world_model.cell_layout import DEFAULT_LAYOUT, Stand

_DEPTH_MATCH = 0.005  # a model point and an observed depth this close (m, along the ray) agree
_MIN_INCIDENCE = 0.25  # cosine between view ray and surface normal (75 deg) below which a point is not judged


@dataclass(frozen=True)
class Detection:
    """One identified piece: letter, pose (model -> base; model origin = the piece's centroid), 6x6 covariance
    over [position (m), rotation (rad)] in base axes, and the fit quality behind it."""

    letter: str
    pose: np.ndarray
    covariance: np.ndarray
    rms: float
    inlier_fraction: float
    coverage: float
    num_points: int
    alternatives: int  # other hypotheses that fitted nearly as well (0 = unambiguous)


@dataclass(frozen=True)
class DetectionSettings:
    """Tunable thresholds of the detection pipeline (metres unless stated)."""

    cube_size: float = DEFAULT_LAYOUT.cube_size
    stride: int = 4  # use every stride-th pixel in each direction
    table_clearance: float = 0.004
    max_height: float = 0.12
    xy_min: tuple[float, float] = (-1.0, -1.0)
    xy_max: tuple[float, float] = (1.0, 1.0)
    # (low xy, high xy) boxes whose points are left out, e.g. the assembly: a search view that sees the pieces
    # already placed must not take them for pieces still to place.
    excluded_areas: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    # Base-frame height above which points in the excluded areas are kept (None: the whole column is left
    # out): a piece that fell onto the assembly lies above the pieces placed so far.
    excluded_below: float | None = None
    # (low xyz, high xyz) base-frame boxes whose points are left out: known geometry such as the fixture and
    # the placed pieces' planned cubes, so that a piece lying beside or against them is still found.
    excluded_boxes: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = ()
    min_segment_points: int = 60
    max_fit_points: int = 300
    hypotheses_to_fit: int = 6
    # Grid hypotheses whose coverage at their grid pose is more than this below the best are not registered.
    prescreen_margin: float = 0.15
    min_inlier_fraction: float = 0.8
    min_coverage: float = 0.75
    # Coverage judges only what some image frames. A fit most of whose surface lies outside every view is a
    # letter given to a fragment: fault trial 101041's Z, slipped into the footprint at the views' edge, showed
    # one cube, took the V (28 % framed, coverage 0.97), and the V took the Z. Right fits read 0.69 and up.
    min_framed: float = 0.5
    # A fit in any orientation (a piece on an edge or leaning) has more freedom to explain a fragment of
    # another piece: a higher bar, and only for segments left unexplained while letters are still missing.
    min_free_points: int = 100
    min_free_inlier_fraction: float = 0.85
    min_free_coverage: float = 0.7  # a piece on its edge shows grazing faces: mixed pixels at their rims
    # The free fit's second chance, judged without grazing faces, has less evidence and a higher bar: 101118's
    # flat V read 0.90 there; a B in a top-only view (tests/skills/look_twice.yaml) read 0.76 as an A.
    min_grazing_free_coverage: float = 0.85
    # kiss-icp stops once an update moves the pose by less than this twist norm: 1e-3 instead of 1e-4 halves
    # the iterations (5 instead of 11 on average) with the same pose errors (17 cached scenes: median
    # 0.47 mm / 0.51 deg, p95 0.89 mm / 1.17 deg, against 0.47 / 0.57 and 0.91 / 1.23).
    registration: RegistrationSettings = field(default_factory=lambda: RegistrationSettings(convergence=1e-3))


@dataclass(frozen=True)
class SceneDetections:
    """Everything one perception pass found: detections, the table plane, and segments nothing explained."""

    detections: list[Detection]
    plane: Plane
    unexplained: list[Segment]


@dataclass(frozen=True)
class _Candidate:
    hypothesis: Hypothesis
    fit: ModelFit
    coverage: float
    framed: float = 1.0  # of the model surface facing some camera, the fraction inside a facing camera's image

    @property
    def score(self) -> float:
        """Ranking of hypotheses: agreement both ways (points on the model, model where points are seen)."""
        return self.fit.inlier_fraction + self.coverage - 0.1 * self.fit.rms / 0.002


MIN_AREA_POINTS = 100  # fewer depth returns than this in the search area is no view of the table at all


def fuse_views(views: Sequence[DepthView], stride: int) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Base-frame points and colours of several views stacked, and the camera centres."""
    clouds = [view_points(v, stride) for v in views]
    points = np.concatenate([c[0] for c in clouds])
    colors = None if any(c[1] is None for c in clouds) else np.concatenate([c[1] for c in clouds])
    return points, colors, np.array([c[2] for c in clouds])


def _coverage(model: PieceModel, pose: np.ndarray, views: Sequence[DepthView]) -> float:
    # Render-and-compare: of the model points some camera should see (in its image, facing it, nothing
    # observed in front of them), the fraction where the camera saw a surface at that depth rather than
    # through it. A wrong hypothesis puts cubes where a camera sees the table behind.
    return _judge(model, pose, views)[0]


def _judge(model: PieceModel, pose: np.ndarray, views: Sequence[DepthView],
           min_incidence: float = 0.0) -> tuple[float, float]:
    # _coverage, and how much of the model any view frames (DetectionSettings.min_framed). With `min_incidence`
    # (the free fit's second chance, `_MIN_INCIDENCE`), faces a view sees at grazing incidence are not judged:
    # there a 0.6 mm pose error reads as a 6-19 mm return seen "through" the surface (fault trial 101118's V:
    # 0.685 with them, 0.90 without). Everywhere else they are: in a top-only view they are what tells letters
    # apart, and measured along the normal instead a phantom cube's grazing sides "match" the table behind them.
    judged = judge_surface(model, pose, views, _DEPTH_MATCH, min_incidence=min_incidence)
    return judged.matched / max(1, judged.matched + judged.violated), judged.framed


def _fit_segment(
    segment: Segment, plane: Plane, table: TableRaster, views: Sequence[DepthView], models: dict[str, PieceModel],
    settings: DetectionSettings, rng: np.random.Generator,
) -> list[_Candidate]:
    grid = observe_grid(segment.points, plane, settings.cube_size, table)
    hypotheses = match_pieces(grid, models, max_mismatch=0)
    if not hypotheses:
        hypotheses = match_pieces(grid, models, max_mismatch=1)
    points = segment.points
    if len(points) > settings.max_fit_points:
        points = points[rng.choice(len(points), settings.max_fit_points, replace=False)]
    if len(hypotheses) > 1:
        # Early rejection: render-and-compare at the grid pose costs a fraction of a registration, and the
        # coverage a hypothesis has there moves by less than 0.07 through registration (seeds 1-8), so one
        # far below the best cannot overtake it.
        initial = [_coverage(models[h.letter], h.pose, views) for h in hypotheses]
        hypotheses = hypotheses_to_fit(hypotheses, initial, max(initial) - settings.prescreen_margin,
                                       settings.hypotheses_to_fit)
    candidates = []
    for hypothesis in hypotheses:
        model = models[hypothesis.letter]
        fit = register_to_model(points, model, hypothesis.pose, settings.registration)
        candidates.append(_Candidate(hypothesis, fit, *_judge(model, fit.pose, views)))
    candidates.sort(key=lambda c: -c.score)
    return candidates


def hypotheses_to_fit(hypotheses: Sequence[Hypothesis], coverage: Sequence[float], bar: float,
                      count: int) -> list[Hypothesis]:
    """The grid hypotheses worth registering: of those whose coverage at the grid pose reaches `bar`, the
    best-covered of every letter, then the next best-covered up to `count` in all. A grid that shows only part
    of a piece (two columns of a P whose third no view saw) fits every letter equally; cut at `count` in grid
    order, the P was never registered and its V-shaped part took the V (trial seeds 30246, 30249)."""
    order = sorted((i for i, c in enumerate(coverage) if c >= bar), key=lambda i: (-coverage[i], i))
    ranked = [hypotheses[i] for i in order]
    letters: set[str] = set()
    first = []
    for hypothesis in ranked:
        if hypothesis.letter not in letters:
            letters.add(hypothesis.letter)
            first.append(hypothesis)
    rest = [h for h in ranked if not any(h is f for f in first)]
    return first + rest[: max(0, count - len(first))]


def _acceptable(candidate: _Candidate, settings: DetectionSettings) -> bool:
    return (candidate.fit.inlier_fraction >= settings.min_inlier_fraction
            and candidate.coverage >= settings.min_coverage and candidate.framed >= settings.min_framed)


def detect_pieces(
    views: Sequence[DepthView],
    settings: DetectionSettings | None = None,
    letters: Sequence[str] | None = None,
    seed: int = 0,
    stand: Stand | None = None,
) -> SceneDetections:
    """Detect and localise the pieces seen in `views` (base-frame camera poses already known).

    `letters` restricts identification to pieces known to be on the table (default: all seven); each letter
    is given to at most one segment. With `stand` (the regrasp stand, standing on the table), the stand's own
    surfaces are left out and a piece lying on its top is found with the top as its support plane.
    """
    settings = settings or DetectionSettings()
    rng = np.random.default_rng(seed)
    # cv2.kmeans (the colour splits) draws its k-means++ centres from OpenCV's global RNG: seeded per call, a
    # detection depends on its views and seed only, not on how many splits earlier calls made (trial seed 10090:
    # the same five views missed the T on the stand in one call and found it in the next).
    cv2.setRNGSeed(seed)
    models = all_piece_models(settings.cube_size)
    if letters is not None:
        models = {k: v for k, v in models.items() if k in set(letters)}
    points, colors, _ = fuse_views(views, settings.stride)
    in_area = np.all((points[:, :2] >= settings.xy_min) & (points[:, :2] <= settings.xy_max), axis=1)
    for low, high in settings.excluded_areas:
        inside = np.all((points[:, :2] >= low) & (points[:, :2] <= high), axis=1)
        if settings.excluded_below is not None:
            inside &= points[:, 2] <= settings.excluded_below
        in_area &= ~inside
    for low, high in settings.excluded_boxes:
        in_area &= ~np.all((points >= low) & (points <= high), axis=1)
    points = points[in_area]
    colors = None if colors is None else colors[in_area]
    if len(points) < MIN_AREA_POINTS:
        # The callers' contract for "no usable data" (a blank or blocked camera) is RuntimeError, not a crash.
        raise RuntimeError(f"only {len(points)} depth points in the search area: a blank or blocked view")
    plane = fit_table_plane(points)
    on_stand = np.zeros(len(points), dtype=bool)
    stand_entries: list[tuple[Segment, list[_Candidate]]] = []
    stand_support: tuple[Plane, TableRaster] | None = None
    if stand is not None:
        # The stand is known geometry: its own surfaces are masked out, and what lies on its top is detected
        # with the top as the support plane (its height from the measured table, the stand stands on it).
        near, above_top, top_plane = _stand_regions(points, plane, stand, settings)
        on_stand = near
        top_seen = near & ~above_top & (np.abs(top_plane.height(points)) <= settings.table_clearance)
        if np.count_nonzero(above_top) >= settings.min_segment_points and np.count_nonzero(top_seen) >= 3:
            stand_support = (top_plane, table_raster(points[top_seen], top_plane))
            stand_entries = _explain_segments(
                points[above_top], None if colors is None else colors[above_top], *stand_support, views, models,
                settings, rng)
    on_table, above = split_table(points, plane, settings.table_clearance)
    above &= (plane.height(points) < settings.max_height) & ~on_stand
    table = table_raster(points[on_table][::2], plane)
    entries = _explain_segments(points[above], None if colors is None else colors[above], plane, table, views,
                                models, settings, rng)
    stand_count = len(stand_entries)
    entries = stand_entries + entries
    chosen = _drop_interpenetrating(_assign_letters(entries, settings), entries, models)
    # Segments nothing explains, and those that lost their letter to a better fit, may be fragments of a
    # piece no view saw whole (a top view misses the side faces between a piece's levels): try each with its
    # neighbours on the same support, then assign again.
    stand_part, table_part = entries[:stand_count], entries[stand_count:]
    merged_any = False
    if stand_support is not None and stand_part:
        stand_part, merged = _merge_fragments(stand_part, {i for i in chosen if i < stand_count}, *stand_support,
                                              views, models, settings, rng)
        merged_any |= merged
    table_part, merged = _merge_fragments(table_part, {i - stand_count for i in chosen if i >= stand_count}, plane,
                                          table, views, models, settings, rng)
    if merged_any or merged:
        entries = stand_part + table_part
        chosen = _drop_interpenetrating(_assign_letters(entries, settings), entries, models)
    unexplained = [segment for i, (segment, _) in enumerate(entries) if i not in chosen]
    detections = [_detection(chosen[i], entries[i][1]) for i in sorted(chosen)]
    taken = {d.letter for d in detections}
    leftover = {k: m for k, m in models.items() if k not in taken}
    if leftover and unexplained:
        # What is left may be a piece on an edge or leaning: no vertical cube axis for the column grid.
        tilted, unexplained = _explain_tilted(unexplained, leftover, views, settings, rng, plane)
        detections += tilted
        leftover = {k: m for k, m in leftover.items() if k not in {d.letter for d in tilted}}
        if leftover and len(unexplained) > 1:
            fitted, unexplained = _explain_tilted_fragments(unexplained, leftover, views, settings, rng, plane)
            detections += fitted
    return SceneDetections(detections, plane, unexplained)


def _explain_tilted_fragments(
    segments: list[Segment], models: dict[str, PieceModel], views: Sequence[DepthView], settings: DetectionSettings,
    rng: np.random.Generator, plane: Plane, max_gap: float = 0.025,
) -> tuple[list[Detection], list[Segment]]:
    # Unexplained neighbours fitted together in any orientation: a piece on its side on the stand came apart
    # into its upright cube and its lying cubes (trial seed 10016: L, "not seen"), and the column grid of their
    # union failed. Returns the detections and the segments still unexplained.
    grouped = [group for group in _neighbour_groups(segments, max_gap) if len(group) > 1]
    if not grouped:
        return [], segments
    unions = [Segment(np.concatenate([segments[i].points for i in group]),
                      None if any(segments[i].colors is None for i in group)
                      else np.concatenate([segments[i].colors for i in group])) for group in grouped]
    fitted, left = _explain_tilted(unions, models, views, settings, rng, plane)
    explained = {i for union, group in zip(unions, grouped, strict=True)
                 if not any(union is other for other in left) for i in group}
    return fitted, [segment for i, segment in enumerate(segments) if i not in explained]


def _neighbour_groups(segments: list[Segment], max_gap: float) -> list[list[int]]:
    # Indices of segments linked by chains of neighbours closer than `max_gap`, one list per group.
    group = list(range(len(segments)))

    def root(i: int) -> int:
        while group[i] != i:
            i = group[i]
        return i

    trees = [cKDTree(segment.points) for segment in segments]
    for i in range(len(segments)):
        for j in range(i + 1, len(segments)):
            if trees[i].query(segments[j].points, distance_upper_bound=max_gap)[0].min() <= max_gap:
                group[root(j)] = root(i)
    out: dict[int, list[int]] = {}
    for i in range(len(segments)):
        out.setdefault(root(i), []).append(i)
    return list(out.values())


def above_support(model: PieceModel, pose: np.ndarray, plane: Plane, tolerance: float = 0.005) -> bool:
    """Whether every cube of the model at `pose` is on or above `plane`: no cube centre lower than half a cube
    (less `tolerance`) above it. The cameras cannot see through the table, so coverage does not judge what a
    fit puts below it."""
    centres = apply(pose, model.cell_centers())
    return bool(plane.height(centres).min() >= model.cube_size / 2 - tolerance)


def _explain_tilted(
    segments: list[Segment], models: dict[str, PieceModel], views: Sequence[DepthView], settings: DetectionSettings,
    rng: np.random.Generator, plane: Plane,
) -> tuple[list[Detection], list[Segment]]:
    # Fit the letters still free to each segment in any orientation (free_fit), with the stricter bar of
    # DetectionSettings.min_free_*; each letter to at most one segment. Returns the detections and the
    # segments still unexplained.
    strict = replace(settings, min_inlier_fraction=settings.min_free_inlier_fraction,
                     min_coverage=settings.min_free_coverage)
    fits = []
    for segment in segments:
        kept = []
        if len(segment.points) >= settings.min_free_points:
            for letter, fit in free_hypotheses(segment.points, models, views, rng, settings.max_fit_points):
                if not above_support(models[letter], fit.pose, plane):
                    # Seed 70224: an upright T fitted as a column of three with one cube 12 mm below the table;
                    # the pick's fingers met the T.
                    continue
                kept.append((Hypothesis(letter, -1, fit.pose, 0, 0), fit))
        fits.append(kept)

    def judged(index: int, bar: DetectionSettings, min_incidence: float = 0.0,
               free: set[str] | None = None) -> list[_Candidate]:
        candidates = [_Candidate(h, fit, *_judge(models[h.letter], fit.pose, views, min_incidence))
                      for h, fit in fits[index] if free is None or h.letter in free]
        return sorted((c for c in candidates if _acceptable(c, bar)), key=lambda c: -c.score)

    entries = [(segment, judged(i, strict)) for i, segment in enumerate(segments)]
    # The free bar, not the grid's: assigning with the grid's 75 % coverage dropped free fits between 70 and 75 %
    # (trial seed 10090: T upright on the stand, 90 % inliers, 74.7 % coverage, 0.6 mm off, "not seen").
    chosen = _assign_letters(entries, strict)
    # A second chance for the segments still unexplained, judged without the faces the views see at grazing
    # incidence (fault trial 101118's flat V), for the letters still free. Only then: in the first pass those
    # faces are what tells an upright V from the P it is part of (no-fault trial 100040 swapped them).
    left = [i for i in range(len(segments)) if i not in chosen]
    free = set(models) - {c.hypothesis.letter for c in chosen.values()}
    if left and free:
        second_bar = replace(strict, min_coverage=settings.min_grazing_free_coverage)
        second = [(segments[i], judged(i, second_bar, _MIN_INCIDENCE, free)) for i in left]
        for k, candidate in _assign_letters(second, second_bar).items():
            chosen[left[k]] = candidate
            entries[left[k]] = second[k]
    detections = [_detection(chosen[i], entries[i][1]) for i in sorted(chosen)]
    return detections, [segment for i, (segment, _) in enumerate(entries) if i not in chosen]


def _stand_regions(points: np.ndarray, plane: Plane, stand: Stand, settings: DetectionSettings,
                   margin: float = 0.004) -> tuple[np.ndarray, np.ndarray, Plane]:
    # Points of the stand and of what lies on it (within three cubes of its top's edges, above the table by
    # more than the tallest piece standing on the table could reach), and the plane of its top.
    reach = 3 * settings.cube_size
    dx = np.abs(points[:, 0] - stand.center[0])
    dy = np.abs(points[:, 1] - stand.center[1])
    height = plane.height(points)
    body = (dx <= stand.size[0] / 2 + margin) & (dy <= stand.size[1] / 2 + margin) & (height > settings.table_clearance)
    top = Plane(plane.normal, plane.offset + stand.height)
    around = (dx <= stand.size[0] / 2 + reach) & (dy <= stand.size[1] / 2 + reach)
    above_top = around & (top.height(points) > settings.table_clearance) & (top.height(points) < settings.max_height)
    return body | above_top, above_top, top


def _explain_segments(
    points: np.ndarray, colors: np.ndarray | None, plane: Plane, table: TableRaster, views: Sequence[DepthView],
    models: dict[str, PieceModel], settings: DetectionSettings, rng: np.random.Generator,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Segment the points above a support plane and fit every segment (splitting touching pieces); segments
    # nothing explains come last with no candidates.
    segments = segment_objects(points, colors, min_points=settings.min_segment_points)
    per_segment: list[tuple[Segment, list[_Candidate]]] = []
    unexplained: list[Segment] = []
    for segment in segments:
        if float(plane.height(segment.points).max()) < settings.cube_size / 2:
            # Lower than half a cube: no piece (a piece rests on a face, an edge or a neighbour, its top at
            # least a cube up). A strip of the cell 11 mm high is in every benchmark scene, and its failed
            # fits and splits cost 12-18 ms CPU per scene. Left unexplained, it may still merge as a fragment.
            unexplained.append(segment)
            continue
        candidates = _fit_segment(segment, plane, table, views, models, settings, rng)
        if candidates and _acceptable(candidates[0], settings):
            per_segment.append((segment, candidates))
            continue
        split = _split_touching(segment, plane, table, views, models, settings, rng) if _shows_level_faces(
            segment, plane) else []
        if split:
            per_segment.extend(split)
        else:
            unexplained.append(segment)
    return per_segment + [(segment, []) for segment in unexplained]


def _level_mask(segment: Segment, plane: Plane, stride: int = 1) -> np.ndarray:
    # Points (every `stride`-th) on faces parallel to the support plane, by their local surface normals.
    normals = surface_normals(segment.points[::stride])
    return np.abs(normals @ plane.normal) > np.cos(np.radians(12.0))


def _shows_level_faces(segment: Segment, plane: Plane, min_fraction: float = 0.1) -> bool:
    # Pieces resting on a cube face show faces parallel to the support (31-77 % of a segment's points on
    # seeds 1-8); a piece on an edge or leaning shows none (0-3 %). The splits of touching pieces read column
    # grids, which only the former have: for the latter they cost 0.4 s CPU and cannot succeed.
    return float(np.mean(_level_mask(segment, plane, max(1, len(segment.points) // 300)))) >= min_fraction


def _merge_fragments(
    entries: list[tuple[Segment, list[_Candidate]]], chosen: set[int], plane: Plane, table: TableRaster,
    views: Sequence[DepthView], models: dict[str, PieceModel], settings: DetectionSettings,
    rng: np.random.Generator, max_gap: float = 0.025,
) -> tuple[list[tuple[Segment, list[_Candidate]]], bool]:
    # A segment left without a letter and a neighbour within `max_gap` (with or without a letter) that one
    # piece explains together are one piece. Returns the new entries and whether anything merged.
    entries = list(entries)
    any_merged = False
    changed = True
    while changed:
        changed = False
        for i, (left, _) in enumerate(entries):
            if i in chosen:
                continue
            tree = cKDTree(left.points)
            for j, (right, _) in enumerate(entries):
                if j == i or tree.query(right.points, distance_upper_bound=max_gap)[0].min() > max_gap:
                    continue
                colors = None if left.colors is None or right.colors is None else np.concatenate(
                    [left.colors, right.colors])
                union = Segment(np.concatenate([left.points, right.points]), colors)
                candidates = _fit_segment(union, plane, table, views, models, settings, rng)
                if not candidates or not _acceptable(candidates[0], settings):
                    continue
                entries = [e for k, e in enumerate(entries) if k not in (i, j)] + [(union, candidates)]
                chosen = set(_assign_letters(entries, settings))
                any_merged = changed = True
                break
            if changed:
                break
    return entries, any_merged


def _split_touching(
    segment: Segment, plane: Plane, table: TableRaster, views: Sequence[DepthView], models: dict[str, PieceModel],
    settings: DetectionSettings, rng: np.random.Generator,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Cheapest and most common first: the exact cover (same-coloured pieces on one lattice) registers every
    # piece of up to 8 covers, 0.2 s CPU, and cannot explain pieces touching at an angle.
    return (_split_by_color(segment, plane, table, views, models, settings, rng)
            or _split_by_subtraction(segment, plane, table, views, models, settings, rng)
            or _split_by_shape(segment, plane, table, views, models, settings, rng))


def _split_by_subtraction(
    segment: Segment, plane: Plane, table: TableRaster, views: Sequence[DepthView], models: dict[str, PieceModel],
    settings: DetectionSettings, rng: np.random.Generator, pieces_left: int = 3,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Pieces touching at an angle share no lattice, and a colour split rarely gives them clean parts (side
    # faces by the contact go to the wrong piece, which then matches no column grid). But a part, or its core
    # (its points more than half a cube from the other parts), is often explained: that piece takes the points
    # its fitted surface explains, and the rest of the segment is fitted again as one piece or, up to three
    # pieces in all, split again.
    level = _level_mask(segment, plane)
    margin = settings.registration.inlier_distance + 0.001
    found: dict[str, _Candidate] = {}  # the best acceptable fit of each letter to a part or a core
    for parts in (2, 3):
        splits = (split_level_faces_by_color(segment, level, parts), split_by_color(segment, parts))
        # Whole parts first (their fits take more of the piece's points), then their cores.
        for part in [*(p for split in splits for p in split if len(split) > 1),
                     *(core for split in splits for core in _cores(split, settings.cube_size / 2))]:
            if len(part.points) < settings.min_segment_points:
                continue
            candidates = _fit_segment(part, plane, table, views, models, settings, rng)
            if not candidates or not _acceptable(candidates[0], settings):
                continue
            best = candidates[0]
            if best.hypothesis.letter not in found or best.score > found[best.hypothesis.letter].score:
                found[best.hypothesis.letter] = best
            distance, _ = models[best.hypothesis.letter].tree.query(apply(invert(best.fit.pose), segment.points))
            mine = distance < margin
            own, rest = (Segment(segment.points[m], None if segment.colors is None else segment.colors[m])
                         for m in (mine, ~mine))
            if len(rest.points) < settings.min_segment_points:
                continue
            own_candidates = _fit_segment(own, plane, table, views, models, settings, rng)
            if not own_candidates or not _acceptable(own_candidates[0], settings):
                continue
            rest_candidates = _fit_segment(rest, plane, table, views, models, settings, rng)
            if rest_candidates and _acceptable(rest_candidates[0], settings):
                return [(own, own_candidates), (rest, rest_candidates)]
            if pieces_left > 2:
                split = _split_by_subtraction(rest, plane, table, views, models, settings, rng, pieces_left - 1)
                if split:
                    return [(own, own_candidates), *split]
    return _pair_of_part_fits(segment, found, models, views, settings) if pieces_left > 2 else []


# A pair split invents a second piece, so both fits must agree with the views better than one piece's fit need
# (0.75): seed 91000's first look split a 290-point fragment of A into A and a V at coverage 0.79 and 0.77 (the
# real V lay 9 cm away); 101033's true V and Z have 0.99 and 0.92 (0.84 and 0.97 in the test's three views).
PAIR_MIN_COVERAGE = 0.80


def _pair_of_part_fits(
    segment: Segment, found: dict[str, _Candidate], models: dict[str, PieceModel], views: Sequence[DepthView],
    settings: DetectionSettings,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Two pieces at an angle where a part fits one piece and another part's core the other, while the rest
    # after either fit keeps side faces of that piece by the contact and fits nothing (trial seed 101033: a V
    # knocked against an upright Z, both unseen for the rest of the run): two fits share the points out.
    ranked = sorted((c for c in found.values() if c.coverage >= PAIR_MIN_COVERAGE), key=lambda c: -c.score)
    for i, first in enumerate(ranked):
        for second in ranked[i + 1:]:
            result = _partition_by_fits(segment, [(first.hypothesis, first.fit), (second.hypothesis, second.fit)],
                                        models, views, settings)
            if result:
                return result
    return []


def _cores(parts: list[Segment], clearance: float) -> list[Segment]:
    # Each part without its points within `clearance` of another part: where labels are wrong, at the contact.
    if len(parts) < 2:
        return []
    cores = []
    for k, part in enumerate(parts):
        others = np.concatenate([p.points for j, p in enumerate(parts) if j != k])
        keep = cKDTree(others).query(part.points, distance_upper_bound=clearance)[0] > clearance
        cores.append(Segment(part.points[keep], None if part.colors is None else part.colors[keep]))
    return cores


def _split_by_color(
    segment: Segment, plane: Plane, table: TableRaster, views: Sequence[DepthView], models: dict[str, PieceModel],
    settings: DetectionSettings, rng: np.random.Generator,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Touching pieces form one voxel component; their colours usually differ, so try 2 then 3 colour parts.
    for parts in (2, 3):
        pieces = split_by_color(segment, parts)
        if len(pieces) < 2:
            return []
        fitted = []
        for part in pieces:
            if len(part.points) < settings.min_segment_points:
                break
            candidates = _fit_segment(part, plane, table, views, models, settings, rng)
            if not candidates or not _acceptable(candidates[0], settings):
                break
            fitted.append((part, candidates))
        else:
            return fitted
    return []


def _split_by_shape(
    segment: Segment, plane: Plane, table: TableRaster, views: Sequence[DepthView], models: dict[str, PieceModel],
    settings: DetectionSettings, rng: np.random.Generator,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Same-coloured touching pieces: explain the merged footprint by an exact cover of pieces side by side,
    # fit each to the points inside its own cubes, and keep the first cover whose every fit is acceptable.
    grid = observe_grid(segment.points, plane, settings.cube_size, table)
    margin = settings.registration.inlier_distance
    for cover in decompose(grid, models):
        fits: list[tuple[Hypothesis, ModelFit]] = []
        for hypothesis in cover:
            model = models[hypothesis.letter]
            local = apply(invert(hypothesis.pose), segment.points)
            inside = np.zeros(len(local), dtype=bool)
            for centre in model.cell_centers():
                inside |= np.all(np.abs(local - centre) <= model.cube_size / 2 + margin, axis=1)
            if inside.sum() < settings.min_segment_points:
                break
            points = segment.points[inside]
            if len(points) > settings.max_fit_points:
                points = points[rng.choice(len(points), settings.max_fit_points, replace=False)]
            fits.append((hypothesis, register_to_model(points, model, hypothesis.pose, settings.registration)))
        else:
            result = _partition_by_fits(segment, fits, models, views, settings)
            if result:
                return result
    return []


def _partition_by_fits(
    segment: Segment, fits: Sequence[tuple[Hypothesis, ModelFit]], models: dict[str, PieceModel],
    views: Sequence[DepthView], settings: DetectionSettings,
) -> list[tuple[Segment, list[_Candidate]]]:
    # Each point goes to the fitted piece whose surface it is nearest; every piece must stay acceptable on its
    # own points (else []).
    distances = np.column_stack([
        models[h.letter].tree.query(apply(invert(f.pose), segment.points))[0] for h, f in fits
    ])
    owner = np.argmin(distances, axis=1)
    result = []
    for k, (hypothesis, fit) in enumerate(fits):
        mine = owner == k
        part = Segment(segment.points[mine], None if segment.colors is None else segment.colors[mine])
        coverage, framed = _judge(models[hypothesis.letter], fit.pose, views)
        candidate = _Candidate(hypothesis, _refit_quality(part.points, models[hypothesis.letter], fit), coverage,
                               framed)
        if not _acceptable(candidate, settings):
            return []
        result.append((part, [candidate]))
    return result


def _refit_quality(points: np.ndarray, model: PieceModel, fit: ModelFit) -> ModelFit:
    sample = points if len(points) <= 2000 else points[:: len(points) // 2000 + 1]
    distance, _ = model.tree.query(apply(invert(fit.pose), sample))
    inliers = distance < 0.003
    return replace(fit, inlier_fraction=float(inliers.mean()), num_points=len(points))


# Score a segment may lose when an augmenting path switches it to another letter. Seed 30246's half-seen P lost
# 0.02 (V to P) to free the true V's letter; on seed 70053 an upright V lost 0.17 (V 1.77 to A 1.60) to give its
# letter to the upper half of an A (coverage 0.75), and the first pick carried the A into the V's cells.
SWITCH_MARGIN = 0.1


def _assign_letters(
    per_segment: list[tuple[Segment, list[_Candidate]]], settings: DetectionSettings
) -> dict[int, _Candidate]:
    # Greedy by score, each letter to at most one segment; then every segment left without a letter takes one
    # along an augmenting path (the segments on it switch to another acceptable letter, none loses its letter).
    # Greedy alone gave the V to a half-seen P whose V-shaped part fitted it best, and left the true V, with
    # no other letter, to a wrong free fit (trial seed 30246); an assignment by total score instead, or
    # augmenting the best-scored segment first, gave a letter to a fragment over the whole piece (benchmark
    # scene 122). Returns the chosen candidate per segment index.
    options: list[dict[str, _Candidate]] = []
    for _, candidates in per_segment:
        best: dict[str, _Candidate] = {}
        for candidate in candidates:
            letter = candidate.hypothesis.letter
            if _acceptable(candidate, settings) and (letter not in best or candidate.score > best[letter].score):
                best[letter] = candidate
        options.append(best)
    ranked = sorted(((c.score, i, k) for i, best in enumerate(options) for k, c in best.items()), reverse=True)
    owner: dict[str, int] = {}
    letter_of: dict[int, str] = {}
    for _, index, letter in ranked:
        if index not in letter_of and letter not in owner:
            owner[letter], letter_of[index] = index, letter

    def augment(index: int, visited: set[str]) -> bool:
        # A segment that holds a letter gives it up only for one that explains it nearly as well.
        floor = options[index][letter_of[index]].score - SWITCH_MARGIN if index in letter_of else -np.inf
        for letter in sorted(options[index], key=lambda k: -options[index][k].score):
            if letter in visited or options[index][letter].score < floor:
                continue
            visited.add(letter)
            if letter not in owner or augment(owner[letter], visited):
                owner[letter], letter_of[index] = index, letter
                return True
        return False

    # The largest segments first: a fragment is smaller than the piece whose letter it would take.
    for _, index in sorted(((len(per_segment[i][0].points), i) for i, best in enumerate(options)
                            if best and i not in letter_of), key=lambda item: (-item[0], item[1])):
        augment(index, set())
    return {index: options[index][letter] for index, letter in letter_of.items()}


def _drop_interpenetrating(
    chosen: dict[int, _Candidate], entries: list[tuple[Segment, list[_Candidate]]], models: dict[str, PieceModel],
    overlap: float = 0.6,
) -> dict[int, _Candidate]:
    """The assignment without the smaller segment of every two whose fitted pieces share space (cube centres
    closer than `overlap` cubes; pieces touching face to face are a cube apart). Seed 70121: a one-cube fragment
    of an upright Z took the V, its other cubes inside the Z, and left the true V unexplained."""
    cubes = {i: apply(c.fit.pose, models[c.hypothesis.letter].cell_centers()) for i, c in chosen.items()}
    dropped: set[int] = set()
    order = sorted(chosen, key=lambda i: (-len(entries[i][0].points), i))
    for a, i in enumerate(order):
        if i in dropped:
            continue
        limit = overlap * models[chosen[i].hypothesis.letter].cube_size
        tree = cKDTree(cubes[i])
        for j in order[a + 1:]:
            if j not in dropped and tree.query(cubes[j])[0].min() < limit:
                dropped.add(j)
    return {i: c for i, c in chosen.items() if i not in dropped}


def _detection(best: _Candidate, candidates: list[_Candidate]) -> Detection:
    close = sum(
        1 for c in candidates
        if c is not best and c.hypothesis.letter != best.hypothesis.letter and c.score > best.score - 0.05
    )
    return Detection(
        best.hypothesis.letter, best.fit.pose, best.fit.covariance, best.fit.rms, best.fit.inlier_fraction,
        best.coverage, best.fit.num_points, close,
    )
