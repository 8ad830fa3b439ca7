"""Inspection views: every view sees its target in the upper part of the image, from the asked distance."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from skills.perception.rigid import apply, invert
from skills.perception.viewpoints import inspection_poses
from world_model.robot.tooling import D435I


@given(st.floats(0.2, 0.5), st.floats(-0.4, 0.4), st.integers(1, 5), st.floats(0.35, 0.7))
def test_target_is_seen_above_the_image_centre(x, y, count, distance):
    target = np.array([x, y, 0.0])
    poses = inspection_poses(target, count, distance)
    assert len(poses) == count
    k = D435I.intrinsics
    for pose in poses:
        p = apply(invert(pose), target[None])[0]
        u, v = k.fx * p[0] / p[2] + k.cx, k.fy * p[1] / p[2] + k.cy
        assert p[2] > 0 and abs(u - k.cx) < 1.0 and abs(v - (k.cy - 115.0)) < 1.0
        assert abs(np.linalg.norm(pose[:3, 3] - target) - distance) < 1e-9
        np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
        assert np.linalg.det(pose[:3, :3]) > 0.999
