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
import signal
import struct
import sys
import time

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from ..paths import use_fastdds_profile
from ..recording.bag import default_run_name, OfferedQos, RunWriter
from ..recording.mcap import ChunkPolicy
from ..recording.schema import message_definition, SchemaError, split_type_name

DEFAULT_EXCLUDE = (r'^/rosout$', r'^/parameter_events$', r'/_action/', r'^/.*/transition_event$')
HISTORY_DEPTH = 10000  # messages per topic the middleware may hold for us: 10 s at 1 kHz
DRAIN_LIMIT = 4.0  # s spent at most taking queued messages after SIGINT/SIGTERM
_STAMP = struct.Struct(
    '<iI'
)  # header.stamp in a little-endian CDR message, right after the 4-byte header


def default_output_folder() -> Path:
    root = Path(os.environ.get('PENDULUM_ROS_ROOT', Path.cwd()))
    return root / 'runs' / default_run_name()


def _policy_name(value) -> str:
    return value.name.lower()


class RecorderNode(Node):
    def __init__(self):
        super().__init__('recorder')
        self.declare_parameter(
            'output', '', _descriptor('run folder to create (default runs/run_<date-time>/)')
        )
        self.declare_parameter(
            'topics',
            [''],
            _descriptor(
                "topics: '/name', or '/name:pkg/msg/Type[:transient_local,best_effort]' to subscribe before the publisher exists; empty: all"
            ),
        )
        self.declare_parameter(
            'discover', True, _descriptor('also record every topic that appears in the graph')
        )
        self.declare_parameter(
            'exclude', list(DEFAULT_EXCLUDE), _descriptor('regexes of topics never recorded')
        )
        self.declare_parameter('discovery_period', 0.1, _descriptor('s between graph scans'))
        self.declare_parameter(
            'chunk_bytes', 512 * 1024, _descriptor('uncompressed bytes per MCAP chunk')
        )
        self.declare_parameter(
            'chunk_age',
            0.5,
            _descriptor('s after which an open chunk is written (kill -9 loses at most this)'),
        )
        output = self.get_parameter('output').value or str(default_output_folder())
        entries = [t for t in self.get_parameter('topics').value if t]
        self.discover = bool(self.get_parameter('discover').value) or not entries
        self.exclude = [re.compile(p) for p in self.get_parameter('exclude').value if p]
        self.sim_time = bool(self.get_parameter('use_sim_time').value)
        policy = ChunkPolicy(
            max_bytes=int(self.get_parameter('chunk_bytes').value),
            max_age=float(self.get_parameter('chunk_age').value),
        )
        self.run = RunWriter(Path(output), policy)
        self.wanted: dict[str, str | None] = {}
        self.flags: dict[str, set[str]] = {}
        for entry in entries:
            name, _, rest = entry.partition(':')
            type_name, _, flags = rest.partition(':')
            self.wanted[name] = type_name or None
            self.flags[name] = set(filter(None, flags.split(',')))
        self.subscriptions_by_topic = {}
        self.has_header: dict[str, bool] = {}
        self.received = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        print(
            f'recorder: recording to {self.run.folder} ({"lockstep /clock" if self.sim_time else "realtime"} timestamps)',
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
            message_type = get_message(type_name)
            offered = [
                OfferedQos(
                    _policy_name(p.qos_profile.history),
                    int(p.qos_profile.depth),
                    _policy_name(p.qos_profile.reliability),
                    _policy_name(p.qos_profile.durability),
                )
                for p in publishers
            ]
            self.run.add_topic(name, type_name, offered or None)
        except (SchemaError, ValueError, AttributeError, ModuleNotFoundError) as error:
            self.get_logger().warning(f'not recording {name} [{type_name}]: {error}')
            self.subscriptions_by_topic[name] = None
            return
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = bool(publishers) and all(
            p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
        )
        if (
            not publishers
        ):  # subscribed ahead of the graph: reliable, volatile unless the entry says
            flags = self.flags.get(name, set())
            reliable = 'best_effort' not in flags
            latched = 'transient_local' in flags
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=HISTORY_DEPTH,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
        )
        definition = message_definition(type_name)
        self.has_header[name] = _first_field_is_header(definition.text)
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


def get_message(type_name: str):
    """The generated Python class of ``pkg/msg/Type`` (what rosidl_runtime_py does, minus the dependency)."""
    import importlib

    package, name = split_type_name(type_name)
    return getattr(importlib.import_module(f'{package}.msg'), name)


def _first_field_is_header(text: str) -> bool:
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            return line.split()[0] in ('std_msgs/Header', 'std_msgs/msg/Header')
    return False


def _descriptor(description: str):
    from rcl_interfaces.msg import ParameterDescriptor

    return ParameterDescriptor(description=description, read_only=True)


def main() -> int:
    # Own signal handling: on SIGINT/SIGTERM stop spinning, drain what DDS still
    # holds for us, then close the file -- rclpy's default handler would shut the
    # context down first and the queued messages could no longer be taken.
    stop = []
    signal.signal(
        signal.SIGINT, lambda *_: stop.append(1)
    )  # before rclpy.init: no window without them
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    use_fastdds_profile()
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        node = RecorderNode()
        executor = _executor()
        executor.add_node(node)
        while not stop:
            executor.spin_once(timeout_sec=0.05)
        before = -1
        # Drain until 50 ms of silence, for at most DRAIN_LIMIT: a recorder that lags on a
        # loaded machine still writes what DDS holds for it; start.sh allows 5 s before SIGKILL.
        deadline = time.monotonic() + DRAIN_LIMIT
        while node.received != before and time.monotonic() < deadline:
            before = node.received
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                executor.spin_once(timeout_sec=0.01)
        print(node.finish(), flush=True)
    except FileExistsError as error:
        print(f'recorder: error: {error}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            if not node.run.closed:
                print(node.finish(), flush=True)
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _executor():
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


if __name__ == '__main__':
    sys.exit(main())
