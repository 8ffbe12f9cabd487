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

"""The recorder and replay over real DDS, against a stand-in publisher (recording_publisher.py)."""

from pathlib import Path
import signal
import subprocess
import sys
import time

from pendulum_ros.recording.reader import open_run
from pendulum_ros.recording.run import load_run
import pytest

HERE = Path(__file__).resolve().parent
PUBLISHER = HERE / 'recording_publisher.py'


def start_recorder(ros_env, folder: Path, *params: str) -> subprocess.Popen:
    command = [
        sys.executable,
        '-m',
        'pendulum_ros.nodes.recorder',
        '--ros-args',
        '-p',
        f'output:={folder}',
    ]
    for p in params:
        command += ['-p', p]
    process = subprocess.Popen(
        command, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    assert process.stdout.readline().startswith('recorder: recording to')
    return process


def stop(process: subprocess.Popen, sig=signal.SIGINT) -> str:
    process.send_signal(sig)
    out, _ = process.communicate(timeout=20)
    return out


def publish(ros_env, rate: float, duration: float) -> dict:
    result = subprocess.run(
        [sys.executable, str(PUBLISHER), str(rate), str(duration)],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    words = result.stdout.strip().splitlines()[-1].split()
    return {words[1]: int(words[2]), words[3]: int(words[4])}


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_recorder_keeps_every_message_and_closes_cleanly(ros_env, tmp_path, sig):
    recorder = start_recorder(ros_env, tmp_path / 'run')
    published = publish(ros_env, 1000.0, 2.0)
    time.sleep(0.3)
    out = stop(recorder, sig)
    assert recorder.returncode == 0, out
    assert 'recorder: wrote' in out
    run = open_run(tmp_path / 'run')
    assert run.recovery.complete
    counts = {topic: len(run.messages_on(topic)) for topic in run.topics()}
    assert counts == published
    assert (tmp_path / 'run' / 'metadata.yaml').exists()
    positions = list(load_run(tmp_path / 'run').theta)
    assert positions == [
        float(k) for k in range(published['/joint_states'])
    ]  # in order, none lost


def test_every_message_decodes_with_rosbags_from_the_embedded_schema(ros_env, tmp_path):
    from rosbags.highlevel import AnyReader

    recorder = start_recorder(ros_env, tmp_path / 'run')
    published = publish(ros_env, 500.0, 1.0)
    stop(recorder)
    with AnyReader([tmp_path / 'run']) as reader:  # builds its types from the file's own schemas
        count = sum(
            1 for c, _, raw in reader.messages() if reader.deserialize(raw, c.msgtype) is not None
        )
    assert count == sum(published.values())


def test_kill_9_leaves_the_finished_chunks_readable(ros_env, tmp_path):
    recorder = start_recorder(ros_env, tmp_path / 'run', 'chunk_age:=0.2')
    publish(ros_env, 1000.0, 2.0)  # returns once the recorder has acknowledged every message
    # Chunks are closed by age (0.2 s) as messages arrive; the chatter topic (10 Hz) keeps
    # none arriving after the publisher ends, so wait until the file holds all 2000 in
    # finished chunks -- on a loaded machine that can take longer than chunk_age.
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline:
        if len(open_run(tmp_path / 'run').messages_on('/joint_states')) == 2000:
            break
        time.sleep(0.1)
    recorder.kill()
    recorder.communicate(timeout=10)
    assert not (tmp_path / 'run' / 'metadata.yaml').exists()
    run = open_run(tmp_path / 'run')
    assert not run.recovery.complete
    assert len(run.messages_on('/joint_states')) == 2000  # every finished chunk survived SIGKILL


def test_replay_gives_a_listener_the_same_messages_in_order_with_the_recorded_spacing(
    ros_env, tmp_path
):
    recorder = start_recorder(ros_env, tmp_path / 'original')
    publish(ros_env, 200.0, 1.0)
    stop(recorder)
    listener = start_recorder(
        ros_env,
        tmp_path / 'replayed',
        "topics:=['/joint_states:sensor_msgs/msg/JointState']",
        'discover:=false',
    )
    assert 'subscribed /joint_states' in listener.stdout.readline()
    replay = subprocess.run(
        [
            sys.executable,
            '-m',
            'pendulum_ros.cli',
            'replay',
            str(tmp_path / 'original'),
            '--topics',
            '/joint_states',
            '--wait-subscribers',
            '1',
        ],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert replay.returncode == 0, replay.stderr
    time.sleep(0.3)
    stop(listener)
    original = open_run(tmp_path / 'original').messages_on('/joint_states')
    replayed = open_run(tmp_path / 'replayed').messages_on('/joint_states')
    assert [m.data for m in replayed] == [m.data for m in original]  # same bytes, same order
    import numpy as np

    recorded_gaps = np.diff([m.log_time for m in original])
    replayed_gaps = np.diff([m.log_time for m in replayed])
    # Paced, not dumped: the replay takes at least the recorded time (a burst would take
    # a few ms), and most messages keep their recorded 5 ms spacing. How closely the
    # spacing is kept is a timing figure (docs/recording.md: 0.5 ms median on a quiet
    # machine, and the replay command reports its own lateness); wall-clock accuracy is
    # not asserted here: it depends on the machine's load, not on the replayer.
    span = (
        original[-1].log_time - original[0].log_time,
        replayed[-1].log_time - replayed[0].log_time,
    )
    assert span[1] >= 0.95 * span[0]
    assert np.median(replayed_gaps) >= 0.5 * np.median(recorded_gaps)
