"""Reading run logs back: open with clear errors, the summary (from the MCAP index, no scan), and typed
queries over single channels and time ranges (only the chunks that hold them are read).

Times the queries return are seconds since the run started (the `soma_run` metadata), the same clock
seconds the writer was given.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.reader import SeekingReader
from mcap.records import Statistics
from mcap_ros2.decoder import DecoderFactory

from logs import topics as tp
from logs.records import (
    GraspPlanRecord,
    PieceTrack,
    PlacedPiece,
    PlacementDecision,
    Pose,
    TreeNodeInfo,
    WorldSnapshot,
)
from logs.topics import OUTCOME_METADATA, RUN_METADATA
from world_model.failures import Failure, FailureCategory, FaultEvent

MCAP_MAGIC = b"\x89MCAP0\r\n"


class LogFileError(Exception):
    """A log that cannot be read as asked: missing, not MCAP, truncated, or not a Soma BT run log."""


@dataclass(frozen=True, slots=True)
class ChannelInfo:
    """One channel of a log: topic, message type (schema name), encoding and message count."""

    topic: str
    type: str
    encoding: str
    count: int


@dataclass(frozen=True, slots=True)
class StatusRecord:
    """One node status change read back from a log."""

    time: float
    node_id: int
    path: str
    old: str
    new: str


@dataclass(frozen=True, slots=True)
class Decoded:
    """One decoded message: its topic, time (s since the run's start) and the message object."""

    topic: str
    time: float
    msg: Any


class RunLog:
    """An open MCAP file; use as a context manager or call close()."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise LogFileError(f"{self.path}: no such file")
        if self.path.is_dir():
            raise LogFileError(f"{self.path}: is a directory; expected an .mcap file")
        self._stream: IO[bytes] = open(self.path, "rb")  # noqa: SIM115 - closed in close()
        try:
            head = self._stream.read(len(MCAP_MAGIC))
            if head != MCAP_MAGIC:
                raise LogFileError(f"{self.path}: not an MCAP file (starts with {head!r}; expected the MCAP magic "
                                   f"{MCAP_MAGIC!r})")
            self._stream.seek(0)
            self._reader = SeekingReader(self._stream, decoder_factories=[DecoderFactory()])
            try:
                summary = self._reader.get_summary()
            except (McapError, EOFError, ValueError, OSError):
                raise LogFileError(
                    f"{self.path}: the MCAP file is truncated or was never finished (no footer at its end); "
                    f"salvage it with: soma logs recover {self.path} -o "
                    f"{self.path.with_name(self.path.stem + '.recovered.mcap')}") from None
            if summary is None or summary.statistics is None:
                raise LogFileError(
                    f"{self.path}: the MCAP file has no summary (index) section, so it cannot be read by index; "
                    f"rewrite it with: soma logs recover {self.path} -o {self.path.with_name(self.path.stem + '.indexed.mcap')}")
            self.summary = summary
            self.statistics: Statistics = summary.statistics
            self.header = self._reader.get_header()
            self.metadata: dict[str, dict[str, str]] = {m.name: dict(m.metadata) for m in
                                                        self._reader.iter_metadata()}
        except BaseException:
            self._stream.close()
            raise
        run = self.metadata.get(RUN_METADATA, {})
        self.mission: str = run.get("mission", "")
        self.start_ns: int = int(run["start_ns"]) if "start_ns" in run else self.statistics.message_start_time

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the file."""
        self._stream.close()

    # ---- summary (index only) -----------------------------------------------------------------------

    @property
    def is_soma_log(self) -> bool:
        """Whether this file was written by the Soma BT run logger."""
        return RUN_METADATA in self.metadata

    @property
    def channels(self) -> list[ChannelInfo]:
        """Every channel with its message count, in channel-id order."""
        counts = self.statistics.channel_message_counts
        out = []
        for cid, ch in sorted(self.summary.channels.items()):
            schema = self.summary.schemas.get(ch.schema_id)
            out.append(ChannelInfo(ch.topic, schema.name if schema else "", ch.message_encoding,
                                   int(counts.get(cid, 0))))
        return out

    @property
    def duration(self) -> float:
        """Seconds from the run's start to its last message."""
        return max(0.0, (self.statistics.message_end_time - self.start_ns) / 1e9) if self.statistics.message_count \
            else 0.0

    @property
    def outcome(self) -> tuple[str, str]:
        """(outcome, detail) from the closing metadata; ('unfinished', ...) for a log whose run never ended."""
        end = self.metadata.get(OUTCOME_METADATA)
        if end is None:
            return "unfinished", "the run did not finish writing this log (killed, or salvaged by recover)"
        return end.get("outcome", "unknown"), end.get("detail", "")

    def count(self, topic: str) -> int:
        """Messages on one topic (from the statistics)."""
        return sum(c.count for c in self.channels if c.topic == topic)

    def require_soma(self) -> None:
        """Raise LogFileError unless this is a Soma BT run log (the message lists the channels it has)."""
        if not self.is_soma_log:
            listed = ", ".join(f"{c.topic} ({c.type})" for c in self.channels) or "none"
            raise LogFileError(f"{self.path}: not a Soma BT run log (no '{RUN_METADATA}' metadata; written by "
                               f"{self.header.library or 'an unknown tool'}); its channels: {listed}")

    # ---- messages -----------------------------------------------------------------------------------

    def seconds(self, ns: int) -> float:
        """Log time in ns to seconds since the run's start."""
        return (ns - self.start_ns) / 1e9

    def _ns(self, seconds: float) -> int:
        return self.start_ns + round(seconds * 1e9)

    def messages(self, topics: Iterable[str] | str | None = None, start: float | None = None,
                 end: float | None = None, reverse: bool = False) -> Iterator[Decoded]:
        """Decoded messages on `topics` with start <= time <= end (seconds), in time order (or reversed)."""
        topic_list = [topics] if isinstance(topics, str) else (list(topics) if topics is not None else None)
        start_ns = self._ns(start) if start is not None else None
        end_ns = self._ns(end) + 1 if end is not None else None
        if topic_list is not None and self._indexed:
            yield from self._by_message_index(set(topic_list), start_ns, end_ns, reverse)
            return
        for _schema, channel, message, decoded in self._reader.iter_decoded_messages(
                topics=topic_list, starting_at=start_ns, ending_before=end_ns, reverse=reverse):
            yield Decoded(channel.topic, self.seconds(message.log_time), decoded)

    @property
    def _indexed(self) -> bool:
        """Whether every chunk has message indexes (our files and rosbag2's do; then queries use them)."""
        chunks = self.summary.chunk_indexes
        return bool(chunks) and all(c.message_index_offsets for c in chunks if c.message_end_time)

    def _by_message_index(self, topics: set[str], start_ns: int | None, end_ns: int | None,
                          reverse: bool) -> Iterator[Decoded]:
        """The messages of a few channels through each chunk's message index: only their records are parsed.

        mcap's reader parses every record of every chunk it opens and filters afterwards; a status query on a
        long log then parses all the joint states and frames around it (0.4 s for a 10-minute log, measured),
        where the index says exactly where the few status records lie."""
        from mcap.data_stream import ReadDataStream
        from mcap.records import Chunk, Message, MessageIndex
        from mcap.stream_reader import get_chunk_data_stream

        summary = self.summary
        channels = {cid: ch for cid, ch in summary.channels.items() if ch.topic in topics}
        found: list[tuple[int, int, int, Message]] = []
        for chunk_index in summary.chunk_indexes:
            if start_ns is not None and chunk_index.message_end_time < start_ns:
                continue
            if end_ns is not None and chunk_index.message_start_time >= end_ns:
                continue
            entries: list[tuple[int, int]] = []
            for cid in channels:
                offset = chunk_index.message_index_offsets.get(cid)
                if offset is None:
                    continue
                self._stream.seek(offset + 1 + 8)  # past the record's opcode and length
                entries += [(t, o) for t, o in MessageIndex.read(ReadDataStream(self._stream)).records
                            if (start_ns is None or t >= start_ns) and (end_ns is None or t < end_ns)]
            if not entries:
                continue
            self._stream.seek(chunk_index.chunk_start_offset + 1 + 8)
            records, _ = get_chunk_data_stream(Chunk.read(ReadDataStream(self._stream)))
            for log_time, offset in sorted(entries, key=lambda e: e[1]):  # one forward pass through the chunk
                records.read(offset - records.count)
                records.read1()  # opcode
                message = Message.read(records, records.read8())
                found.append((log_time, chunk_index.chunk_start_offset, offset, message))
        found.sort(key=lambda item: item[:3], reverse=reverse)
        decoders: dict[int, Any] = {}
        for log_time, _chunk, _offset, message in found:
            decode = decoders.get(message.channel_id)
            if decode is None:
                channel = channels[message.channel_id]
                decode = decoders[message.channel_id] = DecoderFactory().decoder_for(
                    channel.message_encoding, summary.schemas.get(channel.schema_id))
            yield Decoded(channels[message.channel_id].topic, self.seconds(log_time), decode(message.data))

    # ---- typed queries ------------------------------------------------------------------------------

    def tree_structure(self) -> list[TreeNodeInfo]:
        """The tree's nodes as written at the start (empty if the log has none)."""
        for item in self.messages(tp.TREE_STRUCTURE.name):
            return [TreeNodeInfo(id=n.id, parent_id=None if n.parent_id < 0 else n.parent_id, name=n.name,
                                 path=n.path, type=n.type, params={kv.key: kv.value for kv in n.params},
                                 kind=n.kind)
                    for n in item.msg.nodes]
        return []

    def status_changes(self, start: float | None = None, end: float | None = None) -> list[StatusRecord]:
        """Node status changes in time order within [start, end]."""
        return [StatusRecord(d.time, d.msg.node_id, d.msg.path, d.msg.old_status, d.msg.new_status)
                for d in self.messages(tp.NODE_STATUS.name, start, end)]

    def statuses_at(self, time_s: float) -> dict[int, str]:
        """Each node's status at `time_s` (node id -> status name); nodes never changed are absent (IDLE)."""
        out: dict[int, str] = {}
        for rec in self.status_changes(end=time_s):
            out[rec.node_id] = rec.new
        return out

    def world_at(self, time_s: float) -> tuple[float, WorldSnapshot] | None:
        """The last world-model snapshot at or before `time_s`, with its time; None if there is none."""
        for d in self.messages(tp.WORLD.name, end=time_s, reverse=True):
            return d.time, snapshot_from_msg(d.msg)
        return None

    def world_snapshots(self) -> list[tuple[float, WorldSnapshot]]:
        """Every world-model snapshot with its time, in time order."""
        return [(d.time, snapshot_from_msg(d.msg)) for d in self.messages(tp.WORLD.name)]

    def failures(self) -> list[Failure]:
        """Every failure the run logged, in time order (unknown categories or kinds are skipped)."""
        out = []
        for d in self.messages(tp.FAILURE.name):
            try:
                out.append(Failure(d.time, FailureCategory(d.msg.category), d.msg.kind, d.msg.source,
                                   d.msg.message, d.msg.piece or None))
            except ValueError:
                continue
        return out

    def faults(self) -> list[FaultEvent]:
        """Every injected fault, in time order."""
        return [FaultEvent(d.time, d.msg.fault, d.msg.target, {kv.key: kv.value for kv in d.msg.params},
                           d.msg.detail) for d in self.messages(tp.FAULT.name)]

    def placements(self) -> list[tuple[float, PlacementDecision]]:
        """Every placement decision with its time."""
        out = []
        for d in self.messages(tp.PLACEMENT.name):
            m = d.msg
            out.append((d.time, PlacementDecision(
                m.piece, m.orientation, tuple(m.cell), m.source, m.action, m.q_value, m.mask_size,
                tuple(zip(m.candidate_actions, m.candidate_q_values, strict=False)))))
        return out

    def grasp_plans(self) -> list[tuple[float, GraspPlanRecord]]:
        """Every grasp and regrasp plan with its time."""
        out = []
        for d in self.messages(tp.GRASP_PLAN.name):
            m = d.msg
            n = max(1, len(m.joint_names))
            rows = tuple(tuple(m.joint_waypoints[i:i + n]) for i in range(0, len(m.joint_waypoints), n))
            out.append((d.time, GraspPlanRecord(m.piece, m.kind, m.feasible, m.reason, _pose(m.pick_pose),
                                                _pose(m.place_pose), m.grasp_width, tuple(m.joint_names), rows,
                                                tuple(m.waypoint_times))))
        return out

    def joint_states(self) -> tuple[list[str], list[float], list[list[float]]]:
        """(joint names, times, positions per message) from /joint_states."""
        names: list[str] = []
        times: list[float] = []
        rows: list[list[float]] = []
        for d in self.messages(tp.JOINT_STATES.name):
            names = names or list(d.msg.name)
            times.append(d.time)
            rows.append(list(d.msg.position))
        return names, times, rows


def open_log(path: str | Path) -> RunLog:
    """Open a finished MCAP file; LogFileError with a one-line reason if it cannot be read."""
    return RunLog(path)


def _pose(m: Any) -> Pose:
    return Pose((m.position.x, m.position.y, m.position.z),
                (m.orientation.x, m.orientation.y, m.orientation.z, m.orientation.w))


def _cells(flat: list[int]) -> tuple[tuple[int, int, int], ...]:
    return tuple((int(flat[i]), int(flat[i + 1]), int(flat[i + 2])) for i in range(0, len(flat) - 2, 3))


def snapshot_from_msg(m: Any) -> WorldSnapshot:
    """A decoded soma_msgs/WorldSnapshot back into the record the writer was given."""
    return WorldSnapshot(
        target_figure=m.target_figure,
        target_cells=_cells(m.target_cells),
        placed=tuple(PlacedPiece(p.piece, p.orientation, _cells(p.cells)) for p in m.placed),
        pieces=tuple(PieceTrack(t.piece, t.state, _pose(t.pose), tuple(t.covariance),
                                t.last_seen if math.isfinite(t.last_seen) else -1.0) for t in m.pieces),
        entries={kv.key: kv.value for kv in m.entries},
    )
