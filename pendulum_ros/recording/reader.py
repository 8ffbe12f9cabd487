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
inside it). It scans the data section record by record, so it needs no summary:
a file without a footer is read up to the last complete record, every finished
chunk's messages are returned, and :attr:`McapRun.recovery` says what was lost.
A file that is empty, not MCAP, or damaged inside a record raises
:class:`RecordingError` with one line saying what is wrong (the CLI turns that
into exit status 2).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
import struct
from typing import Iterator, NamedTuple
import zlib

from .mcap import (
    MAGIC,
    OP_CHANNEL,
    OP_CHUNK,
    OP_DATA_END,
    OP_FOOTER,
    OP_HEADER,
    OP_MESSAGE,
    OP_METADATA,
    OP_SCHEMA,
)
from ..core.errors import PendulumError

try:
    import zstandard
except ImportError:  # pragma: no cover
    zstandard = None
try:
    import lz4.frame as lz4_frame
except ImportError:  # pragma: no cover
    lz4_frame = None

_RECORD_HEAD = struct.Struct('<BQ')
_MESSAGE_FIXED = struct.Struct('<HIQQ')
_MESSAGE_RECORD = struct.Struct('<BQHIQQ')  # record head + a message's fixed fields


class RecordingError(PendulumError):
    """A run file that cannot be read (empty, not MCAP, corrupt); one-line message."""


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict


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
    problem: str = ''  # why reading stopped early ("" if it did not)

    def describe(self) -> str:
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
    path: Path
    profile: str
    library: str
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


def resolve_run_path(path: str | Path) -> Path:
    """The .mcap file of a run: the file itself, or the one .mcap of a bag folder."""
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


def _string(buffer, offset: int) -> tuple[str, int]:
    (length,) = struct.unpack_from('<I', buffer, offset)
    end = offset + 4 + length
    if end > len(buffer):
        raise ValueError('string runs past its record')
    return bytes(buffer[offset + 4:end]).decode(), end


def _string_map(buffer, offset: int) -> tuple[dict, int]:
    (length,) = struct.unpack_from('<I', buffer, offset)
    end = offset + 4 + length
    result = {}
    position = offset + 4
    while position < end:
        key, position = _string(buffer, position)
        value, position = _string(buffer, position)
        result[key] = value
    return result, end


def _decompress(compression: str, payload: bytes, size: int) -> bytes:
    if compression == '':
        return payload
    if compression == 'zstd':
        if zstandard is None:
            raise RecordingError(
                'chunk is zstd-compressed but the zstandard module is not installed'
            )
        return zstandard.ZstdDecompressor().decompress(payload, max_output_size=size)
    if compression == 'lz4':
        if lz4_frame is None:
            raise RecordingError('chunk is lz4-compressed but the lz4 module is not installed')
        return lz4_frame.decompress(payload)
    raise RecordingError(f'unknown chunk compression {compression!r}')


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
                f'{file_path}: truncated inside the MCAP magic ({len(data)} bytes); nothing to recover'
            )
        raise RecordingError(f'{file_path}: not an MCAP file (bad magic bytes)')
    run = McapRun(file_path, '', '')
    position = len(MAGIC)
    chunks = 0
    complete = False
    problem = ''
    view = memoryview(data)

    wanted_ids: set[int] = set()  # channels to keep, updated as channel records come

    def read_messages(records, where: int) -> None:
        # The hot loop of reading a run (one pass per message): locals only, one unpack per record.
        offset = 0
        end = len(records)
        append = run.messages.append
        unpack_head = _RECORD_HEAD.unpack_from
        unpack_message = _MESSAGE_RECORD.unpack_from
        keep = wanted_ids
        keep_all = topics is None
        make = tuple.__new__  # Message(...) without the Python-level __new__ of a NamedTuple
        while offset < end:
            opcode, length = unpack_head(records, offset)
            body = offset + 9
            stop = body + length
            if stop > end:
                raise RecordingError(
                    f'{file_path}: corrupt chunk at byte {where}: a record runs past the chunk'
                )
            if opcode == OP_MESSAGE:
                if length < 22:
                    raise RecordingError(
                        f'{file_path}: corrupt chunk at byte {where}: a message record of {length} bytes'
                    )
                _, _, channel_id, sequence, log_time, publish_time = unpack_message(
                    records, offset
                )
                if keep_all or channel_id in keep:
                    append(
                        make(
                            Message,
                            (
                                channel_id,
                                sequence,
                                log_time,
                                publish_time,
                                records[body + 22:stop],
                            ),
                        )
                    )
            else:
                handle_definition(opcode, records[body:stop], where)
            offset = stop

    def handle_definition(opcode: int, body, where: int) -> None:
        if opcode == OP_SCHEMA:
            (schema_id,) = struct.unpack_from('<H', body, 0)
            name, offset = _string(body, 2)
            encoding, offset = _string(body, offset)
            (size,) = struct.unpack_from('<I', body, offset)
            run.schemas[schema_id] = Schema(
                schema_id, name, encoding, bytes(body[offset + 4:offset + 4 + size])
            )
        elif opcode == OP_CHANNEL:
            channel_id, schema_id = struct.unpack_from('<HH', body, 0)
            topic, offset = _string(body, 4)
            encoding, offset = _string(body, offset)
            metadata, _ = _string_map(body, offset)
            run.channels[channel_id] = Channel(channel_id, schema_id, topic, encoding, metadata)
            if topics is None or topic in topics:
                wanted_ids.add(channel_id)

    while True:
        if position == len(data):
            problem = 'no footer: the writer did not finish'
            break
        if position + 9 > len(data):
            problem = 'file ends inside a record header'
            break
        opcode, length = _RECORD_HEAD.unpack_from(view, position)
        body_start = position + 9
        body_end = body_start + length
        if body_end > len(data):
            if _footer_valid(data):  # the file was finished: a bad length is damage, not a cut
                raise RecordingError(
                    f'{file_path}: corrupt record at byte {position} (length {length} runs past the end)'
                )
            problem = f'file ends inside a record (opcode 0x{opcode:02x}) at byte {position}'
            break
        body = view[body_start:body_end]
        try:
            if opcode == OP_HEADER:
                run.profile, offset = _string(body, 0)
                run.library, _ = _string(body, offset)
            elif opcode == OP_CHUNK:
                start, end, size, crc = struct.unpack_from('<QQQI', body, 0)
                compression, offset = _string(body, 28)
                (payload_size,) = struct.unpack_from('<Q', body, offset)
                payload = body[offset + 8:offset + 8 + payload_size]
                if len(payload) != payload_size:
                    raise ValueError('chunk payload shorter than its stated size')
                try:
                    records = _decompress(compression, bytes(payload), size)
                except RecordingError:
                    raise
                except Exception as error:  # zstd/lz4 say "corrupt" in many ways
                    raise RecordingError(
                        f'{file_path}: corrupt chunk at byte {position}: {error}'
                    ) from None
                if len(records) != size or (crc and zlib.crc32(records) != crc):
                    raise RecordingError(
                        f'{file_path}: corrupt chunk at byte {position}: CRC or size mismatch'
                    )
                read_messages(records, position)
                chunks += 1
            elif opcode == OP_MESSAGE:  # unchunked files are valid MCAP too
                read_messages(data[position:body_end], position)
            elif opcode == OP_METADATA:
                name, offset = _string(body, 0)
                run.metadata[name], _ = _string_map(body, offset)
            elif opcode in (OP_SCHEMA, OP_CHANNEL):
                handle_definition(opcode, body, position)
            elif opcode == OP_DATA_END:
                complete = _footer_valid(data)
                if not complete:
                    problem = 'summary or footer incomplete'
                position = body_end
                break
            elif opcode == OP_FOOTER:
                complete = True
                position = body_end
                break
            elif opcode == 0:  # 0x10-0xFF are future or private records: skipped, per the spec
                raise RecordingError(
                    f'{file_path}: corrupt data at byte {position} (opcode 0x{opcode:02x})'
                )
        except RecordingError:
            raise
        except (struct.error, ValueError, UnicodeDecodeError) as error:
            raise RecordingError(
                f'{file_path}: corrupt record at byte {position}: {error}'
            ) from None
        position = body_end
    read_bytes = len(data) if complete else position
    run.recovery = Recovery(complete, len(data), read_bytes, chunks, len(run.messages), problem)
    if not run.channels and not run.messages and not complete:
        raise RecordingError(
            f'{file_path}: truncated after {position} of {len(data)} bytes; '
            'no channel or message was recorded before the cut'
        )
    return run


def truncation_status(run: McapRun, prog: str) -> int:
    """After a command used a run: 0 if it was complete, else one line on stderr and 2."""
    import sys

    if run.recovery.complete:
        return 0
    print(f'{prog}: error: {run.path}: {run.recovery.describe()}', file=sys.stderr)
    return 2


def _footer_valid(data: bytes) -> bool:
    if len(data) < len(MAGIC) * 2 + 29 or not data.endswith(MAGIC):
        return False
    footer = len(data) - len(MAGIC) - 29
    opcode, length = _RECORD_HEAD.unpack_from(data, footer)
    return opcode == OP_FOOTER and length == 20


def iter_decoded(
    run: McapRun, topics: set[str] | None = None
) -> Iterator[tuple[Message, Channel, object]]:
    """(message, channel, decoded value) in log-time order, decoded from the file's own schemas."""
    from .cdr import decoder_for

    decoders = {}
    for message in run.in_log_time_order():
        channel = run.channels[message.channel_id]
        if topics is not None and channel.topic not in topics:
            continue
        decode = decoders.get(channel.id)
        if decode is None:
            schema = run.schemas.get(channel.schema_id)
            if schema is None:
                raise RecordingError(f'{run.path}: channel {channel.topic} has no schema')
            decode = decoders[channel.id] = decoder_for(schema.name, schema.data.decode())
        yield message, channel, decode(message.data)
