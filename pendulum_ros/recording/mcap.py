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
The MCAP writer of a run (https://mcap.dev/spec, ``ros2`` profile).

File layout: magic and Header; Schema and Channel records in the data section,
each written as its topic is added; a Chunk with its MessageIndex records for
each finished chunk; DataEnd; the summary (schemas, channels, Statistics,
ChunkIndex records, SummaryOffset records); Footer and magic. Chunks are zstd
(``zstandard``) or lz4 (``lz4``) compressed, or not, and closed by size and by
age (:class:`ChunkPolicy`). The file is written through an unbuffered
descriptor and a chunk goes out with its indexes in one ``write``, so a process
killed with SIGKILL leaves header, schemas, channels and every finished chunk
in the file; only the open chunk, at most ``max_age`` of data, is lost.

This writer is our own, not the ``mcap`` library's ``Writer`` (reading is on the
library), for two measured reasons. The library's ``Writer`` keeps schema and
channel records inside the open chunk, so a recorder killed before its first
chunk closes leaves a 0-byte file, where this one leaves header, schemas and
channels (the reader then says "recovered 0 messages"). And it costs 3-5x as
much per message on the recorder's path: 3.8-4.0 us against 1.1-1.3 us through
:class:`~pendulum_ros.recording.bag.RunWriter` (``bench/bench_recorder.py
--skip-realtime --long-minutes 0.5``, "writer alone"), 4.5-5.2 us against
0.8-1.1 us for ``add_message`` alone with 100-byte messages.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import struct
import time
import zlib

import lz4.frame
from mcap.opcode import Opcode
import zstandard

MAGIC = b'\x89MCAP0\r\n'
LIBRARY = 'pendulum_ros recording'
# A message record's opcode, length, channel, sequence, log time and publish time (ns).
MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_RECORD_HEAD = struct.Struct('<BQ')
_U16, _U32, _U64 = struct.Struct('<H'), struct.Struct('<I'), struct.Struct('<Q')


def _string(text: str) -> bytes:
    return _prefixed(text.encode())


def _prefixed(data: bytes) -> bytes:
    return _U32.pack(len(data)) + data


def _string_map(mapping: dict[str, str]) -> bytes:
    return _prefixed(b''.join(_string(k) + _string(v) for k, v in sorted(mapping.items())))


def _record(opcode: int, body: bytes) -> bytes:
    return _RECORD_HEAD.pack(opcode, len(body)) + body


@dataclass(frozen=True)
class ChunkPolicy:
    """When the open chunk is written out: whichever limit comes first."""

    max_bytes: int = 512 * 1024  # uncompressed message records
    max_age: float = 0.5  # s of wall time since the chunk's first message
    compression: str = 'zstd'  # 'zstd', 'lz4' or '' (uncompressed)
    level: int = 3  # zstd level: fast and about 5x on this data


class McapWriter:
    """Write one MCAP file. Not thread-safe: call from one thread (the recorder's executor)."""

    def __init__(
        self, path: str | Path, policy: ChunkPolicy = ChunkPolicy(), profile: str = 'ros2'
    ):
        if policy.compression not in ('zstd', 'lz4', ''):
            raise ValueError(
                f'chunk compression {policy.compression!r} is not one of zstd, lz4 or ""'
            )
        self.path = Path(path)
        self.policy = policy
        self._compress = {
            'zstd': zstandard.ZstdCompressor(level=policy.level).compress,
            'lz4': lz4.frame.compress,
            '': bytes,
        }[policy.compression]
        self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._offset = 0
        self._schemas: list[bytes] = []  # records, schema id i + 1 at index i
        self._channels: list[bytes] = []  # records, channel id i + 1 at index i
        self._channel_counts: list[int] = []
        self._chunk_indexes: list[bytes] = []
        self._message_count = 0
        self._start_time: int | None = None
        self._end_time: int | None = None
        self._closed = False
        self._new_chunk()
        self._write(MAGIC + _record(Opcode.HEADER, _string(profile) + _string(LIBRARY)))

    def _write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            view = view[os.write(self._fd, view):]
        self._offset += len(data)

    def _new_chunk(self) -> None:
        self._chunk = bytearray()
        self._chunk_index: dict[int, list[int]] = {}  # channel id -> [log, offset, log, ...]
        self._chunk_start = self._chunk_end = 0
        self._chunk_opened_at: float | None = None

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Write a schema record to the file now; return its id."""
        schema_id = len(self._schemas) + 1  # 0 means "no schema"
        body = _U16.pack(schema_id) + _string(name) + _string(encoding) + _prefixed(data)
        self._schemas.append(_record(Opcode.SCHEMA, body))
        self._write(self._schemas[-1])
        return schema_id

    def add_channel(
        self, schema_id: int, topic: str, message_encoding: str, metadata: dict[str, str]
    ) -> int:
        """Write a channel record to the file now; return its id."""
        channel_id = len(self._channels) + 1
        body = (
            _U16.pack(channel_id)
            + _U16.pack(schema_id)
            + _string(topic)
            + _string(message_encoding)
            + _string_map(metadata)
        )
        self._channels.append(_record(Opcode.CHANNEL, body))
        self._channel_counts.append(0)
        self._write(self._channels[-1])
        return channel_id

    def add_message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes, sequence: int = 0
    ) -> None:
        """Add one message (serialized bytes, times in ns) to the open chunk."""
        chunk = self._chunk
        if self._chunk_opened_at is None:
            self._chunk_start = self._chunk_end = log_time
            self._chunk_opened_at = time.monotonic()
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        entries = self._chunk_index.get(channel_id)
        if entries is None:
            entries = self._chunk_index[channel_id] = []
        entries += (log_time, len(chunk))
        chunk += MESSAGE_HEAD.pack(
            Opcode.MESSAGE,
            MESSAGE_HEAD.size - _RECORD_HEAD.size + len(data),
            channel_id,
            sequence & 0xFFFFFFFF,
            log_time,
            publish_time,
        )
        chunk += data
        self._channel_counts[channel_id - 1] += 1
        self._message_count += 1
        if self._start_time is None or log_time < self._start_time:
            self._start_time = log_time
        if self._end_time is None or log_time > self._end_time:
            self._end_time = log_time
        if len(chunk) >= self.policy.max_bytes:
            self.flush_chunk()

    def flush_if_old(self) -> None:
        """Close the open chunk if it is older than the policy's ``max_age`` (call on a timer)."""
        opened = self._chunk_opened_at
        if opened is not None and time.monotonic() - opened >= self.policy.max_age:
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the open chunk and its message indexes (one write), if it has messages."""
        if not self._chunk:
            return
        records = bytes(self._chunk)
        payload = self._compress(records)
        chunk_record = _record(
            Opcode.CHUNK,
            struct.pack(
                '<QQQI', self._chunk_start, self._chunk_end, len(records), zlib.crc32(records)
            )
            + _string(self.policy.compression)
            + _U64.pack(len(payload))
            + payload,
        )
        position = self._offset + len(chunk_record)
        indexes, index_offsets = [], b''
        for channel_id, entries in sorted(self._chunk_index.items()):
            pairs = struct.pack(f'<{len(entries)}Q', *entries)
            indexes.append(_record(Opcode.MESSAGE_INDEX, _U16.pack(channel_id) + _prefixed(pairs)))
            index_offsets += _U16.pack(channel_id) + _U64.pack(position)
            position += len(indexes[-1])
        index_bytes = b''.join(indexes)
        self._chunk_indexes.append(
            _record(
                Opcode.CHUNK_INDEX,
                struct.pack(
                    '<QQQQ', self._chunk_start, self._chunk_end, self._offset, len(chunk_record)
                )
                + _prefixed(index_offsets)
                + _U64.pack(len(index_bytes))
                + _string(self.policy.compression)
                + struct.pack('<QQ', len(payload), len(records)),
            )
        )
        self._write(chunk_record + index_bytes)
        self._new_chunk()

    @property
    def message_count(self) -> int:
        return self._message_count

    def close(self) -> None:
        """Finish the file: last chunk, DataEnd, summary with indexes and statistics, footer."""
        if self._closed:
            return
        self._closed = True
        try:
            self.flush_chunk()
            self._write(_record(Opcode.DATA_END, _U32.pack(0)))  # data section CRC 0: not kept
            summary_start = self._offset
            summary, offsets = b'', b''
            for opcode, group in (
                (Opcode.SCHEMA, self._schemas),
                (Opcode.CHANNEL, self._channels),
                (Opcode.STATISTICS, [_record(Opcode.STATISTICS, self._statistics())]),
                (Opcode.CHUNK_INDEX, self._chunk_indexes),
            ):
                data = b''.join(group)
                if data:
                    where = struct.pack('<BQQ', opcode, summary_start + len(summary), len(data))
                    offsets += _record(Opcode.SUMMARY_OFFSET, where)
                    summary += data
            footer = _RECORD_HEAD.pack(Opcode.FOOTER, 20) + struct.pack(
                '<QQ', summary_start, summary_start + len(summary)
            )
            tail = summary + offsets + footer
            self._write(tail + _U32.pack(zlib.crc32(tail)) + MAGIC)
            os.fsync(self._fd)
        finally:
            os.close(self._fd)

    def _statistics(self) -> bytes:
        counts = b''.join(
            _U16.pack(i + 1) + _U64.pack(n) for i, n in enumerate(self._channel_counts)
        )
        return (
            struct.pack(
                '<QHIIII',
                self._message_count,
                len(self._schemas),
                len(self._channels),
                0,  # attachments
                0,  # metadata records
                len(self._chunk_indexes),
            )
            + struct.pack('<QQ', self._start_time or 0, self._end_time or 0)
            + _prefixed(counts)
        )
