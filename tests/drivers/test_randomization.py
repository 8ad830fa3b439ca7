"""Domain randomisation: seeded, within the paper's ranges, and actually applied to the scene."""

from dataclasses import replace

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drivers.sim import make_sim
from drivers.sim.camera import SimCamera
from drivers.sim.randomization import RANGES, nominal_domain, sample_domain
from world_model.robot.tooling import D435I


def test_same_seed_same_parameters_other_seed_other_parameters():
    a = sample_domain(np.random.default_rng(11))
    b = sample_domain(np.random.default_rng(11))
    c = sample_domain(np.random.default_rng(12))
    assert a == b
    assert a != c


@given(st.integers(min_value=0, max_value=2**32 - 1))
def test_every_parameter_lies_within_the_papers_ranges(seed):
    p = sample_domain(np.random.default_rng(seed))
    for piece in p.pieces.values():
        assert 0.025 * 0.98 <= piece.cube_size <= 0.025 * 1.02
        assert 0.5 <= piece.friction <= 0.9
        assert 900.0 <= piece.density <= 1100.0
        assert 0.01 * 0.8 <= piece.timeconst <= 0.01 * 1.2
        assert 0.59 * 0.8 <= piece.dampratio <= 0.59 * 1.2
        assert all(RANGES.colour[0] <= c <= RANGES.colour[1] for c in piece.colour)
    assert abs(p.table_offset) <= 0.010
    assert max(abs(v) for v in p.camera_offset) <= 0.005
    assert max(abs(v) for v in p.calib_translation) <= 0.001
    assert max(abs(v) for v in p.calib_rotvec) <= np.deg2rad(2.0)
    assert 0.9 <= p.brightness <= 1.1
    assert p.depth_noise_sigma == D435I.depth_noise_sigma == 0.002


def test_parameters_are_spread_over_the_ranges_not_stuck():
    frictions = [sample_domain(np.random.default_rng(s)).pieces["L"].friction for s in range(200)]
    tables = [sample_domain(np.random.default_rng(s)).table_offset for s in range(200)]
    assert min(frictions) < 0.55 and max(frictions) > 0.85
    assert min(tables) < -0.008 and max(tables) > 0.008


def test_nominal_parameters_are_the_papers_materials():
    p = nominal_domain()
    assert all(pc.friction == 0.7 and pc.density == 1000.0 and pc.cube_size == 0.025 for pc in p.pieces.values())
    # damping ratio 0.59 is the spring-damper whose bounce returns e = 0.1
    zeta = p.pieces["V"].dampratio
    assert abs(np.exp(-zeta * np.pi / np.sqrt(1 - zeta**2)) - 0.1) < 0.005


def test_the_scene_is_built_with_the_drawn_parameters():
    sim = make_sim(seed=21)
    m = sim.world.model
    d = sim.domain
    for letter, piece in d.pieces.items():
        geom = m.geom(f"piece_{letter}_0")
        assert np.isclose(geom.size.min(), piece.cube_size / 2)  # a box is a run of whole cubes
        assert np.isclose(geom.friction[0], piece.friction)
        n = {"V": 3}.get(letter, 4)
        assert np.isclose(m.body(f"piece_{letter}").mass[0], n * piece.cube_size**3 * piece.density, rtol=1e-6)
    assert np.isclose(m.geom("table").pos[2], d.table_offset)
    gt = sim.ground_truth()
    true_cam = m.body("d435i").pos
    assert np.allclose(true_cam, np.add(D435I.mount_offset, d.camera_offset))
    reported = sim.camera.mounting()
    assert np.allclose(reported[:3, 3] - gt.camera_mounting[:3, 3], d.calib_translation)
    err = Rotation.from_matrix(reported[:3, :3] @ gt.camera_mounting[:3, :3].T).as_rotvec()
    assert np.allclose(err, d.calib_rotvec, atol=1e-9)


def test_brightness_scales_the_colour_image():
    sim = make_sim(seed=4, randomize=False)
    base = sim.camera.capture().rgb.astype(float)
    dim_camera = SimCamera(sim.world, sim.clock, replace(sim.domain, brightness=0.9), np.random.default_rng(0))
    dim = dim_camera.capture().rgb.astype(float)
    assert 0.88 < dim.sum() / base.sum() < 0.92
    dim_camera.close()
    sim.close()
