"""The world model's point map: voxel downsampling, views, crop, clear."""

import numpy as np

from world_model.point_map import PointMap


def test_map_keeps_one_point_per_millimetre_voxel_and_records_views():
    rng = np.random.default_rng(0)
    cloud = rng.uniform(0.0, 0.01, (20000, 3))  # 1 cm cube: at most 1000 voxels of 1 mm
    point_map = PointMap()
    point_map.add(cloud, np.eye(4), stamp=1.5)
    point_map.add(cloud + 0.0001, np.eye(4), stamp=2.0)
    assert 900 <= len(point_map) <= 1331
    assert [v.stamp for v in point_map.views] == [1.5, 2.0] and point_map.views[0].num_points == 20000
    inside = point_map.crop([0.0, 0.0, 0.0], [0.005, 0.01, 0.01])
    assert 0 < len(inside) < len(point_map) and np.all(inside[:, 0] <= 0.005)
    point_map.clear()
    assert len(point_map) == 0 and not point_map.views
