"""Depth and colour cleanup: temporal mean of valid returns, edge-preserving 3x3 spatial filter."""

import numpy as np

from skills.perception.depth_filter import (
    clean_burst,
    spatial_depth_filter,
    temporal_color_filter,
    temporal_depth_filter,
)


def test_temporal_filter_averages_valid_returns_and_drops_sparse_pixels():
    frames = [np.full((4, 4), v, np.float32) for v in (0.40, 0.41, 0.42, 0.43, 0.44)]
    frames[0][0, 0] = 0.0  # one dropout: mean of the other four
    for f in frames[:3]:
        f[1, 1] = 0.0  # three dropouts of five: too few returns
    out = temporal_depth_filter(frames)
    assert abs(out[2, 2] - 0.42) < 1e-6
    assert abs(out[0, 0] - 0.425) < 1e-6
    assert out[1, 1] == 0.0


def test_burst_filter_reduces_noise_by_about_sqrt5_and_keeps_step_edges():
    rng = np.random.default_rng(0)
    truth = np.full((120, 160), 0.45, np.float32)
    truth[:, 80:] = 0.425  # a 25 mm step, like a cube on the table
    frames = [truth + rng.normal(0, 0.002, truth.shape).astype(np.float32) for _ in range(5)]
    colors = [np.full((120, 160, 3), 100, np.uint8) for _ in range(5)]
    depth, rgb = clean_burst(frames, colors)
    flat = (depth - truth)[:, 5:75]
    assert 0.0004 < flat.std() < 0.002 / np.sqrt(5) * 1.05
    # Pixels next to the step stay on their own side of it (no flying pixels halfway).
    assert np.all(np.abs(depth[:, 79] - 0.45) < 0.006) and np.all(np.abs(depth[:, 80] - 0.425) < 0.006)
    assert rgb.shape == (120, 160, 3)


def test_spatial_filter_keeps_invalid_pixels_invalid():
    depth = np.full((10, 10), 0.5, np.float32)
    depth[5, 5] = 0.0
    assert spatial_depth_filter(depth)[5, 5] == 0.0


def test_temporal_color_filter_is_the_integer_mean():
    frames = [np.full((2, 2, 3), v, np.uint8) for v in (10, 20, 30, 40, 50)]
    assert np.all(temporal_color_filter(frames) == 30)


def test_view_from_a_burst_of_driver_frames():
    from drivers.interfaces import CameraFrame
    from skills.perception.views import view_from_burst
    from world_model.robot.tooling import D435I

    rng = np.random.default_rng(1)
    frames = [CameraFrame(np.zeros((480, 640, 3), np.uint8), (0.4 + rng.normal(0, 0.002, (480, 640))).astype(np.float32),
                          0.1 * k) for k in range(5)]
    view = view_from_burst(frames, D435I.intrinsics, np.eye(4))
    assert view.depth.shape == (480, 640) and abs(float(np.median(view.depth)) - 0.4) < 0.0005
    assert view.depth.std() < 0.002 / np.sqrt(5) * 1.05
