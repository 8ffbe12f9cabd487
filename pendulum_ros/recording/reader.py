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
inside it). It reads the data section with the ``mcap`` library's record stream
reader, which needs no summary: a file without a footer is read up to the last
complete record, every finished chunk's messages are returned, and
:attr:`McapRun.recovery` says what was lost. Chunks are decompressed and their
CRC checked by the library too. Reading stops at DataEnd; the footer says
whether the file was finished, and a damaged summary is ignored; bytes after
the closing magic (another file appended) are counted, not read. A file that is
empty, not a regular file (a FIFO would block), not MCAP, or damaged (bad CRC,
opcode 0 where a record starts, message indexes with no chunk, a summary that
counts other messages or chunks than the data section holds) raises
:class:`RecordingError` with one line saying what is wrong (the CLI turns that
into exit status 2).

The messages of a chunk are located with the chunk's message indexes, with
numpy over the whole chunk at once: the library's per-message record objects
take twice as long on a 10-minute run (``bench/bench_recorder.py --reference``).
Channel and log time come from the message records, which the chunk CRC covers;
a chunk that holds anything besides messages, whose indexes are missing (a cut
between a chunk and its indexes) or disagree with its records, is split record
by record with the library's record parsers.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
import stat
import struct
import sys
from typing import Iterator
import zlib

from mcap.data_stream import ReadDataStream
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    DataEnd,
    Footer,
    Header,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
)
from mcap.records import Message as McapMessage
from mcap.stream_reader import CRCValidationError, get_chunk_data_stream, StreamReader
import numpy as np

from .cdr import decoder_for
from .mcap import MAGIC, MESSAGE_HEAD
from .mcap_run import McapRun, Message, RecordingError, Recovery, resolve_run_path

FOOTER_BYTES = 29  # opcode, length, summary start, summary offset start, CRC


class _WholeReads(io.BytesIO):
    """A file in memory whose short reads raise ``EndOfFile``: a record cut off is not a record."""

    def read(self, size=-1):
        if size is not None and size > sys.maxsize:  # a damaged length: past any end
            raise EndOfFile()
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
        if not stat.S_ISREG(os.stat(file_path).st_mode):  # a FIFO would block the read
            raise RecordingError(f'{file_path}: not a regular file (a FIFO, device or socket)')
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
    try:
        return _read(file_path, data, _Loader(McapRun(file_path), topics))
    except RecordingError as error:
        raise RecordingError(f'{file_path}: {error}') from None


def _read(file_path: Path, data: bytes, loader: _Loader) -> McapRun:
    """Read the data section record by record, then judge by the footer how the file ended."""
    stream = _WholeReads(data)
    records = StreamReader(stream, emit_chunks=True).records
    position, problem, statistics, end = len(MAGIC), '', None, None
    try:
        _check_opcode(data, position)
        for record in records:
            loader.take(record, position)
            if isinstance(record, DataEnd):
                position = stream.tell()
                statistics, end = _summary(records, stream, data)
                break
            position = stream.tell()
            _check_opcode(data, position)
        loader.finish_chunk()
    except EndOfFile:
        loader.finish_chunk()
        problem = _why_it_ends(data, position)
    except RecordingError:
        raise
    except (McapError, struct.error, ValueError, UnicodeDecodeError, IndexError) as error:
        raise RecordingError(f'corrupt record at byte {position}: {error}') from None
    complete = not problem and (end is not None or _has_footer(data))
    if not problem and not complete:
        problem = 'summary or footer incomplete'
    if statistics is not None and (statistics.message_count, statistics.chunk_count) != (
        loader.seen,
        loader.chunks,
    ):
        raise RecordingError(
            f'corrupt data section: the summary counts {statistics.message_count} messages in '
            f'{statistics.chunk_count} chunks, the data section holds {loader.seen} in '
            f'{loader.chunks}'
        )
    run = loader.run
    run.recovery = Recovery(
        complete,
        len(data),
        len(data) if complete else position,
        loader.chunks,
        len(run.messages),
        problem,
        len(data) - end if end is not None else 0,
    )
    if not run.channels and not run.messages and not complete:
        raise RecordingError(
            f'truncated after {position} of {len(data)} bytes; '
            'no channel or message was recorded before the cut'
        )
    return run


def _check_opcode(data: bytes, position: int) -> None:
    """Refuse opcode 0 where a record starts: never written, so damage (the library skips it)."""
    if position < len(data) and data[position] == 0:
        raise RecordingError(f'corrupt data at byte {position} (opcode 0x00)')


def _why_it_ends(data: bytes, position: int) -> str:
    """Say why the data section stops at ``position``; a finished file cut short is damage."""
    if position == len(data):
        return 'no footer: the writer did not finish'
    if position + 9 > len(data):
        return 'file ends inside a record header'
    opcode, length = struct.unpack_from('<BQ', data, position)
    if _has_footer(data):  # the file was finished: a record running past it is damage
        raise RecordingError(
            f'corrupt record at byte {position} (length {length} runs past the end)'
        )
    return f'file ends inside a record (opcode 0x{opcode:02x}) at byte {position}'


def _summary(records, stream: io.BytesIO, data: bytes) -> tuple[Statistics | None, int | None]:
    """
    Read the summary after DataEnd: (its statistics, where the file's closing magic ends).

    A damaged summary is ignored, as readers that scan the data section may:
    (None, None). Statistics whose CRC does not match are not used.
    """
    statistics, footer_at, record = None, stream.tell(), None
    try:
        for record in records:
            if isinstance(record, Statistics):
                statistics = record
            elif isinstance(record, Footer):
                break
            footer_at = stream.tell()
    except (EndOfFile, McapError, struct.error, ValueError, UnicodeDecodeError, IndexError):
        return None, None
    end = stream.tell() + len(MAGIC)
    if not isinstance(record, Footer) or data[end - len(MAGIC):end] != MAGIC:
        return None, None
    covered = data[record.summary_start:footer_at + FOOTER_BYTES - 4]
    if record.summary_crc and zlib.crc32(covered) != record.summary_crc:
        statistics = None
    return statistics, end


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
        self.keep_all = topics is None  # then also messages on channels never defined
        self.topics = topics
        self.wanted: set[int] = set()  # channel ids to keep
        self.chunks = 0
        self.seen = 0  # messages read, kept or not
        self.chunk: Chunk | None = None
        self.chunk_at = 0
        self.indexes: list[MessageIndex] = []

    def take(self, record, position: int) -> None:
        if isinstance(record, MessageIndex):
            if self.chunk is None:
                raise RecordingError(
                    f'corrupt data at byte {position} (a message index with no chunk before it)'
                )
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
        self.seen += 1
        if self.keep_all or record.channel_id in self.wanted:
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
        except CRCValidationError:
            raise RecordingError(
                f'corrupt chunk at byte {self.chunk_at}: CRC or size mismatch'
            ) from None
        except Exception as error:  # zstd and lz4 say "corrupt" in many ways
            raise RecordingError(f'corrupt chunk at byte {self.chunk_at}: {error}') from None
        if len(records) != chunk.uncompressed_size:
            raise RecordingError(f'corrupt chunk at byte {self.chunk_at}: CRC or size mismatch')
        if not self.messages_from_indexes(records):
            try:
                self.split(records)
            except Exception as error:
                raise RecordingError(
                    f'corrupt chunk at byte {self.chunk_at}: {error or type(error).__name__}'
                ) from None
        self.chunks += 1

    def split(self, records: bytes) -> None:
        """Read the chunk's records one by one (anything besides messages, or no indexes)."""
        stream = ReadDataStream(_WholeReads(records))
        while stream.count < len(records):
            opcode, length = stream.read1(), stream.read8()
            start = stream.count
            if opcode == Opcode.MESSAGE:
                self.keep_message(McapMessage.read(stream, length))
            elif opcode == Opcode.SCHEMA:
                self.define(Schema.read(stream))
            elif opcode == Opcode.CHANNEL:
                self.define(Channel.read(stream))
            rest = length - (stream.count - start)
            if rest < 0:
                raise ValueError(f'a record at byte {start - 9} of the chunk runs past its length')
            stream.read(rest)

    def messages_from_indexes(self, records: bytes) -> bool:
        """Take the chunk's messages at its indexed offsets; False if it holds more than those."""
        pairs = [(i.channel_id, t, o) for i in self.indexes for t, o in i.records]
        if not pairs:
            return not records
        try:
            table = np.array(pairs, dtype=np.int64)
        except OverflowError:  # an index past 2^63: damaged, the records decide
            return False
        table = table[np.argsort(table[:, 2], kind='stable')]  # file order
        offsets = table[:, 2]
        raw = np.frombuffer(records, dtype=np.uint8)
        if offsets[0] < 0 or offsets[-1] + MESSAGE_HEAD.size > len(raw):
            return False

        def field_at(start: int, dtype: str) -> np.ndarray:
            width = np.dtype(dtype).itemsize
            gathered = raw[(offsets + start)[:, None] + np.arange(width)]
            return gathered.view(dtype).ravel().astype(np.int64)

        lengths = field_at(1, '<u8')
        ends = offsets + 9 + lengths
        # The indexes lie outside the chunk's CRC: channel and log time are taken from the
        # message records, and an index that disagrees with them sends the chunk to split().
        channel, log_time = field_at(9, '<u2'), field_at(15, '<u8')
        if (
            np.any(raw[offsets] != Opcode.MESSAGE)
            or np.any(lengths < MESSAGE_HEAD.size - 9)
            or int((ends - offsets).sum()) != len(records)  # nothing but these messages
            or np.any(ends[:-1] != offsets[1:])
            or np.any(channel != table[:, 0])
            or np.any(log_time != table[:, 1])
        ):
            return False
        self.seen += len(table)
        sequence = field_at(11, '<u4').tolist()
        publish = field_at(23, '<u8').tolist()
        starts = (offsets + MESSAGE_HEAD.size).tolist()
        make = tuple.__new__  # Message(...) without the Python-level __new__ of a NamedTuple
        rows = zip(channel.tolist(), sequence, log_time.tolist(), publish, starts, ends.tolist())
        if self.keep_all:
            self.run.messages.extend(
                make(Message, (c, s, t, p, records[a:b])) for c, s, t, p, a, b in rows
            )
        else:
            keep = self.wanted
            self.run.messages.extend(
                make(Message, (c, s, t, p, records[a:b])) for c, s, t, p, a, b in rows if c in keep
            )
        return True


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
