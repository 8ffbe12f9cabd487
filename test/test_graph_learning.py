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
The learner node in the live lockstep graph (plant, feedback, feedforward, learner processes).

* a session over a reduced range equals the in-process ``run_learning_session``
  trial for trial (same trials, same learned table), its table catches the whole
  range both ways, and the learner never subscribes to the ground truth;
* a forced over-bleeding trial is detected, recovered (out of view, on the
  learner's own wake-ups), and learning goes on -- again equal to in process;
* a learner killed with SIGKILL and restarted resumes from its file and finishes, also
  when killed out of view in the middle of an over-bleeding trip;
* a table update arriving during a burn takes effect only after it;
* on the true plant: under sensor noise, with the passage estimator and the filtered
  feedback set for all three controllers by one ``/**`` parameters file, and under
  20 ms sensor latency (the learner acts on each late sample as of the tick the plant
  delivered it at), a session equals the in-process session on the same world;
* a bad estimator value is refused at the learner's start in one line.
"""

from dataclasses import asdict
import json
import os
from pathlib import Path
import signal
import time

from graph_harness import CATCHING_TABLE, Recorder, run_graph, start, stop, TEST_DIR
from learning_strategies import OVERBLEED, OVERBLEED_STRATEGY
import numpy as np
from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table, table_to_yaml
from pendulum_ros.core.simulator import simulate_from_boundary
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_params_file
import yaml

PARAMS = load_params(default_params_file())
SOURCES = ['feedback', 'feedforward', 'learner']


def learner_env(env: dict) -> dict:
    """Return ``env`` with this folder on PYTHONPATH: the learner imports the test strategies."""
    path = os.pathsep.join(p for p in (str(TEST_DIR), env.get('PYTHONPATH')) if p)
    return {**env, 'PYTHONPATH': path}


def start_learner(env, log_dir: Path, learner: dict, params_file: Path | None = None):
    return start('learner', learner_env(env), log_dir, params_file, use_sim_time=True, **learner)


def start_graph(
    env,
    log_dir: Path,
    learner: dict,
    stale_timeout: float = 30.0,
    world: dict | None = None,
    params_file: Path | None = None,
) -> dict:
    """
    Start feedback, feedforward, learner and the lockstep plant.

    ``world``: the plant's uncertain world (``uncertainty.<field>``); ``params_file``: a
    parameters file given to the three controllers.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    uncertain = {f'uncertainty.{name}': value for name, value in (world or {}).items()}
    return {
        'feedback': start(
            'feedback',
            env,
            log_dir,
            params_file,
            use_sim_time=True,
            feedforward_timeout=stale_timeout,
        ),
        'feedforward': start('feedforward', env, log_dir, params_file, use_sim_time=True),
        'learner': start_learner(env, log_dir, learner, params_file),
        'plant': start(
            'plant',
            env,
            log_dir,
            clock_mode='lockstep',
            command_sources=SOURCES,
            stale_timeout=stale_timeout,
            **uncertain,
        ),
    }


def finish_graph(processes: dict, log_dir: Path, timeout: float = 120.0) -> dict:
    try:
        processes['learner'].wait(timeout=timeout)
    finally:
        codes = {name: stop(p) for name, p in processes.items()}
    logs = {name: (log_dir / f'{name}.log').read_text() for name in processes}
    lines = [line for line in logs['learner'].splitlines() if line.startswith('LEARNER_SUMMARY ')]
    return {
        'summary': json.loads(lines[-1].split(' ', 1)[1]) if lines else None,
        'logs': logs,
        'codes': codes,
    }


def stored_trials(path: Path) -> list[dict]:
    return json.loads(path.read_text())['trials']


def subscribers_of_ground_truth_and_learner_topics(timeout: float = 20.0):
    """Return who subscribes the ground truth and what the learner subscribes (live)."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('introspection', context=context)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            if 'learner' in names:
                learner_topics = {
                    t for t, _ in node.get_subscriber_names_and_types_by_node('learner', '/')
                }
                # Its sensor subscription is the last one the node's constructor makes.
                if '/joint_states' in learner_topics:
                    truth = {
                        info.node_name
                        for info in node.get_subscriptions_info_by_topic('/pendulum/ground_truth')
                    }
                    return truth, learner_topics
            time.sleep(0.05)
        raise AssertionError('the learner node never subscribed /joint_states')
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_lockstep_learning_session_equals_in_process_catches_its_range_never_reads_ground_truth(
    ros_env, tmp_path
):
    config = LearnerConfig(v_min=1.6, v_max=2.4, seed=1)
    state = tmp_path / 'learner.json'
    processes = start_graph(
        ros_env, tmp_path, {'v_min': 1.6, 'v_max': 2.4, 'seed': 1, 'state_file': str(state)}
    )
    truth_readers, learner_topics = subscribers_of_ground_truth_and_learner_topics()
    result = finish_graph(processes, tmp_path)
    assert result['summary'] is not None, result['logs']['learner'][-3000:]
    assert '/pendulum/ground_truth' not in learner_topics and 'learner' not in truth_readers
    assert '/joint_states' in learner_topics

    reference = run_learning_session(PARAMS, config)
    assert stored_trials(state) == [
        asdict(t) for t in reference.learner.trials
    ]  # trial for trial, bit for bit
    learned = load_table(tmp_path / 'learned_table.yaml')
    assert table_to_yaml(learned) == table_to_yaml(reference.learner.learned_table())
    assert result['summary'] == reference.learner.summary() and result['summary']['complete']
    # The learned table catches every speed of the range, both ways (reference simulator).
    for speed in np.arange(1.6, 2.4001, 0.05):
        for direction in (1, -1):
            outcome = simulate_from_boundary(PARAMS, learned, direction * max(speed, 0.01))
            assert outcome.caught, f'{direction * speed:+.2f} rad/s not caught'
    assert 'learned 1.60-2.40 rad/s in' in result['logs']['learner']
    assert result['codes']['learner'] == 0


def test_a_forced_over_bleeding_trial_is_detected_and_recovered_in_the_graph(ros_env, tmp_path):
    config = LearnerConfig(v_min=2.0, v_max=2.4, seed=1, strategy=OVERBLEED_STRATEGY)
    state = tmp_path / 'learner.json'
    processes = start_graph(
        ros_env,
        tmp_path,
        {
            'v_min': 2.0,
            'v_max': 2.4,
            'seed': 1,
            'state_file': str(state),
            'strategy': OVERBLEED_STRATEGY,
        },
    )
    result = finish_graph(processes, tmp_path)
    assert result['summary'] is not None, result['logs']['learner'][-3000:]
    trials = stored_trials(state)
    first = next(t for t in trials if t['tau'] == OVERBLEED[1])
    assert (
        first['stuck']
        and first['recovered']
        and not first['caught']
        and first['energy_back'] is None
    )
    assert any(
        t['index'] > first['index'] and t['purpose'] != 'free' and t['caught'] for t in trials
    )
    assert result['summary']['recovered'] == 1 and result['summary']['complete']
    # The recovery ran on the learner's announced wake-ups exactly as in process.
    reference = run_learning_session(PARAMS, config)
    assert trials == [asdict(t) for t in reference.learner.trials]


def test_a_killed_learner_resumes_from_its_file_without_repeating_a_stored_trial(
    ros_env, tmp_path
):
    state = tmp_path / 'learner.json'
    parameters = {'v_min': 1.6, 'v_max': 2.8, 'seed': 5, 'state_file': str(state)}
    processes = start_graph(ros_env, tmp_path, parameters)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and not (state.exists() and len(stored_trials(state)) >= 4):
        time.sleep(0.01)
    processes['learner'].send_signal(signal.SIGKILL)
    processes['learner'].wait()
    stored = stored_trials(state)
    assert len(stored) >= 4
    (tmp_path / 'learner.log').rename(tmp_path / 'learner-killed.log')
    processes['learner'] = start_learner(ros_env, tmp_path, parameters)
    result = finish_graph(processes, tmp_path)
    assert result['summary'] is not None, result['logs']['learner'][-3000:]
    assert f'resumed {len(stored)} trials' in result['logs']['learner']
    final = stored_trials(state)
    assert final[: len(stored)] == stored  # kept verbatim, nothing stored is redone
    assert [t['index'] for t in final] == list(range(len(final)))
    assert len(final) > len(stored) and result['summary']['complete']
    assert result['summary']['trips'] == len(final)


def test_a_learner_killed_out_of_view_mid_trip_is_restarted_and_goes_on_as_if_never_stopped(
    ros_env, tmp_path
):
    """
    Kill the learner out of view mid-trip: the restarted one goes on with the same trip.

    SIGKILL right after the over-bleeding trip left the window (the pendulum will not come
    back by itself), restart: the new learner takes the trip from its file, answers the tick
    the plant is still waiting at, recovers the pendulum, and the stored trials are those of
    the uninterrupted in-process session.
    """
    overbleed_tau = OVERBLEED[1]
    state = tmp_path / 'learner.json'
    parameters = {
        'v_min': 2.0,
        'v_max': 2.4,
        'seed': 1,
        'state_file': str(state),
        'strategy': OVERBLEED_STRATEGY,
    }
    processes = start_graph(ros_env, tmp_path, parameters)

    def trip_in_progress():
        try:
            trip = json.loads(state.read_text()).get('trip')
        except (OSError, ValueError):
            return None
        return trip if trip is not None and trip['firing']['tau'] == overbleed_tau else None

    deadline = time.monotonic() + 90
    while time.monotonic() < deadline and trip_in_progress() is None:
        time.sleep(0.005)
    processes['learner'].send_signal(signal.SIGKILL)
    processes['learner'].wait()
    kept = trip_in_progress()
    assert kept is not None, 'the learner never stored the over-bleeding trip'
    (tmp_path / 'learner.log').rename(tmp_path / 'learner-killed.log')
    processes['learner'] = start_learner(ros_env, tmp_path, parameters)
    result = finish_graph(processes, tmp_path)
    assert result['summary'] is not None, result['logs']['learner'][-3000:]
    assert 'and the trip out of view in progress' in result['logs']['learner']
    config = LearnerConfig(v_min=2.0, v_max=2.4, seed=1, strategy=OVERBLEED_STRATEGY)
    reference = run_learning_session(PARAMS, config)
    assert stored_trials(state) == [asdict(t) for t in reference.learner.trials]
    assert result['summary']['recovered'] == 1 and result['summary']['complete']
    assert result['codes']['plant'] == 0 and not json.loads(state.read_text())['trip']


def test_a_table_update_arriving_during_a_burn_takes_effect_only_after_the_burn(ros_env, tmp_path):
    """
    Apply a table update that arrives during a burn only from the next crossing on.

    Realtime graph: kick into U4 (t1 0.42 s, tau 0.2 s); halfway through its burn a
    table with U4's tau doubled arrives on /pendulum/protocol_table. The burn in force
    keeps its 0.2 s; the next crossing (a second kick) fires the new 0.4 s.
    """
    from pendulum_ros.core import topics
    from pendulum_ros.nodes import qos
    from std_msgs.msg import String

    table = load_table(CATCHING_TABLE)
    longer = table_to_yaml(table).replace(
        '{name: U4, v_min: 3.0, v_max: 3.4, t1: 0.42, tau: 0.2}',
        '{name: U4, v_min: 3.0, v_max: 3.4, t1: 0.42, tau: 0.4}',
    )
    assert longer != table_to_yaml(table)
    published = {}

    def during(processes, recorder: Recorder):
        publisher = recorder.node.create_publisher(String, topics.TABLE_TOPIC, qos.TABLE_QOS)
        deadline = time.monotonic() + 30
        # Wait for the firing, then for the plant's own stamps to pass the burn's middle:
        # judged by events, not by the wall clock (a loaded machine lets sim time lag it).
        while not recorder.record.fired and time.monotonic() < deadline:
            time.sleep(0.001)
        firing = recorder.record.fired[0].firing
        middle = (firing.burn_start_ns + firing.burn_end_ns) // 2
        while (
            not recorder.record.truth or recorder.record.truth[-1][0] < middle
        ) and time.monotonic() < deadline:
            time.sleep(0.0005)
        published['ns'] = recorder.record.truth[-1][0]
        publisher.publish(String(data=longer))

    run = run_graph(
        ros_env,
        tmp_path,
        mode='realtime',
        kicks=[(0.5, 3.0), (4.0, -3.1)],
        duration=5.5,
        during=during,
    )
    first = run.record.fired[0].firing
    assert (first.protocol_name, first.tau) == ('U4', 0.2) and first.burn_start_ns < published[
        'ns'
    ] < first.burn_end_ns
    assert any('table accepted from /pendulum/protocol_table' in e for e in run.record.events)
    # Applied torque (ground truth) during the first trip: the 0.2 s burn, not 0.4 s
    # (realtime: a switch may reach the plant a few ticks late on a loaded machine,
    # docs/graph.md; the measured figure is in bench_realtime).
    # (Out of view only: the window ends 0.2 s after the planned burn, long before the return.)
    burn_torque = -3.0 * first.direction
    burnt = [
        t
        for t, _, _, u in run.record.truth
        if first.crossing_time_ns <= t < first.burn_end_ns + 200_000_000 and u == burn_torque
    ]
    assert abs(len(burnt) - 200) <= 10, len(burnt)
    assert burnt[-1] < first.burn_end_ns + 20_000_000
    # Every later crossing fires from the new table (the second kick's is U4 with 0.4 s in the
    # reference; realtime jitter may add a pass first, so judge each by the new table).
    from pendulum_ros.core.protocols import table_from_dict
    import yaml

    new_table = table_from_dict(yaml.safe_load(longer))
    later = [event.firing for event in run.record.fired[1:]]
    assert later and all(f.tau == new_table[new_table.lookup(f.boundary_speed)].tau for f in later)


def assert_graph_session_is_the_in_process_one(
    result: dict, state: Path, log_dir: Path, reference
) -> None:
    """Check trials (bit for bit), learned table and summary against the in-process session."""
    assert result['summary'] is not None, result['logs']['learner'][-3000:]
    assert stored_trials(state) == [asdict(t) for t in reference.learner.trials]
    learned = load_table(log_dir / 'learned_table.yaml')
    assert table_to_yaml(learned) == table_to_yaml(reference.learner.learned_table())
    assert result['summary'] == reference.learner.summary() and result['summary']['complete']
    assert result['codes']['learner'] == 0 and result['codes']['plant'] == 0, result['codes']


# A world the in-process session learns 2.4-2.8 rad/s on in 6 trials, about 40 s (sim).
def run_estimated_graph(env, log_dir: Path, learner: dict, world: dict, estimator: dict):
    """Run a learning graph on ``world``, one ``/**`` file of ``estimator`` for the three."""
    params_file = log_dir / 'estimator.yaml'
    params_file.write_text(yaml.safe_dump({'/**': {'ros__parameters': estimator}}))
    state = log_dir / 'learner.json'
    processes = start_graph(
        env, log_dir, {**learner, 'state_file': str(state)}, world=world, params_file=params_file
    )
    return finish_graph(processes, log_dir), state


NOISY_WORLD = {'seed': 1, 'sensor_noise_angle': 0.01, 'sensor_noise_rate': 0.1}


def test_under_sensor_noise_with_the_passage_estimator_the_graph_session_equals_in_process(
    ros_env, tmp_path
):
    """
    Learn on a noisy sensor: every controller on the passage estimator, as in process.

    One ``/**`` parameters file sets the estimator of feedback, feedforward and learner
    (its mirror of the trigger), with the bias test, as the benchmark's noisy sessions; the
    learner is for a noisy sensor (``noisy_sensor``: its margins differ from
    ``true_plant``'s, so an equal session shows the node took it).
    """
    world = Uncertainty(**NOISY_WORLD)
    settings = EstimatorSettings.believing(
        world, estimator='passage', feedback_filter=True, bias_gate=5.0
    )
    estimator = {
        'estimator': 'passage',
        'estimator_noise_angle': settings.noise_angle,
        'estimator_noise_rate': settings.noise_rate,
        'estimator_bias_gate': 5.0,
        'feedback_filter': True,
    }
    learner = {'v_min': 2.4, 'v_max': 2.8, 'seed': 1, 'noisy_sensor': True}
    config = LearnerConfig.for_noisy_sensor(v_min=2.4, v_max=2.8, seed=1)
    reference = run_learning_session(
        PARAMS, config, max_sim_time=600.0, uncertainty=world, settings=settings
    )
    result, state = run_estimated_graph(ros_env, tmp_path, learner, NOISY_WORLD, estimator)
    for node in ('feedback', 'feedforward', 'learner'):
        assert 'estimator passage' in result['logs'][node], result['logs'][node][-2000:]
        assert 'restarts on a bias of 5 sigma' in result['logs'][node]
    assert 'no feedforward answer' not in result['logs']['feedback']  # every answer came
    assert 'feedback filtered' in result['logs']['learner']
    assert_graph_session_is_the_in_process_one(result, state, tmp_path, reference)


# Every sample 20 ms late; the in-process session learns 2.8-3.2 rad/s in 6 trials, 22 s (sim).
LATE_WORLD = {'seed': 2, 'sensor_latency': 0.02}


def test_under_sensor_latency_the_graph_session_equals_in_process(ros_env, tmp_path):
    """
    Learn on samples 20 ms late: every controller acts on each as of the tick it arrived at.

    The in-process session passes the learner and the controllers the tick a sample is
    delivered at; the nodes are told it by the lockstep plant (the sample's
    ``header.frame_id``). The feedback acts on the sample carried to that tick
    (``feedback_predict``, one ``/**`` file for the three), as on the true plant.
    """
    learner = {'v_min': 2.8, 'v_max': 3.2, 'seed': 2, 'true_plant': True}
    estimator = {'feedback_predict': True}
    result, state = run_estimated_graph(ros_env, tmp_path, learner, LATE_WORLD, estimator)
    for node in ('feedback', 'learner'):
        assert 'feedback carried to now' in result['logs'][node], result['logs'][node][-2000:]
    config = LearnerConfig.for_true_plant(v_min=2.8, v_max=3.2, seed=2)
    reference = run_learning_session(
        PARAMS,
        config,
        max_sim_time=600.0,
        uncertainty=Uncertainty(**LATE_WORLD),
        settings=EstimatorSettings(feedback_predict=True),
    )
    assert_graph_session_is_the_in_process_one(result, state, tmp_path, reference)
