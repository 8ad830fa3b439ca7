"""A piece released on the regrasp stand stays where it was set down until it is picked again (no-fault trial
100036: an upright L released on the stand turned 27 deg and moved 19 mm in the 10 s before its pick, because
MuJoCo's box-box contact with the stand switched between one and two corner points; the insertion then landed
on P, 18 contacts). The stand's pieces now rest on its convex twin (drivers/sim/scene.py)."""

import numpy as np
from scipy.spatial.transform import Rotation

from trees.safety_monitor import contact_pairs
from trees.wiring import build_run, execute
from world_model.cell_layout import DEFAULT_LAYOUT

SEED, UNTIL = 100036, 86.0  # the L's flip onto the stand ends at ~74.5 s and its pick starts at ~84.5 s


def _rests_on_the_stand() -> dict[str, tuple[float, float, float]]:
    """Per piece that rested on the stand untouched by the fingers: (seconds, degrees turned, mm moved)."""
    run = build_run("trees/missions/assemble_cube.yaml", seed=SEED, overrides={"log_path": None})
    stand = DEFAULT_LAYOUT.regrasp_stand
    current: dict[str, tuple[float, np.ndarray, float, float]] = {}  # start, first pose, max turn, max move
    longest: dict[str, tuple[float, float, float]] = {}
    before_tick = run.before_tick

    def watch(dt):
        before_tick(dt)
        now = run.backend.clock.now()
        truth = run.backend.ground_truth()
        fingered = {b if a.startswith("finger") else a for a, b in contact_pairs(run.backend.world)
                    if a.startswith("finger") or b.startswith("finger")}
        for letter, pose in truth.piece_poses.items():
            on_stand = (np.all(np.abs(pose[:2, 3] - np.asarray(stand.center)) < 0.06)
                        and pose[2, 3] > truth.table_z + stand.height)
            if not on_stand or f"piece_{letter}" in fingered:
                current.pop(letter, None)
                continue
            start, first, turned, moved = current.setdefault(letter, (now, pose.copy(), 0.0, 0.0))
            turned = max(turned, np.degrees(Rotation.from_matrix(pose[:3, :3] @ first[:3, :3].T).magnitude()))
            moved = max(moved, 1000 * np.linalg.norm(pose[:3, 3] - first[:3, 3]))
            current[letter] = (start, first, turned, moved)
            if now - start > longest.get(letter, (0.0,))[0]:
                longest[letter] = (now - start, turned, moved)

    run.before_tick = watch
    execute(run, max_ticks=int(UNTIL * 20))
    return longest


def test_an_upright_l_released_on_the_stand_stays_put_until_its_pick():
    rests = _rests_on_the_stand()
    seconds, turned, moved = rests["L"]
    assert seconds > 5.0  # the run still sets the L down on the stand and leaves it there
    assert turned < 0.5 and moved < 0.5, rests["L"]
