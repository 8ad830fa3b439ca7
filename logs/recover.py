"""Salvage a truncated MCAP file (a killed run): read records in order up to the break, write a valid file.

mcap's stream reader yields every complete record, unpacking each complete chunk; the partial chunk at the
break is what is lost (at most one flush period of the run). Schemas, channels, messages and metadata are
copied; indexes and the summary are rebuilt by the writer, and a `soma_recovered` metadata record says so.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from logs.reader import MCAP_MAGIC, LogFileError
from logs.topics import RECOVERED_METADATA


@dataclass(frozen=True, slots=True)
class RecoverResult:
    """What `recover` kept: message count, the last message's log time (ns), and why reading stopped."""

    messages: int
    channels: int
    last_log_time: int
    stopped_by: str


def recover(broken: str | Path, output: str | Path) -> RecoverResult:
    """Copy every complete record of `broken` into a new, finished MCAP file at `output`."""
    src, dst = Path(broken), Path(output)
    if not src.is_file():
        raise LogFileError(f"{src}: no such file")
    if src.resolve() == dst.resolve():
        raise LogFileError(f"{dst}: the output must be a different file from the input")
    with open(src, "rb") as f:
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise LogFileError(f"{src}: not an MCAP file (starts with {head!r}); nothing to recover")
        f.seek(0)
        header_profile, header_library = "", ""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        with open(dst, "wb") as out:
            writer: McapWriter | None = None
            schema_ids: dict[int, int] = {}
            channel_ids: dict[int, int] = {}
            count, last_time, stopped_by = 0, 0, "end of file (the input was complete)"
            records = StreamReader(f, record_size_limit=1 << 31).records
            try:
                for record in records:
                    if writer is None:
                        header_profile = getattr(record, "profile", "")
                        header_library = getattr(record, "library", "")
                        writer = McapWriter(out, compression=CompressionType.ZSTD)
                        writer.start(profile=header_profile, library=header_library or "soma-bt recover")
                        continue
                    if isinstance(record, Schema):
                        if record.id not in schemas:
                            schemas[record.id] = record
                            schema_ids[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                    elif isinstance(record, Channel):
                        if record.id not in channels:
                            channels[record.id] = record
                            channel_ids[record.id] = writer.register_channel(
                                record.topic, record.message_encoding, schema_ids.get(record.schema_id, 0),
                                dict(record.metadata))
                    elif isinstance(record, Message):
                        cid = channel_ids.get(record.channel_id)
                        if cid is None:
                            continue
                        writer.add_message(cid, record.log_time, record.data, record.publish_time, record.sequence)
                        count += 1
                        last_time = max(last_time, record.log_time)
                    elif isinstance(record, Metadata):
                        writer.add_metadata(record.name, dict(record.metadata))
            # A cut file fails in the record parser, in struct unpacking or in the chunk's decompressor (zstd
            # and lz4 errors share no base class), so any error here means "the break".
            except Exception as exc:
                stopped_by = f"{type(exc).__name__}: {exc}".strip()
            if writer is None:
                raise LogFileError(f"{src}: no complete MCAP header; nothing to recover")
            writer.add_metadata(RECOVERED_METADATA, {"source": str(src), "messages": str(count),
                                                     "stopped_by": stopped_by})
            writer.finish()
    return RecoverResult(count, len(channels), last_time, stopped_by)
