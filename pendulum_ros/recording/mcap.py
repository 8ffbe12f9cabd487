# Copyright 2026 pendulum_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
A small MCAP writer: chunked, zstd-compressed, indexed, with a full summary.

Written from the MCAP specification (https://mcap.dev/spec), for the ``ros2``
profile: ``ros2msg`` schemas, ``cdr`` channels. File layout::

    magic, Header(profile="ros2")
    Schema / Channel records     -- written straight into the data section as
                                    they are added, before any chunk uses them
    Chunk, MessageIndex...       -- one group per finished chunk
    ...
    DataEnd
    summary: Schema*, Channel*, Statistics, Metadata/ChunkIndex*, MetadataIndex*
    SummaryOffset*, Footer, magic

Crash safety: the file is written through an unbuffered descriptor, and a chunk
with its message indexes goes out in one ``write`` when it is finished. A
process killed with SIGKILL therefore leaves every finished chunk in the file
(the kernel has it); only the open chunk is lost. Chunks are closed by size and
by age (see :class:`ChunkPolicy`), so at most ``max_age`` of data is at risk.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import struct
import time
import zlib

try:  # zstd for chunks; MCAP readers (rosbag2's, Foxglove's, rosbags) all read it
    import zstandard
except ImportError:  # pragma: no cover - without it chunks stay uncompressed
    zstandard = None

MAGIC = b'\x89MCAP0\r\n'
LIBRARY = 'pendulum_ros recording'

OP_HEADER = 0x01
OP_FOOTER = 0x02
OP_SCHEMA = 0x03
OP_CHANNEL = 0x04
OP_MESSAGE = 0x05
OP_CHUNK = 0x06
OP_MESSAGE_INDEX = 0x07
OP_CHUNK_INDEX = 0x08
OP_STATISTICS = 0x0B
OP_METADATA = 0x0C
OP_METADATA_INDEX = 0x0D
OP_SUMMARY_OFFSET = 0x0E
OP_DATA_END = 0x0F

_MESSAGE_HEAD = struct.Struct('<BQHIQQ')  # opcode, length, channel, sequence, log, publish
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')


def _string(text: str) -> bytes:
    data = text.encode()
    return _U32.pack(len(data)) + data


def _bytes(data: bytes) -> bytes:
    return _U32.pack(len(data)) + data


def _string_map(mapping: dict[str, str]) -> bytes:
    body = b''.join(_string(key) + _string(value) for key, value in sorted(mapping.items()))
    return _U32.pack(len(body)) + body


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack('<BQ', opcode, len(body)) + body


@dataclass(frozen=True)
class ChunkPolicy:
    """When the open chunk is written out: whichever limit comes first."""

    max_bytes: int = 512 * 1024  # uncompressed records
    max_age: float = 0.5  # s of wall time since the chunk's first message
    compression: str = 'zstd' if zstandard is not None else ''
    level: int = 3  # zstd level: fast and ~5x on this data


class McapWriter:
    """Write one MCAP file. Not thread-safe: call from one thread (the recorder's executor)."""

    def __init__(
        self, path: str | Path, policy: ChunkPolicy = ChunkPolicy(), profile: str = 'ros2'
    ):
        self.path = Path(path)
        self.policy = policy
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._offset = 0
        self._compressor = (
            zstandard.ZstdCompressor(level=policy.level) if policy.compression == 'zstd' else None
        )
        self._schemas: dict[int, bytes] = {}  # id -> record
        self._channels: dict[int, bytes] = {}
        self._channel_counts: dict[int, int] = {}
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._message_count = 0
        self._start_time: int | None = None
        self._end_time: int | None = None
        self._closed = False
        self._reset_chunk()
        self._write(MAGIC + record(OP_HEADER, _string(profile) + _string(LIBRARY)))

    # -- data section -----------------------------------------------------------

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._offset += len(data)

    def _reset_chunk(self) -> None:
        self._chunk = bytearray()
        self._chunk_index: dict[int, list[int]] = {}  # channel -> [log, offset, log, offset, ...]
        self._chunk_start: int | None = None
        self._chunk_end: int | None = None
        self._chunk_opened_at: float | None = None

    def add_schema(self, schema_id: int, name: str, encoding: str, data: bytes) -> None:
        body = _U16.pack(schema_id) + _string(name) + _string(encoding) + _bytes(data)
        self._schemas[schema_id] = record(OP_SCHEMA, body)
        self._write(self._schemas[schema_id])

    def add_channel(
        self,
        channel_id: int,
        schema_id: int,
        topic: str,
        message_encoding: str,
        metadata: dict[str, str],
    ) -> None:
        body = (
            _U16.pack(channel_id)
            + _U16.pack(schema_id)
            + _string(topic)
            + _string(message_encoding)
            + _string_map(metadata)
        )
        self._channels[channel_id] = record(OP_CHANNEL, body)
        self._channel_counts.setdefault(channel_id, 0)
        self._write(self._channels[channel_id])

    def add_message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes, sequence: int = 0
    ) -> None:
        chunk = self._chunk
        if self._chunk_start is None:
            self._chunk_start = self._chunk_end = log_time
            self._chunk_opened_at = time.monotonic()
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        entries = self._chunk_index.get(channel_id)
        if entries is None:
            entries = self._chunk_index[channel_id] = []
        entries.append(log_time)
        entries.append(len(chunk))
        chunk += _MESSAGE_HEAD.pack(
            OP_MESSAGE, 22 + len(data), channel_id, sequence & 0xFFFFFFFF, log_time, publish_time
        )
        chunk += data
        self._channel_counts[channel_id] += 1
        self._message_count += 1
        if self._start_time is None or log_time < self._start_time:
            self._start_time = log_time
        if self._end_time is None or log_time > self._end_time:
            self._end_time = log_time
        if len(chunk) >= self.policy.max_bytes:
            self.flush_chunk()

    def flush_if_old(self) -> None:
        """Close the open chunk if it is older than the policy's ``max_age`` (call on a timer)."""
        if (
            self._chunk_opened_at is not None
            and time.monotonic() - self._chunk_opened_at >= self.policy.max_age
        ):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the open chunk and its message indexes (one write), if it has messages."""
        if not self._chunk:
            return
        records = bytes(self._chunk)
        if self._compressor is not None:
            payload, compression = self._compressor.compress(records), 'zstd'
        else:
            payload, compression = records, ''
        body = (
            struct.pack(
                '<QQQI', self._chunk_start, self._chunk_end, len(records), zlib.crc32(records)
            )
            + _string(compression)
            + _U64.pack(len(payload))
            + payload
        )
        chunk_record = record(OP_CHUNK, body)
        chunk_start = self._offset
        index_records = []
        index_offsets = {}
        position = chunk_start + len(chunk_record)
        for channel_id in sorted(self._chunk_index):
            entries = self._chunk_index[channel_id]
            pairs = struct.pack(f'<{len(entries)}Q', *entries)
            index_record = record(
                OP_MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(len(pairs)) + pairs
            )
            index_offsets[channel_id] = position
            position += len(index_record)
            index_records.append(index_record)
        index_bytes = b''.join(index_records)
        offsets_map = b''.join(_U16.pack(c) + _U64.pack(o) for c, o in index_offsets.items())
        self._chunk_indexes.append(
            record(
                OP_CHUNK_INDEX,
                struct.pack(
                    '<QQQQ', self._chunk_start, self._chunk_end, chunk_start, len(chunk_record)
                )
                + _U32.pack(len(offsets_map))
                + offsets_map
                + _U64.pack(len(index_bytes))
                + _string(compression)
                + _U64.pack(len(payload))
                + _U64.pack(len(records)),
            )
        )
        self._write(chunk_record + index_bytes)
        self._reset_chunk()

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        self.flush_chunk()
        data = record(OP_METADATA, _string(name) + _string_map(metadata))
        self._metadata_indexes.append(
            record(OP_METADATA_INDEX, struct.pack('<QQ', self._offset, len(data)) + _string(name))
        )
        self._write(data)

    # -- summary -----------------------------------------------------------------

    @property
    def message_count(self) -> int:
        return self._message_count

    @property
    def bytes_written(self) -> int:
        return self._offset

    def close(self) -> None:
        """Finish the file: last chunk, DataEnd, summary with indexes and statistics, footer."""
        if self._closed:
            return
        self._closed = True
        try:
            self.flush_chunk()
            self._write(record(OP_DATA_END, _U32.pack(0)))
            summary_start = self._offset
            groups: list[tuple[int, bytes]] = [
                (OP_SCHEMA, b''.join(self._schemas[k] for k in sorted(self._schemas))),
                (OP_CHANNEL, b''.join(self._channels[k] for k in sorted(self._channels))),
                (OP_STATISTICS, record(OP_STATISTICS, self._statistics())),
                (OP_CHUNK_INDEX, b''.join(self._chunk_indexes)),
                (OP_METADATA_INDEX, b''.join(self._metadata_indexes)),
            ]
            summary = bytearray()
            offsets = bytearray()
            for opcode, data in groups:
                if data:
                    offsets += record(
                        OP_SUMMARY_OFFSET,
                        struct.pack('<BQQ', opcode, summary_start + len(summary), len(data)),
                    )
                    summary += data
            summary_offset_start = summary_start + len(summary)
            tail = bytes(summary) + bytes(offsets)
            footer_head = struct.pack('<BQQQ', OP_FOOTER, 20, summary_start, summary_offset_start)
            crc = zlib.crc32(tail + footer_head)
            self._write(tail + footer_head + _U32.pack(crc) + MAGIC)
            os.fsync(self._fd)
        finally:
            os.close(self._fd)

    def _statistics(self) -> bytes:
        counts = b''.join(
            _U16.pack(c) + _U64.pack(n) for c, n in sorted(self._channel_counts.items())
        )
        return (
            struct.pack(
                '<QHIIII',
                self._message_count,
                len(self._schemas),
                len(self._channels),
                0,
                len(self._metadata_indexes),
                len(self._chunk_indexes),
            )
            + struct.pack('<QQ', self._start_time or 0, self._end_time or 0)
            + _U32.pack(len(counts))
            + counts
        )
