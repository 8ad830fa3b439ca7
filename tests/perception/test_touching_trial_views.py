"""Touching pieces as a trial's wrist camera saw them: fault trial seed 101033 (a knocked V against an upright Z),
three filtered views cropped to the pair and stored (tests/perception/data, float16 depth)."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from skills.perception.detection import DetectionSettings, detect_pieces
from skills.perception.views import DepthView
from world_model.robot.tooling import CameraIntrinsics

DATA = Path(__file__).parent / "data" / "v_against_upright_z.npz"
# Where the trial's simulator had the pair (cube centres' mean, m, base frame) when these views were taken.
TRUE_CENTRES = {"V": (0.2835, 0.3624, 0.0224), "Z": (0.3361, 0.3744, 0.0351)}


def trial_views() -> list[DepthView]:
    """The stored views, each with its cropped intrinsics and the pose perception believed."""
    data = np.load(DATA)
    views = []
    for i in range(sum(1 for k in data.files if k.startswith("depth"))):
        width, height, fx, fy, cx, cy = data[f"intr{i}"]
        intrinsics = CameraIntrinsics(int(width), int(height), float(fx), float(fy), float(cx), float(cy))
        views.append(DepthView(data[f"depth{i}"].astype(np.float32), data[f"rgb{i}"], intrinsics, data[f"pose{i}"]))
    return views


# A part of the pair's segment fits Z and the core of the other part fits V, but the rest of the segment after
# either fit keeps that piece's side faces by the contact and fits nothing: until the two fits shared the points
# out (detection._pair_of_part_fits), both pieces went unseen for the rest of the run and it ended with them lost.
def test_a_v_knocked_against_an_upright_z_is_found_with_it():
    settings = replace(DetectionSettings(), xy_min=(0.21, 0.29), xy_max=(0.40, 0.45))
    found = {d.letter: d for d in detect_pieces(trial_views(), settings, letters=("V", "Z"), seed=101033).detections}
    assert sorted(found) == ["V", "Z"]
    for letter, centre in TRUE_CENTRES.items():
        cubes = found[letter].pose[:3, 3]
        assert np.linalg.norm(cubes[:2] - np.asarray(centre[:2])) < 0.002, (letter, cubes)
