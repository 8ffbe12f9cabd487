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
The MCAP file of a run, written by the ``mcap`` library's writer (``ros2`` profile).

The library writes the records, chunks (zstd through ``zstandard``, or lz4
through ``lz4``; both pinned in requirements.txt), message indexes and the
summary. What this module adds is crash safety: the library closes a chunk only
when it is full, and a recorder killed with SIGKILL would lose everything since
the last full chunk. :class:`McapWriter` closes the open chunk itself, by size
and by age (:class:`ChunkPolicy`), with the library's ``flush()``, which writes
the chunk and its message indexes and flushes the file to the kernel. A killed
process therefore leaves every finished chunk in the file; only the open chunk,
at most ``max_age`` of data, is lost.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import time

from mcap.writer import CompressionType, Writer

LIBRARY = 'pendulum_ros recording'
COMPRESSION = {'zstd': CompressionType.ZSTD, 'lz4': CompressionType.LZ4, '': CompressionType.NONE}
MESSAGE_RECORD_BYTES = 31  # opcode, length, channel, sequence, log and publish time


@dataclass(frozen=True)
class ChunkPolicy:
    """When the open chunk is written out: whichever limit comes first."""

    max_bytes: int = 512 * 1024  # uncompressed message records
    max_age: float = 0.5  # s of wall time since the chunk's first message
    compression: str = 'zstd'  # 'zstd', 'lz4' or '' (uncompressed)


class McapWriter:
    """Write one MCAP file. Not thread-safe: call from one thread (the recorder's executor)."""

    def __init__(
        self, path: str | Path, policy: ChunkPolicy = ChunkPolicy(), profile: str = 'ros2'
    ):
        if policy.compression not in COMPRESSION:
            raise ValueError(
                f'chunk compression {policy.compression!r} is not one of zstd, lz4 or ""'
            )
        self.path = Path(path)
        self.policy = policy
        self._file = open(self.path, 'wb')
        # The library's own size limit is never reached: this class closes chunks.
        self._writer = Writer(
            self._file, chunk_size=2**62, compression=COMPRESSION[policy.compression]
        )
        self._writer.start(profile=profile, library=LIBRARY)
        self._chunk_bytes = 0
        self._chunk_opened_at: float | None = None
        self._message_count = 0
        self._closed = False

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema; return its id."""
        return self._writer.register_schema(name, encoding, data)

    def add_channel(
        self, schema_id: int, topic: str, message_encoding: str, metadata: dict[str, str]
    ) -> int:
        """Register a channel; return its id."""
        return self._writer.register_channel(topic, message_encoding, schema_id, metadata)

    def add_message(
        self, channel_id: int, log_time: int, publish_time: int, data: bytes, sequence: int = 0
    ) -> None:
        """Add one message (serialized bytes, times in ns) to the open chunk."""
        if self._chunk_opened_at is None:
            self._chunk_opened_at = time.monotonic()
        self._writer.add_message(
            channel_id, log_time, data, publish_time, sequence=sequence & 0xFFFFFFFF
        )
        self._message_count += 1
        self._chunk_bytes += MESSAGE_RECORD_BYTES + len(data)
        if self._chunk_bytes >= self.policy.max_bytes:
            self.flush_chunk()

    def flush_if_old(self) -> None:
        """Close the open chunk if it is older than the policy's ``max_age`` (call on a timer)."""
        if (
            self._chunk_opened_at is not None
            and time.monotonic() - self._chunk_opened_at >= self.policy.max_age
        ):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the open chunk and its message indexes to the file, if it has messages."""
        if self._chunk_opened_at is None:
            return
        self._writer.flush()
        self._chunk_bytes = 0
        self._chunk_opened_at = None

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        """Write a metadata record (after the open chunk)."""
        self.flush_chunk()
        self._writer.add_metadata(name, metadata)

    @property
    def message_count(self) -> int:
        return self._message_count

    @property
    def bytes_written(self) -> int:
        return self._file.tell()

    def close(self) -> None:
        """Finish the file: last chunk, summary with indexes and statistics, footer."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.finish()
            self._file.flush()
            os.fsync(self._file.fileno())
        finally:
            self._file.close()
