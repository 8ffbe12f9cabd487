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
Plant node: integrates the pendulum, senses it, sums and applies the commands.

Per tick it runs :class:`pendulum_ros.core.plant.Plant` exactly like the reference
simulator: kicks due, observe, (controllers answer), RK4 with the saturated sum
of the held commands. Two clock modes (parameter ``clock_mode``):

* ``lockstep`` (:mod:`.plant_lockstep`) -- the plant owns sim time and publishes
  ``/clock``; it waits, per tick, for every source that is due
  (:class:`pendulum_ros.core.lockstep.CommandBook`) and integrates freely while
  nothing is visible and no wake-up is due.
* ``realtime`` (:mod:`.plant_realtime`) -- a 1 kHz steady wall-clock loop; ticks
  are stamped on ROS (system) time; the held commands are applied as they are,
  never waited for; its timing goes to :class:`pendulum_ros.core.timing.RealtimeStats`.

Publishes ``/joint_states`` only while visible, ground truth every tick on
``/pendulum/ground_truth`` (recording only) and the applied kicks on
``/pendulum/disturbance``; a final one-line ``PLANT_SUMMARY {json}`` on stdout.
The uncertain world (:mod:`.plant_world`: parameters, the ``/pendulum/world`` text)
applies in both modes: each sample ``Plant.delivered`` at a tick goes out then,
stamped with the instant it describes (in realtime, latency delays publication).
"""

from __future__ import annotations

from functools import partial
import json

from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from trajectory_msgs.msg import JointTrajectory

from .lifecycle import run_node, wait_for_acks
from .messages import (
    ns_to_time,
    read_await_policy,
    read_command,
    read_next_effort,
    sample_message,
)
from .plant_lockstep import CLOCK_PERIOD_NS, LockstepLoop
from .plant_parameters import declare_plant_parameters, KICK_LIMIT, SPEED_LIMIT
from .plant_realtime import on_liveliness, RealtimeLoop
from .plant_start import GraphError
from .plant_summary import plant_summary
from .plant_world import announce_world
from .qos import CLOCK_QOS, COMMAND_QOS, GROUND_TRUTH_QOS, KICK_QOS, SENSOR_QOS
from .timers import node_now_ns
from ..core.lockstep import CommandBook
from ..core.plant import Plant, steps_for
from ..core.timing import RealtimeStats
from ..core.topics import (
    CLOCK_TOPIC,
    command_topic,
    DISTURBANCE_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_NAME,
    JOINT_STATES_TOPIC,
    KICK_TOPIC,
)


class PlantNode(Node):
    """The plant on the graph: the pieces of a tick; the loops drive them."""

    def __init__(self):
        super().__init__('plant')
        settings = declare_plant_parameters(self)
        self.params = settings.params
        self.mode = settings.mode
        realtime = self.mode == 'realtime'
        world = settings.uncertainty
        self.plant = Plant(self.params, settings.initial_state, settings.kicks, world)
        self.steps = steps_for(settings.duration, self.params) if settings.duration > 0 else None
        late = world.sensor_latency > 0.0 or world.sensor_jitter > 0.0
        self.book = CommandBook(settings.command_sources, self.params, late_samples=late)
        self.world_publisher = announce_world(self, world)
        self.sample_publisher = self.create_publisher(JointState, JOINT_STATES_TOPIC, SENSOR_QOS)
        self.truth_publisher = self.create_publisher(
            JointState, GROUND_TRUTH_TOPIC, GROUND_TRUTH_QOS
        )
        self.disturbance_publisher = self.create_publisher(JointState, DISTURBANCE_TOPIC, KICK_QOS)
        self.clock_publisher = (
            None if realtime else self.create_publisher(ClockMessage, CLOCK_TOPIC, CLOCK_QOS)
        )
        self.command_subscriptions = {
            source: self.create_subscription(
                JointTrajectory,
                command_topic(source),
                partial(self.on_command, source),
                COMMAND_QOS,
                event_callbacks=SubscriptionEventCallbacks(
                    liveliness=partial(on_liveliness, self, source)
                )
                if realtime
                else None,
            )
            for source in self.book.sources
        }
        self.create_subscription(Float64, KICK_TOPIC, self.on_kick, KICK_QOS)
        self.truth = JointState(name=[JOINT_NAME], position=[0.0], velocity=[0.0], effort=[0.0])
        self.origin_ns = 0  # ROS time of tick 0 (0 in lockstep, system time in realtime)
        self.stats = {'samples': 0, 'stale': [], 'kicks': []}
        # Fed by on_command (when each answer arrived), so the node's, not the loop's.
        self.timing = RealtimeStats(self.params.control_period_ns) if realtime else None
        self.last_clock_ns = -CLOCK_PERIOD_NS  # the latest /clock published (lockstep)
        self.get_logger().info(settings.describe())

    # --- inputs -------------------------------------------------------------------------

    def on_command(self, source: str, message: JointTrajectory) -> None:
        """Hold a source's answer (in the CommandBook); drop a malformed one with a line."""
        try:
            stamp_ns, effort, next_ns = read_command(message)
        except ValueError as error:
            self.get_logger().warning(f'dropped a malformed command from {source}: {error}')
            return
        if self.timing is not None:
            announced = self.book.sources[source].next_wake_ns
            self.timing.answer_arrived(source, stamp_ns, node_now_ns(self), announced, effort)
        event = self.book.receive(
            source,
            stamp_ns,
            effort,
            next_ns,
            near_edge_only=read_await_policy(message),
            next_command=read_next_effort(message),
        )
        if event == 'revived':
            self.get_logger().warning(f"command source '{source}' answers again: no longer stale")

    def on_kick(self, message: Float64) -> None:
        """Queue a run-time kick (rad/s) for the next tick; refuse one out of range (a line)."""
        size = message.data
        speed = self.plant.omega + self.plant.pending_kick + size
        if not abs(size) <= KICK_LIMIT:
            self.get_logger().warning(
                f'refused kick {size!r} rad/s: outside [-{KICK_LIMIT:g}, {KICK_LIMIT:g}] rad/s'
            )
            return
        if not abs(speed) <= SPEED_LIMIT:
            self.get_logger().warning(
                f'refused kick {size!r} rad/s: it would spin the pendulum at {speed:+.1f} rad/s, '
                f'beyond [-{SPEED_LIMIT:g}, {SPEED_LIMIT:g}] rad/s'
            )
            return
        self.plant.kick_now(size)
        self.get_logger().info(f'run-time kick {message.data:+.3f} rad/s queued for the next tick')

    # --- one tick ---------------------------------------------------------------------

    def publish_clock(self, t_ns: int) -> None:
        """Publish ``/clock`` at ``t_ns`` (lockstep)."""
        self.clock_publisher.publish(ClockMessage(clock=ns_to_time(t_ns)))
        self.last_clock_ns = t_ns

    def begin_tick(self):
        """Start the tick: kicks due, observe; return the tick's stamp (the samples: plant)."""
        kick, _ = self.plant.begin_tick()
        stamp = ns_to_time(self.origin_ns + self.plant.t_ns)
        if kick:
            self.stats['kicks'].append({'t': self.plant.t_ns * 1e-9, 'delta_omega': kick})
            self.disturbance_publisher.publish(
                JointState(header=Header(stamp=stamp), name=[JOINT_NAME], velocity=[kick])
            )
        return stamp

    def publish_sample(self, m) -> None:
        """Publish a delivered sample, stamped with its instant (lockstep: and the tick)."""
        self.stats['samples'] += 1
        tick_ns = self.plant.t_ns if self.mode == 'lockstep' else None
        self.sample_publisher.publish(sample_message(m, self.origin_ns, tick_ns))

    def end_tick(self, stamp) -> None:
        """End the tick: publish the ground truth, integrate with the saturated sum held."""
        torque = self.book.torque()
        truth = self.truth
        truth.header.stamp = stamp
        truth.position[0], truth.velocity[0] = self.plant.theta, self.plant.omega
        truth.effort[0] = torque
        self.truth_publisher.publish(truth)
        self.plant.advance(torque)

    def done(self) -> bool:
        """Return True once the run's duration is integrated."""
        return self.steps is not None and self.plant.tick >= self.steps

    def flush(self) -> float:
        """Let the readers acknowledge the last ticks (only if recorders were asked for)."""
        if self.get_parameter('wait_for_recorders').value <= 0:
            return 0.0
        return wait_for_acks(
            [self.truth_publisher, self.sample_publisher, self.disturbance_publisher]
        )


def spin_plant(node: PlantNode) -> None:
    """Run the node's clock mode; print the summary and flush (not if refused before tick 0)."""
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    loop = (LockstepLoop if node.mode == 'lockstep' else RealtimeLoop)(node, executor)
    try:
        loop.run()
    except GraphError:  # a second graph in the domain: no run, so no summary either
        executor.remove_node(node)
        raise
    except BaseException:
        end_run(node, executor, loop)
        raise
    end_run(node, executor, loop)


def end_run(node: PlantNode, executor: SingleThreadedExecutor, loop) -> None:
    """Flush the last ticks to the readers and print the PLANT_SUMMARY line."""
    summary = plant_summary(node, loop.started_wall, loop.figures())  # the run's wall time
    flushed = node.flush()
    node.get_logger().info(
        f'stopped at t = {summary["simulated_s"]:.3f} s after {summary["ticks"]} ticks, '
        f'{summary["samples"]} samples, {len(summary["stale"])} stale source(s); '
        f'{flushed:.1f} s waiting for the readers to acknowledge the last samples'
    )
    print(f'PLANT_SUMMARY {json.dumps(summary)}', flush=True)
    executor.remove_node(node)


def main() -> int:
    """Run the plant node (its own signal handling: an interrupted run still flushes)."""
    return run_node(PlantNode, spin_plant, own_signals=True, program='plant')


if __name__ == '__main__':
    raise SystemExit(main())
