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
``pendulum-ros live-view [RUN]``: the graph or a run, live in Foxglove, without a ROS install.

Serves Foxglove's WebSocket protocol (the ``foxglove-sdk`` package) on
ws://127.0.0.1:8765: in Foxglove, "Open connection", "Foxglove WebSocket", that
address, then the layout config/foxglove_layout.json. Without RUN it serves the
running graph: every topic of the ROS domain (ROS_DOMAIN_ID), subscribed over
DDS like the recorder, as the CDR bytes DDS delivers, with ros2msg schemas. With
RUN (a bag folder or .mcap) it plays the recording at its own pace (its log
times; --speed 2 twice as fast) from the first subscription of a client on,
again and again until stopped (--once: one pass, then exit). Bound to localhost
unless --host says otherwise (--host 0.0.0.0 opens it to the network).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import threading
import time

from .common import add_subcommand, in_range, truncation_status, UsageError

DEFAULT_PORT = 8765
ENCODING = 'cdr'  # ROS 2 messages as DDS delivers them (with the 4-byte encapsulation header)
SCHEMA_ENCODING = 'ros2msg'
SUBSCRIBE_GRACE = 0.5  # s (wall) from a client's first subscription to the start of playback
# Graph mode: a channel nobody subscribes is advertised anew (closed, opened again) this long
# after its last advertisement, at most READVERTISE_TIMES times (GraphChannels says why).
READVERTISE_AFTER = 1.0  # s (wall)
READVERTISE_TIMES = 5


def register(subparsers) -> None:
    parser = add_subcommand(
        subparsers, 'live-view', 'serve the graph or a run to Foxglove (WebSocket)', __doc__
    )
    parser.add_argument(
        'path',
        type=Path,
        nargs='?',
        default=None,
        metavar='RUN',
        help='a recorded run to play (default: the running graph over DDS)',
    )
    parser.add_argument(
        '--host',
        default='127.0.0.1',
        help='address to bind (default 127.0.0.1: this machine only)',
    )
    parser.add_argument(
        '--port',
        type=in_range(0, 65535, integer=True),
        default=DEFAULT_PORT,
        help=f'TCP port (default {DEFAULT_PORT}; 0: any free port)',
    )
    parser.add_argument(
        '--speed',
        type=in_range(0.01, 100.0),
        default=1.0,
        help='RUN: recorded seconds per second (default 1)',
    )
    parser.add_argument('--once', action='store_true', help='RUN: play it once, then exit')
    parser.set_defaults(run=run)


def first_subscription_listener():
    """Return a Foxglove ServerListener whose ``event`` is set once any client subscribes."""
    from foxglove.websocket import ServerListener

    class FirstSubscription(ServerListener):

        def __init__(self):
            self.event = threading.Event()

        def on_subscribe(self, client, channel) -> None:
            self.event.set()

    return FirstSubscription()


def start_server(host: str, port: int, listener=None):
    """Start the Foxglove WebSocket server; UsageError in one line if it cannot bind."""
    import foxglove

    try:
        return foxglove.start_server(
            name='pendulum_ros',
            host=host,
            port=port,
            server_listener=listener,
            capabilities=[foxglove.Capability.Time],
        )
    except Exception as error:  # the SDK raises its own error types; say it in one line
        raise UsageError(
            f'pendulum-ros live-view: error: cannot serve on {host}:{port}: {error}'
        ) from None


def make_channel(topic: str, type_name: str, definition: str):
    """Return a Foxglove channel for a ROS topic of ``type_name`` (its ros2msg text)."""
    from foxglove import Channel, Schema

    schema = Schema(name=type_name, encoding=SCHEMA_ENCODING, data=definition.encode('utf-8'))
    return Channel(topic, message_encoding=ENCODING, schema=schema)


def run(args: argparse.Namespace) -> int:
    """Serve until stopped (or, with --once, until the run was played); return the status."""
    if args.path is not None:
        return serve_run(args)
    if args.once:
        raise UsageError('pendulum-ros live-view: error: --once needs a RUN to play')
    return serve_graph(args)


def announce(server, host: str, what: str) -> None:
    """Say where the server listens (the port it really bound: --port 0 picks one)."""
    print(
        f'live-view: serving {what} on ws://{host}:{server.port} '
        '(Foxglove: Open connection > Foxglove WebSocket); Ctrl-C stops',
        file=sys.stderr,
        flush=True,
    )


def serve_run(args: argparse.Namespace) -> int:
    """Play a recorded run to every connected client, at its log times over --speed."""
    from ..recording.reader import open_run

    mcap = open_run(args.path)
    messages = mcap.in_log_time_order()
    if not messages:
        raise UsageError(f'pendulum-ros live-view: error: {mcap.path}: the run has no messages')
    listener = first_subscription_listener()
    server = None
    try:
        server = start_server(args.host, args.port, listener)
        channels = {}
        for channel in mcap.channels.values():
            schema = mcap.definition_of(channel)
            channels[channel.id] = make_channel(
                channel.topic, schema.name, schema.data.decode('utf-8')
            )
        announce(server, args.host, f'{mcap.path} ({len(messages)} messages)')
        while not listener.event.wait(0.1):
            pass
        time.sleep(SUBSCRIBE_GRACE)  # a client subscribes channel by channel: wait for the rest
        while True:
            play(server, channels, messages, args.speed)
            if args.once:
                break
    finally:
        if server is not None:
            server.stop()
    return truncation_status(mcap, 'pendulum-ros live-view')


def play(server, channels: dict, messages, speed: float) -> None:
    """Log every message at its log time (relative to the first) over ``speed``, wall clock."""
    first = messages[0].log_time
    began = time.monotonic()
    last_time_sent = None
    for message in messages:
        due = (message.log_time - first) * 1e-9 / speed
        wait = due - (time.monotonic() - began)
        if wait > 0:
            time.sleep(wait)
        if message.log_time != last_time_sent:
            server.broadcast_time(message.log_time)
            last_time_sent = message.log_time
        channels[message.channel_id].log(bytes(message.data), log_time=message.log_time)


class GraphChannels:
    """
    The Foxglove channels of the graph's topics, advertised anew while nobody subscribes.

    foxglove-sdk 0.30.3 sends a new channel's advertisement to a connected client
    before it records the channel as advertised to that client. A client that
    subscribes at once can be answered ``Unknown channel ID`` and is never served
    that channel (a client that connects later gets the advertisement without that
    race). So a channel with no subscriber when a message comes, READVERTISE_AFTER s
    after it was advertised, is closed and opened again under a new id, at most
    READVERTISE_TIMES times: a client that was refused subscribes the new one.
    """

    def __init__(self):
        self.channels: dict[str, list] = {}  # topic -> [channel, type, definition, when, times]

    def add(self, topic: str, type_name: str, definition: str) -> None:
        channel = make_channel(topic, type_name, definition)
        self.channels[topic] = [channel, type_name, definition, time.monotonic(), 0]

    def log(self, topic: str, data: bytes) -> None:
        entry = self.channels[topic]
        channel, type_name, definition, advertised, times = entry
        if not channel.has_sinks() and times < READVERTISE_TIMES:
            now = time.monotonic()
            if now - advertised >= READVERTISE_AFTER:
                channel.close()
                channel = make_channel(topic, type_name, definition)
                entry[:] = [channel, type_name, definition, now, times + 1]
        channel.log(bytes(data), log_time=time.time_ns())


def serve_graph(args: argparse.Namespace) -> int:
    """Serve every topic of the running graph (this ROS domain) until Ctrl-C; return 0."""
    import rclpy

    from ..nodes.graph_tap import GraphTap, spin_tap
    from ..nodes.lifecycle import init_rclpy, stop_requested

    channels = GraphChannels()

    def on_topic(topic: str, type_name: str, definition: str) -> None:
        channels.add(topic, type_name, definition)
        print(f'live-view: serving {topic} [{type_name}]', file=sys.stderr, flush=True)

    # Ctrl-C or SIGTERM from here on: a flag the loop reads, then a clean end (the
    # server's threads would keep the process alive if a KeyboardInterrupt skipped its stop).
    init_rclpy(own_signals=True)
    server = tap = None
    try:
        server = start_server(args.host, args.port)
        tap = GraphTap(on_topic, channels.log)
        announce(server, args.host, 'the running graph')
        spin_tap(tap, stop=lambda: stop_requested() or not rclpy.ok())
    finally:
        if tap is not None:
            tap.destroy_node()
        if server is not None:
            server.stop()
        if rclpy.ok():
            rclpy.shutdown()
    return 0
