"""One perception pass as a perceive skill runs it: register the views into one map, detect the pieces on
the fused cloud, and fuse each detection into the world model's piece tracks."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from skills.perception.detection import DetectionSettings, SceneDetections, detect_pieces
from skills.perception.multiview import MultiViewResult, MultiViewSettings, register_views
from skills.perception.views import DepthView
from world_model.point_map import PointMap
from world_model.tracking import PieceTracker


@dataclass(frozen=True)
class PerceptionPass:
    """What one pass produced: the registration, the detections, the letters whose tracks refused the new
    detection as an outlier, and the letters still too uncertain to act on (re-perceive those)."""

    registration: MultiViewResult
    scene: SceneDetections
    rejected: tuple[str, ...]
    too_uncertain: tuple[str, ...]


def perceive_scene(
    views: Sequence[DepthView], stamp: float, tracker: PieceTracker | None = None,
    point_map: PointMap | None = None, letters: Sequence[str] | None = None,
    detection: DetectionSettings | None = None, multiview: MultiViewSettings | None = None,
) -> PerceptionPass:
    """Register, detect and (optionally) update `tracker` and `point_map` with views taken at `stamp` (s)."""
    registration = register_views(views, multiview, point_map, [stamp] * len(views))
    scene = detect_pieces(registration.views, detection, letters)
    rejected: list[str] = []
    if tracker is not None:
        for found in scene.detections:
            if not tracker.update(found.letter, stamp, found.pose, found.covariance):
                rejected.append(found.letter)
    expected = letters if letters is not None else [d.letter for d in scene.detections]
    uncertain = tuple(k for k in expected if tracker is None or tracker.too_uncertain(k, stamp))
    return PerceptionPass(registration, scene, tuple(rejected), uncertain)
