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

"""A run's uncertainty settings: the world topic written, read back by rosbags and by us."""

import json

from pendulum_ros.cli import main
from pendulum_ros.core.topics import JOINT_STATES_TOPIC, WORLD_TOPIC
from pendulum_ros.core.uncertainty import Uncertainty, uncertainty_from_yaml, uncertainty_to_yaml
from pendulum_ros.recording.bag import OfferedQos, RunWriter
from pendulum_ros.recording.run import load_run
import pytest
from recording_samples import joint_state_bytes, string_bytes, write_run
from rosbags.highlevel import AnyReader

WORLD = Uncertainty(seed=3, sensor_noise_angle=0.01, sensor_latency=0.02, friction=0.02)


def write_world_run(folder, world_text: str, samples: int = 200):
    """Write joint states 1 ms apart with one world message first, latched as the plant's."""
    run = RunWriter(folder)
    run.add_topic(
        WORLD_TOPIC, 'std_msgs/msg/String', [OfferedQos(depth=1, durability='transient_local')]
    )
    run.add_topic(JOINT_STATES_TOPIC, 'sensor_msgs/msg/JointState')
    run.write(WORLD_TOPIC, string_bytes(world_text), 1_000_000_000, 1_000_000_000)
    for k in range(samples):
        t = 1_000_000_000 + k * 1_000_000
        run.write(JOINT_STATES_TOPIC, joint_state_bytes(k), t, t)
    run.close()
    return folder


def test_the_world_message_is_read_back_by_rosbags_and_by_load_run(tmp_path):
    folder = write_world_run(tmp_path / 'run', uncertainty_to_yaml(WORLD))
    with AnyReader([folder]) as reader:  # rosbags: its own MCAP and CDR readers
        texts = [
            reader.deserialize(raw, c.msgtype).data
            for c, _, raw in reader.messages()
            if c.topic == WORLD_TOPIC
        ]
    assert len(texts) == 1 and uncertainty_from_yaml(texts[0]) == WORLD
    for fast in (True, False):
        run = load_run(folder, fast=fast)
        assert run.uncertainty == WORLD
        assert run.worlds == [(1_000_000_000, texts[0])]
        assert len(run.sample_ns) == 200


def test_inspect_prints_the_fields_that_are_on(tmp_path, capsys):
    folder = write_world_run(tmp_path / 'run', uncertainty_to_yaml(WORLD))
    assert main(['inspect', str(folder)]) == 0
    text = capsys.readouterr().out
    line = next(line for line in text.splitlines() if line.startswith('uncertainty:'))
    assert line == (
        'uncertainty: sensor_noise_angle = 0.01 rad, sensor_latency = 0.02 s, '
        'friction = 0.02 N m s/rad (seed 3)'
    )
    assert main(['inspect', str(folder), '--json']) == 0
    summary = json.loads(capsys.readouterr().out)['uncertainty']
    assert summary == {
        'recorded': True,
        'on': {'sensor_noise_angle': 0.01, 'sensor_latency': 0.02, 'friction': 0.02},
        'seed': 3,
        'text': line[len('uncertainty: '):],
    }


@pytest.mark.parametrize('announced', [None, Uncertainty(seed=5)])
def test_a_run_without_the_topic_or_with_nothing_on_reads_as_off(announced, tmp_path, capsys):
    if announced is None:
        folder = tmp_path / 'run'
        write_run(folder, samples=200)
    else:
        folder = write_world_run(tmp_path / 'run', uncertainty_to_yaml(announced))
    assert load_run(folder).uncertainty == announced
    assert main(['inspect', str(folder)]) == 0
    assert 'uncertainty: off\n' in capsys.readouterr().out
    assert main(['inspect', str(folder), '--json']) == 0
    summary = json.loads(capsys.readouterr().out)['uncertainty']
    assert summary['text'] == 'off' and summary['on'] == {}
    assert summary['recorded'] is (announced is not None)


def test_a_world_the_core_refuses_is_one_line_and_exit_2(tmp_path, capsys):
    folder = write_world_run(tmp_path / 'run', 'seed: 0\nfriction: 20\n')
    assert main(['inspect', str(folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and WORLD_TOPIC in err[0] and "'friction'" in err[0]
