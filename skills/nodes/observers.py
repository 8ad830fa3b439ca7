"""The camera piece observer: RGB-D views -> skills.perception's detection pipeline -> piece observations."""

from __future__ import annotations

import numpy as np

from skills.nodes.cell import PieceObservation, View
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout

# The registration covariance only holds the point noise; the errors the skills see also come from the
# hand-eye and cube-size errors (benchmark: 0.45 mm / 0.56 deg median, 0.83 mm / 1.15 deg p95), so every
# detection carries at least this much, which keeps the tracks' fusion and gating honest.
COVARIANCE_FLOOR = np.diag([0.0007**2] * 3 + [np.radians(0.8) ** 2] * 3)
# Above the planned top of the assembly by this much (m) a point is no longer the placed pieces' (2 mm depth
# noise, a piece seated up to 2 mm high).
ASSEMBLY_TOP_MARGIN = 0.006
# Sideways margin (m) around a placed cube's planned box and the fixture: placed pieces sit 1-3 mm off their
# cells, and the depth noise is 2 mm.
PLACED_MARGIN = 0.005
TABLE_OFFSET_BOUND = 0.012  # m: the table may sit up to 10 mm off its nominal height before the map measures it


class CameraObserver:
    """Runs skills.perception.detection on the views; cube centres come from the fitted piece models."""

    def __init__(self, layout: CellLayout = DEFAULT_LAYOUT, seed: int = 0) -> None:
        from skills.perception.detection import DetectionSettings
        from skills.perception.piece_models import all_piece_models

        self.layout = layout
        self.models = all_piece_models(layout.cube_size)
        self.seed = seed
        self.settings = DetectionSettings(cube_size=layout.cube_size, excluded_areas=(assembly_area(layout),))

    def observe(self, views: list[View], letters: tuple[str, ...], assembly_top: float | None = None,
                placed_centres: np.ndarray | None = None) -> list[PieceObservation]:
        """Detections of the given letters in the views. By default the assembly's whole footprint is left out;
        with `assembly_top` (base-frame z of the highest placed cube's top) only below that top (a piece that
        fell onto the assembly is found); with `placed_centres` (the placed pieces' planned cube centres, base
        frame; none placed: an empty array) only the fixture and those cubes: a piece knocked, slipped or
        mistakenly set down in the footprint is found too."""
        from dataclasses import replace

        from skills.perception.detection import detect_pieces

        depth_views = _depth_views(views)
        settings = self.settings
        if placed_centres is not None:
            settings = replace(self.settings, excluded_areas=(),
                               excluded_boxes=placed_boxes(self.layout, np.asarray(placed_centres, dtype=float)))
        elif assembly_top is not None:
            settings = replace(self.settings, excluded_below=assembly_top + ASSEMBLY_TOP_MARGIN)
        found = detect_pieces(depth_views, settings, letters=letters, seed=self.seed,
                              stand=self.layout.regrasp_stand)
        out = []
        for det in found.detections:
            model = self.models[det.letter]
            centres = det.pose[:3, :3] @ model.cell_centers().T + det.pose[:3, 3:4]
            out.append(PieceObservation(det.letter, centres.T, det.covariance + COVARIANCE_FLOOR,
                                        self.layout.cube_size))
        return out


    def observe_placed(self, views: list[View], letter: str, planned_centres: np.ndarray,
                       other_centres: np.ndarray) -> PieceObservation | None:
        """The piece just placed, registered from its planned cube centres (base frame) with the table, the
        fixture and the other placed pieces masked out; None when too little of it is seen to fit."""
        from skills.perception.verification import check_placement
        model = self.models[letter]
        planned = planned_pose(model.cell_centers(), np.asarray(planned_centres, dtype=float))
        if planned is None:
            return None
        depth_views = _depth_views(views)
        try:
            check = check_placement(depth_views, letter, planned, layout=self.layout, seed=self.seed,
                                    other_centres=other_centres)
        except (ValueError, RuntimeError):
            return None
        if check.fit.num_points < 30 or check.fit.inlier_fraction < 0.5:
            return None
        pose = check.fit.pose
        centres = pose[:3, :3] @ model.cell_centers().T + pose[:3, 3:4]
        return PieceObservation(letter, centres.T, check.fit.covariance, self.layout.cube_size)

    def stray_points(self, views: list[View], filled_centres: np.ndarray, empty_centres: np.ndarray) -> np.ndarray:
        """Surface points inside cells that should be empty and near no cube that should be filled (base frame;
        `skills.perception.verification.stray_points`)."""
        from skills.perception.verification import stray_points

        depth_views = _depth_views(views)
        return stray_points(depth_views, filled_centres, empty_centres, self.layout)

    def check_assembly(self, views: list[View], placed: list[tuple[str, np.ndarray]]) -> list:
        """Every placed piece (letter, planned cube centres in the base frame) checked against its plan in one
        pass: `skills.perception.verification.PieceInPlace` per piece, in the given order (a piece whose planned
        centres fit no lattice rotation is left out)."""
        from skills.perception.verification import check_assembly
        poses = []
        for letter, centres in placed:
            pose = planned_pose(self.models[letter].cell_centers(), np.asarray(centres, dtype=float))
            if pose is not None:
                poses.append((letter, pose))
        depth_views = _depth_views(views)
        try:
            return check_assembly(depth_views, poses, layout=self.layout, seed=self.seed)
        except (ValueError, RuntimeError):
            return []


def assembly_area(layout: CellLayout, margin: float = 0.01) -> tuple[tuple[float, float], tuple[float, float]]:
    """The assembly's footprint on the table with its fixture (low xy, high xy), widened by `margin`."""
    from skills.nodes.geometry import PLACE_GAP

    ox, oy, _ = layout.assembly_origin
    side = 3 * (layout.cube_size + PLACE_GAP) + PLACE_GAP
    low = (ox - layout.fixture_thickness - margin, oy - layout.fixture_thickness - margin)
    return low, (ox + side + margin, oy + side + margin)


def placed_boxes(layout: CellLayout, placed_centres: np.ndarray,
                 margin: float = PLACED_MARGIN) -> tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...]:
    """(low xyz, high xyz) boxes of the assembly's known geometry: the L-shaped fixture's two walls and each
    placed cube's planned box, widened by `margin` (ASSEMBLY_TOP_MARGIN above). The floor is the lowest
    planned cube's bottom (the measured table); with nothing placed, the layout's table height, whose unknown
    offset (TABLE_OFFSET_BOUND) widens the walls' boxes up and down."""
    s, t, h = layout.cube_size, layout.fixture_thickness, layout.fixture_height
    ox, oy, _ = layout.assembly_origin
    if len(placed_centres):
        floor, slack = float(np.min(placed_centres[:, 2])) - s / 2, 0.0
    else:
        floor, slack = layout.table_height, TABLE_OFFSET_BOUND
    reach = 3 * s + 0.01  # the walls' length along the assembly, with its widened spacing
    walls = [((ox - t, oy - t), (ox, oy + reach)), ((ox - t, oy - t), (ox + reach, oy))]
    boxes = [((lx - margin, ly - margin, floor - slack - margin),
              (hx + margin, hy + margin, floor + slack + h + ASSEMBLY_TOP_MARGIN)) for (lx, ly), (hx, hy) in walls]
    half = s / 2 + margin
    for c in placed_centres:
        boxes.append(((c[0] - half, c[1] - half, c[2] - half), (c[0] + half, c[1] + half, c[2] + s / 2 + ASSEMBLY_TOP_MARGIN)))
    return tuple(boxes)


def planned_pose(model_centres: np.ndarray, target_centres: np.ndarray) -> np.ndarray | None:
    """The model -> base pose whose cube centres fall on `target_centres` (any order; a proper rotation of the
    24 that maps the cube lattice onto itself), or None when no rotation fits within a quarter cube."""
    from world_model.puzzle.rotations import ROTATIONS

    centre = target_centres.mean(axis=0)
    spacing = float(np.min(np.linalg.norm(model_centres[:, None] - model_centres[None], axis=2)
                           + np.eye(len(model_centres)) * 1e9)) if len(model_centres) > 1 else 0.025
    best, best_error = None, spacing / 4
    for rotation in ROTATIONS:
        r = np.asarray(rotation, dtype=float)
        moved = model_centres @ r.T + centre
        error = float(np.max(np.min(np.linalg.norm(moved[:, None] - target_centres[None], axis=2), axis=1)))
        if error < best_error:
            best, best_error = r, error
    if best is None:
        return None
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = best, centre
    return pose


def _depth_views(views: list[View]):
    """The skills' views as perception's DepthViews (the same arrays, no copies)."""
    from skills.perception.views import DepthView

    return [DepthView(v.frame.depth, v.frame.rgb, _intrinsics(v), v.camera_to_base) for v in views]


def _intrinsics(view: View):
    intrinsics = getattr(view, "intrinsics", None)
    if intrinsics is None:
        from world_model.robot.tooling import D435I

        intrinsics = D435I.intrinsics
    return intrinsics


__all__ = ["CameraObserver", "assembly_area", "placed_boxes", "planned_pose"]
