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
Monitor node: prints what the graph did, as it happens and in a final summary.

Not part of the control loop, so it may read the ground truth (to say whether
the pendulum was caught). Live lines: kicks, firings, returns into view; on
shutdown (SIGINT/SIGTERM) the same summary text as ``pendulum-ros simulate``,
built from the recorded topics by :mod:`pendulum_ros.core.graph_result`, in the
world the plant announced on ``/pendulum/world`` (its ``uncertainty:`` line included).
Times count from the plant's tick 0 as it announces it on ``/pendulum/run`` (a monitor
started late tells the same times); with ``end_with_plant`` it prints the summary and
stops once the plant's run has ended.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .events import read_firing_event
from .lifecycle import run_node
from .messages import time_to_ns
from .parameters import (
    declare_physical_parameters,
    read_only_descriptor,
    refuse_undeclared_parameters,
    string_descriptor,
)
from .plant_run import follow_the_plant, PlantEnd, spin_until_the_plant_ended
from .qos import EVENTS_QOS, GROUND_TRUTH_QOS, KICK_QOS, SENSOR_QOS, WORLD_QOS
from ..core.errors import ParameterError
from ..core.feedback import FeedbackRegion
from ..core.graph_result import FiredEvent, graph_result
from ..core.plant import Kick
from ..core.protocols import load_table
from ..core.story import run_story
from ..core.topics import (
    DISTURBANCE_TOPIC,
    EVENTS_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_STATES_TOPIC,
    WORLD_TOPIC,
)
from ..core.uncertainty import uncertainty_from_yaml
from ..paths import default_table_file


class MonitorNode(Node):
    """Prints the graph's events as they come and a summary at the end."""

    def __init__(self):
        super().__init__('monitor')
        self.params = declare_physical_parameters(self)
        self.declare_parameter(
            'table_file',
            '',
            string_descriptor('the table the feedforward node uses (for the summary header)'),
        )
        self.declare_parameter(
            'end_with_plant',
            False,
            read_only_descriptor(
                "print the summary and stop once the plant announces its run's end"
            ),
        )
        refuse_undeclared_parameters(self)
        self.plant_end = PlantEnd(bool(self.get_parameter('end_with_plant').value))
        self.table_path = self.get_parameter('table_file').value or str(default_table_file())
        self.table = load_table(self.table_path)
        self.region = FeedbackRegion.for_params(self.params)
        self.truth, self.samples, self.fired, self.kicks = [], {}, [], []
        self.origin_ns = None  # the plant's tick 0 (/pendulum/run), else the first truth's
        self.plant_origin = False
        self.last_sample_ns = None
        follow_the_plant(self, self.on_run)
        self.create_subscription(JointState, GROUND_TRUTH_TOPIC, self.on_truth, GROUND_TRUTH_QOS)
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self.on_sample, SENSOR_QOS)
        self.create_subscription(DiagnosticArray, EVENTS_TOPIC, self.on_event, EVENTS_QOS)
        self.create_subscription(JointState, DISTURBANCE_TOPIC, self.on_kick, KICK_QOS)
        self.world = None  # the plant's Uncertainty, once announced
        self.create_subscription(String, WORLD_TOPIC, self.on_world, WORLD_QOS)

    def seconds(self, t_ns: int) -> float:
        return (t_ns - (self.origin_ns or 0)) * 1e-9

    def say(self, t_ns: int, text: str) -> None:
        print(f'  t = {self.seconds(t_ns):7.3f} s  {text}', flush=True)

    def on_run(self, run: dict) -> None:
        self.origin_ns, self.plant_origin = run['origin_ns'], True
        self.plant_end.note(run)

    def on_truth(self, m: JointState) -> None:
        t = time_to_ns(m.header.stamp)
        if not self.plant_origin and self.origin_ns is None:
            self.origin_ns = t
        self.truth.append((t, m.position[0], m.velocity[0], m.effort[0]))

    def on_sample(self, m: JointState) -> None:
        t = time_to_ns(m.header.stamp)
        theta, omega = m.position[0], m.velocity[0]
        if (
            self.last_sample_ns is not None
            and t - self.last_sample_ns > 2 * self.params.control_period_ns
        ):
            where = 'inside' if self.region.contains(theta, omega) else 'outside'
            self.say(
                t,
                f"back in view at theta = {theta:.3f} rad, theta' = {omega:+.3f} rad/s, "
                f'{where} the feedback region',
            )
        self.samples[t] = (theta, omega)
        self.last_sample_ns = t

    def on_event(self, m: DiagnosticArray) -> None:
        parsed = read_firing_event(m)
        if parsed is None:
            print(f'  feedforward: {m.status[0].message}', flush=True)
            return
        sample_ns, firing = parsed
        self.fired.append(FiredEvent(sample_ns, firing))
        self.say(firing.crossing_time_ns, f'left view; {m.status[0].message}')

    def on_world(self, m: String) -> None:
        try:
            self.world = uncertainty_from_yaml(m.data, source=WORLD_TOPIC)
        except ParameterError as error:
            print(f'  monitor: ignored the world settings: {error}', flush=True)
            return
        print(f'  uncertainty: {self.world.describe()}', flush=True)

    def on_kick(self, m: JointState) -> None:
        t = time_to_ns(m.header.stamp)
        self.kicks.append(Kick(self.seconds(t), m.velocity[0]))
        self.say(t, f'kick {m.velocity[0]:+.3f} rad/s')

    def final_summary(self) -> str:
        if not self.truth:
            return 'monitor: no ground truth received'
        t_last, theta, omega, _ = self.truth[-1]
        result = graph_result(
            self.params,
            self.truth,
            self.samples,
            self.fired,
            (theta, omega),
            origin_ns=self.origin_ns,
            region=self.region,
            uncertainty=self.world,
        )
        text = run_story(result, self.kicks, self.table, self.table_path, label='graph run')
        first = self.seconds(self.truth[0][0])
        if first > self.params.control_period:  # joined late: say what the story covers
            text = (
                f'monitor: joined the run at t = {first:.3f} s; this story covers '
                f'{first:.3f}-{self.seconds(t_last):.3f} s only\n' + text
            )
        return "summary, from the graph's topics:\n" + text


def spin_monitor(node: MonitorNode) -> None:
    """Spin until stopped (or the plant's run ended, ``end_with_plant``); print the summary."""
    try:
        spin_until_the_plant_ended(node, node.plant_end)
    finally:
        print(node.final_summary(), flush=True)


def main() -> int:
    """Run the monitor node."""
    return run_node(MonitorNode, spin_monitor, program='monitor')


if __name__ == '__main__':
    raise SystemExit(main())
