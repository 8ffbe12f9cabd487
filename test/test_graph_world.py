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

"""The uncertain world in the node graph: realtime latency, start.sh's options."""

import math
from pathlib import Path
import subprocess

from graph_harness import graph_result, run_graph
import numpy as np
from pendulum_ros.core.feedback import FeedbackRegion
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.uncertainty import Uncertainty, uncertainty_from_yaml
import pytest

ROOT = Path(__file__).resolve().parent.parent
LATENCY = 0.005  # s: far below the ~15 ms from which the high-gain feedback falls out


def test_realtime_latency_delays_publication_and_the_kick_is_still_caught(ros_env, tmp_path):
    # A margin on every effect: a realtime run adds its own answer delays to the latency.
    world = {'seed': 5, 'sensor_latency': LATENCY, 'sensor_noise_rate': 0.002}
    extra = {f'uncertainty.{name}': value for name, value in world.items()}
    run = run_graph(
        ros_env, tmp_path, mode='realtime', kicks=[(0.5, 3.0)], duration=3.0, plant_extra=extra
    )
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert [uncertainty_from_yaml(text) for text in run.record.world] == [Uncertainty(**world)]
    # A sample goes out the latency after the instant it describes (its stamp): a real
    # delay on the wall clock (the plant never runs a tick early). Only the lower bound
    # is asserted, on whatever samples this Python recorder took: it lags behind 2000
    # messages/s on a loaded machine and may miss the end of the run.
    delays = np.array([run.record.arrival_ns[t] - t for t in run.record.samples]) * 1e-9
    assert len(delays) > 100
    assert delays.min() >= LATENCY - 0.001, np.percentile(delays, [0, 5, 50])
    assert graph_result(run).uncertainty == Uncertainty(**world)
    assert 'U4' in [event.firing.protocol_name for event in run.record.fired]
    # Caught: the plant's own final state (not the lagging recorder's) is held upright in
    # the feedback region. Not the simulator's settle tolerance: 1 mrad of sensor noise
    # through k1 = 1000 N m/rad keeps theta' jittering by about 0.05 rad/s.
    theta, omega = run.summary['final_state']['theta'], run.summary['final_state']['omega']
    assert abs(theta - math.pi) <= 0.02, run.summary['final_state']
    assert FeedbackRegion.for_params(PendulumParams()).contains(theta, omega), (theta, omega)


@pytest.mark.parametrize(
    'option, value, words',
    [
        ('--latency', '5', "'sensor_latency' = 5.0 is outside the allowed range [0, 1] s"),
        ('--friction', 'abc', "--friction 'abc': not a number"),
        ('--sensor-noise', '0.1,x', "--sensor-noise '0.1,x'"),
        ('--seed', '-1', "--seed '-1': expected a whole number"),
    ],
)
def test_start_script_refuses_a_bad_world_before_anything_starts(
    option, value, words, ros_env, tmp_path
):
    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path)}
    done = subprocess.run(
        [str(ROOT / 'scripts' / 'start.sh'), '--no-record', option, value],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stdout + done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith('start:')]
    assert len(errors) == 1 and words in errors[0], done.stderr
    assert 'graph' not in done.stdout  # nothing was started
    assert not list(tmp_path.glob('start-*'))


@pytest.mark.parametrize(
    'parameter, named',
    [
        ('uncertainty.sensor_latency:=5.0', 'uncertainty.sensor_latency out of range Min: 0.0'),
        ('uncertainty.seed:=-3', 'uncertainty.seed out of range'),
        ('uncertainty.wind:=1.0', "'uncertainty.wind'"),
    ],
)
def test_the_plant_refuses_a_bad_world_in_one_line(parameter, named, ros_env):
    from graph_harness import EXECUTABLES

    done = subprocess.run(
        [str(EXECUTABLES / 'plant'), '--ros-args', '-p', parameter],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    lines = done.stderr.splitlines()
    assert done.returncode == 2, done.stdout + done.stderr
    assert len(lines) == 1 and 'Traceback' not in done.stderr, lines
    assert lines[0].startswith('plant: error:') and named in lines[0], lines


def test_a_recorded_start_script_run_carries_its_world(ros_env, tmp_path):
    from pendulum_ros.recording.run import load_run

    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path)}
    done = subprocess.run(
        [
            str(ROOT / 'scripts' / 'start.sh'),
            '--duration',
            '1.5',
            '--record-dir',
            str(tmp_path / 'runs'),
            '--name',
            'noisy',
            '--sensor-noise',
            '0.01,0.1',
            '--latency',
            '0.02',
            '--friction',
            '0.02',
            '--seed',
            '3',
        ],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    world = Uncertainty(
        seed=3, sensor_noise_angle=0.01, sensor_noise_rate=0.1, sensor_latency=0.02, friction=0.02
    )
    story = f'uncertainty: {world.describe()}'
    assert f'start: {story}' in done.stdout  # the script's story...
    assert (
        f'  {story}' in done.stdout.split("summary, from the graph's topics:")[1]
    )  # ...the monitor's
    assert load_run(tmp_path / 'runs' / 'noisy').uncertainty == world  # ...and the recording's
