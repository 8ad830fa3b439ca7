"""The run logger: one MCAP file per run in the ROS 2 profile, written as an observer of the engine, the world
model and the drivers.

The runner opens it with `open_run_log(path, mission_name)` as a context manager and hands it to whatever
emits events; nothing else imports it. Chunks are closed and flushed at least every `flush_period` of wall clock
(on the next write, or by a background timer in quiet spells), so a killed process loses at most about the
last that much of wall time; leaving the `with` block normally, by an exception or by Ctrl-C finishes the file.
Times passed in are the run's clock seconds; the log stamps them as wall-clock epoch nanoseconds of the run's
start plus the clock's offset, so ROS tools show real dates and `soma logs` shows seconds since the start.
"""

from __future__ import annotations

import atexit
import logging
import math
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.well_known import MessageEncoding, SchemaEncoding
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

# Reviewed (session 2): mcap-ros2-support's public Writer cannot give channels metadata (QoS for latched topics)
# nor close a chunk on demand, and rosbags' public serializers cost ~0.55 s per run to set up (5 % of the make-run
# run), so we drive mcap's own Writer and borrow mcap-ros2-support's encoder factory (0.04 s for all our types).
from mcap_ros2._dynamic import serialize_dynamic

from logs import ros_messages as rm
from logs import topics as tp
from logs.fast_cdr import encode_joint_state, encode_tf_message, encode_tick
from logs.records import FrameSet, GraspPlanRecord, PlacementDecision, Transform, TreeNodeInfo, WorldSnapshot
from logs.schemas import ros2_type_name, schema_text
from logs.topics import LOG_FORMAT_VERSION, OUTCOME_METADATA, RUN_METADATA
from trees.engine.events import StatusChange, TickEvent
from world_model.cell_layout import DEFAULT_LAYOUT, CellLayout
from world_model.failures import Failure, FaultEvent

# Messages this large (camera frames, maps) get a chunk of their own, so a query for small channels (status,
# world, failures) never decompresses an image: readers skip chunks by their message index.
BIG_MESSAGE_BYTES = 32 * 1024
# Queued messages beyond this many are written at once, whatever the flush period (bounds the queue's memory).
MAX_PENDING = 5000

# rcl_interfaces/Log levels by name; Python's logging levels use the same numbers.
LEVELS: dict[str, int] = {"DEBUG": 10, "INFO": 20, "WARN": 30, "WARNING": 30, "ERROR": 40, "FATAL": 50,
                          "CRITICAL": 50}


class LogConfigError(ValueError):
    """A bad `log:` setting; `key` names it so the mission loader can point at its line."""

    def __init__(self, message: str, key: str):
        super().__init__(message)
        self.key = key


@dataclass(frozen=True, slots=True)
class LogConfig:
    """Rates and file settings; the defaults are the ones a mission gets without a `log:` section."""

    joint_states_hz: float = 50.0
    tf_hz: float = 20.0
    camera_hz: float = 1.0
    # Noisy depth hardly compresses (~15 ms and ~200 KB a frame), so it goes with every fifth colour frame.
    depth_hz: float = 0.2
    map_hz: float = 0.2
    image_format: str = "jpeg"  # jpeg or png (CompressedImage), or raw (Image rgb8)
    jpeg_quality: int = 85
    log_ticks: bool = True
    flush_period: float = 0.5  # s of wall clock; bounds what a killed process loses
    chunk_size: int = 256 * 1024  # bytes before a chunk closes on its own
    compression: str = "zstd"  # zstd, lz4 or none
    base_frame: str = "base_link"

    def __post_init__(self) -> None:
        if self.image_format not in ("jpeg", "png", "raw"):
            raise LogConfigError(f"log.image_format is {self.image_format!r}; expected jpeg, png or raw",
                                 "image_format")
        if self.compression not in ("zstd", "lz4", "none"):
            raise LogConfigError(f"log.compression is {self.compression!r}; expected zstd, lz4 or none",
                                 "compression")
        for name in ("joint_states_hz", "tf_hz", "camera_hz", "depth_hz", "map_hz", "flush_period"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
                raise LogConfigError(f"log.{name} is {value!r}; expected a number >= 0", name)
        if not isinstance(self.jpeg_quality, int) or not 1 <= self.jpeg_quality <= 100:
            raise LogConfigError(f"log.jpeg_quality is {self.jpeg_quality!r}; expected an integer 1..100",
                                 "jpeg_quality")
        if not isinstance(self.chunk_size, int) or isinstance(self.chunk_size, bool) or self.chunk_size < 1024:
            raise LogConfigError(f"log.chunk_size is {self.chunk_size!r}; expected an integer >= 1024 (bytes)",
                                 "chunk_size")
        if not isinstance(self.log_ticks, bool):
            raise LogConfigError(f"log.log_ticks is {self.log_ticks!r}; expected true or false", "log_ticks")
        if not isinstance(self.base_frame, str) or not self.base_frame:
            raise LogConfigError(f"log.base_frame is {self.base_frame!r}; expected a frame name", "base_frame")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> LogConfig:
        """Build from a mission's `log:` section (a `path` key is the runner's and ignored here); an unknown
        key raises LogConfigError naming the known ones."""
        known = {f.name for f in fields(cls)}
        for key in values:
            if key not in known and key != "path":
                raise LogConfigError(f"unknown log setting {key!r}; expected one of: path, "
                                     f"{', '.join(sorted(known))}", str(key))
        return cls(**{k: v for k, v in values.items() if k in known})


def _compression(name: str) -> CompressionType:
    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[name]


class RunLogger:
    """Writes everything one run does to an MCAP file; every `on_*` / `log_*` method is safe from any thread."""

    def __init__(self, path: str | Path, mission: str, config: LogConfig | None = None,
                 clock: Any = None, layout: CellLayout = DEFAULT_LAYOUT, start_wall_ns: int | None = None):
        self.path = Path(path)
        self.mission = mission
        self.config = config or LogConfig()
        self.layout = layout
        self._clock = clock
        self._clock_start = float(clock.now()) if clock is not None else 0.0
        self._start_ns = time.time_ns() if start_wall_ns is None else int(start_wall_ns)
        self._lock = threading.RLock()
        self._stream: IO[bytes] = open(self.path, "wb")  # noqa: SIM115 - closed in finish()
        self._mcap = McapWriter(self._stream, chunk_size=self.config.chunk_size,
                                compression=_compression(self.config.compression))
        self._mcap.start(profile="ros2", library=f"soma-bt logs/{LOG_FORMAT_VERSION}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._encoders: dict[str, Callable[[Any], bytes]] = {}
        self._later: dict[tuple[str, Callable], Callable[[tuple], bytes]] = {}
        self._last_emit: dict[str, float] = {}
        self._last_time = self._clock_start
        self._last_world: WorldSnapshot | None = None
        self._last_root_status: str | None = None
        self._outcome: str | None = None
        self._outcome_detail = ""
        self._finished = False
        self._captured: list[tuple[logging.Logger, logging.Handler, int]] = []
        self._pending: list[tuple[int, int, Callable[[Any], bytes] | None, Any]] = []
        self._last_flush_wall = time.monotonic()
        self._mcap.add_metadata(RUN_METADATA, {
            "mission": mission,
            "start_ns": str(self._start_ns),
            "clock_start": repr(self._clock_start),
            "format_version": LOG_FORMAT_VERSION,
            "tool": "soma-bt",
        })
        self._write(tp.RUN, self._clock_start, rm.run_info(self._start_ns, mission, "running", "", 0.0))
        self._stop_timer = threading.Event()
        self._timer = threading.Thread(target=self._flush_loop, name="run-log-flush", daemon=True)
        self._timer.start()
        # A script that never closes its log still gets a finished file when the interpreter exits normally.
        atexit.register(self._finish_at_exit)

    # ---- context manager ----------------------------------------------------------------------------

    def __enter__(self) -> RunLogger:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: Any) -> None:
        if exc_type is None:
            self.finish()
        elif issubclass(exc_type, KeyboardInterrupt):
            self.finish("interrupted", "Ctrl-C")
        else:
            self.finish("error", f"{exc_type.__name__}: {exc}")

    # ---- engine observer ----------------------------------------------------------------------------

    def on_status_change(self, event: StatusChange) -> None:
        """A node changed status (engine observer)."""
        ns = self._ns(event.time)
        self._queue(tp.NODE_STATUS, event.time, self._built_later(tp.NODE_STATUS, rm.node_status),
                    (ns, event.node_id, event.path, event.old.value, event.new.value), ns)

    def on_tick(self, event: TickEvent) -> None:
        """The root was ticked (engine observer); the last root status decides the default outcome."""
        self._last_root_status = event.status.value
        if self.config.log_ticks:
            ns = self._ns(event.time)
            self._queue(tp.TICK, event.time, _encode_tick, (ns, event.tick, event.status.value), ns)
        else:
            self._touch(event.time)

    def log_tree(self, tree: Any, tree_name: str = "", time_s: float | None = None) -> None:
        """The tree structure, once: a BehaviorTree (its `structure()`), the engine's NodeInfo records, or
        TreeNodeInfo records."""
        nodes = tree.structure() if hasattr(tree, "structure") else tree
        infos = [n if isinstance(n, TreeNodeInfo) else _node_info(n) for n in nodes]
        t = self._now(time_s)
        ns = self._ns(t)
        self._write(tp.TREE_STRUCTURE, t, rm.tree_structure(ns, tree_name or self.mission, infos), ns)

    # ---- world model --------------------------------------------------------------------------------

    def log_world(self, time_s: float, snapshot: WorldSnapshot) -> bool:
        """A world-model snapshot, written only if it differs from the last one; also refreshes the assembly
        markers and the piece frames on /tf when those parts changed. Returns whether anything was written."""
        with self._lock:
            last = self._last_world
            if last == snapshot:
                self._touch(time_s)
                return False
            self._last_world = snapshot
            ns = self._ns(time_s)
            self._write(tp.WORLD, time_s, rm.world_snapshot(ns, snapshot), ns)
            if last is None or last.placed != snapshot.placed:
                self._write(tp.ASSEMBLY_MARKERS, time_s, rm.assembly_markers(
                    ns, self.config.base_frame, snapshot.placed, self.layout.cube_size,
                    self.layout.assembly_origin), ns)
            if snapshot.pieces and (last is None or last.pieces != snapshot.pieces):
                pieces = snapshot.pieces
                self._queue(tp.TF, time_s, _encode_tf, (
                    ns, [self.config.base_frame] * len(pieces), [f"piece_{p.piece}" for p in pieces],
                    [(*p.pose.position, *p.pose.orientation) for p in pieces]), ns)
            return True

    def log_placement(self, time_s: float, decision: PlacementDecision) -> None:
        """A placement chosen for the current piece (policy or solver), with Q-values and mask size."""
        ns = self._ns(time_s)
        self._write(tp.PLACEMENT, time_s, rm.placement(ns, decision), ns)

    def log_grasp_plan(self, time_s: float, plan: GraspPlanRecord) -> None:
        """A grasp or regrasp plan."""
        ns = self._ns(time_s)
        self._write(tp.GRASP_PLAN, time_s, rm.grasp_plan(ns, plan), ns)

    def on_fault(self, event: FaultEvent) -> None:
        """A fault the fault plan injected (fault-injection observer)."""
        ns = self._ns(event.time)
        self._write(tp.FAULT, event.time, rm.fault(ns, event.fault, event.target, event.params, event.detail), ns)
        # Also a console line, so a log viewer's console panel (Foxglove, rqt_console) shows it in context.
        self._write(tp.ROSOUT, event.time, rm.rosout(ns, LEVELS["WARN"], "soma.faults",
                                                     f"fault injected: {event.fault} on {event.target}"
                                                     + (f" ({event.detail})" if event.detail else "")), ns)

    def on_failure(self, failure: Failure) -> None:
        """A classified failure (recover node / runner)."""
        ns = self._ns(failure.time)
        self._write(tp.FAILURE, failure.time, rm.failure(ns, failure.category.value, failure.kind,
                                                         failure.source, failure.message, failure.piece), ns)
        self._write(tp.ROSOUT, failure.time, rm.rosout(ns, LEVELS["WARN"], "soma.failures",
                                                       f"{failure.category.value}/{failure.kind} at {failure.source}: "
                                                       f"{failure.message}"), ns)

    # ---- drivers ------------------------------------------------------------------------------------

    def log_joint_state(self, time_s: float, names: Sequence[str], positions: Sequence[float],
                        velocities: Sequence[float] | None = None, efforts: Sequence[float] | None = None) -> bool:
        """Arm joint state (rad, rad/s, N m), throttled to `joint_states_hz`. Returns whether it was written."""
        with self._lock:
            if not self._due("joints", time_s, self.config.joint_states_hz):
                return False
            ns = self._ns(time_s)
            self._queue(tp.JOINT_STATES, time_s, _encode_joint_state,
                        (ns, tuple(names), _floats(positions), _floats(velocities), _floats(efforts)), ns)
            return True

    def log_robot_state(self, time_s: float, names: Sequence[str], positions: Sequence[float],
                        frames: Callable[[], FrameSet | Sequence[Transform]]) -> bool:
        """A run's per-tick robot state in one call: the joint state (throttled to `joint_states_hz`) and the
        frames on /tf (throttled to `tf_hz`; `frames()` is called at the next flush, only if /tf was due).
        One lock and one queue check instead of two of each: this is the run's most frequent call."""
        cfg, last = self.config, self._last_emit
        with self._lock:
            joints = cfg.joint_states_hz > 0 and time_s - last.get("joints", -math.inf) >= 0.999 / cfg.joint_states_hz
            tf = cfg.tf_hz > 0 and time_s - last.get("tf", -math.inf) >= 0.999 / cfg.tf_hz
            if not (joints or tf):
                return False
            ns = self._ns(time_s)
            if joints:
                last["joints"] = time_s
                self._queue(tp.JOINT_STATES, time_s, _encode_joint_state, (ns, tuple(names), list(positions), [], []),
                            ns, flush_check=not tf)
            if tf:
                last["tf"] = time_s
                self._queue(tp.TF, time_s, _encode_frames_later, (ns, frames), ns)
            return joints

    def log_transforms(self, time_s: float, transforms: FrameSet | Sequence[Transform] | Callable[[], Any],
                       static: bool = False) -> bool:
        """Frames on /tf (throttled to `tf_hz`) or, with static=True, on the latched /tf_static (always).
        `transforms` is a FrameSet, Transform records, or a callable giving either: that is called only if the
        message is due, at the next flush (so a caller's kinematics runs only for frames that are written, in
        the batch); it must compute from values it captured, not from state that changes meanwhile."""
        with self._lock:
            if not static and not self._due("tf", time_s, self.config.tf_hz):
                return False
            ns = self._ns(time_s)
            topic = tp.TF_STATIC if static else tp.TF
            if callable(transforms):
                self._queue(topic, time_s, _encode_frames_later, (ns, transforms), ns)
            else:
                self._queue(topic, time_s, _encode_tf, _tf_args(ns, transforms), ns)
            return True

    def log_robot_description(self, urdf: str, time_s: float | None = None) -> None:
        """The robot's URDF on the latched /robot_description."""
        t = self._now(time_s)
        self._write(tp.ROBOT_DESCRIPTION, t, rm.string_msg(urdf))

    def log_camera(self, time_s: float, rgb: np.ndarray | None = None, depth: np.ndarray | None = None,
                   intrinsics: Any = None, frame_id: str = "camera_color_optical_frame") -> bool:
        """A camera frame, throttled to `camera_hz`: colour (HxWx3 uint8), camera_info from `intrinsics` (width,
        height, fx, fy, cx, cy) and, further throttled to `depth_hz`, depth (HxW metres float or uint16 mm).
        Returns whether the frame was written."""
        if not self._due("camera", time_s, self.config.camera_hz):
            return False
        ns = self._ns(time_s)
        if rgb is not None:
            if self.config.image_format == "raw":
                self._write(tp.COLOR_RAW, time_s, rm.raw_image(ns, frame_id, np.asarray(rgb)), ns, big=True)
            else:
                self._write(tp.COLOR_COMPRESSED, time_s, rm.compressed_image(
                    ns, frame_id, np.asarray(rgb), self.config.image_format, self.config.jpeg_quality), ns, big=True)
        if depth is not None and self._due("depth", time_s, self.config.depth_hz):
            d = np.asarray(depth)
            d = d if d.dtype == np.uint16 else rm.depth_to_mm(d)
            self._write(tp.DEPTH_RAW, time_s, rm.raw_image(ns, frame_id, d), ns, big=True)
        if intrinsics is not None:
            i = intrinsics
            self._write(tp.CAMERA_INFO, time_s,
                        rm.camera_info(ns, frame_id, i.width, i.height, i.fx, i.fy, i.cx, i.cy), ns)
        return True

    def log_map(self, time_s: float, points: np.ndarray, frame_id: str | None = None) -> bool:
        """The registered point-cloud map (Nx3, m), throttled to `map_hz`. Returns whether it was written."""
        if not self._due("map", time_s, self.config.map_hz):
            return False
        ns = self._ns(time_s)
        self._write(tp.MAP, time_s, rm.point_cloud(ns, frame_id or self.config.base_frame, points), ns, big=True)
        return True

    def log_console(self, level: int | str, text: str, name: str = "soma", time_s: float | None = None,
                    file: str = "", function: str = "", line: int = 0) -> None:
        """A console message on /rosout; level is a name (INFO, WARN, ...) or a logging/rcl number."""
        lvl = LEVELS.get(level.upper(), 20) if isinstance(level, str) else _rcl_level(level)
        t = self._now(time_s)
        ns = self._ns(t)
        self._write(tp.ROSOUT, t, rm.rosout(ns, lvl, name, text, file, function, line), ns)

    def logging_handler(self, level: int = logging.INFO) -> logging.Handler:
        """A `logging.Handler` that forwards Python log records to /rosout (attach it to the 'soma' logger)."""
        return _RosoutHandler(self, level)

    def capture_logging(self, name: str = "soma", level: int = logging.INFO) -> None:
        """Forward the Python logger `name` and its children to /rosout until the file is finished (then the
        handler is removed and the logger's level restored)."""
        target = logging.getLogger(name)
        handler = self.logging_handler(level)
        self._captured.append((target, handler, target.level))
        target.addHandler(handler)
        if target.getEffectiveLevel() > level:
            target.setLevel(level)

    # ---- outcome and closing -----------------------------------------------------------------------

    def set_outcome(self, outcome: str, detail: str = "") -> None:
        """Record the run's outcome (success, failure, interrupted, error, stopped) for when the file closes."""
        self._outcome, self._outcome_detail = outcome, detail

    @property
    def finished(self) -> bool:
        """Whether the file has been finished."""
        return self._finished

    def finish(self, outcome: str | None = None, detail: str = "") -> None:
        """Write the outcome and the summary, and close the file; later calls do nothing. Without an outcome:
        the one set before, else the root's last status (success, failure; stopped if still running)."""
        with self._lock:
            if self._finished:
                return
            atexit.unregister(self._finish_at_exit)
            self._stop_timer.set()
            if outcome is not None:
                self._outcome = outcome
            if detail:
                self._outcome_detail = detail
            final = self._outcome or {"SUCCESS": "success", "FAILURE": "failure"}.get(
                self._last_root_status or "", "stopped")
            end_time = self._now(None)
            duration = end_time - self._clock_start
            ns = self._ns(end_time)
            self._write(tp.RUN, end_time, rm.run_info(ns, self.mission, final, self._outcome_detail, duration), ns)
            try:
                self._flush_locked(time.monotonic())
            except ValueError as exc:  # the file is finished anyway; the loss is said in the file itself
                self._mcap.add_message(self._channel(tp.ROSOUT), ns, self._encoder(tp.ROSOUT)(
                    rm.rosout(ns, LEVELS["ERROR"], "soma.logs", str(exc))), ns)
            self._mcap.add_metadata(OUTCOME_METADATA, {"outcome": final, "detail": self._outcome_detail,
                                                       "duration": repr(duration), "end_ns": str(ns)})
            self._mcap.finish()
            self._stream.close()
            self._finished = True
            for target, handler, level in self._captured:
                target.removeHandler(handler)
                target.setLevel(level)
        if self._timer is not threading.current_thread():
            self._timer.join(timeout=2.0)

    # ---- internals ----------------------------------------------------------------------------------

    def _finish_at_exit(self) -> None:
        self.finish(detail=self._outcome_detail or "the process exited without closing the log")

    def _ns(self, time_s: float) -> int:
        return self._start_ns + max(0, round((time_s - self._clock_start) * 1e9))

    def _now(self, time_s: float | None) -> float:
        if time_s is not None:
            return time_s
        if self._clock is not None:
            return float(self._clock.now())
        return self._last_time

    def _due(self, key: str, time_s: float, rate_hz: float) -> bool:
        if rate_hz <= 0:
            return False
        with self._lock:
            last = self._last_emit.get(key)
            # A small tolerance keeps a 50 Hz stream at 50 Hz when the caller's clock steps are 0.02 s exactly.
            if last is not None and time_s - last < (1.0 / rate_hz) * 0.999:
                return False
            self._last_emit[key] = time_s
            return True

    def _touch(self, time_s: float) -> None:
        with self._lock:
            self._last_time = max(self._last_time, time_s)

    def _channel(self, topic: tp.Topic) -> int:
        """The topic's channel id, registering schema and channel on first use."""
        found = self._channels.get(topic.name)
        if found is None:
            schema_name = ros2_type_name(topic.type)
            schema_id = self._schemas.get(schema_name)
            if schema_id is None:
                text = schema_text(topic.type)
                schema_id = self._mcap.register_schema(schema_name, SchemaEncoding.ROS2, text.encode())
                self._schemas[schema_name] = schema_id
            found = self._channels[topic.name] = self._mcap.register_channel(
                topic.name, MessageEncoding.CDR, schema_id, tp.channel_metadata(topic))
        return found

    def _encoder(self, topic: tp.Topic) -> Callable[[Any], bytes]:
        """The library's CDR encoder of the topic's type, built on first use."""
        encode = self._encoders.get(topic.type)
        if encode is None:
            schema_name = ros2_type_name(topic.type)
            encode = self._encoders[topic.type] = serialize_dynamic(schema_name, schema_text(topic.type))[schema_name]
        return encode

    def _built_later(self, topic: tp.Topic, builder: Callable[..., dict[str, Any]]) -> Callable[[tuple], bytes]:
        """An encoder of builder arguments: the message dict is built at the flush too, not on the caller's tick."""
        key = (topic.name, builder)
        encode = self._later.get(key)
        if encode is None:
            library = self._encoder(topic)
            encode = self._later[key] = lambda args: library(builder(*args))
        return encode

    def _write(self, topic: tp.Topic, time_s: float, msg: dict[str, Any], ns: int | None = None,
               big: bool = False) -> None:
        """Write a message body (a dict in the .msg layout) with the library's encoder: queued, or for `big` ones
        (images, maps) encoded at once so they get a chunk of their own."""
        with self._lock:
            encode = self._encoder(topic)
            if big:
                self._add(topic, time_s, encode(msg), ns)
            else:
                self._queue(topic, time_s, encode, msg, ns)

    def _add(self, topic: tp.Topic, time_s: float, data: bytes, ns: int | None = None) -> None:
        """Write one encoded message; one of BIG_MESSAGE_BYTES or more closes the chunk before and after it."""
        with self._lock:
            if len(data) < BIG_MESSAGE_BYTES:
                self._queue(topic, time_s, None, data, ns)
                return
            self._check_open(topic)
            channel_id = self._channel(topic)
            log_ns = self._ns(time_s) if ns is None else ns
            self._flush_locked(time.monotonic())
            self._mcap.add_message(channel_id, log_time=log_ns, data=data, publish_time=log_ns)
            self._last_time = max(self._last_time, time_s)
            self._flush_locked(time.monotonic(), force=True)

    def _queue(self, topic: tp.Topic, time_s: float, encode: Callable[[Any], bytes] | None, payload: Any,
               ns: int | None = None, flush_check: bool = True) -> None:
        """Queue a message until the next flush, as `encode(payload)` (or `payload` itself when encode is None).

        Batching is the point: a run interleaves the logger's few calls per tick with physics and planning, so
        encoding and mcap's bookkeeping ran with cold caches every tick (measured ~4x their cost in a tight
        loop); at a flush they run back to back. Crash safety is unchanged: mcap keeps an open chunk in memory
        too, so a kill loses the same last flush period either way. The payload must not change afterwards."""
        with self._lock:
            if self._finished:
                self._check_open(topic)
            channel_id = self._channels.get(topic.name)
            if channel_id is None:
                channel_id = self._channel(topic)
            self._pending.append((channel_id, self._ns(time_s) if ns is None else ns, encode, payload))
            if time_s > self._last_time:
                self._last_time = time_s
            if not flush_check:  # the caller queues another message at once and checks then
                return
            now = time.monotonic()
            # Wall clock, not log time: a kill loses the last flush_period of wall time however fast the sim
            # clock runs (flushing every 0.5 s of a 7x sim clock closed 7x more, smaller chunks for nothing).
            if now - self._last_flush_wall >= self.config.flush_period or len(self._pending) >= MAX_PENDING:
                self._flush_locked(now)

    def _check_open(self, topic: tp.Topic) -> None:
        if self._finished:
            raise RuntimeError(f"run log {self.path} is already finished; cannot write {topic.name}")

    def _flush_locked(self, now: float, force: bool = False) -> None:
        """Encode and add the queued messages, then close the chunk and flush the file."""
        pending, self._pending = self._pending, []
        add = self._mcap.add_message
        failed: list[str] = []
        for channel_id, ns, encode, payload in pending:
            try:
                data = payload if encode is None else encode(payload)
            except (TypeError, ValueError, struct.error, KeyError, AttributeError) as exc:
                # One bad message must not cost the others; its error still reaches the caller below.
                failed.append(f"channel {channel_id} at {ns} ns: {type(exc).__name__}: {exc}")
                continue
            add(channel_id, ns, data, ns)  # log_time, data, publish_time
        if pending or force:
            self._mcap.flush()
        self._last_flush_wall = now
        if failed:
            raise ValueError(f"run log {self.path}: {len(failed)} message(s) could not be encoded, first "
                             f"{failed[0]}")

    def _flush_loop(self) -> None:
        period = max(0.05, self.config.flush_period / 2)
        while not self._stop_timer.wait(period):
            with self._lock:
                now = time.monotonic()
                if not self._finished and self._pending and now - self._last_flush_wall >= self.config.flush_period:
                    self._flush_locked(now)


def _encode_joint_state(args: tuple) -> bytes:
    return encode_joint_state(*args)


def _encode_tick(args: tuple) -> bytes:
    return encode_tick(*args)


def _encode_tf(args: tuple) -> bytes:
    return encode_tf_message(*args)


def _tf_args(ns: int, frames: FrameSet | Sequence[Transform]) -> tuple:
    """encode_tf_message's arguments for a FrameSet or Transform records."""
    if isinstance(frames, FrameSet):
        values = frames.values.tolist() if isinstance(frames.values, np.ndarray) else frames.values
        return ns, frames.parents, frames.children, values
    return (ns, [f.parent for f in frames], [f.child for f in frames],
            [(*f.translation, *f.rotation) for f in frames])


def _encode_frames_later(args: tuple) -> bytes:
    ns, make = args
    return encode_tf_message(*_tf_args(ns, make()))


def _floats(values: Sequence[float] | np.ndarray | None) -> list[float]:
    """Numbers as a list of Python floats (what struct packs fastest); None is empty."""
    if values is None:
        return []
    if isinstance(values, np.ndarray):
        return values.astype(float, copy=False).ravel().tolist()
    return list(values)  # a copy, as it is encoded later; struct checks the numbers then


def _rcl_level(level: int) -> int:
    for value in (50, 40, 30, 20):
        if level >= value:
            return value
    return 10


def _node_info(node: Any) -> TreeNodeInfo:
    """The engine's NodeInfo (or anything shaped like it) as a TreeNodeInfo."""
    try:
        type_name = node.type_name if hasattr(node, "type_name") else node.type
        return TreeNodeInfo(id=int(node.id), parent_id=None if node.parent_id is None else int(node.parent_id),
                            name=str(node.name), path=str(node.path), type=str(type_name),
                            params=dict(getattr(node, "params", None) or {}), kind=str(getattr(node, "kind", "")))
    except AttributeError as exc:
        raise TypeError(f"cannot log tree node {node!r}: {exc}; expected id, parent_id, name, path, type_name, "
                        "kind, params") from exc


class _RosoutHandler(logging.Handler):
    """Forwards Python logging records to a run log's /rosout."""

    def __init__(self, logger: RunLogger, level: int):
        super().__init__(level)
        self._logger = logger

    def emit(self, record: logging.LogRecord) -> None:
        if self._logger.finished:
            return
        try:
            self._logger.log_console(record.levelno, self.format(record), record.name, file=record.pathname,
                                     function=record.funcName, line=record.lineno)
        except Exception:  # a log handler must never break the run it reports on
            self.handleError(record)


def open_run_log(path: str | Path, mission: str, config: LogConfig | Mapping[str, Any] | None = None,
                 clock: Any = None, layout: CellLayout = DEFAULT_LAYOUT) -> RunLogger:
    """Open the MCAP log of one run; use it as a context manager so every way out finishes the file.

    `config` is a LogConfig or a mission's `log:` mapping; `clock` (anything with `now()` in seconds) stamps
    console messages and sets the run's time zero (else 0.0).
    """
    cfg = config if isinstance(config, LogConfig) else LogConfig.from_mapping(config or {})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    return RunLogger(path, mission, cfg, clock=clock, layout=layout)

