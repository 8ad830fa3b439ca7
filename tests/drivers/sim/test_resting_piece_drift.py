"""A placed piece that rests on two supports of different heights must stay where it was put.

Scenario from trial seed 8006 (ground truth at 77 s): P lies across B's two levels, B's cubes 25.04 mm and P's
24.88 mm, so P's lower face hangs 0.16 mm above B's lower top when its upper face rests on B's upper top and P
tips onto a three-point support. With MuJoCo's box-box collider P rocked at ~17 Hz for minutes and walked
4.7 mm / 3.2 deg in 60 s (drivers/sim/scene.py explains the fix).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.spatial.transform import Rotation

from drivers.sim.layouts import PiecePose, random_layout
from drivers.sim.randomization import nominal_domain
from drivers.sim.scene import build_scene_xml
from drivers.sim.world import SimWorld
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import piece_by_name

SETTLE = 5.0  # s for the drop of 0.05 mm and P's tip onto its third support point
WATCH = 40.0  # s of rest watched after the settle: about the time two more pieces take to be placed
# A wooden piece under its own weight on mu >= 0.5 does not move at all; the bound leaves room for the soft
# contacts' elastic give only (20-40 um penetration, a 0.2 mm tip spread over a 75 mm piece). Before the fix
# P's farthest cube moved 2.5-3.5 mm over these 40 s; 0.3 mm is also well under the 2.5 mm placement tolerance.
MAX_DRIFT = 0.0003

# Episode parameters of B and P in seed 8006 (cube size, friction, density, contact time constant and ratio).
_B = dict(cube_size=0.0250406047, friction=0.6921348993901626, density=900.3747969244508,
          timeconst=0.011795766834647748, dampratio=0.5914624400485848)
_P = dict(cube_size=0.024878121, friction=0.5231372592090026, density=913.2991359723402,
          timeconst=0.00861562975578249, dampratio=0.5647059031282138)
_B_ROTATION = Rotation.from_matrix([[1, 0, 0], [0, 0, 1], [0, -1, 0]])
_P_IN_B_ROTATION = Rotation.from_matrix([[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
_P_IN_B_OFFSET = np.array([0.000101, -0.024844, 0.026525])  # m, in B's frame: P 0.65 mm off its cells, as placed
_B_POSITION_XY = (0.46581, 0.00553)
_LIFT = 0.00005  # m: both start just clear of their supports


def _pose(rotation: Rotation, position: np.ndarray) -> PiecePose:
    x, y, z, w = rotation.as_quat()
    return PiecePose(tuple(float(v) for v in position), (float(w), float(x), float(y), float(z)))


def _world_with_p_on_b() -> SimWorld:
    domain = nominal_domain()
    pieces = dict(domain.pieces)
    pieces["B"] = dataclasses.replace(pieces["B"], **_B)
    pieces["P"] = dataclasses.replace(pieces["P"], **_P)
    domain = dataclasses.replace(domain, pieces=pieces)
    table_z = DEFAULT_LAYOUT.table_height + domain.table_offset
    poses = random_layout(np.random.default_rng(3), DEFAULT_LAYOUT.staging,
                          {k: p.cube_size for k, p in pieces.items()}, table_z)
    b_position = np.array([*_B_POSITION_XY, table_z + 1.5 * _B["cube_size"] + _LIFT])
    poses["B"] = _pose(_B_ROTATION, b_position)
    p_position = b_position + _B_ROTATION.apply(_P_IN_B_OFFSET) + [0.0, 0.0, 2 * _LIFT]
    poses["P"] = _pose(_B_ROTATION * _P_IN_B_ROTATION, p_position)
    return SimWorld(build_scene_xml(DEFAULT_LAYOUT, domain, poses))


def _cube_centres(world: SimWorld, letter: str, cells: np.ndarray, size: float) -> np.ndarray:
    pose = world.body_pose(f"piece_{letter}")
    return cells * size @ pose[:3, :3].T + pose[:3, 3]


def test_a_piece_resting_on_two_support_heights_does_not_drift() -> None:
    world = _world_with_p_on_b()
    cells = {k: np.array(piece_by_name(k).cells, float) for k in "BP"}
    sizes = {"B": _B["cube_size"], "P": _P["cube_size"]}
    world.step(int(round(SETTLE / world.timestep)))
    start = {k: _cube_centres(world, k, cells[k], sizes[k]) for k in "BP"}
    assert start["P"][:, 2].min() > start["B"][:, 2].min() + 0.02, "P must still lie on top of B after the settle"
    world.step(int(round(WATCH / world.timestep)))
    for k in "BP":
        drift = np.linalg.norm(_cube_centres(world, k, cells[k], sizes[k]) - start[k], axis=1).max()
        assert drift < MAX_DRIFT, f"{k}'s farthest cube moved {1000 * drift:.2f} mm in {WATCH:.0f} s of rest"
