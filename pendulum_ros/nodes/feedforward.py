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
Feedforward node: the decision-boundary trigger, its burn realised with rclpy timers.

On every sample it asks the core :class:`FeedforwardTrigger` (fire / cancel). At a
firing it publishes an event and creates two timers on ROS time, one for the
burn's start and one for its end, each with period = deadline - clock.now(), so
the deadline is exact whatever the lag of the node's clock (in lockstep the clock
may still be a tick behind the sample). A timer callback answers with the
trigger's torque at its time and the next switch. The table comes from
``table_file`` (parameter, re-settable) and from ``/pendulum/protocol_table``
(std_msgs/String, YAML); a bad table is refused with a logged reason, the old kept.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
import yaml

from .common import (
    add_validator,
    COMMAND_QOS,
    command_topic,
    declare_physical_parameters,
    EVENTS_QOS,
    EVENTS_TOPIC,
    JOINT_STATES_TOPIC,
    make_command,
    plain_descriptor,
    read_sample,
    run_node,
    SENSOR_QOS,
    status_array,
    TABLE_QOS,
    TABLE_TOPIC,
)
from .participant import finish_participant, ReadyAnnouncer, spin_with_sample_fast_path
from ..core.controller import FeedforwardTrigger, Firing
from ..core.errors import TableError
from ..core.lockstep import near_edge_answer_owed
from ..core.protocols import load_table, ProtocolTable, table_from_dict
from ..paths import default_table_file

SOURCE = 'feedforward'
TIMER_SLACK_NS = (
    0.5  # rclpy truncates period * 1e9 to int: +0.5 ns keeps it from landing 1 ns early
)


def firing_event(firing: Firing, event: str, sample_ns: int) -> DiagnosticArray:
    """A firing as diagnostic_msgs (Foxglove's Diagnostics panels and ros2 topic echo read it)."""
    values = {
        'event': event,
        'protocol': firing.protocol_name,
        'protocol_index': '' if firing.protocol_index is None else str(firing.protocol_index),
        'boundary_speed_rad_s': repr(firing.boundary_speed),
        'direction': str(firing.direction),
        'sample_time_ns': str(sample_ns),
        'crossing_time_ns': str(firing.crossing_time_ns),
        't1_s': repr(firing.t1),
        'tau_s': repr(firing.tau),
        'burn_start_ns': str(firing.burn_start_ns),
        'burn_end_ns': str(firing.burn_end_ns),
        'torque_Nm': repr(firing.torque),
    }
    if firing.protocol_index is None:
        line = (
            f"|theta'0| = {firing.boundary_speed:.3f} rad/s: no protocol covers it, nothing fired"
        )
    elif not firing.burns:
        line = f"{firing.protocol_name} (no burn) at |theta'0| = {firing.boundary_speed:.3f} rad/s"
    else:
        line = (
            f"{firing.protocol_name} at |theta'0| = {firing.boundary_speed:.3f} rad/s: burn {firing.torque:+g} N m "
            f'for t1 = {firing.t1:.3f} s <= t - t_c < t1 + tau = {firing.t1 + firing.tau:.3f} s'
        )
    return status_array(sample_ns, 'feedforward', DiagnosticStatus.OK, f'{event}: {line}', values)


class FeedforwardNode(Node):
    def __init__(self):
        super().__init__('feedforward')
        self.params = declare_physical_parameters(self)
        self.declare_parameter(
            'table_file',
            '',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                'protocol table YAML; empty: the shipped config/protocols.yaml',
            ),
        )
        table_file = self.get_parameter('table_file').value or str(default_table_file())
        self.trigger = FeedforwardTrigger(self.params, load_table(table_file))
        self.timers_in_force: list = []
        self.last_answer_held = (
            False  # the last answer carried a non-zero torque or a switch (the ready one: no)
        )
        self.dropped = 0
        self.command_publisher = self.create_publisher(
            type(make_command(0, 0.0)), command_topic(SOURCE), COMMAND_QOS
        )
        self.event_publisher = self.create_publisher(DiagnosticArray, EVENTS_TOPIC, EVENTS_QOS)
        add_validator(self, {'table_file': self.on_table_file})
        self.samples = self.create_subscription(
            JointState, JOINT_STATES_TOPIC, self.on_sample, SENSOR_QOS
        )
        self.create_subscription(String, TABLE_TOPIC, self.on_table_message, TABLE_QOS)
        # Its first answer already declares the near-edge rule: a plant that took a plain
        # "ready" from it would wait for it on every sample, which it no longer answers.
        self.ready = ReadyAnnouncer(
            self, self.command_publisher, [self.event_publisher], self.answer
        )
        self.get_logger().info(
            f'protocol table {table_file}: {self.describe_table(self.trigger.table)}'
        )

    # --- tables ---------------------------------------------------------------------

    @staticmethod
    def describe_table(table: ProtocolTable) -> str:
        low, high = table.coverage
        return f'{len(table)} protocols covering {low:g}-{high:g} rad/s ({table.source or "no source"})'

    def use_table(self, table: ProtocolTable, origin: str) -> None:
        self.trigger.set_table(table)
        message = f'table accepted from {origin}: {self.describe_table(table)} (used from the next crossing)'
        self.get_logger().info(message)
        self.event_publisher.publish(
            status_array(
                self.now_ns(),
                'feedforward',
                DiagnosticStatus.OK,
                message,
                {'event': 'table_accepted'},
            )
        )

    def refuse_table(self, reason: str, origin: str) -> None:
        message = f'table refused from {origin}, keeping the old one: {reason}'
        self.get_logger().error(message)
        self.event_publisher.publish(
            status_array(
                self.now_ns(),
                'feedforward',
                DiagnosticStatus.ERROR,
                message,
                {'event': 'table_refused', 'reason': reason},
            )
        )

    def on_table_file(self, value) -> str | None:
        path = value or str(default_table_file())
        try:
            table = load_table(path)
        except TableError as error:
            self.refuse_table(str(error), f'parameter table_file = {path!r}')
            return str(error)
        self.use_table(table, f'file {path}')
        return None

    def on_table_message(self, message: String) -> None:
        try:
            table = table_from_dict(yaml.safe_load(message.data), source_name=TABLE_TOPIC)
        except yaml.YAMLError as error:
            self.refuse_table(f'not valid YAML ({error})', TABLE_TOPIC)
            return
        except TableError as error:
            self.refuse_table(str(error), TABLE_TOPIC)
            return
        self.use_table(table, TABLE_TOPIC)

    # --- samples and timers --------------------------------------------------------------

    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_sample(self, message: JointState) -> None:
        m = read_sample(message)
        if m is None:
            self.dropped += 1
            return
        sample_ns = m.t_ns
        outcome = self.trigger.on_sample(m)
        if outcome.cancelled is not None:
            self.cancel_timers()
        if outcome.fired is not None:
            self.event_publisher.publish(firing_event(outcome.fired, 'fired', sample_ns))
            if outcome.fired.burns:
                now = self.now_ns()
                for deadline in (outcome.fired.burn_start_ns, outcome.fired.burn_end_ns):
                    if deadline > sample_ns:
                        self.start_timer(deadline, now)
        # Answers that say "0 N m, no wake-up" on samples the plant does not wait on are
        # left out (core.lockstep.near_edge_answer_owed): one message per sample less.
        holds = self.trigger.holds_action_at(sample_ns)
        if near_edge_answer_owed(
            m.theta, m.omega, sample_ns, self.params, holds, self.last_answer_held
        ):
            self.answer(sample_ns)

    def start_timer(self, deadline_ns: int, now_ns: int) -> None:
        holder = {}

        def fire():
            timer = holder['timer']
            self.destroy_timer(timer)
            self.timers_in_force.remove(timer)
            now = self.now_ns()
            if now < deadline_ns:  # never seen; kept so a clock oddity cannot fire a burn early
                self.start_timer(deadline_ns, now)
                return
            self.answer(now)

        period = (deadline_ns - now_ns + TIMER_SLACK_NS) * 1e-9  # s
        holder['timer'] = self.create_timer(max(period, 0.0), fire)
        self.timers_in_force.append(holder['timer'])

    def cancel_timers(self) -> None:
        for timer in self.timers_in_force:
            self.destroy_timer(timer)
        self.timers_in_force = []

    def answer(self, t_ns: int) -> None:
        """Publish the torque in force at ``t_ns`` and the next switch the node knows of."""
        next_switch = self.trigger.next_switch_ns(t_ns)
        next_effort = self.trigger.torque_at(next_switch) if next_switch is not None else 0.0
        self.last_answer_held = self.trigger.holds_action_at(t_ns)
        # Near-edge only: the trigger fires only on a sample whose next step leaves the
        # window, and otherwise answers 0 N m / no wake-up unless a firing is held.
        self.command_publisher.publish(
            make_command(
                t_ns, self.trigger.torque_at(t_ns), next_switch, next_effort, near_edge_only=True
            )
        )


def read_firing_event(array: DiagnosticArray):
    """(sample ns, Firing) from a 'fired' event, None for any other event (tables)."""
    if not array.status:
        return None
    values = {kv.key: kv.value for kv in array.status[0].values}
    if values.get('event') != 'fired':
        return None
    firing = Firing(
        protocol_index=int(values['protocol_index']) if values['protocol_index'] else None,
        protocol_name=values['protocol'],
        boundary_speed=float(values['boundary_speed_rad_s']),
        direction=int(values['direction']),
        crossing_time_ns=int(values['crossing_time_ns']),
        t1=float(values['t1_s']),
        tau=float(values['tau_s']),
        burn_start_ns=int(values['burn_start_ns']),
        burn_end_ns=int(values['burn_end_ns']),
        torque=float(values['torque_Nm']),
    )
    return int(values['sample_time_ns']), firing


def spin_feedforward(node: FeedforwardNode) -> None:
    # The burn's timers fire on /clock, which only the executor serves: it spins while
    # a firing's timers are in force (out of view, where no samples come anyway).
    spin_with_sample_fast_path(
        node, node.samples, lambda: not node.ready.done or bool(node.timers_in_force)
    )


def main() -> int:
    return run_node(FeedforwardNode, spin_feedforward, finish=finish_participant)


if __name__ == '__main__':
    raise SystemExit(main())
