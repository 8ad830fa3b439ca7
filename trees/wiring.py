"""Builds a run from a mission's sections and executes it: the only place the assembly is wired together.

`driver:` -> the MuJoCo backend (seed, randomisation, which piece observer), `world:` -> the target figure,
`policy:` -> the placement checkpoint, `log:` -> the logs engineer's RunLogger as an observer, `faults:` ->
the drivers' fault plan (when drivers.faults exists). The world-model sections and the `cell` entry (driver
interfaces and services) go on the blackboard; a before-tick hook steps the simulator, refreshes
world.robot and runs the safety monitors.

    report = run_mission_file("trees/missions/assemble_cube.yaml", seed=3)
"""

from __future__ import annotations

import inspect
import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from trees.engine import BaseObserver, Status, TickEvent
from trees.mission import Mission, MissionError, error_at, load_mission
from trees.run_log import LoggedCamera, RunLogFeed
from trees.safety_monitor import SafetyCounters, count_new_contacts
from world_model.failures import FailureCategory
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.state import PieceLocation, WorldModel

PLACED_TOLERANCE = 0.006  # m: a placed piece counts when every cube is within this of its cell centre


@dataclass(frozen=True)
class RunSettings:
    """What the sections ask for, with defaults (a trial overrides seed, faults and ablations)."""

    seed: int = 0
    randomize: bool = True
    perception: str = "camera"  # camera | ground_truth (test-only oracle, see GroundTruthObserver)
    oracle_noise: float = 0.0005  # m, position noise of the oracle
    figure: str = "cube"
    checkpoint: str | None = None
    log_path: str | None = None
    log_config: Mapping[str, Any] = field(default_factory=dict)
    faults: Any = None
    guard: bool = True
    recovery: bool = True
    chooser: str = "dqn"  # dqn | exact (an ablation swaps ChoosePlacement for ExactPlacement)
    auto_start: bool = True


def _section_value(section: Any, key: str, kind: type | tuple[type, ...], default: Any) -> Any:
    if key not in section:
        return default
    value = section[key]
    if isinstance(value, bool) and kind in (int, float):
        raise error_at(section, key, f"'{key}' must be a number", f"{value!r}", kind.__name__)
    if kind is float and isinstance(value, int):
        value = float(value)
    if not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " | ".join(k.__name__ for k in kind)
        raise error_at(section, key, f"'{key}' has the wrong type", f"{type(value).__name__} {value!r}", names)
    return value


def settings_from_mission(mission: Mission) -> RunSettings:
    """RunSettings from the mission's sections; a bad value is a MissionError at its line."""
    driver, world, policy, log = mission.driver, mission.world, mission.policy, mission.log
    for section, allowed in ((driver, ("backend", "seed", "randomize", "perception", "oracle_noise", "guard",
                                       "recovery", "auto_start")),
                             (world, ("figure",)), (policy, ("checkpoint", "chooser"))):
        for key in section:
            if key not in allowed:
                raise error_at(section, key, f"unknown key {key!r}", repr(key), ", ".join(allowed))
    backend = _section_value(driver, "backend", str, "sim")
    if backend != "sim":
        raise error_at(driver, "backend", "only the sim backend runs here (ros2 needs rclpy)", repr(backend), "sim")
    perception = _section_value(driver, "perception", str, "camera")
    if perception not in ("camera", "ground_truth"):
        raise error_at(driver, "perception", "unknown perception source", repr(perception), "camera | ground_truth")
    chooser = _section_value(policy, "chooser", str, "dqn")
    if chooser not in ("dqn", "exact"):
        raise error_at(policy, "chooser", "unknown chooser", repr(chooser), "dqn | exact")
    log_config = {k: v for k, v in log.items()} if log else {}
    return RunSettings(
        seed=_section_value(driver, "seed", int, 0),
        randomize=_section_value(driver, "randomize", bool, True),
        perception=perception,
        oracle_noise=_section_value(driver, "oracle_noise", float, 0.0005),
        figure=_section_value(world, "figure", str, "cube"),
        checkpoint=_section_value(policy, "checkpoint", str, None),
        log_path=log_config.pop("path", None),
        log_config=log_config,
        faults=mission.sections.get("faults"),
        guard=_section_value(driver, "guard", bool, True),
        recovery=_section_value(driver, "recovery", bool, True),
        chooser=chooser,
        auto_start=_section_value(driver, "auto_start", bool, True),
    )


class GroundTruthObserver:
    """TEST-ONLY piece observer: reads the simulator's true piece poses (plus noise) instead of running
    perception, for pieces at rest whose cubes the camera view sees. Selected by `driver: {perception:
    ground_truth}`; it lives here, outside skills/, because skills must never read simulator ground truth."""

    def __init__(self, backend: Any, noise: float, rng: np.random.Generator) -> None:
        self.backend = backend
        self.noise = noise
        self.rng = rng

    def observe(self, views: list, letters: tuple[str, ...]) -> list:
        """Noisy true cube centres of the resting pieces in view."""
        from skills.nodes.cell import PieceObservation

        # A blank frame (camera blackout) shows nothing, as it would to the real pipeline.
        views = [v for v in views if np.any(v.frame.depth > 0)]
        if not views:
            return []
        truth = self.backend.ground_truth()
        out = []
        for letter in letters:
            if truth.piece_speeds[letter] > 0.01 or letter in truth.held_pieces:
                continue
            s = truth.domain.pieces[letter].cube_size
            from world_model.puzzle.pieces import piece_by_name

            cells = np.array(piece_by_name(letter).cells, dtype=float) * s
            pose = truth.piece_poses[letter]
            centres = cells @ pose[:3, :3].T + pose[:3, 3]
            if not any(_in_view(v, centres) for v in views):
                continue
            shift = self.rng.normal(0.0, self.noise, 3)
            cov = np.diag([self.noise**2] * 3 + [(self.noise / 0.05) ** 2] * 3)
            out.append(PieceObservation(letter, centres + shift, cov, s))
        return out


def _in_view(view: Any, points: np.ndarray) -> bool:
    intr = view.intrinsics
    base_to_cam = np.linalg.inv(view.camera_to_base)
    p = points @ base_to_cam[:3, :3].T + base_to_cam[:3, 3]
    if np.any(p[:, 2] <= 0.05):
        return False
    u = intr.fx * p[:, 0] / p[:, 2] + intr.cx
    v = intr.fy * p[:, 1] / p[:, 2] + intr.cy
    return bool(np.all((u >= 0) & (u < intr.width) & (v >= 0) & (v < intr.height)))


@dataclass
class RunReport:
    """How one run went, in the numbers the trial tables use."""

    mission: str
    seed: int
    success: bool
    status: str
    stopped_by: str
    pieces_placed: int
    pieces_total: int
    verified_placed: int  # placed pieces the simulator confirms within tolerance (evaluation only)
    robot_time: float  # s of sim time
    wall_time: float  # s
    regrasps: int
    trajectory_length: float  # m of TCP travel
    failures: dict[str, int]
    failure_kinds: dict[str, int]
    remedies: list[tuple[float, str, str]]
    faults: list[str]
    collisions: int
    joint_limit_violations: int
    lost_pieces: int
    log_path: str | None
    lost: tuple[str, ...] = ()  # "<letter>: <why>" for each lost piece, for the clear end-of-run report

    def summary(self) -> str:
        """The end-of-run summary lines."""
        cats = ", ".join(f"{k} {v}" for k, v in self.failures.items() if v) or "none"
        lines = [
            f"{self.mission}: {'SUCCESS' if self.success else 'FAILURE'} ({self.stopped_by})",
            f"pieces placed: {self.pieces_placed}/{self.pieces_total} (verified {self.verified_placed})",
            f"robot time: {self.robot_time:.1f} s ({self.robot_time / 60:.2f} min); wall time {self.wall_time:.1f} s",
            f"regrasps: {self.regrasps}; TCP travel {self.trajectory_length:.2f} m",
            f"failures by category: {cats}",
            f"collisions: {self.collisions}; joint-limit violations: {self.joint_limit_violations}; "
            f"lost pieces: {self.lost_pieces}" + (f" ({'; '.join(self.lost)})" if self.lost else ""),
            f"log: {self.log_path or '(no log)'}",
        ]
        return "\n".join(lines)


class ProgressPrinter(BaseObserver):
    """Live progress, at most once per `interval_s` of wall time: pieces placed, running skill, sim and wall time."""

    def __init__(self, run: Run, stream: TextIO | None = None, interval_s: float = 1.0) -> None:
        self.run = run
        self.stream = stream if stream is not None else sys.stdout
        self.interval_s = interval_s
        self._last = -math.inf
        self._wall0 = time.monotonic()

    def on_tick(self, event: TickEvent) -> None:
        """Print one progress line when due."""
        now = time.monotonic()
        if now - self._last < self.interval_s and not event.status.is_done:
            return
        self._last = now
        world = self.run.world
        running = [n.path for n in self.run.mission.tree if n.status is Status.RUNNING and not n.children]
        skill = running[-1].rsplit("/", 1)[-1] if running else "-"
        step = ""
        if running:
            node = self.run.mission.tree.node(running[-1])
            step = getattr(node, "step_name", "") or ""
        placed = len(world.assembly.placed)
        total = len(PIECE_LETTERS)
        self.stream.write(f"[sim {event.time:7.1f} s | wall {now - self._wall0:6.1f} s] placed {placed}/{total}  "
                          f"skill {skill}{' (' + step + ')' if step else ''}  failures {len(world.failures.history)}\n")
        self.stream.flush()


@dataclass
class Run:
    """A wired run: the mission, the simulated cell, the world model, the cell handles and the hooks."""

    mission: Mission
    settings: RunSettings
    backend: Any
    world: WorldModel
    cell: Any
    logger: Any = None
    safety: SafetyCounters = field(default_factory=SafetyCounters)
    fault_injector: Any = None
    camera: LoggedCamera | None = None
    log_feed: RunLogFeed | None = None
    stack_area: tuple | None = None  # the figure's footprint, for the contact monitor (set on the first tick)

    def before_tick(self, dt: float) -> None:
        """Step physics, refresh world.robot, run the joint-limit and collision monitors, feed the log."""
        self.backend.step(dt)
        arm, gripper = self.backend.arm, self.backend.gripper
        robot = self.world.robot
        robot.joints = arm.joint_positions()
        robot.tcp_pose = self.cell.kin().fk(robot.joints)
        robot.gripper_width = gripper.width()
        robot.gripper_force = gripper.force()
        robot.object_detected = gripper.object_detected()
        robot.time = self.backend.clock.now()
        limits = self.cell.kin().limits
        if not limits.within_soft(robot.joints, 1e-3):
            self.safety.joint_limit_violations += 1
        target = self.world.plan.grasp.letter if self.world.plan.grasp is not None else None
        if self.stack_area is None and self.world.assembly.figure_cells:
            self.stack_area = figure_footprint(self.backend.layout, self.world.assembly.figure_cells)
        count_new_contacts(self.safety, self.backend.world, f"piece_{target}" if target else None, self.stack_area)
        if self.log_feed is not None:
            self.log_feed.feed(self.world, arm.joint_names)


def build_run(mission_path: str | Path, seed: int | None = None, overrides: Mapping[str, Any] | None = None,
              substitutions: list | None = None) -> Run:
    """Load the mission with the world-model entries provided, and wire the simulated cell to it."""
    import skills.nodes  # noqa: F401  (registers the node types)
    from drivers.sim import make_sim
    from skills.commands import CommandChannel, KeyboardCommands
    from skills.nodes.cell import Cell
    from world_model.puzzle.figure import CUBE, load_figure, named_figure

    provided = {**WorldModel.entry_types(), "cell": Cell}
    mission = load_mission(str(mission_path), provided=provided, substitutions=substitutions or [])
    settings = settings_from_mission(mission)
    changes = dict(overrides or {})
    if seed is not None:
        changes["seed"] = seed
    if changes:
        settings = RunSettings(**{**settings.__dict__, **changes})
    if settings.figure == "cube":
        figure = CUBE
    elif settings.figure.endswith((".yaml", ".yml")):
        figure = load_figure(mission_relative(mission, settings.figure))
    else:
        figure = named_figure(settings.figure)
    backend = make_sim(settings.seed, randomize=settings.randomize)
    world = WorldModel()
    faulty = None
    if settings.faults:
        faulty = _install_faults(backend, settings.faults, world, mission)
    world.assembly.figure_name = figure.name
    world.assembly.figure_cells = tuple(figure.cells)
    if settings.perception == "ground_truth":
        observer = GroundTruthObserver(backend, settings.oracle_noise, np.random.default_rng([settings.seed, 99]))
    else:
        from skills.nodes.observers import CameraObserver

        observer = CameraObserver(backend.layout, settings.seed)
    if faulty is not None:
        observer = FaultFilteredObserver(observer, faulty)
    commands = CommandChannel([KeyboardCommands()]) if not settings.auto_start else CommandChannel()
    camera = LoggedCamera(backend.camera, backend.clock)
    cell = Cell(backend.arm, backend.gripper, camera, observer, commands, backend.layout,
                policy_path=None if settings.checkpoint is None else str(mission_relative(mission, settings.checkpoint)),
                guard=settings.guard, recovery=settings.recovery,
                auto_start=settings.auto_start)
    if settings.chooser == "exact":
        for node in mission.tree:
            if node.type_name == "ChoosePlacement":
                node.execute = _always_failure  # the Fallback's ExactPlacement then chooses
    backend.arm.set_solver(None)
    board = mission.tree.blackboard
    for key, value in world.entries().items():
        board.set(key, value)
    board.set("cell", cell)
    run = Run(mission, settings, backend, world, cell)
    run.fault_injector = faulty
    run.camera = camera
    return run


def mission_relative(mission: Mission, value: str) -> Path:
    """A file the mission names: relative to the mission file when it exists there, else as given (the cwd)."""
    path = Path(value)
    if not path.is_absolute() and (Path(mission.path).parent / path).exists():
        return Path(mission.path).parent / path
    return path


def _always_failure() -> Status:
    return Status.FAILURE


def _install_faults(backend: Any, section: Any, world: WorldModel, mission: Mission) -> Any:
    """Wrap the backend's drivers with the mission's fault plan (drivers.faults); every fault is recorded in
    world.failures.faults. Must run before the Cell takes the drivers."""
    from drivers.faults import FaultPlanError, install

    try:
        return install(backend, section, world.failures.faults.append)
    except FaultPlanError as exc:
        loc = getattr(section, "loc", None) or mission.location_of(0)
        raise MissionError(loc, f"faults: {exc}") from None


@dataclass
class _Detection:
    letter: str
    pose: np.ndarray
    observation: Any


class FaultFilteredObserver:
    """Passes an observer's results through the fault plan's perception faults (missed, swapped, pose noise)."""

    def __init__(self, inner: Any, faulty: Any) -> None:
        self.inner = inner
        self.faulty = faulty
        if hasattr(inner, "observe_placed"):  # Verify asks for it only when the observer has it
            self.observe_placed = self._observe_placed
        # The fault plan's perception faults act on detections; the whole-assembly check and the stray points fit
        # none, so they pass through unchanged (a blacked-out camera still reaches them as blank frames). Without
        # stray_points every fault trial's Verify went without that check: fault seed 103106's V, set down with
        # one cube a layer too high, passed, and A came down on it.
        for name in ("check_assembly", "stray_points"):
            if hasattr(inner, name):
                setattr(self, name, getattr(inner, name))

    def observe(self, views: list, letters: tuple[str, ...], assembly_top: float | None = None,
                placed_centres: np.ndarray | None = None) -> list:
        """The inner observations with the active perception faults applied; `assembly_top` and `placed_centres`
        (what the assembly masks out) are the inner observer's, passed on when it takes them."""
        accepts = inspect.signature(self.inner.observe).parameters
        extra = {name: value for name, value in (("assembly_top", assembly_top), ("placed_centres", placed_centres))
                 if value is not None and name in accepts}
        return self._filtered(self.inner.observe(views, letters, **extra))

    def _observe_placed(self, views: list, letter: str, planned_centres: np.ndarray,
                        other_centres: np.ndarray) -> Any:
        """The inner observer's fit of the piece just placed, through the same perception faults."""
        found = self.inner.observe_placed(views, letter, planned_centres, other_centres)
        kept = self._filtered([found] if found is not None else [])
        return next((o for o in kept if o.letter == letter), None)

    def _filtered(self, observations: list) -> list:
        from dataclasses import replace

        detections = []
        for obs in observations:
            pose = np.eye(4)
            pose[:3, 3] = np.mean(obs.cube_centres, axis=0)
            detections.append(_Detection(obs.letter, pose, obs))
        out = []
        for det in self.faulty.filter_detections(detections):
            obs = det.observation
            before = np.eye(4)
            before[:3, 3] = np.mean(obs.cube_centres, axis=0)
            delta = det.pose @ np.linalg.inv(before)
            centres = obs.cube_centres @ delta[:3, :3].T + delta[:3, 3]
            out.append(replace(obs, letter=det.letter, cube_centres=centres))
        return out


def figure_footprint(layout: Any, cells: Any, pad: float = 0.01) -> tuple[tuple[float, float], tuple[float, float]]:
    """The (x, y) corners of the figure's cells where they are built (spaced wider than a cube), `pad` wider a side
    (a placed piece may sit a few mm off its cells): where pieces stack on purpose."""
    from skills.nodes.geometry import assembly_point

    centres = np.array([assembly_point(layout, c)[:2] for c in cells]).reshape(-1, 2)
    half = layout.cube_size / 2 + pad
    low, high = centres.min(axis=0) - half, centres.max(axis=0) + half
    return (float(low[0]), float(low[1])), (float(high[0]), float(high[1]))


def _verified(run: Run) -> int:
    from skills.nodes.geometry import assembly_point
    from world_model.puzzle.pieces import piece_by_name

    truth = run.backend.ground_truth()
    count = 0
    for placed in run.world.assembly.placed:
        s = truth.domain.pieces[placed.letter].cube_size
        cells = np.array(piece_by_name(placed.letter).cells, dtype=float) * s
        pose = truth.piece_poses[placed.letter]
        true = cells @ pose[:3, :3].T + pose[:3, 3]
        expected = np.array([assembly_point(run.backend.layout, c, truth.table_z) for c in placed.cells])
        err = np.max(np.min(np.linalg.norm(expected[:, None] - true[None], axis=2), axis=1))
        count += bool(err < PLACED_TOLERANCE)
    return count


def execute(run: Run, progress: TextIO | None = None, interval_s: float = 1.0,
            max_ticks: int | None = None, timeout_s: float | None = None) -> RunReport:
    """Tick the run to the end (with live progress when `progress` is a stream) and report it."""
    from trees.runner import run as tick_loop

    observers: list[Any] = []
    if progress is not None:
        observers.append(ProgressPrinter(run, progress, interval_s))
    log_path = run.settings.log_path
    if log_path:
        from logs.writer import open_run_log

        log_path = log_path.replace("{seed}", str(run.settings.seed))
        run.logger = open_run_log(log_path, run.mission.name, run.settings.log_config, clock=run.backend.clock,
                                  layout=run.backend.layout)
        run.log_feed = RunLogFeed(run.logger)
        run.log_feed.start(run.mission.tree, run.cell.kin(), run.backend.clock.now(), run.camera,
                           run.fault_injector)
        observers.append(run.logger)
    wall0 = time.monotonic()
    try:
        result = tick_loop(run.mission, run.backend.clock, observers=observers, before_tick=[run.before_tick],
                           max_ticks=max_ticks, timeout_s=timeout_s)
    finally:
        if run.logger is not None:
            run.logger.finish()
        run.backend.close()
    wall = time.monotonic() - wall0
    world = run.world
    by_cat = {c.value: n for c, n in world.failures.by_category().items()}
    kinds: dict[str, int] = {}
    for f in world.failures.history:
        key = f"{f.category.value}/{f.kind}"
        kinds[key] = kinds.get(key, 0) + 1
    success = result.succeeded
    verified = _verified_safe(run)
    lost = [] if success else lost_pieces(world)
    return RunReport(
        mission=run.mission.name, seed=run.settings.seed, success=success, status=result.status.value,
        stopped_by=result.stopped_by, pieces_placed=len(world.assembly.placed), pieces_total=len(PIECE_LETTERS),
        verified_placed=verified, robot_time=result.sim_time, wall_time=wall, regrasps=world.plan.regrasps,
        trajectory_length=world.plan.trajectory_length, failures=by_cat, failure_kinds=kinds,
        remedies=list(world.failures.remedies), faults=[f.fault for f in world.failures.faults],
        collisions=run.safety.collisions, joint_limit_violations=run.safety.joint_limit_violations,
        lost_pieces=len(lost), log_path=str(log_path) if log_path else None, lost=tuple(lost),
    )


def lost_pieces(world: WorldModel) -> list[str]:
    """'<letter>: <why>' for every piece not in the assembly whose whereabouts the run does not know: never seen,
    or not seen again since it was last seen (a slip, a drop, a knock); a piece known on the table is not lost."""
    placed = set(world.assembly.placed_letters)
    out = []
    for letter in PIECE_LETTERS:
        estimate = world.pieces.estimates.get(letter)
        if letter in placed:
            continue
        if estimate is None:
            out.append(f"{letter}: never seen")
        elif estimate.location is PieceLocation.UNKNOWN:
            out.append(f"{letter}: not seen since {estimate.last_seen:.1f} s")
    return out


def _verified_safe(run: Run) -> int:
    try:
        return _verified(run)
    except Exception:  # noqa: BLE001 - the renderer may be closed; evaluation must not mask the run's result
        return -1


def run_mission_file(path: str | Path, seed: int | None = None, progress: TextIO | None = None,
                     overrides: Mapping[str, Any] | None = None, **kw: Any) -> RunReport:
    """Build and execute one mission; the entry point of `soma run` for assembly missions and of trials."""
    return execute(build_run(path, seed, overrides), progress, **kw)


def is_wired_mission(mission_path: str | Path) -> bool:
    """Whether a mission has a `driver:` section (it needs the cell wiring rather than a bare tree)."""
    from trees.mission import parse_yaml

    try:
        data = parse_yaml(Path(mission_path).read_text(encoding="utf-8"), str(mission_path))
    except (OSError, MissionError):
        return False
    return isinstance(data, dict) and "driver" in data


FAILURE_CATEGORIES = tuple(c.value for c in FailureCategory)
__all__ = ["GroundTruthObserver", "ProgressPrinter", "Run", "RunReport", "RunSettings", "build_run", "execute",
           "is_wired_mission", "run_mission_file", "settings_from_mission"]


def cmd_run_wired(args: Any) -> int:
    """`soma run` for a mission with a `driver:` section: wire the cell, show live progress, print the summary."""
    import signal

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        run = build_run(args.mission, seed=getattr(args, "seed", None))
    except MissionError as exc:
        print(f"soma run: error: {exc}", file=sys.stderr)
        return 2
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        quiet = getattr(args, "print", "tree") == "quiet"
        report = execute(run, None if quiet else sys.stdout, interval_s=max(getattr(args, "interval", 1.0), 0.2),
                         max_ticks=getattr(args, "max_ticks", None), timeout_s=getattr(args, "timeout", None))
    finally:
        signal.signal(signal.SIGTERM, previous)
    print(report.summary())
    if report.stopped_by == "interrupted":
        return 130
    return 0 if report.success else 1
