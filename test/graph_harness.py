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
Start the real node processes over DDS and record what the graph publishes.

Not a test module: the ROS graph tests import it. The recorder is a plain rclpy
subscriber in the test process (its own context, spun in a thread) of the topics a
real recorder would record; plant and controllers are told to wait for it
(``wait_for_recorders``), so nothing is missed at t = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import signal
import subprocess
import threading
import time

from ament_index_python.packages import get_package_prefix

TEST_DIR = Path(__file__).resolve().parent
CATCHING_TABLE = TEST_DIR / 'data' / 'catching_table.yaml'
EXECUTABLES = Path(get_package_prefix('pendulum_ros')) / 'lib' / 'pendulum_ros'
COMMAND_SOURCES = ('feedback', 'feedforward')  # the controllers run_graph starts


def node_command(name: str, **parameters) -> list[str]:
    command = [str(EXECUTABLES / name), '--ros-args']
    for key, value in parameters.items():
        if isinstance(value, bool):
            value = 'true' if value else 'false'
        elif isinstance(value, (list, tuple)):
            value = '[' + ','.join(repr(v) if not isinstance(v, str) else v for v in value) + ']'
        command += ['-p', f'{key}:={value}']
    return command


def start(
    name: str, env: dict, log_dir: Path, params_file: Path | None = None, **parameters
) -> subprocess.Popen:
    """Start node ``name`` with ``-p`` ``parameters`` (and ``--params-file``, if given)."""
    log = open(log_dir / f'{name}.log', 'w')
    command = node_command(name, **parameters)
    if params_file is not None:
        command += ['--params-file', str(params_file)]
    return subprocess.Popen(
        command, env=env, stdout=log, stderr=subprocess.STDOUT, text=True
    )


def stop(process: subprocess.Popen, sig=signal.SIGINT, timeout: float = 10.0) -> int:
    if process.poll() is None:
        process.send_signal(sig)
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    return process.returncode


@dataclass
class Record:
    truth: list = field(default_factory=list)  # (stamp ns, theta, omega, torque)
    samples: dict = field(default_factory=dict)  # stamp ns -> (theta, omega)
    sample_list: list = field(default_factory=list)  # (stamp ns, theta, omega) in arrival order
    fired: list = field(default_factory=list)  # FiredEvent
    events: list = field(default_factory=list)  # every DiagnosticArray's status message
    world: list = field(default_factory=list)  # every /pendulum/world text (the plant's once)
    arrival_ns: dict = field(default_factory=dict)  # sample stamp ns -> system time it came


class Recorder:
    """Subscribes the sensor, ground truth and events topics in a thread."""

    def __init__(self, with_ground_truth: bool = True):
        from diagnostic_msgs.msg import DiagnosticArray
        from pendulum_ros.core import topics
        from pendulum_ros.core.graph_result import FiredEvent
        from pendulum_ros.nodes import qos
        from pendulum_ros.nodes.events import read_firing_event
        from pendulum_ros.nodes.messages import time_to_ns
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        self.record = Record()
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('test_recorder', context=self.context)
        record = self.record

        def on_sample(m):
            t = time_to_ns(m.header.stamp)
            record.samples[t] = (m.position[0], m.velocity[0])
            record.arrival_ns[t] = time.time_ns()
            record.sample_list.append((t, m.position[0], m.velocity[0]))

        def on_truth(m):
            record.truth.append(
                (time_to_ns(m.header.stamp), m.position[0], m.velocity[0], m.effort[0])
            )

        def on_event(m):
            record.events.append(m.status[0].message)
            parsed = read_firing_event(m)
            if parsed is not None:
                record.fired.append(FiredEvent(*parsed))

        self.node.create_subscription(
            JointState, topics.JOINT_STATES_TOPIC, on_sample, qos.SENSOR_QOS
        )
        if with_ground_truth:
            self.node.create_subscription(
                JointState, topics.GROUND_TRUTH_TOPIC, on_truth, qos.GROUND_TRUTH_QOS
            )
        self.events = self.node.create_subscription(
            DiagnosticArray, topics.EVENTS_TOPIC, on_event, qos.EVENTS_QOS
        )
        self.node.create_subscription(
            String, topics.WORLD_TOPIC, lambda m: record.world.append(m.data), qos.WORLD_QOS
        )
        # The controllers count this recorder on their command topics before they report
        # ready, so it subscribes them too, but on a node of its own that is never spun:
        # their effect is on ground truth already, and taking 2000 commands/s in this
        # thread made it lag behind a realtime run. Unread, each keeps its last 100.
        self.command_node = rclpy.create_node('test_recorder_commands', context=self.context)
        for source in COMMAND_SOURCES:
            self.command_node.create_subscription(
                JointTrajectory,
                topics.command_topic(source),
                lambda _message: None,
                qos.COMMAND_QOS,
            )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.running = True
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while self.running:
            self.executor.spin_once(timeout_sec=0.05)

    def drain(self, expected_truth: int | None, timeout: float = 10.0):
        deadline = time.monotonic() + timeout
        while (
            expected_truth is not None
            and len(self.record.truth) < expected_truth
            and time.monotonic() < deadline
        ):
            time.sleep(0.02)
        time.sleep(0.2)  # the last events

    def close(self):
        import rclpy

        self.running = False
        self.thread.join(timeout=5)
        self.executor.shutdown()
        self.command_node.destroy_node()
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@dataclass
class Run:
    summary: dict
    record: Record
    logs: dict
    returncodes: dict


def run_graph(
    env: dict,
    log_dir: Path,
    *,
    mode: str = 'lockstep',
    kicks=((0.5, 3.0),),
    duration: float = 3.0,
    table: Path = CATCHING_TABLE,
    initial=(3.141592653589793, 0.0),
    plant_extra=None,
    during=None,
    timeout: float = 120.0,
    controller_extra=None,
    feedback_extra=None,
) -> Run:
    """
    One graph run: feedback + feedforward + plant (+ the in-process recorder).

    ``controller_extra``: parameters given to both controllers (e.g. the estimator's);
    ``feedback_extra``: to the feedback node alone.
    """
    log_dir.mkdir(parents=True, exist_ok=True)
    sim = mode == 'lockstep'
    recorder = Recorder()
    # Each controller reports ready only once its publishers are matched to the recorder
    # (a reader that sees a writer is not yet seen by it: discovery runs both ways).
    processes = {
        'feedback': start(
            'feedback',
            env,
            log_dir,
            use_sim_time=sim,
            wait_for_recorders=1,
            **(controller_extra or {}),
            **(feedback_extra or {}),
        ),
        'feedforward': start(
            'feedforward',
            env,
            log_dir,
            use_sim_time=sim,
            table_file=str(table),
            wait_for_recorders=1,
            **(controller_extra or {}),
        ),
    }
    plant_parameters = {
        'clock_mode': mode,
        'duration': duration,
        'wait_for_recorders': 1,
        'kick_times': [float(t) for t, _ in kicks] or [0.0],
        'kick_sizes': [float(v) for _, v in kicks] or [0.0],
        'initial_theta': float(initial[0]),
        'initial_omega': float(initial[1]),
    }
    plant_parameters.update(plant_extra or {})
    processes['plant'] = start('plant', env, log_dir, **plant_parameters)
    try:
        if during is not None:
            during(processes, recorder)
        processes['plant'].wait(timeout=timeout)
    finally:
        returncodes = {name: stop(p) for name, p in processes.items()}
        logs = {name: (log_dir / f'{name}.log').read_text() for name in processes}
        summary_lines = [
            line for line in logs['plant'].splitlines() if line.startswith('PLANT_SUMMARY ')
        ]
        summary = json.loads(summary_lines[-1].split(' ', 1)[1]) if summary_lines else {}
        recorder.drain(summary.get('ticks'))
        recorder.close()
    return Run(summary, recorder.record, logs, returncodes)


def graph_result(run: Run):
    """Rebuild the run's result, in the world the plant announced (its last world text)."""
    from pendulum_ros.core.graph_result import graph_result as build
    from pendulum_ros.core.params import load_params
    from pendulum_ros.core.uncertainty import uncertainty_from_yaml
    from pendulum_ros.paths import default_params_file

    params = load_params(default_params_file())
    world = uncertainty_from_yaml(run.record.world[-1]) if run.record.world else None
    return build(
        params,
        run.record.truth,
        run.record.samples,
        run.record.fired,
        (run.summary['final_theta_unwrapped'], run.summary['final_state']['omega']),
        origin_ns=run.summary.get('origin_ns', 0),
        uncertainty=world,
    )


def isolated_env(ros_env: dict) -> dict:
    return {**ros_env, 'PYTHONUNBUFFERED': '1'}


__all__ = [
    'CATCHING_TABLE',
    'EXECUTABLES',
    'Recorder',
    'Run',
    'graph_result',
    'node_command',
    'run_graph',
    'start',
    'stop',
    'os',
]
