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
Recorder node: every topic of the graph (or a given list), serialized CDR straight to MCAP.

Topic-agnostic: it discovers topics and types from the ROS graph (every
``discovery_period`` s) and/or takes ``topics`` (``/name`` or ``/name:pkg/msg/Type``;
with a type it subscribes at once, before any publisher exists). Subscriptions are
``raw=True``: the bytes DDS delivered go to the file untouched, with no
deserialise/serialise round trip. QoS follows the publishers (reliable when they
all are; transient-local when they all are, so a latched table is recorded),
with a deep history so that a slow moment of this process loses nothing.

Timestamps (docs/recording.md): ``log_time`` = receive time on this node's ROS
clock (system time in realtime, ``/clock`` time with ``use_sim_time``), as
``ros2 bag record`` does; ``publish_time`` = the DDS source timestamp in realtime,
and in lockstep the message's ``header.stamp`` if it has one (else log_time), so
both of a message's times are on one clock.

Stops on SIGINT/SIGTERM: takes what is still queued, then writes the summary,
indexes and ``metadata.yaml``, and prints one line ``recorder: wrote N messages ...``.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import struct
import time

from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from .lifecycle import run_node, stop_requested
from .parameters import read_only_descriptor, refuse_undeclared_parameters
from .recorded_topics import (
    first_field_is_header,
    message_class,
    offered_profiles,
    parse_topic_entry,
    recording_qos,
)
from ..core.errors import ParameterError
from ..recording.bag import default_run_name, RunWriter
from ..recording.mcap import ChunkPolicy
from ..recording.schema import message_definition, SchemaError

DEFAULT_EXCLUDE = (r'^/rosout$', r'^/parameter_events$', r'/_action/', r'^/.*/transition_event$')
HISTORY_DEPTH = 10000  # messages per topic the middleware may hold for us: 10 s at 1 kHz
DRAIN_LIMIT = 4.0  # s spent at most taking queued messages after SIGINT/SIGTERM
DRAIN_SILENCE = 0.05  # s without a new message after which the drain ends
SPIN_PERIOD = 0.05  # s: how often the recording loop looks for a stop signal
# header.stamp in a little-endian CDR message, right after the 4-byte encapsulation header
_STAMP = struct.Struct('<iI')
RECORDER_PARAMETERS = (  # (name, default, description); all read-only
    ('output', '', 'run folder to create (default runs/run_<date-time>/)'),
    (
        'topics',
        [''],
        "topics: '/name', or '/name:pkg/msg/Type[:transient_local,best_effort]' "
        'to subscribe before the publisher exists; empty: all',
    ),
    ('discover', True, 'also record every topic that appears in the graph'),
    ('exclude', list(DEFAULT_EXCLUDE), 'regexes of topics never recorded'),
    ('discovery_period', 0.1, 's between graph scans'),
    ('chunk_bytes', 512 * 1024, 'uncompressed bytes per MCAP chunk'),
    ('chunk_age', 0.5, 's after which an open chunk is written (kill -9 loses at most this)'),
)


def default_output_folder() -> Path:
    """Return runs/run_<date-time>/ under PENDULUM_ROS_ROOT (default: the current folder)."""
    root = Path(os.environ.get('PENDULUM_ROS_ROOT', Path.cwd()))
    return root / 'runs' / default_run_name()


class RecorderNode(Node):
    """Records raw CDR of the graph's topics into one run folder."""

    def __init__(self):
        super().__init__('recorder')
        for name, default, description in RECORDER_PARAMETERS:
            self.declare_parameter(name, default, read_only_descriptor(description))
        # Before the run folder exists: a refused start leaves nothing half-written.
        refuse_undeclared_parameters(self)
        output = self.get_parameter('output').value or str(default_output_folder())
        entries = [t for t in self.get_parameter('topics').value if t]
        self.discover = bool(self.get_parameter('discover').value) or not entries
        try:
            self.exclude = [re.compile(p) for p in self.get_parameter('exclude').value if p]
        except re.error as error:
            raise ParameterError(f"parameter 'exclude': bad regex {error.pattern!r}: {error}")
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        policy = ChunkPolicy(
            max_bytes=int(self.get_parameter('chunk_bytes').value),
            max_age=float(self.get_parameter('chunk_age').value),
        )
        try:
            self.run = RunWriter(Path(output), policy)
        except OSError as error:  # exists already, or cannot be created
            reason = str(error) if isinstance(error, FileExistsError) else error.strerror
            raise ParameterError(f"parameter 'output' = {output!r}: {reason}") from error
        self.wanted: dict[str, str | None] = {}
        self.flags: dict[str, set[str]] = {}
        for entry in entries:
            name, type_name, flags = parse_topic_entry(entry)
            self.wanted[name], self.flags[name] = type_name, flags
        self.subscriptions_by_topic = {}
        self.has_header: dict[str, bool] = {}
        self.received = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        print(
            f'recorder: recording to {self.run.folder} '
            f'({"lockstep /clock" if self.sim_time else "realtime"} timestamps)',
            flush=True,
        )
        for name, type_name in self.wanted.items():
            if type_name:
                self.subscribe(name, type_name, [])
        self.create_timer(
            float(self.get_parameter('discovery_period').value), self.scan_graph, clock=wall
        )
        self.create_timer(0.1, self.run.flush_if_old, clock=wall)
        self.scan_graph()

    # -- discovery ---------------------------------------------------------------

    def scan_graph(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if name in self.subscriptions_by_topic:
                continue
            if name in self.wanted:
                pass
            elif not self.discover or any(p.search(name) for p in self.exclude):
                continue
            if len(types) != 1:
                self.get_logger().warning(
                    f'not recording {name}: it carries {len(types)} types {types}'
                )
                self.subscriptions_by_topic[name] = None
                continue
            publishers = self.get_publishers_info_by_topic(name)
            if not publishers:
                continue  # only subscribers so far: nothing to record, look again later
            self.subscribe(name, types[0], publishers)

    def subscribe(self, name: str, type_name: str, publishers) -> None:
        try:
            message_type = message_class(type_name)
            self.run.add_topic(name, type_name, offered_profiles(publishers) or None)
        except (SchemaError, ValueError, AttributeError, ModuleNotFoundError) as error:
            self.get_logger().warning(f'not recording {name} [{type_name}]: {error}')
            self.subscriptions_by_topic[name] = None
            return
        qos = recording_qos(publishers, self.flags.get(name, set()), HISTORY_DEPTH)
        self.has_header[name] = first_field_is_header(message_definition(type_name).text)
        self.subscriptions_by_topic[name] = self.create_subscription(
            message_type, name, self._make_callback(name), qos, raw=True
        )
        print(f'recorder: subscribed {name} [{type_name}]', flush=True)

    def _make_callback(self, topic: str):
        write = self.run.write
        clock = self.get_clock()
        sim_time = self.sim_time
        stamped = self.has_header[topic]

        def on_message(data: bytes, info: dict) -> None:
            self.received += 1
            log_time = clock.now().nanoseconds
            if not sim_time:
                publish_time = info.get('source_timestamp') or log_time
            elif stamped and len(data) >= 12 and data[1] == 1:
                sec, nanosec = _STAMP.unpack_from(data, 4)
                publish_time = sec * 1_000_000_000 + nanosec
            else:
                publish_time = log_time
            write(topic, data, log_time, max(publish_time, 0))

        return on_message

    def finish(self) -> str:
        counts = ', '.join(f'{t.name}: {t.count}' for t in self.run.topics.values())
        self.run.close({'recorder': 'pendulum_ros', 'clock': 'sim' if self.sim_time else 'system'})
        size = self.run.mcap_path.stat().st_size
        return (
            f'recorder: wrote {self.run.message_count} messages ({counts}) to {self.run.folder}, '
            f'{size} bytes; received {self.received}'
        )


def spin_recorder(node: RecorderNode) -> None:
    """
    Record until SIGINT/SIGTERM, drain what DDS still holds for us, then close the file.

    The drain runs until DRAIN_SILENCE without a message, for at most DRAIN_LIMIT: a
    recorder that lags on a loaded machine still writes what DDS holds for it
    (start.sh allows 5 s before SIGKILL). The file is closed whatever happened.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while not stop_requested():
            executor.spin_once(timeout_sec=SPIN_PERIOD)
        before = -1
        deadline = time.monotonic() + DRAIN_LIMIT
        while node.received != before and time.monotonic() < deadline:
            before = node.received
            end = time.monotonic() + DRAIN_SILENCE
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
    finally:
        if not node.run.closed:
            print(node.finish(), flush=True)


def main() -> int:
    """
    Run the recorder node, with its own signal handling.

    rclpy's default handler would shut the context down first, and the queued
    messages could no longer be taken.
    """
    return run_node(RecorderNode, spin_recorder, own_signals=True, program='recorder')


if __name__ == '__main__':
    raise SystemExit(main())
