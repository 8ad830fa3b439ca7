"""Table plane fit and removal, on synthetic tilted tables with boxes on them."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from skills.perception.table_plane import fit_table_plane, split_table


@given(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03), st.floats(-0.02, 0.02), st.integers(0, 1000))
def test_plane_fit_recovers_tilt_and_height_despite_objects(tilt_x, tilt_y, height, seed):
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-0.2, 0.2, (20000, 2))
    z = height + tilt_x * xy[:, 0] + tilt_y * xy[:, 1] + rng.normal(0, 0.001, len(xy))
    table = np.column_stack([xy, z])
    boxes = np.column_stack([rng.uniform(0, 0.05, (4000, 2)), rng.uniform(0.005, 0.075, 4000) + height])
    plane = fit_table_plane(np.concatenate([table, boxes]))
    normal = np.array([-tilt_x, -tilt_y, 1.0]) / np.linalg.norm([-tilt_x, -tilt_y, 1.0])
    assert np.degrees(np.arccos(min(1.0, plane.normal @ normal))) < 0.2
    assert abs(plane.height(np.array([[0.0, 0.0, height]]))[0]) < 0.0005
    on_table, above = split_table(np.concatenate([table, boxes]), plane, 0.004)
    assert above[len(table):].mean() > 0.9 and above[: len(table)].mean() < 0.01
