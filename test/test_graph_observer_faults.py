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
Faults around the control loop (real processes over DDS): none may disturb the run.

A recorder killed mid-run (SIGKILL: no goodbye on the wire), a second plant in the
domain, the script that started the nodes killed, kicks out of range.
"""

import math
from pathlib import Path
import signal
import subprocess
import time

from graph_harness import CATCHING_TABLE, EXECUTABLES, graph_result, run_graph, start, stop
import numpy as np
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.paths import default_params_file

ROOT = Path(__file__).resolve().parent.parent
TICKS_PER_S = 1000


def cpu_seconds(pid: int) -> float:
    """Return the user + system CPU time a process used so far, s (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / 100.0  # utime, stime in clock ticks


def wait_until(condition, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert condition()


def start_recorder(env: dict, tmp_path: Path, sim: bool) -> subprocess.Popen:
    """Start a real recorder node, with the typed topics start.sh gives it."""
    topics = [
        '/joint_states:sensor_msgs/msg/JointState',
        '/pendulum/ground_truth:sensor_msgs/msg/JointState',
        '/pendulum/command/feedback:trajectory_msgs/msg/JointTrajectory',
        '/pendulum/command/feedforward:trajectory_msgs/msg/JointTrajectory',
    ]
    return start(
        'recorder',
        env,
        tmp_path,
        use_sim_time=sim,
        output=str(tmp_path / 'bag'),
        topics='[' + ','.join(f"'{t}'" for t in topics) + ']',
    )


def test_a_recorder_killed_mid_run_leaves_the_lockstep_run_equal_to_the_reference(
    ros_env, tmp_path
):
    recorder = start_recorder(ros_env, tmp_path, sim=True)

    def kill_recorder(processes, harness):
        wait_until(lambda: len(harness.record.truth) > 1200)  # after the firing, mid-burn
        recorder.kill()

    try:
        # wait_for_recorders 2: the harness's recorder and the real one
        run = run_graph(
            ros_env,
            tmp_path,
            kicks=[(0.5, 3.0)],
            duration=3.0,
            during=kill_recorder,
            plant_extra={'wait_for_recorders': 2},
        )
    finally:
        stop(recorder)
    assert recorder.returncode == -signal.SIGKILL
    assert run.summary.get('ticks') == 3000 and run.summary['stale'] == [], run.summary
    graph = graph_result(run)
    params = load_params(default_params_file())
    ref = simulate(params, load_table(CATCHING_TABLE), (np.pi, 0.0), 3.0, [Kick(0.5, 3.0)])
    np.testing.assert_array_equal(graph.trajectory.torque, ref.trajectory.torque)
    assert np.max(np.abs(graph.trajectory.theta - ref.trajectory.theta)) <= 1e-9
    assert graph.firings == ref.firings and graph.caught == ref.caught is True


def test_a_recorder_killed_mid_run_costs_the_realtime_plant_nothing_once_its_lease_ends(
    ros_env, tmp_path
):
    """
    Kill the recorder of a realtime run and compare the plant's CPU per tick before and after.

    A reliable reader that dies without a goodbye stays matched until its participant's
    lease ends, and every writer it read from pays for its growing backlog on each sample
    (Fast DDS's 20 s lease: 4-7 times the CPU per publish, and the realtime plant fell
    behind its ticks and lost the pendulum). With config/fastdds.xml's 2 s lease, from
    2.5 s after the kill on the plant's CPU per tick is what it was before (margin 1.6x,
    CPU time, not wall time, so the machine's load does not enter), and the catch holds.
    """
    recorder = start_recorder(ros_env, tmp_path, sim=False)
    cpu = {}

    def at_tick(harness, tick: int, name: str, plant_pid: int) -> None:
        wait_until(lambda: len(harness.record.truth) >= tick, timeout=60)
        cpu[name] = cpu_seconds(plant_pid)

    def kill_recorder(processes, harness):
        pid = processes['plant'].pid
        at_tick(harness, 2000, 'before_start', pid)  # caught by 1.9 s, upright in view
        at_tick(harness, 3500, 'before_end', pid)
        recorder.kill()
        cpu['killed_tick'] = len(harness.record.truth)
        at_tick(harness, 6000, 'after_start', pid)  # 2.5 s after the kill: its lease is over
        at_tick(harness, 7500, 'after_end', pid)

    try:
        run = run_graph(
            ros_env,
            tmp_path,
            mode='realtime',
            kicks=[(0.5, 3.0)],
            duration=8.0,
            during=kill_recorder,
            plant_extra={'wait_for_recorders': 2},
        )
    finally:
        stop(recorder)
    assert recorder.returncode == -signal.SIGKILL
    assert run.summary.get('ticks') == 8000, run.logs['plant'][-2000:]
    before = cpu['before_end'] - cpu['before_start']
    after = cpu['after_end'] - cpu['after_start']
    print(f'plant CPU per 1500 ticks: {before:.3f} s before the kill, {after:.3f} s after')
    assert after <= 1.6 * before + 0.05, (before, after)
    # The catch is unchanged: the first firing is the reference's, it brings the pendulum
    # back into the feedback region, and it stays in view from the kill to 3 s after it
    # (a realtime run on a loaded machine may still lose it later, for its own reasons).
    result = graph_result(run)
    assert result.firings and result.firings[0].protocol_name == 'U4', result.firings
    assert result.returns and result.returns[0]['in_feedback_region']
    origin = run.summary['origin_ns']
    kill_ns = origin + cpu['killed_tick'] * 1_000_000
    in_window = [
        abs((theta % (2 * math.pi)) - math.pi) <= 0.3
        for t, theta, _, _ in run.record.truth
        if kill_ns <= t <= kill_ns + 3_000_000_000
    ]
    assert len(in_window) > 2500 and all(in_window), sum(in_window)


def test_a_plant_refuses_to_run_beside_another_plant_in_its_domain(ros_env, tmp_path):
    # Realtime, no controllers: each waits for its sources, in the same domain.
    plants = []
    for name in ('first', 'second'):
        (tmp_path / name).mkdir()
        plants.append(start('plant', ros_env, tmp_path / name, clock_mode='realtime'))
    try:  # the one that sees the other first refuses; then the other is alone
        wait_until(lambda: any(p.poll() is not None for p in plants), timeout=30)
    finally:
        codes = [stop(p, signal.SIGTERM) for p in plants]
    logs = [(tmp_path / name / 'plant.log').read_text() for name in ('first', 'second')]
    refused = [log for code, log in zip(codes, logs) if code == 2]
    assert len(refused) >= 1, (codes, logs)
    errors = [line for line in refused[0].splitlines() if 'error' in line]
    assert len(errors) == 1 and errors[0].startswith('plant: error: another plant publishes')
    assert f'ROS_DOMAIN_ID={ros_env["ROS_DOMAIN_ID"]}' in errors[0]
    assert 'PLANT_SUMMARY' not in refused[0] and 'Traceback' not in refused[0]


def test_a_second_source_of_a_command_topic_is_refused_before_the_run(ros_env, tmp_path):
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    feedbacks = [start('feedback', ros_env, tmp_path / name, use_sim_time=True) for name in 'ab']
    try:
        done = subprocess.run(
            [str(EXECUTABLES / 'plant'), '--ros-args', '-p', 'duration:=1.0'],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        for process in feedbacks:
            stop(process)
    assert done.returncode == 2, done.stdout[-2000:] + done.stderr
    errors = [line for line in done.stderr.splitlines() if 'error' in line]  # not the INFO log
    assert len(errors) == 1 and errors[0].startswith('plant: error: '), done.stderr
    assert "command source 'feedback' has 2 writers" in errors[0]
    assert 'PLANT_SUMMARY' not in done.stdout and 'Traceback' not in done.stderr


def session_processes(session_id: int) -> list[str]:
    out = subprocess.run(
        ['ps', '-ww', '-eo', 'pid=,sid=,args='], capture_output=True, text=True
    ).stdout
    return [line for line in out.splitlines() if int(line.split()[1]) == session_id]


def test_sigkill_of_the_start_script_leaves_no_node_behind(ros_env, tmp_path):
    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path)}
    script = subprocess.Popen(
        [
            str(ROOT / 'scripts' / 'start.sh'),
            '--duration',
            '60',
            '--record-dir',
            str(tmp_path / 'runs'),
            '--name',
            'orphans',
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    lines = []
    for line in script.stdout:  # until the run is under way
        lines.append(line)
        if 'kick' in line and line.strip().startswith('t ='):
            break
    nodes = [p for p in session_processes(script.pid) if '/lib/pendulum_ros/' in p]
    assert len(nodes) >= 5, lines  # plant, feedback, feedforward, monitor, recorder (markers)
    script.kill()  # SIGKILL: the script cannot stop anything itself
    script.wait(timeout=10)
    deadline = time.monotonic() + 20  # SIGTERM from the kernel; the recorder drains < 4 s
    while session_processes(script.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert session_processes(script.pid) == [], nodes
    # The recorder was stopped by SIGTERM, not killed: its bag is closed and complete.
    from pendulum_ros.recording.run import load_run

    assert load_run(tmp_path / 'runs' / 'orphans').mcap.recovery.complete


def test_kicks_out_of_range_are_refused_in_one_line_and_the_plant_runs_on(ros_env, tmp_path):
    from pendulum_ros.core import topics
    from pendulum_ros.nodes import qos
    from std_msgs.msg import Float64

    bad = [1e308, -1e9, 50.5, float('nan'), float('inf')]

    def kick_hard(processes, harness):
        publisher = harness.node.create_publisher(Float64, topics.KICK_TOPIC, qos.KICK_QOS)
        wait_until(lambda: publisher.get_subscription_count() >= 1 and harness.record.truth)
        log = tmp_path / 'plant.log'
        for size in bad:
            publisher.publish(Float64(data=size))
        wait_until(lambda: log.read_text().count('refused kick') == len(bad), timeout=30)
        for size in [40.0, 40.0, 40.0]:  # 3 x 40 rad/s: the third would pass 100 rad/s
            publisher.publish(Float64(data=size))
            time.sleep(0.05)

    run = run_graph(ros_env, tmp_path, mode='realtime', kicks=[], duration=4.0, during=kick_hard)
    log = run.logs['plant']
    assert run.summary.get('ticks') == 4000 and run.returncodes['plant'] == 0, log[-2000:]
    refused = [line for line in log.splitlines() if 'refused kick' in line]
    assert len(refused) == len(bad) + 1, refused
    assert all('outside [-50, 50] rad/s' in line for line in refused[: len(bad)])
    assert 'beyond [-100, 100] rad/s' in refused[-1]
    assert [k['delta_omega'] for k in run.summary['kicks']] == [40.0, 40.0]
    final = run.summary['final_state']
    assert math.isfinite(final['theta']) and math.isfinite(final['omega'])
    assert all(math.isfinite(v) for _, theta, omega, _ in run.record.truth for v in (theta, omega))


def test_a_kick_size_parameter_out_of_range_is_one_line_and_exit_2(ros_env, tmp_path):
    plant = EXECUTABLES / 'plant'
    for sizes, needle in (('[60.0]', "'kick_sizes'[0] = 60.0"), ('[1e308]', "'kick_sizes'[0]")):
        done = subprocess.run(
            [str(plant), '--ros-args', '-p', f'kick_sizes:={sizes}', '-p', 'kick_times:=[0.5]'],
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=30,
        )
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 2 and len(lines) == 1 and needle in lines[0], done.stderr
        assert 'PLANT_SUMMARY' not in done.stdout


def test_a_late_monitor_counts_from_the_plants_tick_0_and_every_node_ends_with_the_plant(
    ros_env, tmp_path
):
    """
    Start the monitor once the lockstep run is under way; end everybody with the plant.

    Its times come from the plant's stamps and tick 0 (/pendulum/run), not from the first
    message it got: the firing (latched on the events topic) is printed at the reference's
    crossing time. With ``end_with_plant`` the controllers and the monitor stop by
    themselves, cleanly, when the plant's run ends; the monitor prints its summary then.
    """
    params = load_params(default_params_file())
    ref = simulate(params, load_table(CATCHING_TABLE), (np.pi, 0.0), 6.0, [Kick(0.5, 3.0)])
    crossing = ref.firings[0].crossing_time_ns * 1e-9
    common = {'use_sim_time': True, 'end_with_plant': True}
    nodes = {
        'feedback': start('feedback', ros_env, tmp_path, **common),
        'feedforward': start(
            'feedforward', ros_env, tmp_path, table_file=str(CATCHING_TABLE), **common
        ),
    }
    nodes['plant'] = start(
        'plant', ros_env, tmp_path, duration=6.0, kick_times=[0.5], kick_sizes=[3.0]
    )
    try:
        plant_log = tmp_path / 'plant.log'
        wait_until(lambda: 'starting' in plant_log.read_text(), timeout=60)
        nodes['monitor'] = start('monitor', ros_env, tmp_path, **common)
        for name, process in nodes.items():  # nobody is stopped by the test
            process.wait(timeout=90)
    finally:
        codes = {name: stop(process) for name, process in nodes.items()}
    assert codes == dict.fromkeys(nodes, 0), codes
    monitor = (tmp_path / 'monitor.log').read_text()
    assert f't = {crossing:7.3f} s  left view; fired: U4' in monitor, monitor
    assert "summary, from the graph's topics" in monitor, monitor
    joined = [line for line in monitor.splitlines() if line.startswith('monitor: joined the run')]
    assert len(joined) == 1 and joined[0].endswith('-5.999 s only'), joined  # last tick 5.999
    for name in ('feedback', 'feedforward'):
        assert "the plant's run ended at tick 6000" in (tmp_path / f'{name}.log').read_text()


def test_a_poison_table_latched_on_its_topic_is_refused_again_by_a_restarted_node(
    ros_env, tmp_path
):
    """
    Publish poison on the transient-local table topic; a (re)started feedforward survives it.

    Each refuses it in one line (and an ERROR event), keeps its table and keeps running,
    also when it is started anew with the poison still latched on the topic.
    """
    from pendulum_ros.core import topics
    from pendulum_ros.nodes import qos
    import rclpy
    from std_msgs.msg import String

    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('poisoner', context=context)
    publisher = node.create_publisher(String, topics.TABLE_TOPIC, qos.TABLE_QOS)
    poisons = ['[' * 100_000, 'protocols: &a [*a]', 'protocols: [{name: U0}]\nprotocols: []\n']
    try:
        for index, poison in enumerate(poisons):
            publisher.publish(String(data=poison))  # latched: the last one stays on the topic
            for attempt in ('first', 'restarted'):
                folder = tmp_path / f'{index}-{attempt}'
                folder.mkdir()
                feedforward = start('feedforward', ros_env, folder, table_file=str(CATCHING_TABLE))
                log = folder / 'feedforward.log'
                try:
                    wait_until(lambda: 'table refused' in log.read_text(), timeout=60)
                    time.sleep(0.5)
                    assert feedforward.poll() is None, log.read_text()  # still running
                finally:
                    code = stop(feedforward)
                text = log.read_text()
                assert code == 0 and 'Traceback' not in text, text[-2000:]
                refused = [line for line in text.splitlines() if 'table refused' in line]
                assert len(refused) == 1 and 'keeping the old one' in refused[0], refused
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
