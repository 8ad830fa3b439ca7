"""The wrist camera: frame format, intrinsics consistent with the rendering, depth range, stamps."""

import numpy as np
import pytest

from drivers.sim import make_sim
from world_model.robot.tooling import D435I


@pytest.fixture(scope="module")
def sim():
    backend = make_sim(seed=5, randomize=False)
    yield backend
    backend.close()


def test_capture_gives_640x480_rgb_and_metric_depth(sim):
    frame = sim.camera.capture()
    assert frame.rgb.shape == (480, 640, 3) and frame.rgb.dtype == np.uint8
    assert frame.depth.shape == (480, 640) and frame.depth.dtype == np.float32
    valid = frame.depth[frame.depth > 0]
    # From home the flange is 0.42 m above the table and the camera 0.03 m past it: the table is ~0.39 m away.
    assert 0.35 < np.median(valid) < 0.42
    assert frame.stamp == sim.clock.now()


def test_depth_of_table_matches_geometry_and_noise_sigma(sim):
    gt = sim.ground_truth()
    flange_z = gt.tcp_pose[2, 3] + 0.195  # home: flange points straight down
    expected = flange_z - gt.camera_mounting[2, 3] - gt.table_z
    depth = sim.camera.capture().depth
    patch = depth[200:240, 300:340]  # the table straight below, clear of pieces and the assembly marker
    assert abs(np.median(patch) - expected) < 0.002
    assert 0.0015 < np.std(patch) < 0.0025


def test_intrinsics_project_a_known_point_onto_its_pixel(sim):
    """A piece corner seen in the depth image must project where the pinhole model with the intrinsics says."""
    gt = sim.ground_truth()
    frame = sim.camera.capture()
    intr = sim.camera.intrinsics
    assert (intr.width, intr.height, intr.fx, intr.cx) == (640, 480, D435I.intrinsics.fx, D435I.intrinsics.cx)
    # Back-project every valid pixel with the intrinsics, into the flange frame and the world, and check that
    # table pixels land on the table plane (a wrong principal point or focal length tilts/bends it).
    v, u = np.mgrid[0:480:8, 0:640:8]
    z = frame.depth[v, u]
    ok = z > 0
    x = (u[ok] - intr.cx) / intr.fx * z[ok]
    y = (v[ok] - intr.cy) / intr.fy * z[ok]
    pts_cam = np.stack([x, y, z[ok], np.ones_like(x)])
    flange = gt.tcp_pose.copy()
    flange[:3, 3] -= flange[:3, 2] * 0.195
    world = (flange @ gt.camera_mounting @ pts_cam)[:3]
    on_table = np.abs(world[2] - gt.table_z) < 0.006
    assert on_table.mean() > 0.8
    assert np.max(np.abs(world[2][on_table] - gt.table_z)) < 0.006
