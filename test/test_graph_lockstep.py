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
Lockstep: the ROS graph equals the reference simulator, sample for sample, and repeats itself.

Each case kicks the pendulum from rest upright (t = 0.5 s) so that it leaves the
window at a speed covered by a different protocol of the test table, in both
directions; the graph runs as real node processes over DDS.
"""

from graph_harness import CATCHING_TABLE, graph_result, run_graph
import numpy as np
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.paths import default_params_file
import pytest

DURATION = 3.0  # s
# kick (rad/s) -> protocol fired at the boundary (|theta'0| in its band)
CASES = {3.0: 'U4', -2.2: 'U2', 3.8: 'U6', -4.4: 'U7', 1.9: 'U1'}


def reference(kick: float):
    params = load_params(default_params_file())
    return simulate(params, load_table(CATCHING_TABLE), (np.pi, 0.0), DURATION, [Kick(0.5, kick)])


def assert_equivalent(graph, ref):
    g, r = graph.trajectory, ref.trajectory
    assert len(g) == len(r), 'the graph recorded a different number of ticks'
    np.testing.assert_array_equal(g.t, r.t)
    assert np.max(np.abs(g.theta - r.theta)) <= 1e-9
    assert np.max(np.abs(g.omega - r.omega)) <= 1e-9
    np.testing.assert_array_equal(g.visible, r.visible)  # same samples...
    np.testing.assert_array_equal(g.torque, r.torque)  # ...same torque every tick...
    np.testing.assert_array_equal(g.mode, r.mode)  # ...same mode
    assert graph.firings == ref.firings
    assert (graph.caught, graph.catch_time, graph.returns) == (
        ref.caught,
        ref.catch_time,
        ref.returns,
    )


@pytest.mark.parametrize('kick', list(CASES), ids=[f'kick{k:+g}-{p}' for k, p in CASES.items()])
def test_lockstep_graph_equals_the_reference_simulator(kick, ros_env, tmp_path):
    run = run_graph(ros_env, tmp_path, kicks=[(0.5, kick)], duration=DURATION)
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert run.summary['stale'] == []
    graph = graph_result(run)
    ref = reference(kick)
    assert [f.protocol_name for f in ref.firings] == [CASES[kick]]
    # The samples the controllers got are exactly the reference's observations.
    visible = ref.trajectory.visible
    ref_samples = {int(round(t * 1e9)) for t in ref.trajectory.t[visible]}
    assert set(run.record.samples) == ref_samples
    assert_equivalent(graph, ref)
    # ...although the plant waited for the near-edge feedforward node on only a few of them
    # (near the window edge, or while it held a firing); feedback was awaited on every one.
    awaited = run.summary['awaited_sample_answers']
    assert awaited['feedback'] == run.summary['samples'] == len(ref_samples)
    assert 0 < awaited['feedforward'] < len(ref_samples) / 20, awaited
    assert awaited['feedforward'] + run.summary['skipped_sample_answers']['feedforward'] == len(
        ref_samples
    )
    assert graph.returns and graph.returns[0]['in_feedback_region'], (
        'the protocol should bring it back into the region'
    )
    assert all(code == 0 for code in run.returncodes.values()), run.returncodes


def test_two_lockstep_runs_are_identical(ros_env, tmp_path):
    runs = [
        run_graph(ros_env, tmp_path / str(i), kicks=[(0.5, -3.6)], duration=2.5) for i in range(2)
    ]
    first, second = (r.record for r in runs)
    assert len(first.truth) == 2500
    assert first.truth == second.truth  # bit-identical states and torques
    assert first.sample_list == second.sample_list
    assert [e.firing for e in first.fired] == [e.firing for e in second.fired]


# Sensor noise, latency (every sample 20 ms late, stamped with its instant), friction and a
# heavier pendulum than the controllers' model, seeded: the graph still equals the reference.
WORLD = {
    'seed': 3,
    'sensor_noise_angle': 0.002,
    'sensor_noise_rate': 0.02,
    'sensor_latency': 0.02,
    'friction': 0.01,
    'mass_ratio': 1.02,
}
# ...and every other effect: jitter (samples bunch up, several delivered at one tick),
# dropouts, actuator delay and gain, torque noise, the disturbance out of view.
EVERYTHING = {
    **WORLD,
    'sensor_jitter': 0.004,
    'sensor_dropout': 0.02,
    'actuator_delay': 0.003,
    'actuator_gain': 0.97,
    'torque_noise': 0.01,
    'disturbance_torque': 0.05,
}


@pytest.mark.parametrize(
    'kick, settings',
    [(3.0, WORLD), (-2.2, WORLD), (3.8, EVERYTHING)],
    ids=['kick+3-U4', 'kick-2.2-U2', 'kick+3.8-everything'],
)
def test_lockstep_graph_equals_the_reference_in_an_uncertain_world(
    kick, settings, ros_env, tmp_path
):
    from pendulum_ros.core.uncertainty import Uncertainty, uncertainty_from_yaml

    world = Uncertainty(**settings)
    extra = {f'uncertainty.{name}': value for name, value in settings.items()}
    run = run_graph(ros_env, tmp_path, kicks=[(0.5, kick)], duration=DURATION, plant_extra=extra)
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert run.summary['stale'] == []
    assert [uncertainty_from_yaml(text) for text in run.record.world] == [world]
    params = load_params(default_params_file())
    ref = simulate(
        params,
        load_table(CATCHING_TABLE),
        (np.pi, 0.0),
        DURATION,
        [Kick(0.5, kick)],
        uncertainty=world,
    )
    assert ref.firings, 'the case should fire a protocol'
    graph = graph_result(run)
    # The samples are the reference's, noise and all, each stamped with its instant.
    ref_samples = sorted(
        (m.t_ns, m.theta, m.omega) for m in delivered_samples(params, kick, world)
    )
    assert sorted(run.record.sample_list) == ref_samples
    if world.sensor_jitter:  # some ticks delivered several samples, handed over in order
        assert len(ref_samples) > ref.trajectory.visible.sum()
    assert_equivalent(graph, ref)
    assert graph.uncertainty == world
    assert all(code == 0 for code in run.returncodes.values()), run.returncodes


def delivered_samples(params, kick, world):
    """Return every sample the reference's plant delivers, in order (fed its torques)."""
    from pendulum_ros.core.plant import Plant

    ref = simulate(
        params,
        load_table(CATCHING_TABLE),
        (np.pi, 0.0),
        DURATION,
        [Kick(0.5, kick)],
        uncertainty=world,
    )
    plant = Plant(params, (np.pi, 0.0), [Kick(0.5, kick)], world)
    samples = []
    for torque in ref.trajectory.torque:
        plant.begin_tick()
        samples.extend(plant.delivered)
        plant.advance(float(torque))
    return samples


def test_lockstep_graph_equals_the_reference_when_burns_start_before_the_news(ros_env, tmp_path):
    """
    Check a burn whose start lies before the sample announcing it is delivered.

    Every protocol's t1 set to 0: the burn starts at the crossing, which the last
    sample in view predicts but reaches the controllers 20 ms late. The plant must
    wait for the switch the feedforward node answers on the clock at the tick.
    """
    import dataclasses

    from pendulum_ros.core.protocols import save_table
    from pendulum_ros.core.uncertainty import Uncertainty

    shipped = load_table(CATCHING_TABLE)
    table = dataclasses.replace(
        shipped, protocols=tuple(dataclasses.replace(p, t1=0.0) for p in shipped.protocols)
    )
    save_table(table, tmp_path / 'burn_at_crossing.yaml')
    world = {'seed': 1, 'sensor_latency': 0.02, 'sensor_noise_rate': 0.01}
    extra = {f'uncertainty.{name}': value for name, value in world.items()}
    run = run_graph(
        ros_env,
        tmp_path,
        kicks=[(0.5, 3.0)],
        duration=DURATION,
        table=tmp_path / 'burn_at_crossing.yaml',
        plant_extra=extra,
    )
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert run.summary['stale'] == []
    params = load_params(default_params_file())
    ref = simulate(
        params, table, (np.pi, 0.0), DURATION, [Kick(0.5, 3.0)], uncertainty=Uncertainty(**world)
    )
    late = [f for f in ref.firings if f.burns and f.burn_start_ns < f.crossing_time_ns + 20e6]
    assert late, 'some burn should start before its firing sample is delivered'
    assert_equivalent(graph_result(run), ref)
    # How late each burn starts: the node acts at the tick the plant delivered the sample.
    assert any(f.late_ns > 0 for f in ref.firings)
    assert [event.firing.late_ns for event in run.record.fired] == [f.late_ns for f in ref.firings]
