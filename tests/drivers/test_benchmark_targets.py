"""The benchmark harness's targets: clear of each other and of the static obstacles (the regrasp stand)."""

import numpy as np
import pytest

from drivers.sim import make_sim
from world_model.cell_layout import DEFAULT_LAYOUT


def test_static_obstacles_are_the_stand_and_the_fixture_walls(bench):
    sim = make_sim(seed=5, randomize=False)
    obstacles = bench.static_obstacles(sim)
    stand = DEFAULT_LAYOUT.regrasp_stand
    assert len(obstacles) == 3
    tall = [o for o in obstacles if o.top > 0.05]
    assert len(tall) == 1 and np.allclose(tall[0].centre, stand.center) and np.allclose(tall[0].half * 2, stand.size)
    assert tall[0].top == pytest.approx(stand.height, abs=1e-9)
    sim.close()


@pytest.mark.parametrize("seed", [3, 6])
def test_targets_and_the_gripper_placing_them_keep_clear_of_the_stand(bench, seed):
    sim = make_sim(seed=seed)
    gt = sim.ground_truth()
    obstacles = bench.static_obstacles(sim)
    grasps = bench.episode_grasps(gt)
    targets = bench.episode_targets(gt, np.random.default_rng([seed, 7]), obstacles=obstacles, grasps=grasps)
    plain = bench.episode_targets(gt, np.random.default_rng([seed, 7]))
    for letter, target in targets.items():
        s = gt.domain.pieces[letter].cube_size
        assert bench.place_is_clear(letter, target, s, grasps[letter], gt.piece_poses[letter], obstacles)
    # Without the check some target of these seeds meets the stand (the regression this guards against).
    assert not all(bench.place_is_clear(k, t, gt.domain.pieces[k].cube_size, grasps[k], gt.piece_poses[k], obstacles)
                   for k, t in plain.items())
    sim.close()
