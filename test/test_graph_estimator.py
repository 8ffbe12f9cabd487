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
The passage estimator in the node graph: lockstep still equals the reference.

Both controllers run ``estimator:=passage`` with the filtered feedback in a noisy
world (fixed seed), or ``feedback_predict:=true`` under 20 ms sensor latency; the
graph's samples, torques, modes and firings (their sigmas included) must be the
reference simulator's with the same settings.
"""

import subprocess

from graph_harness import CATCHING_TABLE, EXECUTABLES, run_graph
import numpy as np
from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.graph_result import graph_result
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_params_file
import pytest
from test_graph_lockstep import assert_equivalent

DURATION = 3.0  # s
WORLD = {'seed': 3, 'sensor_noise_angle': 0.01, 'sensor_noise_rate': 0.1, 'sensor_dropout': 0.05}


def test_lockstep_graph_equals_the_reference_with_the_passage_estimator(ros_env, tmp_path):
    world = Uncertainty(**WORLD)
    settings = EstimatorSettings.believing(world, estimator='passage', feedback_filter=True)
    controller_extra = {
        'estimator': 'passage',
        'estimator_noise_angle': settings.noise_angle,
        'estimator_noise_rate': settings.noise_rate,
        'feedback_filter': True,
    }
    extra = {f'uncertainty.{name}': value for name, value in WORLD.items()}
    run = run_graph(
        ros_env,
        tmp_path,
        kicks=[(0.5, 3.0)],
        duration=DURATION,
        plant_extra=extra,
        controller_extra=controller_extra,
    )
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert run.summary['stale'] == []
    assert 'estimator passage' in run.logs['feedforward'], run.logs['feedforward'][-2000:]
    assert 'feedback filtered' in run.logs['feedback'], run.logs['feedback'][-2000:]
    params = load_params(default_params_file())
    ref = simulate(
        params,
        load_table(CATCHING_TABLE),
        (np.pi, 0.0),
        DURATION,
        [Kick(0.5, 3.0)],
        uncertainty=world,
        settings=settings,
    )
    assert ref.firings and all(f.sigma_speed > 0.0 for f in ref.firings)
    graph = graph_result(
        params,
        run.record.truth,
        run.record.samples,
        run.record.fired,
        (run.summary['final_theta_unwrapped'], run.summary['final_state']['omega']),
        uncertainty=world,
        settings=settings,  # the modes: the feedback acted on the estimate
    )
    assert_equivalent(graph, ref)
    assert all(code == 0 for code in run.returncodes.values()), run.returncodes


LATE_WORLD = {'seed': 2, 'sensor_latency': 0.02}


def test_lockstep_graph_equals_the_reference_with_the_feedback_carried_to_now(ros_env, tmp_path):
    # 20 ms old samples; the feedback node carries each to the tick the plant says it
    # delivered it at, with the commands it held since (feedback_predict).
    world = Uncertainty(**LATE_WORLD)
    settings = EstimatorSettings(feedback_predict=True)
    run = run_graph(
        ros_env,
        tmp_path,
        kicks=[(0.5, 3.0)],
        duration=DURATION,
        plant_extra={f'uncertainty.{name}': value for name, value in LATE_WORLD.items()},
        controller_extra={'feedback_predict': True},
    )
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert run.summary['stale'] == []
    assert 'feedback carried to now' in run.logs['feedback'], run.logs['feedback'][-2000:]
    params = load_params(default_params_file())
    table = load_table(CATCHING_TABLE)
    ref = simulate(
        params, table, (np.pi, 0.0), DURATION, [Kick(0.5, 3.0)], uncertainty=world,
        settings=settings,
    )  # fmt: skip
    raw = simulate(params, table, (np.pi, 0.0), DURATION, [Kick(0.5, 3.0)], uncertainty=world)
    assert not np.array_equal(raw.trajectory.torque, ref.trajectory.torque)  # it acts
    graph = graph_result(
        params,
        run.record.truth,
        run.record.samples,
        run.record.fired,
        (run.summary['final_theta_unwrapped'], run.summary['final_state']['omega']),
        uncertainty=world,
        settings=settings,
    )
    assert_equivalent(graph, ref)
    assert all(code == 0 for code in run.returncodes.values()), run.returncodes


@pytest.mark.parametrize(
    'node, rule, named',
    [
        ('feedforward', 'estimator:=kalman', "'estimator'"),
        ('feedback', 'estimator_margin:=20.0', 'estimator_margin'),
        ('feedforward', 'estimator_bias_gate:=-1.0', 'estimator_bias_gate'),
        ('learner', 'estimator:=kalman', "'estimator'"),
        ('learner', 'estimator_noise_angle:=5.0', 'estimator_noise_angle'),
    ],
)
def test_a_bad_estimator_parameter_is_refused_in_one_line(node, rule, named, ros_env):
    done = subprocess.run(
        [str(EXECUTABLES / node), '--ros-args', '-p', rule],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60.0,
    )
    lines = done.stderr.splitlines()
    assert done.returncode == 2, done.stdout + done.stderr
    assert len(lines) == 1 and 'Traceback' not in done.stderr, lines
    assert lines[0].startswith(f'{node}: error: ') and named in lines[0], lines
