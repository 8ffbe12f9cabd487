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
A run's MCAP file as read back: :class:`McapRun`, its messages and how the file ended.

:func:`~pendulum_ros.recording.reader.open_run` builds these; a file that cannot
be read raises :class:`RecordingError` with one line saying what is wrong.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

from mcap.records import Channel, Schema

from ..core.errors import PendulumError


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
    ignored_bytes: int = 0  # after the closing magic (another file appended), not read

    def describe(self) -> str:
        """Say in one line how complete the file was."""
        if self.complete:
            ignored = (
                f'; {self.ignored_bytes} bytes after its closing magic ignored'
                if self.ignored_bytes
                else ''
            )
            return f'complete: {self.messages} messages in {self.chunks} chunks{ignored}'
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
