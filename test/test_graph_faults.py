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

"""Realtime, sensor denial and faults of the node graph (real processes over DDS)."""

import json
import math
from pathlib import Path
import signal
import subprocess
import time

from graph_harness import CATCHING_TABLE, graph_result, Recorder, run_graph, start, stop
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
CONTROL_LOOP_NODES = {'plant', 'feedback', 'feedforward'}


def test_realtime_graph_catches_the_kick_lockstep_catches(ros_env, tmp_path):
    run = run_graph(ros_env, tmp_path, mode='realtime', kicks=[(0.5, 3.0)], duration=3.0)
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    result = graph_result(run)
    assert [f.protocol_name for f in result.firings] == ['U4']
    assert result.returns and result.returns[0]['in_feedback_region'], result.returns
    switches = run.summary['switches']
    assert {s['kind'] for s in switches} == {'onset', 'end'}
    # Each switch took effect either as announced ahead or on its answer (core.timing);
    # the burn ends 2 s before the run does, so every answer has arrived by then.
    assert all(s['via'] in {'announced', 'answer'} for s in switches), switches
    assert all(s['source'] == 'feedforward' for s in switches), switches
    assert all(
        s['arrival_error_us'] is not None and math.isfinite(s['arrival_error_us'])
        for s in switches
    ), switches
    # The timing error is a reported figure (bench/bench_realtime.py), not asserted.
    print('realtime switches:', switches, 'step period:', run.summary.get('step_period_us'))


def test_no_control_loop_node_reads_ground_truth_and_no_sample_leaves_the_window(
    ros_env, tmp_path
):
    seen = {}

    def inspect_graph(processes, recorder: Recorder):
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len(recorder.record.truth) < 100:
            time.sleep(0.05)
        node = recorder.node
        while time.monotonic() < deadline:  # the graph cache fills in asynchronously
            seen['truth_readers'] = {
                i.node_name for i in node.get_subscriptions_info_by_topic('/pendulum/ground_truth')
            }
            seen['sensor_readers'] = {
                i.node_name for i in node.get_subscriptions_info_by_topic('/joint_states')
            }
            seen['nodes'] = set(node.get_node_names())
            if (
                CONTROL_LOOP_NODES <= seen['nodes']
                and {'feedback', 'feedforward'} <= seen['sensor_readers']
            ):
                break
            time.sleep(0.05)

    run = run_graph(ros_env, tmp_path, kicks=[(0.5, 3.0)], duration=2.5, during=inspect_graph)
    assert CONTROL_LOOP_NODES <= seen['nodes']
    assert seen['truth_readers'] == {'test_recorder'}
    assert {'feedback', 'feedforward'} <= seen['sensor_readers']
    # A sample exists exactly at the ticks where the pendulum is visible, and only there.
    visible_ticks = {
        t for t, theta, _, _ in run.record.truth if abs((theta % (2 * math.pi)) - math.pi) <= 0.3
    }
    assert set(run.record.samples) == visible_ticks
    assert all(abs(theta - math.pi) <= 0.3 for _, theta, _ in run.record.sample_list)
    assert len(visible_ticks) < len(run.record.truth)  # it did go out of view


FILTERED = {  # the feedback's filter models the feedforward's burns from its answers
    'estimator': 'passage',
    'estimator_noise_angle': 0.005,
    'estimator_noise_rate': 0.05,
    'feedback_filter': True,
}


@pytest.mark.parametrize('controllers', [{}, FILTERED], ids=['raw', 'filtered'])
def test_killing_feedforward_mid_run_leaves_plant_and_feedback_running(
    controllers, ros_env, tmp_path
):
    """
    Kill the feedforward node at its first firing: the plant and the feedback go on.

    With the filter the feedback waits, in lockstep, for the feedforward's answer the
    plant waited for; given up as long after the sample as the plant gives up on it
    (``feedforward_timeout`` = ``stale_timeout``), the feedback is not late itself.
    """

    def kill_at_first_firing(processes, recorder):
        deadline = time.monotonic() + 60
        while not recorder.record.fired and time.monotonic() < deadline:
            time.sleep(0.005)
        processes['feedforward'].kill()

    # 3 s: after the catch the run goes on tick by tick in view (a second of wall time),
    # so the kill lands mid-run even if the event reaches this process late.
    run = run_graph(
        ros_env,
        tmp_path,
        kicks=[(0.5, 3.0)],
        duration=3.0,
        during=kill_at_first_firing,
        plant_extra={'stale_timeout': 1.0},
        controller_extra=controllers,
        feedback_extra={'feedforward_timeout': 1.0} if controllers else None,
    )
    assert run.summary.get('ticks') == 3000, run.logs['plant'][-2000:]
    assert {s['source'] for s in run.summary['stale']} == {'feedforward'}, run.summary['stale']
    assert "command source 'feedforward' is stale" in run.logs['plant']
    if controllers:  # it waited for the dead node's answer, and said when it gave up
        assert 'going on without it' in run.logs['feedback'], run.logs['feedback'][-2000:]
    assert run.returncodes['feedback'] == 0  # alive until the harness stopped it, then clean
    assert run.returncodes['plant'] == 0
    assert len(run.record.truth) == 3000


def test_a_feedforward_node_restarted_mid_run_is_taken_back_without_stalling_the_plant(
    ros_env, tmp_path
):
    """
    Take back a restarted feedforward node without stalling the plant.

    Lockstep: once the first kick is caught and the pendulum rests upright (in view, far
    from the edge), SIGKILL the feedforward node; once the plant has declared it stale,
    start a new one. The plant takes it back at its first answer and never waits for it
    again on a sample it does not answer (it answers only the samples it owes, and its
    first answer already says so); a second kick, given once it is back, fires it.
    """
    from pendulum_ros.core import topics
    from pendulum_ros.nodes import qos
    from std_msgs.msg import Float64

    def plant_log():
        return (tmp_path / 'plant.log').read_text()

    def wait_until(condition, timeout=60.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not condition():
            time.sleep(0.005)
        assert condition(), plant_log()[-2000:]

    def kill_restart_and_kick(processes, recorder):
        kick = recorder.node.create_publisher(Float64, topics.KICK_TOPIC, qos.KICK_QOS)
        wait_until(lambda: recorder.record.fired and len(recorder.record.truth) > 4000)
        processes['feedforward'].kill()
        processes['feedforward'].wait()
        (tmp_path / 'feedforward.log').rename(tmp_path / 'feedforward-killed.log')
        wait_until(lambda: "command source 'feedforward' is stale" in plant_log())
        processes['feedforward'] = start(
            'feedforward',
            ros_env,
            tmp_path,
            use_sim_time=True,
            table_file=str(CATCHING_TABLE),
            wait_for_recorders=1,
        )
        wait_until(lambda: "command source 'feedforward' answers again" in plant_log())
        kick.publish(Float64(data=-3.0))

    # Long enough for a slow machine: the plant runs on while the new node starts.
    run = run_graph(
        ros_env,
        tmp_path,
        kicks=[(0.5, 3.0)],
        duration=30.0,
        during=kill_restart_and_kick,
        plant_extra={'stale_timeout': 1.0},
    )
    assert run.summary.get('ticks') == 30000, run.logs['plant'][-2000:]
    stale = [s for s in run.summary['stale'] if s['source'] == 'feedforward']
    assert len(stale) == 1, stale  # the kill, and nothing after the restart
    assert [e.firing.protocol_name for e in run.record.fired] == [
        'U4',
        'U4',
    ]  # the second from the new node
    assert run.record.fired[1].sample_ns > stale[0]['t'] * 1e9
    assert run.returncodes['feedforward'] == 0 and run.returncodes['plant'] == 0


def set_parameter(node, target: str, name: str, value):
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter

    client = node.create_client(SetParameters, f'/{target}/set_parameters')
    assert client.wait_for_service(timeout_sec=30)
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    # A reply can be lost when the call follows discovery closely (the client's reply
    # reader not matched yet): send again every 5 s until one arrives.
    deadline = time.monotonic() + 30
    future = client.call_async(request)
    while not future.done() and time.monotonic() < deadline:
        resend = time.monotonic() + 5
        while not future.done() and time.monotonic() < min(resend, deadline):
            time.sleep(0.02)
        if not future.done():
            future = client.call_async(request)
    node.destroy_client(client)
    return future.result().results[0]


def test_bad_parameter_and_bad_table_are_refused_and_the_old_table_kept(ros_env, tmp_path):
    from pendulum_ros.core import topics
    from pendulum_ros.nodes import qos
    from std_msgs.msg import String

    bad = tmp_path / 'bad.yaml'
    bad.write_text(
        (CATCHING_TABLE.read_text()).replace('t1: 0.42, tau: 0.2}', 't1: -0.42, tau: 0.2}')
    )
    recorder = Recorder(with_ground_truth=False)
    feedforward = start('feedforward', ros_env, tmp_path, table_file=str(CATCHING_TABLE))
    plant = start(
        'plant', ros_env, tmp_path, clock_mode='realtime'
    )  # waits for feedback: only serves parameters
    try:
        result = set_parameter(recorder.node, 'feedforward', 'table_file', str(bad))
        assert not result.successful and "'t1'" in result.reason and 'row 4' in result.reason
        result = set_parameter(recorder.node, 'plant', 'stale_timeout', -1.0)
        assert not result.successful
        result = set_parameter(recorder.node, 'plant', 'mass', 2.0)
        assert not result.successful  # physics is read-only while running
        publisher = recorder.node.create_publisher(String, topics.TABLE_TOPIC, qos.TABLE_QOS)
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        publisher.publish(
            String(data='protocols: [{name: U0, v_min: 1.0, v_max: 0.5, t1: 0, tau: 0}]')
        )
        # Wait for *this* refusal (the table_file one above is refused too): the topic keeps
        # only its latest table, so publishing the good one early would replace the bad one.
        while (
            not any('table refused' in e and "'v_max'" in e for e in recorder.record.events)
            and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        publisher.publish(String(data=CATCHING_TABLE.read_text()))
        while (
            not any('table accepted' in e for e in recorder.record.events)
            and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        assert feedforward.poll() is None and plant.poll() is None  # both still running
    finally:
        codes = [stop(feedforward), stop(plant, signal.SIGTERM)]
        recorder.close()
    refused = [e for e in recorder.record.events if 'refused' in e]
    assert any("'v_max'" in e for e in refused), recorder.record.events
    assert any('accepted' in e for e in recorder.record.events)
    log = (tmp_path / 'feedforward.log').read_text()
    assert 'table refused' in log and 'keeping the old one' in log
    assert codes == [0, 0]


def session_processes(session_id: int) -> list[str]:
    out = subprocess.run(['ps', '-eo', 'pid=,sid=,args='], capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if int(line.split()[1]) == session_id]


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_interrupted_start_script_leaves_no_process_behind(sig, ros_env, tmp_path):
    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path)}
    script = subprocess.Popen(
        [
            str(ROOT / 'scripts' / 'start.sh'),
            '--duration',
            '30',
            '--record-dir',
            str(tmp_path / 'runs'),
            '--name',
            'cut',
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        # As from a terminal: a suite started from a background job (POSIX: a non-
        # interactive shell's asynchronous commands ignore SIGINT) passes SIGINT on
        # ignored, and bash cannot trap a signal that was ignored when it started.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    lines = []
    for line in script.stdout:  # until the run is under way
        lines.append(line)
        if 'kick' in line and line.strip().startswith('t ='):
            break
    assert len(session_processes(script.pid)) >= 6, (
        lines
    )  # the script, its four nodes and the recorder
    script.send_signal(sig)
    output = script.communicate(timeout=30)[0]
    assert script.returncode in (130, 143)
    time.sleep(0.5)
    assert session_processes(script.pid) == [], output
    assert 'Traceback' not in output
    # The recorder was stopped cleanly: a finished bag with what the graph published so far.
    from pendulum_ros.recording.run import load_run

    folder = tmp_path / 'runs' / 'cut'
    assert (folder / 'metadata.yaml').exists(), output
    assert f'start: recorded to {folder}/cut_0.mcap' in output
    assert f'pendulum-ros inspect {folder}' in output
    run = load_run(folder)
    assert run.mcap.recovery.complete
    assert len(run.truth_ns) > 0 and np.array_equal(
        run.truth_ns - run.truth_ns[0], np.arange(len(run.truth_ns)) * 1_000_000
    )
    assert len(run.kicks) == 1  # the kick line was printed: its message is in the file


def test_start_script_records_by_default_and_not_with_no_record(ros_env, tmp_path):
    from pendulum_ros.recording.run import load_run

    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path)}
    start_sh = [
        str(ROOT / 'scripts' / 'start.sh'),
        '--duration',
        '2',
        '--record-dir',
        str(tmp_path / 'runs'),
    ]
    done = subprocess.run(
        start_sh + ['--name', 'whole'], env=env, capture_output=True, text=True, timeout=180
    )
    assert done.returncode == 0, done.stdout + done.stderr
    plant = json.loads(
        next(line for line in done.stdout.splitlines() if line.startswith('plant: '))[7:]
    )
    run = load_run(tmp_path / 'runs' / 'whole')
    assert run.mcap.recovery.complete
    assert len(run.truth_ns) == plant['ticks'] == 2000 and len(run.sample_ns) == plant['samples']
    assert len(run.recorded_firings()) == 1 and len(run.kicks) == 1
    # ... and start.sh counted them against the plant's summary itself
    assert 'start: the recording holds every ground-truth message and sample the plant' in (
        done.stdout
    )
    assert done.stdout.rstrip().splitlines()[-2].startswith('  pendulum-ros plot ')
    again = subprocess.run(
        start_sh + ['--name', 'whole'], env=env, capture_output=True, text=True, timeout=60
    )
    assert again.returncode == 2 and 'exists already' in again.stderr
    off = subprocess.run(
        start_sh + ['--no-record', '--name', 'none'],
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert off.returncode == 0, off.stdout + off.stderr
    assert not (tmp_path / 'runs' / 'none').exists() and 'recorded to' not in off.stdout


def test_realtime_plant_zeroes_the_command_of_a_feedforward_node_that_died(ros_env, tmp_path):
    """
    Zero the command of a dead realtime source: the liveliness lease tells the plant.

    Realtime: the plant never waits, so a dead source would hold its last command (or
    its announced burn) forever; the command topics' liveliness lease tells the plant.
    """
    from pendulum_ros.core.topics import KICK_TOPIC
    from pendulum_ros.nodes.qos import KICK_QOS
    from std_msgs.msg import Float64

    killed_at = []
    kicked = []
    stale_line = "command source 'feedforward' is stale: its command publisher lost liveliness"

    def kill_then_kick_once_noticed(processes, recorder):
        deadline = time.monotonic() + 60
        while not recorder.record.fired and time.monotonic() < deadline:
            time.sleep(0.002)
        processes['feedforward'].kill()  # SIGKILL: no goodbye on the wire
        killed_at.append(time.time_ns())  # system time, the realtime plant's ROS time
        # The plant may still hold the dead node's announced burn, and that burn may catch
        # the pendulum before the lease runs out. So the out-of-view stretch this test
        # judges is made after the plant said so: a run-time kick, sent once its log has
        # the line, with the feedforward node dead (however loaded the machine).
        kicker = recorder.node.create_publisher(Float64, KICK_TOPIC, KICK_QOS)
        log = tmp_path / 'plant.log'
        while time.monotonic() < deadline and processes['plant'].poll() is None:
            if stale_line in log.read_text() and kicker.get_subscription_count() > 0:
                kicker.publish(Float64(data=3.0))
                kicked.append(time.time_ns())
                return
            time.sleep(0.02)

    # kick 3 rad/s: U4 fires at ~0.6 s and burns from ~1.02 s for 0.2 s.
    run = run_graph(
        ros_env,
        tmp_path,
        mode='realtime',
        kicks=[(0.5, 3.0)],
        duration=8.0,
        during=kill_then_kick_once_noticed,
    )
    assert run.summary.get('ticks') == 8000, run.logs['plant'][-2000:]
    stale = [s for s in run.summary['stale'] if s['source'] == 'feedforward']
    assert stale and stale[0]['reason'] == 'liveliness lost', run.summary['stale']
    assert stale_line in run.logs['plant']
    assert kicked, 'the run ended before the plant said the feedforward node was stale'
    # Noticed after the kill, on the plant's clock; how soon after is a timing figure (the
    # lease, COMMAND_LEASE_S, plus the machine's load), not asserted. That it was noticed
    # during the run shows below: zero torque out of view from then on.
    kill_t = (killed_at[0] - run.summary['origin_ns']) * 1e-9
    assert kill_t < stale[0]['t'], (kill_t, stale)
    # From then on nothing but feedback acts, silent out of view: zero torque there.
    after = stale[0]['t'] * 1e9 + 5e6
    out_of_view = [
        torque
        for t, theta, _, torque in run.record.truth
        if t - run.summary['origin_ns'] > after and abs((theta % (2 * math.pi)) - math.pi) > 0.3
    ]
    assert out_of_view and all(torque == 0.0 for torque in out_of_view), (
        stale[0]['t'],
        (kicked[0] - run.summary['origin_ns']) * 1e-9,
        len(run.record.truth),
    )
    assert run.returncodes['plant'] == 0 and run.returncodes['feedback'] == 0
