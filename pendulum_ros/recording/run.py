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
A recorded run as arrays: sensor samples, ground truth, commands, firings, catches.

Topic names follow the graph's contract (docs/graph.md); every piece is
optional, so a run with only ``/joint_states`` still yields samples, firings
(re-derived with the core trigger, marked ``derived``) and catches. Times are
integer ns of the messages' own ``header.stamp`` (the plant's time: sim time in
lockstep, system time in realtime); :attr:`RecordedRun.origin_ns` is the first
plant tick, so ``(t_ns - origin_ns) * 1e-9`` is run time in s.

The plant's uncertainty settings come from the world topic (``/pendulum/world``,
:func:`pendulum_ros.core.uncertainty.uncertainty_to_yaml`'s text):
:attr:`RecordedRun.uncertainty` is the first announced world, or None for a
run without the topic (the model's world: every run recorded before the topic
existed). A world text the core refuses makes the run unreadable (one line).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import operator
from pathlib import Path

import numpy as np

from .columns import column_decoder_for, stamps_ns
from .mcap_run import RecordingError
from .reader import iter_decoded, McapRun, open_run
from ..core.errors import ParameterError, TableError
from ..core.protocols import load_table, ProtocolTable, table_from_dict
from ..core.topics import (
    COMMAND_PREFIX,
    DISTURBANCE_TOPIC,
    EVENTS_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_STATES_TOPIC,
    TABLE_TOPIC,
    WORLD_TOPIC,
)
from ..core.uncertainty import Uncertainty, uncertainty_from_yaml
from ..core.yaml_files import load_yaml_text
from ..paths import default_table_file

ANALYSED_TOPICS = {
    JOINT_STATES_TOPIC,
    GROUND_TRUTH_TOPIC,
    EVENTS_TOPIC,
    TABLE_TOPIC,
    DISTURBANCE_TOPIC,
    WORLD_TOPIC,
}


def stamp_ns(header) -> int:
    """Return the int ns of a decoded std_msgs/Header's stamp."""
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


@dataclass
class Commands:
    """One controller's answers: stamp (ns), effort (N m), next switch (ns, -1 = none)."""

    stamp_ns: np.ndarray
    effort: np.ndarray
    next_switch_ns: np.ndarray
    log_time: np.ndarray


@dataclass
class RecordedRun:
    mcap: McapRun
    sample_ns: np.ndarray  # /joint_states stamps
    theta: np.ndarray
    omega: np.ndarray
    truth_ns: np.ndarray  # ground truth stamps (empty if not recorded)
    truth_theta: np.ndarray
    truth_omega: np.ndarray
    truth_torque: np.ndarray  # torque held over the tick, N m
    commands: dict[str, Commands] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # decoded event key/values, in order
    tables: list[tuple[int, str]] = field(default_factory=list)  # (log time, YAML text)
    kicks: list[tuple[int, float]] = field(default_factory=list)  # (stamp ns, delta omega)
    worlds: list[tuple[int, str]] = field(default_factory=list)  # (log time, YAML text)
    uncertainty: Uncertainty | None = None  # the first announced world; None: no world topic

    @property
    def origin_ns(self) -> int:
        candidates = [a[0] for a in (self.truth_ns, self.sample_ns) if len(a)]
        return int(min(candidates)) if candidates else 0

    def recorded_firings(self) -> list[dict]:
        return [e for e in self.events if e.get('event') == 'fired']

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
        """
        Return (t ns, theta rad, theta' rad/s, source) of every recorded state.

        The ground truth if the run has it (the pendulum out of view too), else
        ``/joint_states`` (gaps out of view).
        """
        if len(self.truth_ns):
            return self.truth_ns, self.truth_theta, self.truth_omega, 'ground truth'
        return self.sample_ns, self.theta, self.omega, JOINT_STATES_TOPIC

    def held_command(self, source: str, t_ns: np.ndarray) -> np.ndarray:
        """
        Return the command (N m) ``source`` holds at each time of ``t_ns``; 0 before its first.

        Commands are in log-time order; a stable sort by stamp keeps the later
        answer of a tick last.
        """
        commands = self.commands.get(source)
        if commands is None or len(commands.stamp_ns) == 0:
            return np.zeros(len(t_ns))
        order = np.argsort(commands.stamp_ns, kind='stable')
        held = np.searchsorted(commands.stamp_ns[order], t_ns, side='right') - 1
        return np.where(held >= 0, commands.effort[order][np.maximum(held, 0)], 0.0)

    def applied_torque(self) -> tuple[np.ndarray, np.ndarray]:
        """Return the applied torque as a step function (t ns, u N m)."""
        if len(self.truth_ns) and np.isfinite(self.truth_torque).any():
            return self.truth_ns, self.truth_torque
        if not self.commands:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        stamps = np.unique(np.concatenate([c.stamp_ns for c in self.commands.values()]))
        return stamps, sum(self.held_command(source, stamps) for source in self.commands)


_LOG_TIME = operator.itemgetter(2)  # Message.log_time
FAST_TYPES = {
    'sensor_msgs/msg/JointState',
    'trajectory_msgs/msg/JointTrajectory',
}  # columnar decoding (.columns)


def load_run(path: str | Path, fast: bool = True) -> RecordedRun:
    """
    Read the run at ``path`` as arrays.

    JointState and JointTrajectory topics go through the column fast path
    (:mod:`.columns`) unless ``fast`` is False (then every message is decoded by
    the reference decoder, :mod:`.cdr`); both give the same run. A message or
    schema that cannot be decoded (damage the chunk CRC did not cover, or a file
    written without CRCs) is a :class:`RecordingError`, one line.
    """
    mcap = open_run(path)
    try:
        return _load(mcap, fast)
    except RecordingError:
        raise
    except Exception as error:  # a decoder meeting damaged bytes fails in many ways
        text = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise RecordingError(f'{mcap.path}: corrupt message data ({text})') from None


def _load(mcap: McapRun, fast: bool) -> RecordedRun:
    """Decode ``mcap``'s analysed topics into a :class:`RecordedRun` (see :func:`load_run`)."""
    wanted = set(ANALYSED_TOPICS) | {t for t in mcap.topics() if t.startswith(COMMAND_PREFIX)}
    by_channel: dict[int, list] = {c.id: [] for c in mcap.channels.values() if c.topic in wanted}
    for message in mcap.messages:
        bucket = by_channel.get(message.channel_id)
        if bucket is not None:
            bucket.append(message)
    samples, truth, kicks, events, tables, worlds = [], [], [], [], [], []
    commands: dict[str, list] = {}
    slow: set[str] = set()
    for channel_id, messages in by_channel.items():
        channel = mcap.channels[channel_id]
        type_name = mcap.type_of(channel)
        topic = channel.topic
        fast_topic = topic in (JOINT_STATES_TOPIC, GROUND_TRUTH_TOPIC) or topic.startswith(
            COMMAND_PREFIX
        )
        if not (fast and fast_topic and type_name in FAST_TYPES):
            slow.add(topic)
            continue
        messages.sort(key=_LOG_TIME)
        columns = _columns(mcap, channel, messages)
        if type_name == 'sensor_msgs/msg/JointState':
            _joint_state_rows(topic, columns, samples, truth)
        else:
            name = topic[len(COMMAND_PREFIX):] if topic.startswith(COMMAND_PREFIX) else topic
            part = _command_rows(
                columns, np.fromiter(map(_LOG_TIME, messages), np.int64, len(messages))
            )
            if part is not None:
                commands.setdefault(name, []).append(part)
    if slow:
        for message, channel, value in iter_decoded(mcap, slow):
            if channel.topic == WORLD_TOPIC:
                worlds.append((message.log_time, value.data))
                continue
            _decoded_row(
                channel.topic, message, value, samples, truth, kicks, events, tables, commands
            )
    worlds.sort(key=operator.itemgetter(0))
    sample_ns, theta, omega = _sorted(samples, 2)
    truth_ns, truth_theta, truth_omega, truth_torque = _sorted(truth, 3)
    return RecordedRun(
        mcap=mcap,
        sample_ns=sample_ns,
        theta=theta,
        omega=omega,
        truth_ns=truth_ns,
        truth_theta=truth_theta,
        truth_omega=truth_omega,
        truth_torque=truth_torque,
        commands={name: _commands(parts) for name, parts in commands.items()},
        events=events,
        tables=tables,
        kicks=kicks,
        worlds=worlds,
        uncertainty=recorded_uncertainty(mcap, worlds),
    )


def recorded_uncertainty(mcap: McapRun, worlds: list[tuple[int, str]]) -> Uncertainty | None:
    """Return the first world the run announces, None if it has none; refuse a bad one."""
    if not worlds:
        return None
    source = f'{mcap.path}: {WORLD_TOPIC}'
    try:
        return uncertainty_from_yaml(worlds[0][1], source=source)
    except ParameterError as error:  # a range error does not name the source: add it
        message = str(error)
        raise RecordingError(message if source in message else f'{source}: {message}') from None


def _columns(mcap: McapRun, channel, messages):
    schema = mcap.definition_of(channel)
    return column_decoder_for(schema.name, schema.data.decode()).decode([m.data for m in messages])


def _sorted(parts: list, values: int) -> tuple:
    """
    Return rows as (int64 stamps, float arrays...), sorted by stamp, then by value.

    Rows are (stamp, v1, ...) tuples from the reference path or tuples of arrays
    from the fast path; the order is that of sorted tuples.
    """
    arrays = [part for part in parts if isinstance(part[0], np.ndarray)]
    tuples = [part for part in parts if not isinstance(part[0], np.ndarray)]
    if tuples:
        columns = list(zip(*tuples))
        arrays.append(
            tuple(np.array(c, dtype=np.int64 if i == 0 else float) for i, c in enumerate(columns))
        )
    if not arrays:
        return (np.zeros(0, dtype=np.int64),) + tuple(np.zeros(0) for _ in range(values))
    columns = [np.concatenate([a[i] for a in arrays]) for i in range(values + 1)]
    order = np.lexsort(tuple(columns[::-1]))
    return tuple(c[order].astype(np.int64 if i == 0 else float) for i, c in enumerate(columns))


def _joint_state_rows(topic: str, columns, samples: list, truth: list) -> None:
    if columns.n == 0:
        return
    stamps = stamps_ns(columns)
    position, velocity = columns.first('position'), columns.first('velocity')
    if topic == JOINT_STATES_TOPIC:
        keep = (columns.count('position') > 0) & (columns.count('velocity') > 0)
        samples.append((stamps[keep], position[keep], velocity[keep]))
    else:
        truth.append((stamps, position, velocity, columns.first('effort')))


def _command_rows(columns, log_time: np.ndarray):
    if columns.n == 0:
        return None
    points = columns.count('points')
    keep = (points > 0) & (columns.count('points[0].effort') > 0)
    if not keep.any():
        return None
    stamps = stamps_ns(columns)
    effort = columns.first('points[0].effort')
    next_ns = np.full(columns.n, -1, dtype=np.int64)
    if 'points[1].time_from_start.sec' in columns:
        offset = stamps_ns(columns, 'points[1].time_from_start')
        next_ns = np.where(points > 1, stamps + offset, -1)
    return stamps[keep], effort[keep], next_ns[keep], log_time[keep]


def _commands(parts: list) -> Commands:
    """Return one source's commands in log-time order (ties in file order, as the reference)."""
    arrays = [part for part in parts if isinstance(part[0], np.ndarray)]
    tuples = [part for part in parts if not isinstance(part[0], np.ndarray)]
    if tuples:
        arrays.append(
            tuple(
                np.array(c, dtype=float if i == 1 else np.int64)
                for i, c in enumerate(zip(*tuples))
            )
        )
    columns = [np.concatenate([a[i] for a in arrays]) for i in range(4)]
    order = np.argsort(columns[3], kind='stable')
    return Commands(
        *(c[order].astype(float if i == 1 else np.int64) for i, c in enumerate(columns))
    )


def _decoded_row(topic, message, value, samples, truth, kicks, events, tables, commands) -> None:
    """One message decoded by the reference decoder into the run's rows."""
    if topic == JOINT_STATES_TOPIC:
        if value.position and value.velocity:
            samples.append((stamp_ns(value.header), value.position[0], value.velocity[0]))
    elif topic == GROUND_TRUTH_TOPIC:
        effort = value.effort[0] if value.effort else np.nan
        truth.append((stamp_ns(value.header), value.position[0], value.velocity[0], effort))
    elif topic.startswith(COMMAND_PREFIX):
        points = value.points
        if not points or not points[0].effort:
            return
        stamp = stamp_ns(value.header)
        next_ns = -1
        if len(points) > 1:
            offset = points[1].time_from_start
            next_ns = stamp + offset.sec * 1_000_000_000 + offset.nanosec
        commands.setdefault(topic[len(COMMAND_PREFIX):], []).append(
            (stamp, points[0].effort[0], next_ns, message.log_time)
        )
    elif topic == EVENTS_TOPIC:
        events.extend(status_entries(value))
    elif topic == TABLE_TOPIC:
        tables.append((message.log_time, value.data))
    elif topic == DISTURBANCE_TOPIC:
        if value.velocity:
            kicks.append((stamp_ns(value.header), value.velocity[0]))


def status_entries(array) -> list[dict]:
    """Return the key/values of each status of a decoded DiagnosticArray, plus its message."""
    entries = []
    for status in array.status:
        entry = {kv.key: kv.value for kv in status.values}
        entry['message'] = status.message
        entries.append(entry)
    return entries


def run_table(run: RecordedRun, table_path: Path | None = None) -> tuple[ProtocolTable, str]:
    """
    Return the protocol table to read ``run`` with, and where it came from.

    ``table_path`` if given, else the table the run recorded, else the shipped one.
    """
    if table_path:
        return load_table(table_path), str(table_path)
    table = recorded_table(run)
    if table is not None:
        return table, "the run's recorded table"
    return load_table(default_table_file()), str(default_table_file())


def recorded_table(run: RecordedRun) -> ProtocolTable | None:
    """Return the first protocol table the run carries on its table topic, if any."""
    for _, text in run.tables:
        try:
            document = load_yaml_text(text, 'recorded table', TableError)
            return table_from_dict(document, 'recorded table')
        except TableError:  # a refused table is part of the record, not a table to use
            continue
    return None
