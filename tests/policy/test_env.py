"""The Gymnasium environment: API conformance, masks in info, termination, both order modes."""

import gymnasium as gym
import numpy as np
from gymnasium.utils.env_checker import check_env

from learned_policy.curriculum import cube_solutions, random_build_order
from learned_policy.env import ENV_ID, SomaAssemblyEnv
from learned_policy.observation import OBS_DIM
from world_model.puzzle.action_space import ACTION_PIECE


def test_check_env_passes_for_both_orders():
    for order in ("random", "agent"):
        check_env(SomaAssemblyEnv(order=order), skip_render_check=True)


def test_registered_id_makes_the_env():
    env = gym.make(ENV_ID, order="agent")
    obs, info = env.reset(seed=3)
    assert obs.shape == (OBS_DIM,)
    assert info["action_mask"].shape == (2484,)
    assert np.array_equal(env.unwrapped.action_masks(), info["action_mask"])


def test_solution_in_executable_order_completes_with_bonus():
    env = SomaAssemblyEnv(order="agent")
    _obs, info = env.reset(seed=0)
    order = random_build_order(cube_solutions()[17], np.random.default_rng(1))
    total = 0.0
    for k, a in enumerate(order):
        assert info["action_mask"][a]
        _obs, reward, done, truncated, info = env.step(a)
        total += reward
        assert done == (k == 6) and not truncated
    assert info["success"] and not info["dead_end"]
    assert info["reward_terms"]["complete"] == 100.0
    assert env.occupancy == (1 << 27) - 1
    assert np.array_equal(env.reset(seed=0)[0][27:34], np.ones(7, dtype=np.float32))


def test_random_mode_mask_only_allows_current_piece_and_obs_shows_it():
    env = SomaAssemblyEnv(order="random")
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        cur = info["current_piece"]
        legal = np.flatnonzero(info["action_mask"])
        assert (ACTION_PIECE[legal] == cur).all()
        assert obs[34 + cur] == 1.0 and obs[34:41].sum() == 1.0


def test_illegal_action_ends_episode_with_penalty():
    env = SomaAssemblyEnv(order="agent")
    _obs, info = env.reset(seed=0)
    illegal = int(np.flatnonzero(~info["action_mask"])[0])
    _obs, reward, done, _trunc, info = env.step(illegal)
    assert done and info["invalid"] and reward == env.reward_config.invalid


def test_reset_with_same_seed_is_reproducible():
    env = SomaAssemblyEnv(order="random", level=2)
    a = env.reset(seed=42)
    b = env.reset(seed=42)
    assert np.array_equal(a[0], b[0]) and a[1]["current_piece"] == b[1]["current_piece"]


def test_dead_end_is_reported():
    env = SomaAssemblyEnv(order="random")
    rng = np.random.default_rng(0)
    dead = 0
    for seed in range(60):
        _obs, info = env.reset(seed=seed)
        done = False
        while not done:
            legal = np.flatnonzero(info["action_mask"])
            _obs, _r, done, _t, info = env.step(int(legal[rng.integers(len(legal))]))
        dead += info["dead_end"]
        assert info["dead_end"] != info["success"]
    assert dead > 50  # random play almost never completes the cube
