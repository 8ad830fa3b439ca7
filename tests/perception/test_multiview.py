"""Multi-view registration on rendered frames: views with pose errors are brought into one map."""

from dataclasses import replace

import numpy as np
from scene_render import Scene, SceneRenderer, look_at, random_layout

from skills.perception.cloud import view_points
from skills.perception.multiview import register_views
from skills.perception.rigid import apply, from_rotvec, make_transform
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.point_map import PointMap


def rms_against_truth(views, true_poses):
    errors = []
    for view, truth in zip(views, true_poses, strict=True):
        local = view_points(replace(view, camera_to_base=np.eye(4)), 6)[0]
        errors.append(np.sum((apply(view.camera_to_base, local) - apply(truth, local)) ** 2, axis=1))
    return float(np.sqrt(np.mean(np.concatenate(errors))))


def test_views_with_pose_errors_register_to_within_a_millimetre():
    rng = np.random.default_rng(4)
    centre = np.array([*DEFAULT_LAYOUT.staging.center, 0.0])
    renderer = SceneRenderer(Scene(random_layout(rng)))
    poses = [look_at(centre + [0, 0, 0.5], centre)] + [
        look_at(centre + [0.25 * np.cos(a), 0.25 * np.sin(a), 0.43], centre) for a in (0.3, 2.4, 4.5)
    ]
    views = [renderer.view(p, rng) for p in poses]
    renderer.close()
    errors = [np.eye(4)] + [
        make_transform(from_rotvec(rng.normal(0, np.radians(0.2), 3)), rng.normal(0, 0.0015, 3)) for _ in poses[1:]
    ]
    wrong = [replace(v, camera_to_base=e @ v.camera_to_base) for v, e in zip(views, errors, strict=True)]
    point_map = PointMap()
    result = register_views(wrong, point_map=point_map, stamps=[0.0, 1.0, 2.0, 3.0])
    before, after = rms_against_truth(wrong, poses), rms_against_truth(result.views, poses)
    assert before > 0.0015 and after < 0.001
    assert len(point_map.views) == 4 and len(point_map) > 10000
    np.testing.assert_allclose(result.corrections[0], np.eye(4))
