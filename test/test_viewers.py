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
The viewers on one real recorded ``scripts/start.sh`` run.

The markers node's pictures against the recorded ground truth, the Foxglove
layout's topics and message paths against the recording (the project's reader
and rosbags), ``live-view`` through a real WebSocket client, ``animate``'s files
decoded and the bob found in their pixels. Expected values come from the
recording as rosbags decodes it, never from the code under test.
"""

import asyncio
import json
import math
import os
from pathlib import Path
import re
import signal
import struct
import subprocess
import sys
import threading

import numpy as np
from pendulum_ros.cli import main
import pytest

pytest.importorskip('pendulum_ros.nodes.markers')
ROOT = Path(__file__).resolve().parent.parent
LAYOUT = ROOT / 'config' / 'foxglove_layout.json'
DURATION = 10.0  # s simulated: kick at 0.5 s, burn at about 1.05-1.22 s, caught at 1.85 s;
# held upright the rest, so that live-view (discovering topics every 0.1 s of wall time)
# has a lockstep run of several wall seconds to find and serve the markers in.
MARKER_PERIOD_NS = 20_000_000  # 50 Hz of sim time
BOB_BLUE = np.array([31, 89, 191])  # core.scene COLORS, in 0..255 (the test's own copy)
BOB_RED = np.array([217, 26, 26])


@pytest.fixture(scope='module')
def watched_run(tmp_path_factory, isolated_ros_world):
    """
    Record a start.sh run while ``live-view`` serves the graph to a WebSocket client.

    The client is connected before the graph starts, and its first subscription
    to ``/pendulum/markers`` is refused (it names a channel id the server does not
    have), as foxglove-sdk refuses one that comes too soon after a new channel's
    advertisement (cli/live_view.py, GraphChannels). Return the run folder, what the
    client received while the graph ran (topic -> decoded messages) and the status
    messages the server sent it.
    """
    from conftest import fresh_domain_id

    folder = tmp_path_factory.mktemp('viewers')
    env = {
        **os.environ,
        'ROS_DOMAIN_ID': str(fresh_domain_id()),
        'ROS_LOG_DIR': str(folder / 'log'),
        'PYTHONUNBUFFERED': '1',
    }
    server = subprocess.Popen(
        [sys.executable, '-m', 'pendulum_ros.cli', 'live-view', '--port', '0'],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    client = None
    try:
        client = ServedMessages(server_port(server), {'/pendulum/markers'}, refuse_first=True)
        done = subprocess.run(
            [
                str(ROOT / 'scripts' / 'start.sh'),
                '--duration',
                str(DURATION),
                '--record-dir',
                str(folder),
                '--name',
                'run',
                '--viewers',
                '1',  # live-view: the nodes wait for it too, so the recording misses nothing
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=180,
        )
        assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
        served = client.stop()
        server.send_signal(signal.SIGINT)
        assert server.wait(timeout=30) == 0  # Ctrl-C ends it cleanly
    finally:
        if client is not None:
            client.stop()
        server.kill()
        server.wait()
    return folder / 'run', served, client.statuses


@pytest.fixture(scope='module')
def recorded(watched_run):
    return watched_run[0]


def server_port(server: subprocess.Popen) -> int:
    """Read the server's lines until the one naming its address; return the port."""
    for line in server.stderr:
        found = re.search(r'on ws://127\.0\.0\.1:(\d+)', line)
        if found:
            return int(found.group(1))
    raise AssertionError(f'live-view ended without serving (exit {server.wait()})')


def rosbags_messages(run: Path) -> dict[str, list]:
    """Every message of the run by topic, (log time, decoded), by rosbags (independent)."""
    from rosbags.highlevel import AnyReader

    out: dict[str, list] = {}
    with AnyReader([run]) as reader:
        for connection, t, raw in reader.messages():
            out.setdefault(connection.topic, []).append(
                (t, reader.deserialize(raw, connection.msgtype))
            )
    return out


@pytest.fixture(scope='module')
def messages(recorded):
    return rosbags_messages(recorded)


def stamp(header) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def test_markers_show_the_true_angle_at_50_hz_with_the_burn_and_the_phases(messages):
    truth = {stamp(m.header): m for _, m in messages['/pendulum/ground_truth']}
    commands = sorted(
        (stamp(m.header), m.points[0].effort[0])
        for _, m in messages['/pendulum/command/feedforward']
    )
    arrays = [m for _, m in messages['/pendulum/markers']]
    stamps = [stamp(a.markers[0].header) for a in arrays]
    last_tick = max(truth)
    assert stamps == list(range(0, last_tick + 1, MARKER_PERIOD_NS))  # every 20 ms, none missed
    phases = []
    for array, t in zip(arrays, stamps):
        by_ns = {m.ns: m for m in array.markers}
        assert set(by_ns) == {'denied', 'window', 'rod', 'pivot', 'bob', 'phase'}
        assert all(m.header.frame_id == 'world' for m in array.markers)
        theta = truth[t].position[0]
        bob = by_ns['bob'].pose.position
        assert (bob.x, bob.y, bob.z) == pytest.approx((math.sin(theta), 0.0, -math.cos(theta)))
        held = [effort for s, effort in commands if s <= t]
        burning = bool(held) and held[-1] != 0.0
        color = by_ns['bob'].color
        assert (color.r > 0.8 and color.b < 0.2) == burning, t
        phases.append(by_ns['phase'].text.split('  ', 1)[1])
    story = [p for k, p in enumerate(phases) if k == 0 or p != phases[k - 1]]
    assert story == ['in view', 'denied', 'burn', 'denied', 'caught']


def layout_references():
    """Return (topics, message paths) every panel of the layout names; fail on an unknown panel."""
    layout = json.loads(LAYOUT.read_text())
    topics, paths = set(), set()
    for panel_id, config in layout['configById'].items():
        kind = panel_id.split('!')[0]
        if kind == '3D':
            topics |= set(config['topics'])
        elif kind == 'Plot':
            paths |= {p['value'] for p in config['paths']}
        elif kind in ('DiagnosticSummary', 'DiagnosticStatusPanel'):
            topics.add(config['topicToRender'])
        elif kind == 'RawMessages':
            topics.add(config['topicPath'])
        else:
            pytest.fail(f'the test does not know panel {panel_id}: check what it names')
    return topics, paths


def resolve(message, path: str):
    """Follow a Foxglove message path ``.field[index].field`` through a decoded message."""
    value = message
    for name, index in re.findall(r'\.(\w+)((?:\[\d+\])*)', path):
        value = getattr(value, name)
        for k in re.findall(r'\[(\d+)\]', index):
            value = value[int(k)]
    return value


def test_every_topic_and_path_of_the_foxglove_layout_decodes_with_both_readers(recorded, messages):
    from pendulum_ros.recording.cdr import decoder_for
    from pendulum_ros.recording.reader import open_run

    topics, paths = layout_references()
    assert {'/pendulum/markers', '/joint_states', '/pendulum/feedforward/events'} <= topics
    mcap = open_run(recorded)
    ours: dict[str, list] = {}
    for message in mcap.messages:
        channel = mcap.channels[message.channel_id]
        schema = mcap.definition_of(channel)
        decode = decoder_for(schema.name, schema.data.decode())
        ours.setdefault(channel.topic, []).append(decode(message.data))
    for topic in topics | {p.split('.', 1)[0] for p in paths}:
        assert ours.get(topic) and messages.get(topic), f'{topic} is not in the recording'
        assert len(ours[topic]) == len(messages[topic])
    for path in paths:
        topic, rest = path.split('.', 1)
        values = [resolve(m, '.' + rest) for m in ours[topic]]
        expected = [resolve(m, '.' + rest) for _, m in messages[topic]]
        assert all(isinstance(v, float) and math.isfinite(v) for v in values), path
        assert sorted(values) == sorted(expected), path  # same values; file order vs log order


class ServedMessages:
    """
    A Foxglove WebSocket client in a thread: subscribes ``topics``, decodes what arrives.

    It subscribes each channel of those topics as the server advertises it and
    decodes the CDR payloads with rosbags. :meth:`stop` (or ``wanted`` messages in
    all) ends it and returns topic -> decoded messages.
    """

    def __init__(
        self, port: int, topics: set[str], wanted: int | None = None, refuse_first=False
    ):
        from rosbags.typesys import get_typestore, Stores

        self.port, self.topics, self.wanted = port, topics, wanted
        self.refuse_first = refuse_first  # the first advertisement: subscribe an unknown id
        self.statuses: list[str] = []
        self.store = get_typestore(Stores.ROS2_JAZZY)
        self.got: dict[str, list] = {}
        self.done = threading.Event()
        self.error = None
        self.thread = threading.Thread(target=lambda: asyncio.run(self.client()), daemon=True)
        self.thread.start()

    def count(self) -> int:
        return sum(len(v) for v in self.got.values())

    async def client(self):
        import websockets

        try:
            async with websockets.connect(
                f'ws://127.0.0.1:{self.port}', subprotocols=['foxglove.sdk.v1'], close_timeout=1
            ) as socket:
                subscribed = {}
                while not self.done.is_set():
                    try:
                        frame = await asyncio.wait_for(socket.recv(), 0.2)
                    except asyncio.TimeoutError:
                        continue
                    if isinstance(frame, str):
                        await self.on_text(socket, json.loads(frame), subscribed)
                    elif frame[0] == 1:  # message data: opcode, subscription, log time, CDR
                        number, _ = struct.unpack_from('<IQ', frame, 1)
                        channel = subscribed[number]
                        decoded = self.store.deserialize_cdr(
                            bytes(frame[13:]), channel['schemaName']
                        )
                        self.got.setdefault(channel['topic'], []).append(decoded)
                        if self.wanted is not None and self.count() >= self.wanted:
                            self.done.set()
        except Exception as error:  # noqa: B902 - handed to the test thread by stop()
            self.error = error

    async def on_text(self, socket, text: dict, subscribed: dict) -> None:
        if text.get('op') == 'status':
            self.statuses.append(text['message'])
        if text.get('op') != 'advertise':
            return
        requests = []
        for channel in text['channels']:
            if channel['topic'] in self.topics and channel['encoding'] == 'cdr':
                number = len(subscribed) + 1
                subscribed[number] = channel
                channel_id = channel['id']
                if self.refuse_first:
                    self.refuse_first = False
                    channel_id += 1_000_000  # no such channel: the server refuses it
                requests.append({'id': number, 'channelId': channel_id})
        if requests:
            await socket.send(json.dumps({'op': 'subscribe', 'subscriptions': requests}))

    def stop(self, timeout: float = 60.0) -> dict[str, list]:
        self.thread.join(timeout if self.wanted is not None else 0.0)
        self.done.set()
        self.thread.join(10.0)
        if self.error is not None:
            raise self.error
        return self.got


def test_live_view_serves_the_running_graph_to_a_websocket_client(watched_run, messages):
    _, served, statuses = watched_run
    assert any('Unknown channel ID' in s for s in statuses), statuses  # was refused once
    markers = served.get('/pendulum/markers', [])
    truth = {stamp(m.header): m.position[0] for _, m in messages['/pendulum/ground_truth']}
    recorded_stamps = [stamp(m.markers[0].header) for _, m in messages['/pendulum/markers']]
    stamps = [stamp(m.markers[0].header) for m in markers]
    # live-view subscribes a topic once it discovers it, and the client once it is advertised:
    # the first arrays of a fast lockstep run may pass before; then it gets every one
    assert len(markers) >= 25
    assert stamps == recorded_stamps[len(recorded_stamps) - len(stamps):]  # then every one
    for array, t in zip(markers, stamps):
        bob = next(m for m in array.markers if m.ns == 'bob').pose.position
        assert (bob.x, bob.z) == pytest.approx((math.sin(truth[t]), -math.cos(truth[t])))


def test_live_view_plays_the_recording_to_a_websocket_client(recorded, messages, ros_env):
    server = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'pendulum_ros.cli',
            'live-view',
            str(recorded),
            '--port',
            '0',
            '--once',
            '--speed',
            '4',
        ],
        env=ros_env,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        client = ServedMessages(server_port(server), {'/pendulum/markers', '/joint_states'}, 200)
        got = client.stop()
        assert server.wait(timeout=60) == 0  # --once: one pass, then it ends by itself
    finally:
        server.kill()
        server.wait()
    markers = got['/pendulum/markers']
    recorded_markers = [m for _, m in messages['/pendulum/markers']]
    assert len(markers) >= 5
    assert [stamp(m.markers[0].header) for m in markers] == [
        stamp(m.markers[0].header) for m in recorded_markers[: len(markers)]
    ]  # from the first on, in order
    assert markers[0].markers[4].pose.position.z == recorded_markers[0].markers[4].pose.position.z
    samples = got['/joint_states']
    assert [s.position[0] for s in samples] == [
        m.position[0] for _, m in messages['/joint_states'][: len(samples)]
    ]


def test_live_view_refuses_a_port_in_use_in_one_line(recorded, capsys):
    import socket

    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        assert main(['live-view', str(recorded), '--port', str(port)]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and f'cannot serve on 127.0.0.1:{port}' in err


def bob_angle(frame: np.ndarray, color: np.ndarray) -> float | None:
    """Return the pendulum angle (rad) of the bob of ``color`` in an RGB frame, about the pivot."""
    left = frame[:, : int(0.38 * frame.shape[1])].astype(int)
    bob = np.argwhere(np.abs(left - color).sum(axis=2) < 40)
    if len(bob) < 20:
        return None
    pivot = np.argwhere(left.max(axis=2) < 45)  # the pivot dot: the only near-black there
    (by, bx), (py, px) = bob.mean(axis=0), pivot.mean(axis=0)
    # image rows grow downwards: x = sin(theta), z = -cos(theta) and row = -z
    return math.atan2(bx - px, by - py) % (2 * math.pi)


def test_animate_gif_has_the_frames_and_the_bob_where_the_recording_says(
    recorded, messages, tmp_path, capsys
):
    from PIL import Image

    out = tmp_path / 'run.gif'
    start, end, fps = 0.5, 2.0, 10.0
    assert (
        main(
            [
                'animate',
                str(recorded),
                '--out',
                str(out),
                '--start',
                str(start),
                '--end',
                str(end),
                '--fps',
                str(fps),
            ]
        )
        == 0
    )
    truth = sorted((stamp(m.header), m.position[0]) for _, m in messages['/pendulum/ground_truth'])
    truth_ns = np.array([t for t, _ in truth])
    commands = sorted(
        (stamp(m.header), m.points[0].effort[0])
        for _, m in messages['/pendulum/command/feedforward']
    )
    image = Image.open(out)
    assert image.n_frames == 16  # 0.5 ... 2.0 s at 10 frames/s, both ends included
    colours_seen = set()
    for k in range(image.n_frames):
        image.seek(k)
        frame = np.asarray(image.convert('RGB'))
        t_ns = int(round((start + k / fps) * 1e9))
        theta = truth[int(np.searchsorted(truth_ns, t_ns, side='right')) - 1][1]
        held = [e for s, e in commands if s <= t_ns]
        burning = bool(held) and held[-1] != 0.0
        angle = bob_angle(frame, BOB_RED if burning else BOB_BLUE)
        assert angle is not None, f'frame {k}: no {"red" if burning else "blue"} bob'
        assert bob_angle(frame, BOB_BLUE if burning else BOB_RED) is None, f'frame {k}'
        error = (angle - theta % (2 * math.pi) + math.pi) % (2 * math.pi) - math.pi
        assert abs(error) < 0.05, (k, angle, theta)
        colours_seen.add(burning)
    assert colours_seen == {True, False}  # the chosen span has frames in and out of the burn


def test_animate_mp4_decodes_with_the_expected_frame_count(recorded, tmp_path):
    import imageio_ffmpeg

    out = tmp_path / 'run.mp4'
    assert (
        main(
            [
                'animate',
                str(recorded),
                '--out',
                str(out),
                '--end',
                '1.0',
                '--fps',
                '20',
                '--speed',
                '0.5',
                '--dpi',
                '40',
            ]
        )
        == 0
    )
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    frames = sum(1 for _ in reader)
    assert frames == 41 and meta['size'] == (384, 160)  # 1 s at half speed, 20 frames/s


@pytest.mark.parametrize(
    'arguments, message',
    [
        (['--out', 'x.avi'], 'the format must be one of .gif, .mp4'),
        (['--out', 'x.gif', '--end', '99'], "after the run's end"),
        (['--out', 'x.gif', '--start', '2', '--end', '1'], 'must be after --start'),
        (['--out', 'x.gif', '--fps', '0'], 'out of range'),
    ],
)
def test_animate_refuses_bad_input_in_one_line_and_writes_nothing(
    recorded, tmp_path, capsys, arguments, message
):
    arguments = [a if not a.startswith('x.') else str(tmp_path / a) for a in arguments]
    assert main(['animate', str(recorded), *arguments]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count('\n') == 1
    assert list(tmp_path.iterdir()) == []


def test_the_markers_node_refuses_a_bad_rate_in_one_line(ros_env):
    from graph_harness import EXECUTABLES

    done = subprocess.run(
        [str(EXECUTABLES / 'markers'), '--ros-args', '-p', 'rate:=0.0'],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert done.stderr.count('\n') == 1 and done.stderr.startswith('markers: error: ')
    assert 'rate' in done.stderr and 'Min: 1.0, Max: 1000.0' in done.stderr


def test_the_markers_node_ends_with_the_plant(ros_env, tmp_path):
    """
    With ``end_with_plant`` the markers node stops by itself, cleanly, after the run's end.

    A 1 s lockstep run of the plant and the feedback controller, the plant waiting for
    the markers node on its ground truth; nobody stops the markers node but the plant's
    announcement on ``/pendulum/run``.
    """
    from graph_harness import start, stop

    markers = start(
        'markers', ros_env, tmp_path, use_sim_time=True, end_with_plant=True, rate=10.0
    )
    feedback = start('feedback', ros_env, tmp_path, use_sim_time=True)
    plant = start(
        'plant',
        ros_env,
        tmp_path,
        duration=1.0,
        command_sources=['feedback'],
        wait_for_recorders=1,
    )
    try:
        assert plant.wait(timeout=90) == 0, (tmp_path / 'plant.log').read_text()[-2000:]
        assert markers.wait(timeout=30) == 0  # nobody stops it but the plant's end
    finally:
        codes = [stop(p) for p in (markers, feedback, plant)]
    assert codes[0] == 0 and 'Traceback' not in (tmp_path / 'markers.log').read_text()
