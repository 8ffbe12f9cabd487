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
Read an MCAP run back, also one that was cut off (SIGKILL, full disk).

:func:`open_run` accepts a ``.mcap`` file or a rosbag2 folder (the ``.mcap``
inside it). It reads the file with the ``mcap`` library's record stream
reader, which needs no summary: a file without a footer is read up to the last
complete record, every finished chunk's messages are returned, and
:attr:`McapRun.recovery` says what was lost. Chunks are decompressed and their
CRC checked by the library too. A file that is empty, not MCAP, or damaged
inside a record raises :class:`RecordingError` with one line saying what is
wrong (the CLI turns that into exit status 2).

The messages of a chunk are located with the chunk's message indexes, with
numpy over the whole chunk at once: the library's per-message record objects
take twice as long on a 10-minute run (``bench/bench_recorder.py --reference``). A chunk that
holds anything besides messages, or whose indexes are missing (a cut between a
chunk and its indexes), is split by the library's own ``breakup_chunk``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import io
from pathlib import Path
import struct
import sys
from typing import Iterator, NamedTuple

from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Footer, Header, MessageIndex, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream, StreamReader
import numpy as np

from .cdr import decoder_for
from ..core.errors import PendulumError

MAGIC = b'\x89MCAP0\r\n'
FOOTER_BYTES = 29  # opcode, length, summary start, summary offset start, CRC
MESSAGE_HEAD = 31  # a message record's opcode, length, channel, sequence and two times


class RecordingError(PendulumError):
    """A run file that cannot be read (empty, not MCAP, corrupt); one-line message."""


class Message(NamedTuple):
    """One message record (a tuple: a 10-minute run has millions, and tuples are cheap to make)."""

    channel_id: int
    sequence: int
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


@dataclass
class Recovery:
    """How the file ended. ``complete``: summary and footer present."""

    complete: bool
    file_bytes: int
    read_bytes: int  # bytes up to the end of the last complete record
    chunks: int  # complete chunks read
    messages: int
    problem: str = ''  # why reading stopped early ('' if it did not)

    def describe(self) -> str:
        """Say in one line how complete the file was."""
        if self.complete:
            return f'complete: {self.messages} messages in {self.chunks} chunks'
        lost = self.file_bytes - self.read_bytes
        return (
            f'truncated ({self.problem}): recovered {self.messages} messages in {self.chunks} '
            f'complete chunks, {self.read_bytes} of {self.file_bytes} bytes; '
            f'the last {lost} bytes (an unfinished record) were lost'
        )


@dataclass
class McapRun:
    """A run's file: schemas and channels (``mcap.records``), messages in file order."""

    path: Path
    profile: str = ''
    library: str = ''
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: dict[str, dict] = field(default_factory=dict)
    recovery: Recovery | None = None

    def topics(self) -> dict[str, Channel]:
        return {channel.topic: channel for channel in self.channels.values()}

    def type_of(self, channel: Channel) -> str:
        schema = self.schemas.get(channel.schema_id)
        return schema.name if schema else ''

    def messages_on(self, topic: str) -> list[Message]:
        ids = {c.id for c in self.channels.values() if c.topic == topic}
        return [m for m in self.messages if m.channel_id in ids]

    def in_log_time_order(self) -> list[Message]:
        """Messages sorted by log time; ties keep file order (Python's sort is stable)."""
        return sorted(self.messages, key=lambda m: m.log_time)

    def definition_of(self, channel: Channel) -> Schema:
        """Return the schema of ``channel``; a channel without one is a damaged file."""
        schema = self.schemas.get(channel.schema_id)
        if schema is None:
            raise RecordingError(f'{self.path}: channel {channel.topic} has no schema')
        return schema


def resolve_run_path(path: str | Path) -> Path:
    """Return the .mcap file of a run: the file itself, or the one .mcap of a bag folder."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'))
        if not files:
            raise RecordingError(f'{path}: folder holds no .mcap file (not a rosbag2 MCAP bag)')
        if len(files) > 1:
            raise RecordingError(
                f'{path}: folder holds {len(files)} .mcap files; split bags are not supported'
            )
        return files[0]
    if not path.exists():
        raise RecordingError(f'{path}: no such file or folder')
    return path


class _WholeReads(io.BytesIO):
    """A file in memory whose short reads raise ``EndOfFile``: a record cut off is not a record."""

    def read(self, size=-1):
        data = super().read(size)
        if size is not None and 0 < size != len(data):
            raise EndOfFile()
        return data


def open_run(path: str | Path, topics: set[str] | None = None) -> McapRun:
    """
    Read the run at ``path`` (file or bag folder); only ``topics`` if given.

    Raises :class:`RecordingError` for an empty, non-MCAP or corrupt file. A
    truncated file is not an error: check ``run.recovery.complete``.
    """
    file_path = resolve_run_path(path)
    try:
        data = file_path.read_bytes()
    except OSError as error:
        raise RecordingError(f'{file_path}: cannot read: {error.strerror}') from None
    if not data:
        raise RecordingError(f'{file_path}: empty file (0 bytes), not an MCAP recording')
    if not data.startswith(MAGIC):
        if MAGIC.startswith(data):
            raise RecordingError(
                f'{file_path}: truncated inside the MCAP magic ({len(data)} bytes); '
                'nothing to recover'
            )
        raise RecordingError(f'{file_path}: not an MCAP file (bad magic bytes)')
    loader = _Loader(McapRun(file_path), topics)
    stream = _WholeReads(data)
    position, complete, problem, summary = len(MAGIC), False, '', False
    try:
        for record in StreamReader(stream, emit_chunks=True).records:
            loader.take(record, position)
            position = stream.tell()
            if isinstance(record, DataEnd):
                summary = True
            elif isinstance(record, Footer):
                complete = True
        loader.finish_chunk()
    except EndOfFile:
        loader.finish_chunk()
        if _has_footer(data):  # the file was finished: a record running past it is damage
            raise RecordingError(
                f'{file_path}: corrupt record at byte {position} (it runs past the end)'
            ) from None
        if summary:
            problem = 'summary or footer incomplete'
        elif position == len(data):
            problem = 'no footer: the writer did not finish'
        else:
            problem = f'file ends inside a record at byte {position}'
    except RecordingError as error:
        raise RecordingError(f'{file_path}: {error}') from None
    except (McapError, struct.error, ValueError, UnicodeDecodeError, IndexError) as error:
        raise RecordingError(f'{file_path}: corrupt record at byte {position}: {error}') from None
    run = loader.run
    read_bytes = len(data) if complete else position
    run.recovery = Recovery(
        complete, len(data), read_bytes, loader.chunks, len(run.messages), problem
    )
    if not run.channels and not run.messages and not complete:
        raise RecordingError(
            f'{file_path}: truncated after {position} of {len(data)} bytes; '
            'no channel or message was recorded before the cut'
        )
    return run


def _has_footer(data: bytes) -> bool:
    """Whether ``data`` ends in a footer record and the closing magic."""
    if len(data) < 2 * len(MAGIC) + FOOTER_BYTES or not data.endswith(MAGIC):
        return False
    footer = data[-len(MAGIC) - FOOTER_BYTES:]
    return footer[0] == Opcode.FOOTER and int.from_bytes(footer[1:9], 'little') == 20


class _Loader:
    """The records of one file into a :class:`McapRun`; a chunk waits for its indexes."""

    def __init__(self, run: McapRun, topics: set[str] | None):
        self.run = run
        self.topics = topics
        self.wanted: set[int] = set()  # channel ids to keep
        self.chunks = 0
        self.chunk: Chunk | None = None
        self.chunk_at = 0
        self.indexes: list[MessageIndex] = []

    def take(self, record, position: int) -> None:
        if isinstance(record, MessageIndex) and self.chunk is not None:
            self.indexes.append(record)
            return
        self.finish_chunk()
        if isinstance(record, Chunk):
            self.chunk, self.chunk_at, self.indexes = record, position, []
        elif isinstance(record, McapMessage):  # unchunked files are valid MCAP too
            self.keep_message(record)
        elif isinstance(record, Header):
            self.run.profile, self.run.library = record.profile, record.library
        elif isinstance(record, Metadata):
            self.run.metadata[record.name] = dict(record.metadata)
        else:
            self.define(record)

    def define(self, record) -> None:
        if isinstance(record, Schema):
            self.run.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel):
            self.run.channels.setdefault(record.id, record)
            if self.topics is None or record.topic in self.topics:
                self.wanted.add(record.id)

    def keep_message(self, record: McapMessage) -> None:
        if record.channel_id in self.wanted:
            self.run.messages.append(
                Message(
                    record.channel_id,
                    record.sequence,
                    record.log_time,
                    record.publish_time,
                    record.data,
                )
            )

    def finish_chunk(self) -> None:
        chunk, self.chunk = self.chunk, None
        if chunk is None:
            return
        try:
            stream, size = get_chunk_data_stream(chunk, validate_crc=True)
            records = stream.read(size)
            if not self.messages_from_indexes(records):
                for record in breakup_chunk(chunk):
                    if isinstance(record, McapMessage):
                        self.keep_message(record)
                    else:
                        self.define(record)
        except Exception as error:  # zstd, lz4 and the CRC check say "corrupt" in many ways
            raise RecordingError(f'corrupt chunk at byte {self.chunk_at}: {error}') from None
        self.chunks += 1

    def messages_from_indexes(self, records: bytes) -> bool:
        """Take the chunk's messages at its indexed offsets; False if it holds more than those."""
        pairs = [(i.channel_id, t, o) for i in self.indexes for t, o in i.records]
        if not pairs:
            return not records
        table = np.array(pairs, dtype=np.int64)
        table = table[np.argsort(table[:, 2], kind='stable')]  # file order
        offsets = table[:, 2]
        raw = np.frombuffer(records, dtype=np.uint8)
        if offsets[0] < 0 or offsets[-1] + MESSAGE_HEAD > len(raw):
            return False

        def field_at(start: int, dtype: str) -> np.ndarray:
            width = np.dtype(dtype).itemsize
            gathered = raw[(offsets + start)[:, None] + np.arange(width)]
            return gathered.view(dtype).ravel().astype(np.int64)

        lengths = field_at(1, '<u8')
        ends = offsets + 9 + lengths
        if (
            np.any(raw[offsets] != Opcode.MESSAGE)
            or np.any(lengths < MESSAGE_HEAD - 9)
            or int((ends - offsets).sum()) != len(records)  # nothing but these messages
            or np.any(ends[:-1] != offsets[1:])
        ):
            return False
        channel = table[:, 0].tolist()
        sequence = field_at(11, '<u4').tolist()
        publish = field_at(23, '<u8').tolist()
        starts = (offsets + MESSAGE_HEAD).tolist()
        keep = self.wanted
        make = tuple.__new__  # Message(...) without the Python-level __new__ of a NamedTuple
        self.run.messages.extend(
            make(Message, (c, s, t, p, records[a:b]))
            for c, s, t, p, a, b in zip(
                channel, sequence, table[:, 1].tolist(), publish, starts, ends.tolist()
            )
            if c in keep
        )
        return True


def truncation_status(run: McapRun, prog: str) -> int:
    """After a command used a run: 0 if it was complete, else one line on stderr and 2."""
    if run.recovery.complete:
        return 0
    print(f'{prog}: error: {run.path}: {run.recovery.describe()}', file=sys.stderr)
    return 2


def iter_decoded(
    run: McapRun, topics: set[str] | None = None
) -> Iterator[tuple[Message, Channel, object]]:
    """Yield (message, channel, decoded value) in log-time order, decoded by the file's schemas."""
    decoders = {}
    for message in run.in_log_time_order():
        channel = run.channels[message.channel_id]
        if topics is not None and channel.topic not in topics:
            continue
        decode = decoders.get(channel.id)
        if decode is None:
            schema = run.definition_of(channel)
            decode = decoders[channel.id] = decoder_for(schema.name, schema.data.decode())
        yield message, channel, decode(message.data)
