"""The camera piece observer: RGB-D views -> skills.perception's detection pipeline -> piece observations."""

from __future__ import annotations

from skills.nodes.cell import PieceObservation, View
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout


class CameraObserver:
    """Runs skills.perception.detection on the views; cube centres come from the fitted piece models."""

    def __init__(self, layout: CellLayout = DEFAULT_LAYOUT, seed: int = 0) -> None:
        from skills.perception.piece_models import all_piece_models

        self.layout = layout
        self.models = all_piece_models(layout.cube_size)
        self.seed = seed

    def observe(self, views: list[View], letters: tuple[str, ...]) -> list[PieceObservation]:
        """Detections of the given letters in the views."""
        from skills.perception.detection import detect_pieces
        from skills.perception.views import DepthView

        depth_views = [DepthView(v.frame.depth, v.frame.rgb, _intrinsics(v), v.camera_to_base) for v in views]
        found = detect_pieces(depth_views, letters=letters, seed=self.seed)
        out = []
        for det in found.detections:
            model = self.models[det.letter]
            centres = det.pose[:3, :3] @ model.cell_centers().T + det.pose[:3, 3:4]
            out.append(PieceObservation(det.letter, centres.T, det.covariance, self.layout.cube_size))
        return out


def _intrinsics(view: View):
    intrinsics = getattr(view, "intrinsics", None)
    if intrinsics is None:
        from world_model.robot.tooling import D435I

        intrinsics = D435I.intrinsics
    return intrinsics


__all__ = ["CameraObserver"]
