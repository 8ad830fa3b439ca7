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


def test_a_marker_renders_where_the_pinhole_model_projects_it():
    """A small sphere placed in the scene lands on the pixel the intrinsics and true mount predict (0.3 px)."""
    from drivers.clock import SimClock
    from drivers.sim.backend import HOME_JOINTS
    from drivers.sim.camera import SimCamera, true_mounting
    from drivers.sim.layouts import random_layout
    from drivers.sim.randomization import nominal_domain
    from drivers.sim.scene import build_scene_xml
    from drivers.sim.world import SimWorld
    from world_model.cell_layout import DEFAULT_LAYOUT

    domain = nominal_domain()
    poses = random_layout(np.random.default_rng(0), DEFAULT_LAYOUT.staging, {k: 0.025 for k in domain.pieces}, 0.0)
    plain = SimWorld(build_scene_xml(DEFAULT_LAYOUT, domain, poses))
    plain.data.qpos[plain.arm_qpos_adr] = HOME_JOINTS
    # A point off the optical axis in both directions, 0.3 m in front of the camera.
    marker = (plain.body_pose("link_6") @ true_mounting(domain) @ np.array([0.031, -0.017, 0.30, 1.0]))[:3]
    xml = build_scene_xml(DEFAULT_LAYOUT, domain, poses).replace(
        "<worldbody>", f'<worldbody><geom name="marker" type="sphere" size="0.006" pos="{marker[0]} {marker[1]} '
                       f'{marker[2]}" rgba="1 0 1 1" contype="0" conaffinity="0"/>', 1)
    world = SimWorld(xml)
    world.data.qpos[world.arm_qpos_adr] = HOME_JOINTS
    world.refresh_kinematics()
    camera = SimCamera(world, SimClock(), domain, np.random.default_rng(0))
    depth = camera.capture().depth
    flange = world.body_pose("link_6")
    cam = flange @ true_mounting(domain)
    p = np.linalg.inv(cam) @ np.append(marker, 1.0)
    intr = camera.intrinsics
    expected_u = intr.fx * p[0] / p[2] + intr.cx
    expected_v = intr.fy * p[1] / p[2] + intr.cy
    # The silhouette from depth near the prediction (shading would bias a colour threshold to the lit side).
    window = np.zeros(depth.shape, bool)
    window[int(expected_v) - 25:int(expected_v) + 25, int(expected_u) - 25:int(expected_u) + 25] = True
    v, u = np.nonzero(window & (depth > 0.28) & (depth < 0.33))
    assert len(u) > 200
    assert abs(u.mean() - expected_u) < 0.15 and abs(v.mean() - expected_v) < 0.15
    camera.close()
