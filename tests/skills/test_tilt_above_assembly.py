"""A flip's tilting move passes over the assembly (the staging area and the stand lie on either side of it): its
joint path dips below its ends, and the collision check models held cubes a little small, so plans that grazed
a placed piece's top edge passed and knocked it out in the simulator (cube seeds 40005, 40177). The carried
piece now keeps TILT_ABOVE_ASSEMBLY over the assembly and TILT_BESIDE_ASSEMBLY beside it (seed 60027: a tilt
past the assembly's corner hit Z's side), lifting higher where it must."""

from __future__ import annotations

import math

import numpy as np
import pytest

import skills.nodes.flip_plan as flip_plan
from skills.nodes.flips import stand_flips
from skills.nodes.geometry import RestingGrid, assembly_point
from trees.wiring import build_run

L_CELLS = ((0, 0, 0), (0, 1, 0), (0, 2, 0), (1, 0, 0))


@pytest.fixture(scope="module")
def cell():
    return build_run("trees/missions/assemble_cube.yaml", 7, {"log_path": None}).cell


def lowest_over_assembly(cell, plan, centres, assembly, cube) -> float:
    """The lowest point (m) of the carried cubes over the assembly's footprint along the planned tilt."""
    lo, hi = assembly[:, :2].min(axis=0) - cube / 2, assembly[:, :2].max(axis=0) + cube / 2
    held = (centres - plan.pick_tcp[:3, 3]) @ plan.pick_tcp[:3, :3]
    lowest = math.inf
    for q in flip_plan._joint_path(plan.pick_joints, plan.place_joints):
        tcp = cell.kin().fk(q)
        world = held @ tcp[:3, :3].T + tcp[:3, 3]
        over = np.all((world[:, :2] > lo) & (world[:, :2] < hi), axis=1)
        if over.any():
            corner_drop = np.abs(tcp[2, :3]).sum() * cube / 2  # a turned cube's lowest corner below its centre
            lowest = min(lowest, float((world[over, 2] - corner_drop).min()))
    return lowest


def plans_over_a_full_assembly(cell) -> list[float | None]:
    """Each of the first flips of an L on the staging area over a full 3-layer assembly: how far (m) its tilt keeps
    the carried piece above the assembly's top (None: no plan)."""
    layout, table_z = cell.layout, cell.layout.table_height
    cube = layout.cube_size
    assembly = np.array([assembly_point(layout, (x, y, z), table_z)
                         for x in range(3) for y in range(3) for z in range(3)])
    grid = RestingGrid(-0.67, np.array([0.44, 0.37, table_z + cube / 2]), L_CELLS, cube)
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in L_CELLS])
    scene = flip_plan.FlipScene({}, assembly, table_z)
    out = []
    for flip in stand_flips(L_CELLS, cube, layout.regrasp_stand)[:6]:
        plan, _ = flip_plan.plan_flip(cell, grid, flip, centres, cell.arm.joint_positions(), scene, "L", table_z, 1)
        out.append(None if plan is None else lowest_over_assembly(cell, plan, centres, assembly, cube) -
                   (assembly[:, 2].max() + cube / 2))
    return out


def test_every_flip_clears_a_full_assembly_by_the_margin(cell):
    clearances = plans_over_a_full_assembly(cell)
    assert all(c is not None for c in clearances)  # raising the lift keeps every flip plannable
    assert min(clearances) > flip_plan.TILT_ABOVE_ASSEMBLY - 0.002


def test_without_the_margin_a_plan_grazes_the_assembly(cell, monkeypatch):
    monkeypatch.setattr(flip_plan, "_above_assembly", lambda contents: {})
    clearances = [c for c in plans_over_a_full_assembly(cell) if c is not None]
    assert min(clearances) < 0.003  # 0.9 mm: what knocked placed pieces out


def closest_approach(cell, plan, centres, assembly, cube) -> float:
    """The smallest distance (m, fcl) between a carried cube and an assembly cube along the planned tilt."""
    import fcl

    held = (centres - plan.pick_tcp[:3, 3]) @ plan.pick_tcp[:3, :3]
    placed = [fcl.CollisionObject(fcl.Box(cube, cube, cube), fcl.Transform(np.eye(3), c)) for c in assembly]
    request, closest = fcl.DistanceRequest(), math.inf
    for q in flip_plan._joint_path(plan.pick_joints, plan.place_joints):
        tcp = cell.kin().fk(q)
        for c in held @ tcp[:3, :3].T + tcp[:3, 3]:
            carried = fcl.CollisionObject(fcl.Box(cube, cube, cube), fcl.Transform(tcp[:3, :3], c))
            closest = min(closest, min(fcl.distance(carried, o, request, fcl.DistanceResult()) for o in placed))
    return closest


def approaches_beside_a_full_assembly(cell) -> list[float]:
    """The closest approach (m) of each planned tilt of an L resting near the assembly's -x side (its tilts sweep
    past the assembly's corner) to a full 3-layer assembly."""
    layout, table_z = cell.layout, cell.layout.table_height
    cube = layout.cube_size
    assembly = np.array([assembly_point(layout, (x, y, z), table_z)
                         for x in range(3) for y in range(3) for z in range(3)])
    grid = RestingGrid(0.65, np.array([0.42, 0.38, table_z + cube / 2]), L_CELLS, cube)
    return tilt_approaches(cell, grid, flip_plan.FlipScene({}, assembly, table_z), assembly, 6)


def tilt_approaches(cell, grid: RestingGrid, scene, obstacle: np.ndarray, flips: int) -> list[float]:
    """The closest approach (m) to the `obstacle` cubes of each planned tilt of the L lying on `grid`, over its
    first `flips` stand flips (those without a plan left out)."""
    layout, table_z = cell.layout, cell.layout.table_height
    centres = np.array([grid.world(np.array(c, dtype=float)) for c in L_CELLS])
    approaches = []
    for flip in stand_flips(L_CELLS, layout.cube_size, layout.regrasp_stand)[:flips]:
        plan, _ = flip_plan.plan_flip(cell, grid, flip, centres, cell.arm.joint_positions(), scene, "L", table_z, 1)
        if plan is not None:
            approaches.append(closest_approach(cell, plan, centres, obstacle, layout.cube_size))
    return approaches


def test_every_tilt_keeps_the_margin_beside_the_assembly(cell):
    # Seed 60027: L's tilt dipped past the assembly's corner below its top and hit Z's side (1.9 mm deep); the
    # margin above the assembly did not cover its side.
    approaches = approaches_beside_a_full_assembly(cell)
    assert len(approaches) == 6
    # Held cubes are modelled 0.5 mm small and the path is checked between samples: 1 mm of slack.
    assert min(approaches) > flip_plan.TILT_BESIDE_ASSEMBLY - 0.001, approaches


def test_without_the_side_margin_a_tilt_passes_the_assembly_closely(cell, monkeypatch):
    above_only = flip_plan._above_assembly
    monkeypatch.setattr(flip_plan, "_above_assembly",
                        lambda contents: {"above_assembly": above_only(contents)["above_assembly"]})
    assert min(approaches_beside_a_full_assembly(cell)) < 0.003  # 1.8 mm


def approaches_to_a_column_under_the_tilt(cell) -> list[float]:
    """The closest approach (m) of the first two flips' tilts of an L on the staging area to a two-cube column
    under their path, where they pass it closest (seed 81229: a tilt swept L over B, two cubes tall, and knocked
    it 6 cm)."""
    layout, table_z = cell.layout, cell.layout.table_height
    cube = layout.cube_size
    grid = RestingGrid(-0.67, np.array([0.32, 0.39, table_z + cube / 2]), L_CELLS, cube)
    column = np.array([[0.39, 0.17, table_z + cube / 2], [0.39, 0.17, table_z + 1.5 * cube]])
    return tilt_approaches(cell, grid, flip_plan.FlipScene({"B": column}, np.zeros((0, 3)), table_z), column, 2)


def test_every_tilt_keeps_the_margin_from_the_resting_pieces(cell):
    approaches = approaches_to_a_column_under_the_tilt(cell)
    assert approaches and min(approaches) > flip_plan.TILT_PIECE_MARGIN - 0.001, approaches


def test_without_the_piece_margin_a_tilt_passes_a_resting_piece_closely(cell, monkeypatch):
    monkeypatch.setattr(flip_plan, "TILT_PIECE_MARGIN", 0.0)
    assert min(approaches_to_a_column_under_the_tilt(cell)) < 0.0035  # 3.0 mm
