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

"""A recorded lockstep run of the node graph (plant, feedback, feedforward), and what tools say."""

import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table, save_table
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.paths import default_params_file, default_table_file
from pendulum_ros.recording.command_check import owed_but_unanswered
from pendulum_ros.recording.run import load_run
import pytest

pytest.importorskip('pendulum_ros.nodes.plant')
PARAMS = load_params(default_params_file())
TABLE = load_table(default_table_file())

TOPICS = (
    "['/joint_states:sensor_msgs/msg/JointState',"
    "'/pendulum/ground_truth:sensor_msgs/msg/JointState',"
    "'/pendulum/command/feedback:trajectory_msgs/msg/JointTrajectory',"
    "'/pendulum/command/feedforward:trajectory_msgs/msg/JointTrajectory',"
    "'/pendulum/feedforward/events:diagnostic_msgs/msg/DiagnosticArray:transient_local',"
    "'/pendulum/disturbance:sensor_msgs/msg/JointState']"
)
KICK, DURATION = 3.0, 4.0  # rad/s at 0.5 s, s simulated: the Fig. 4 scenario (U2)


def node(module: str, ros_env, *params: str, **kwargs) -> subprocess.Popen:
    command = [sys.executable, '-m', f'pendulum_ros.nodes.{module}', '--ros-args']
    for p in params:
        command += ['-p', p]
    return subprocess.Popen(
        command, env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **kwargs
    )


class CommandWatcher:
    """Keep the highest stamp answered on each command topic (seen from its own rclpy context)."""

    def __init__(self, domain_id: int):
        import threading

        from pendulum_ros.core import topics
        from pendulum_ros.nodes import qos
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from trajectory_msgs.msg import JointTrajectory

        self.latest = {'feedback': -1, 'feedforward': -1}
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('command_watcher', context=self.context)
        from diagnostic_msgs.msg import DiagnosticArray

        for source in self.latest:
            self.node.create_subscription(
                JointTrajectory,
                topics.command_topic(source),
                lambda m, s=source: self.on_command(s, m),
                qos.COMMAND_QOS,
            )
        # Subscribed like the recorder, so that the controllers wait for both
        # (wait_for_recorders:=2).
        self.node.create_subscription(
            DiagnosticArray, topics.EVENTS_TOPIC, lambda m: None, qos.EVENTS_QOS
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self.spin, daemon=True)
        self.thread.start()

    def on_command(self, source, message):
        stamp = message.header.stamp.sec * 1_000_000_000 + message.header.stamp.nanosec
        self.latest[source] = max(self.latest[source], stamp)

    def spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        import rclpy

        self.running = False
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture(scope='module')
def lockstep_run(tmp_path_factory, isolated_ros_world):
    # A domain of its own, like the ros_env fixture gives each test (that one is per test;
    # this run is shared by the module's tests).
    import os

    from conftest import fresh_domain_id

    domain_id = fresh_domain_id()
    ros_env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_DOMAIN_ID': str(domain_id)}
    folder = tmp_path_factory.mktemp('graph') / 'run'
    watcher = CommandWatcher(domain_id)
    recorder = node(
        'recorder', ros_env, f'output:={folder}', f'topics:={TOPICS}', 'use_sim_time:=true'
    )
    # The controllers report ready only once matched to the recorder and this watcher, so the
    # recording has their first answers too.
    controllers = [
        node(name, ros_env, 'use_sim_time:=true', 'wait_for_recorders:=2')
        for name in ('feedback', 'feedforward')
    ]
    try:
        plant = subprocess.run(
            [
                sys.executable,
                '-m',
                'pendulum_ros.nodes.plant',
                '--ros-args',
                '-p',
                'clock_mode:=lockstep',
                '-p',
                'kick_times:=[0.5]',
                '-p',
                f'kick_sizes:=[{KICK}]',
                '-p',
                f'duration:={DURATION}',
                '-p',
                'wait_for_recorders:=1',
            ],  # starts only once the recorder is matched
            env=ros_env,
            capture_output=True,
            text=True,
            timeout=90,
        )
        assert plant.returncode == 0, plant.stderr[-2000:]
        summary = json.loads(
            next(x for x in plant.stdout.splitlines() if x.startswith('PLANT_SUMMARY'))[14:]
        )
        # Nothing to wait for: every answer a controller owes the plant waited for, and
        # stopped, each one lets the recorder acknowledge its last messages first.
    finally:
        watcher.close()
        for process in controllers + [recorder]:
            process.send_signal(signal.SIGINT)
        outputs = [p.communicate(timeout=20)[0] for p in controllers + [recorder]]
    assert recorder.returncode == 0, outputs[-1]
    return folder, summary, outputs[-1]


def test_recorded_lockstep_run_has_exactly_what_the_plant_published(lockstep_run):
    folder, summary, _ = lockstep_run
    run = load_run(folder)
    assert run.mcap.recovery.complete
    assert len(run.sample_ns) == summary['samples']
    assert len(run.truth_ns) == summary['ticks']
    # feedback answers every sample; feedforward (near-edge only) every sample it owes
    # and few others: all of them are in the file
    samples = set(run.sample_ns.tolist())
    assert samples <= set(run.commands['feedback'].stamp_ns.tolist())
    answered = samples & set(run.commands['feedforward'].stamp_ns.tolist())
    missing, owed = owed_but_unanswered(
        recorded_samples(run), recorded_answers(run, 'feedforward'), PARAMS, TABLE
    )
    assert missing == [] and 0 < owed == len(answered) < len(samples) / 10
    assert len(run.kicks) == 1


def test_the_check_finds_a_feedforward_answer_left_out_that_was_owed(lockstep_run):
    run = load_run(lockstep_run[0])
    answers = recorded_answers(run, 'feedforward')
    samples = recorded_samples(run)
    by_stamp = {t: (theta, omega) for t, theta, omega in samples}
    # the answer to the sample the protocol fired on (near the edge, so owed) goes missing
    dropped = next(a for a in answers if a[0] in by_stamp and a[2] >= 0)
    missing, _ = owed_but_unanswered(
        samples, [a for a in answers if a is not dropped], PARAMS, TABLE
    )
    assert missing == [dropped[0]]


def recorded_samples(run):
    return list(zip(run.sample_ns.tolist(), run.theta.tolist(), run.omega.tolist()))


def recorded_answers(run, source):
    c = run.commands[source]
    return sorted(zip(c.stamp_ns.tolist(), c.effort.tolist(), c.next_switch_ns.tolist()))


def test_recorded_samples_equal_the_reference_simulator(lockstep_run):
    folder, _, _ = lockstep_run
    run = load_run(folder)
    params = load_params(default_params_file())
    reference = simulate(
        params, load_table(default_table_file()), (math.pi, 0.0), DURATION, [Kick(0.5, KICK)]
    )
    trajectory = reference.trajectory
    visible = trajectory.visible
    expected_ns = np.round(trajectory.t[visible] * 1e9).astype(np.int64)
    assert np.array_equal(run.sample_ns - run.origin_ns, expected_ns)
    from pendulum_ros.core.dynamics import wrap_angle

    assert np.max(np.abs(run.theta - wrap_angle(trajectory.theta[visible]))) <= 1e-9
    assert np.max(np.abs(run.omega - trajectory.omega[visible])) <= 1e-9


def test_check_mode_finds_no_difference_and_a_changed_table_is_caught(
    lockstep_run, tmp_path, capsys
):
    folder, _, _ = lockstep_run
    assert main(['replay', str(folder), '--check']) == 0
    assert '0 difference(s)' in capsys.readouterr().out
    table = load_table(default_table_file())
    from dataclasses import replace

    changed = replace(table, protocols=tuple(replace(r, t1=r.t1 + 0.01) for r in table.protocols))
    save_table(changed, tmp_path / 'changed.yaml')
    assert main(['replay', str(folder), '--check', '--table', str(tmp_path / 'changed.yaml')]) == 1
    out = capsys.readouterr().out
    assert '0 difference(s)' not in out and 'feedforward at t =' in out


def test_inspect_reports_the_firing_and_the_catch(lockstep_run, capsys):
    folder, _, _ = lockstep_run
    assert main(['inspect', str(folder), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['firings_source'] == 'recorded events' and len(info['firings']) == 1
    assert info['firings'][0]['protocol'] == 'U2' or info['firings'][0]['protocol'].startswith('U')
    assert len(info['catches']) == 1


@pytest.mark.parametrize('suffix', ['.png', '.svg'])
def test_plot_writes_a_non_empty_image(lockstep_run, tmp_path, suffix):
    folder, _, _ = lockstep_run
    out = tmp_path / f'fig4{suffix}'
    assert main(['plot', str(folder), '--out', str(out)]) == 0
    assert out.stat().st_size > 10_000


def test_fast_path_agrees_with_the_reference_decoder_on_every_message(lockstep_run):
    from column_check import disagreements
    from pendulum_ros.recording.reader import open_run
    from pendulum_ros.recording.run import FAST_TYPES

    folder, summary, _ = lockstep_run
    mcap = open_run(folder)
    checked = {}
    for channel in mcap.channels.values():
        schema = mcap.schemas[channel.schema_id]
        if schema.name in FAST_TYPES:
            messages = [m.data for m in mcap.messages if m.channel_id == channel.id]
            compared, problems = disagreements(schema.name, schema.data.decode(), messages)
            assert problems == [], problems[:5]
            checked[channel.topic] = len(messages)
    assert (
        checked['/pendulum/ground_truth'] == summary['ticks']
        and checked['/joint_states'] == summary['samples']
    )
    assert {'/pendulum/command/feedback', '/pendulum/command/feedforward'} <= set(checked)
    fast, reference = load_run(folder), load_run(folder, fast=False)
    for name in (
        'sample_ns',
        'theta',
        'omega',
        'truth_ns',
        'truth_theta',
        'truth_omega',
        'truth_torque',
    ):
        assert np.array_equal(getattr(fast, name), getattr(reference, name)), name
    assert fast.commands.keys() == reference.commands.keys()
    for source in fast.commands:
        for column in ('stamp_ns', 'effort', 'next_switch_ns', 'log_time'):
            assert np.array_equal(
                getattr(fast.commands[source], column), getattr(reference.commands[source], column)
            )
    assert fast.events == reference.events and fast.kicks == reference.kicks


def test_a_controller_told_to_wait_for_a_recorder_holds_the_start_until_one_subscribes(
    ros_env, tmp_path
):
    """
    Hold the start while no recorder subscribes to a controller told to wait for one.

    A controller started with wait_for_recorders:=1 does not report ready while only the
    plant subscribes its commands, so the plant (which waits for every source) does not start;
    once a recorder (here the command watcher) subscribes, the run goes ahead.
    """
    from graph_harness import start, stop

    feedback = start('feedback', ros_env, tmp_path, use_sim_time=True, wait_for_recorders=1)
    plant = start(
        'plant',
        ros_env,
        tmp_path,
        clock_mode='lockstep',
        duration=0.5,
        command_sources=['feedback'],
    )
    watcher = None
    try:
        deadline = time.monotonic() + 30.0
        while (
            'waiting for 1 recorder(s)' not in (tmp_path / 'feedback.log').read_text()
            and time.monotonic() < deadline
        ):
            time.sleep(0.05)
        assert (
            'waiting for 1 recorder(s) on /pendulum/command/feedback'
            in (tmp_path / 'feedback.log').read_text()
        )
        time.sleep(
            1.0
        )  # well over the announcer's 20 ms poll: it would have reported ready by now
        assert (
            plant.poll() is None
            and 'all sources ready' not in (tmp_path / 'plant.log').read_text()
        )
        watcher = CommandWatcher(int(ros_env['ROS_DOMAIN_ID']))
        plant.wait(timeout=60)
        assert (
            plant.returncode == 0 and 'all sources ready' in (tmp_path / 'plant.log').read_text()
        )
        assert watcher.latest['feedback'] >= 0  # the recorder got the controller's answers
    finally:
        stop(plant)
        stop(feedback)
        if watcher is not None:
            watcher.close()
