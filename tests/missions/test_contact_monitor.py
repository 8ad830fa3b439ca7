"""The trial's collision monitor: which simulator contacts count as collisions."""

from __future__ import annotations

from trees.safety_monitor import robot_contacts

L, R = "finger_l_body", "finger_r_body"


def test_arm_links_housing_and_camera_always_count():
    pairs = [("link_5", "piece_V"), ("table", "rg2"), ("d435i", "regrasp_stand")]
    assert robot_contacts(pairs, "piece_V") == {("link_5", "piece_V"), ("rg2", "table"), ("d435i", "regrasp_stand")}


def test_fingers_on_the_planned_piece_are_a_grasp():
    assert robot_contacts([(L, "piece_T")], "piece_T") == set()


def test_a_piece_held_by_both_fingers_is_a_grasp_even_without_a_plan():
    # Recover sets a held piece down, or takes a placed one out: no planned grasp names it.
    assert robot_contacts([(L, "piece_A"), ("piece_A", R)], None) == set()


def test_one_finger_on_another_piece_counts():
    pairs = [(L, "piece_T"), (R, "piece_T"), (R, "piece_L")]
    assert robot_contacts(pairs, "piece_T") == {(R, "piece_L")}
    assert robot_contacts([(L, "piece_L")], "piece_T") == {(L, "piece_L")}
    assert robot_contacts([(L, "table")], None) == {(L, "table")}
    assert robot_contacts([(L, "table"), (R, "table")], None) == {(L, "table"), (R, "table")}


def test_robot_self_contacts_do_not_count():
    assert robot_contacts([("link_6", "rg2"), (L, R), ("rg2", L)], None) == set()


# --- the carried piece, the first-touch grace and the per-tick scan (count_new_contacts) ---

from types import SimpleNamespace  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from trees.safety_monitor import (  # noqa: E402
    FIRST_TOUCH_GRACE_S,
    SafetyCounters,
    carried_contacts,
    contact_pairs,
    count_new_contacts,
    gripped_pieces,
    side_contacts,
)

BODIES = ["world", "link_5", L, R, "piece_A", "piece_B", "piece_C", "piece_L", "piece_T", "piece_Z"]


class FakeSim:
    """A stand-in for the simulator: one geom per body (the world's is the table), contacts set per tick."""

    def __init__(self) -> None:
        model = SimpleNamespace(ngeom=len(BODIES), geom_bodyid=np.arange(len(BODIES)))
        model.body = lambda i: SimpleNamespace(name=BODIES[i])
        model.geom = lambda g: SimpleNamespace(name="table" if g == 0 else "")
        self.model = model
        self.data = SimpleNamespace(time=0.0, ncon=0, contact=None)

    def touch(self, t: float, *pairs: tuple[str, str], vertical: tuple[tuple[str, str], ...] = (),
              at: tuple[float, float] = (0.0, 0.0)) -> None:
        """Set this tick's contacts at (x, y) `at`: side on (horizontal normal) unless the pair is in `vertical`."""
        index = {**{b: i for i, b in enumerate(BODIES)}, "table": 0}
        g = np.array([[index[a], index[b]] for a, b in pairs], dtype=int).reshape(-1, 2)
        frame = np.zeros((len(pairs), 9))
        frame[:, 0] = 1.0
        for i, pair in enumerate(pairs):
            if pair in vertical:
                frame[i, :3] = (0.0, 0.0, -1.0)
        self.data.time, self.data.ncon = t, len(pairs)
        pos = np.zeros((len(pairs), 3))
        pos[:, :2] = at
        self.data.contact = SimpleNamespace(geom1=g[:, 0], geom2=g[:, 1], frame=frame, pos=pos)


def run_ticks(ticks: list[tuple[float, list[tuple[str, str]]]], target: str | None = None,
              vertical: tuple[tuple[str, str], ...] = (), at: tuple[float, float] = (0.0, 0.0),
              stack_area=None) -> SafetyCounters:
    sim, safety = FakeSim(), SafetyCounters()
    for t, pairs in ticks:
        sim.touch(t, *pairs, vertical=vertical, at=at)
        count_new_contacts(safety, sim, target, stack_area)
    return safety


def test_a_carried_piece_hitting_another_piece_counts_once_per_contact():
    grip = [(L, "piece_A"), (R, "piece_A")]
    safety = run_ticks([(0.0, grip), (0.1, [*grip, ("piece_A", "piece_B")]), (0.2, [*grip, ("piece_B", "piece_A")]),
                        (0.3, grip), (0.4, [*grip, ("piece_A", "piece_B")])], target="piece_A")
    assert safety.collisions == 2
    assert safety.collision_pairs == {("piece_A", "piece_B")}


def test_a_contact_that_existed_before_the_grip_is_not_a_hit():
    rest = [("piece_A", "piece_B"), ("table", "piece_A")]
    grip = [(L, "piece_A"), (R, "piece_A")]
    safety = run_ticks([(0.0, rest), (0.1, [*rest, (L, "piece_A")]), (0.2, [*rest, *grip])], target="piece_A")
    assert safety.collisions == 0


def test_a_carried_piece_set_down_on_the_piece_under_it_is_not_a_hit_but_tilting_against_it_is():
    # Seed 7: B's cube, 2 % larger pieces under it, meets T's top just before the release.
    grip = [(L, "piece_B"), (R, "piece_B")]
    on_top = ("piece_B", "piece_T")
    assert run_ticks([(0.0, grip), (0.1, [*grip, on_top])], vertical=(on_top,)).collisions == 0
    # Seed 6063: Z lands on B's top 25 mm above its seat, tilts in the grip and meets B side on.
    grip = [(L, "piece_Z"), (R, "piece_Z")]
    landing, side = ("piece_Z", "piece_B"), ("piece_B", "piece_Z")
    safety = run_ticks([(0.0, grip), (0.1, [*grip, landing]), (0.2, [*grip, landing, side])], vertical=(landing,))
    assert safety.collisions == 1 and safety.collision_pairs == {("piece_Z", "piece_B")}


def test_a_carried_piece_set_down_on_a_piece_outside_the_figure_is_a_hit():
    grip = [(L, "piece_B"), (R, "piece_B")]
    on_top = ("piece_B", "piece_T")
    figure = ((0.4, -0.05), (0.5, 0.05))
    ticks = [(0.0, grip), (0.1, [*grip, on_top])]
    assert run_ticks(ticks, vertical=(on_top,), at=(0.45, 0.0), stack_area=figure).collisions == 0
    assert run_ticks(ticks, vertical=(on_top,), at=(0.30, 0.25), stack_area=figure).collisions == 1


def test_a_carried_piece_jolted_off_a_finger_by_its_impact_still_counts():
    # Seed 81229: the tick L's tilt hit B, L touched one finger pad only; the knock went uncounted.
    grip = [(L, "piece_L"), (R, "piece_L")]
    safety = run_ticks([(0.0, grip), (0.05, [(L, "piece_L"), ("piece_L", "piece_B")]), (0.1, grip)],
                       target="piece_L")
    assert safety.collisions == 1 and safety.collision_pairs == {("piece_L", "piece_B")}


def test_resting_pieces_touching_each_other_do_not_count():
    assert run_ticks([(0.0, [("piece_A", "piece_B")]), (0.1, [("piece_C", "piece_B")])]).collisions == 0


def test_the_carried_piece_on_the_table_does_not_count():
    grip = [(L, "piece_A"), (R, "piece_A")]
    assert run_ticks([(0.0, grip), (0.1, [*grip, ("piece_A", "table")])]).collisions == 0


def test_a_first_finger_on_an_unplanned_piece_that_is_then_gripped_is_a_grasp():
    # A take-out has no planned grasp: one finger reaches the piece a few ticks before the other.
    safety = run_ticks([(0.0, [(L, "piece_B")]), (0.1, [(L, "piece_B")]), (0.15, [(L, "piece_B"), (R, "piece_B")]),
                        (2.0, [(L, "piece_B"), (R, "piece_B")])])
    assert safety.collisions == 0


def test_a_finger_brushing_an_unplanned_piece_counts_after_the_grace():
    safety = run_ticks([(0.0, [(L, "piece_B")]), (0.1, []), (FIRST_TOUCH_GRACE_S - 0.05, []),
                        (FIRST_TOUCH_GRACE_S + 0.05, [])])
    assert safety.collisions == 1
    assert safety.collision_pairs == {(L, "piece_B")}


def test_arm_contacts_count_at_once():
    assert run_ticks([(0.0, [("link_5", "table")])]).collisions == 1


def test_gripped_and_carried_rules():
    assert gripped_pieces([(L, "piece_A"), ("piece_A", R), (L, "table"), (R, "table")]) == {"piece_A"}
    now = {("piece_A", "piece_B"), ("piece_B", "piece_C")}
    assert carried_contacts(now, {("piece_B", "piece_C")}, {"piece_B"}) == {("piece_B", "piece_A")}
    assert carried_contacts(now, set(), set()) == set()


def _settled_world(xml: str) -> SimpleNamespace:
    """A MuJoCo model and its data after one forward pass (contacts computed), shaped like the sim's world."""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return SimpleNamespace(model=model, data=data)


def test_contact_pairs_reads_mujocos_contact_arrays():
    xml = """<mujoco><worldbody><geom name="table" type="plane" size="1 1 0.1"/>
      <body name="piece_A" pos="0 0 0.0249"><freejoint/><geom type="box" size="0.025 0.025 0.025"/></body>
      <body name="other" pos="0.5 0 0.0249"><freejoint/><geom type="box" size="0.025 0.025 0.025"/></body>
      </worldbody></mujoco>"""
    world = _settled_world(xml)
    pairs = contact_pairs(world)
    assert world.data.ncon >= 2  # the piece's and the other box's corners on the table
    assert pairs and set(pairs) == {("table", "piece_A")}


def test_side_contacts_reads_the_normals_stacked_is_not_side_on():
    def pieces_at(second: str) -> set:
        xml = f"""<mujoco><worldbody><geom name="table" type="plane" size="1 1 0.1"/>
          <body name="piece_A" pos="0 0 0.0249"><freejoint/><geom type="box" size="0.025 0.025 0.025"/></body>
          <body name="piece_B" pos="{second}"><freejoint/><geom type="box" size="0.025 0.025 0.025"/></body>
          </worldbody></mujoco>"""
        return side_contacts(_settled_world(xml))

    assert pieces_at("0 0 0.0748") == set()  # B resting on A
    assert pieces_at("0.0499 0 0.0249") == {("piece_A", "piece_B")}  # B beside A, touching side on


def test_a_released_piece_settling_against_its_neighbour_is_not_a_hit():
    # Released from both fingers, a piece drops its last 2 mm into its cells and touches the piece beside it: a
    # rule that counted every piece gripped the tick before counted 2-4 such "hits" in every trial (seed 93003).
    grip = [(L, "piece_T"), (R, "piece_T")]
    assert run_ticks([(0.0, grip), (0.05, [("piece_T", "piece_Z")])], target="piece_T").collisions == 0


def test_the_stacking_area_covers_every_cube_of_the_figure_where_it_is_built():
    # Session 11's first footprint took the cells at cube pitch; cells are built 3 mm wider apart, so pieces set
    # down on the outer cells' tops stacked outside it and counted as hits (no-fault finals: 15 contacts, most not).
    from skills.nodes.geometry import assembly_point
    from trees.wiring import figure_footprint
    from world_model.cell_layout import DEFAULT_LAYOUT
    from world_model.puzzle.figure import named_figure

    cells = named_figure("cube").cells
    (x0, y0), (x1, y1) = figure_footprint(DEFAULT_LAYOUT, cells)
    half = DEFAULT_LAYOUT.cube_size / 2 + 0.005  # a cube's top face, its piece placed 5 mm off
    for c in cells:
        x, y, _ = assembly_point(DEFAULT_LAYOUT, c)
        assert x0 <= x - half and x + half <= x1 and y0 <= y - half and y + half <= y1
