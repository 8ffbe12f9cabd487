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

* ``lockstep`` -- the plant owns sim time and publishes ``/clock``; it waits, per
  tick, for every source that is due (:class:`pendulum_ros.core.lockstep.CommandBook`)
  and integrates freely while nothing is visible and no wake-up is due.
* ``realtime`` -- a 1 kHz steady wall-clock timer; ticks are stamped on ROS
  (system) time; the held commands are applied as they are, never waited for.

Publishes ``/joint_states`` only while visible, ground truth every tick on
``/pendulum/ground_truth`` (recording only) and the applied kicks on
``/pendulum/disturbance``; a final one-line ``PLANT_SUMMARY {json}`` on stdout.
"""

from __future__ import annotations

import json
import math
import os
import time

import numpy as np
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMessage
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Header
from trajectory_msgs.msg import JointTrajectory

from .common import (
    add_validator,
    CLOCK_QOS,
    COMMAND_LEASE_S,
    COMMAND_QOS,
    command_topic,
    declare_physical_parameters,
    float_descriptor,
    GROUND_TRUTH_QOS,
    GROUND_TRUTH_TOPIC,
    int_descriptor,
    JOINT_NAME,
    JOINT_STATES_TOPIC,
    KICK_QOS,
    KICK_TOPIC,
    ns_to_time,
    plain_descriptor,
    read_await_policy,
    read_command,
    read_next_effort,
    run_node,
    SENSOR_QOS,
    stop_requested,
    wait_for_acks,
)
from ..core.errors import ParameterError
from ..core.lockstep import CommandBook, tick_at_or_after
from ..core.topics import DISTURBANCE_TOPIC
from ..core.plant import Kick, Plant, steps_for

CLOCK_PERIOD_NS = 10_000_000  # ns of sim time between /clock messages while integrating freely
REPUBLISH_PERIOD = 0.1  # s wall: /clock is re-sent while waiting (rclpy subscribes it best-effort)
SPIN_EVERY_TICKS = 20  # ticks: kicks and parameter services are served this often in lockstep


class PlantNode(Node):
    def __init__(self):
        super().__init__('plant')
        self.params = declare_physical_parameters(self)
        p = self.declare_parameter
        p(
            'clock_mode',
            'lockstep',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                'lockstep (sim time, /clock) or realtime (1 kHz wall timer)',
                read_only=True,
            ),
        )
        p(
            'initial_theta',
            math.pi,
            float_descriptor('initial angle, pi = upright', 'rad', -100.0, 100.0, read_only=True),
        )
        p(
            'initial_omega',
            0.0,
            float_descriptor('initial angular velocity', 'rad/s', -50.0, 50.0, read_only=True),
        )
        p(
            'kick_times',
            [0.0],
            plain_descriptor(
                ParameterType.PARAMETER_DOUBLE_ARRAY,
                'times of scenario kicks [s], rounded up to a tick',
                read_only=True,
            ),
        )
        p(
            'kick_sizes',
            [0.0],
            plain_descriptor(
                ParameterType.PARAMETER_DOUBLE_ARRAY,
                'angular velocity added by each kick [rad/s]',
                read_only=True,
            ),
        )
        p(
            'duration',
            0.0,
            float_descriptor(
                'simulated time to run, then exit; 0 = until stopped',
                's',
                0.0,
                1e6,
                read_only=True,
            ),
        )
        p(
            'command_sources',
            ['feedback', 'feedforward'],
            plain_descriptor(
                ParameterType.PARAMETER_STRING_ARRAY,
                'controllers whose /pendulum/command/<name> is summed (and waited for in lockstep)',
                read_only=True,
            ),
        )
        p(
            'stale_timeout',
            2.0,
            float_descriptor(
                'wall time a due source may take to answer before it is declared stale',
                's',
                0.05,
                3600.0,
            ),
        )
        p(
            'realtime_priority',
            0,
            int_descriptor(
                'realtime mode: run the tick loop under SCHED_FIFO at this priority (1-99; 0 = normal scheduling); refused without the privilege, with a log line',
                0,
                99,
            ),
        )
        p(
            'wait_for_recorders',
            0,
            int_descriptor(
                'start only once this many recorders (subscribers of ground truth and /joint_states beyond the sources) are matched',
                0,
                100,
            ),
        )
        add_validator(self, {})
        value = lambda name: self.get_parameter(name).value  # noqa: E731
        self.mode = value('clock_mode')
        if self.mode not in ('lockstep', 'realtime'):
            raise ParameterError(
                f"parameter 'clock_mode' = {self.mode!r} must be 'lockstep' or 'realtime'"
            )
        times, sizes = list(value('kick_times')), list(value('kick_sizes'))
        if len(times) != len(sizes):
            raise ParameterError(
                f"parameters 'kick_times' ({len(times)}) and 'kick_sizes' ({len(sizes)}) must have equal lengths"
            )
        kicks = [Kick(t, dv) for t, dv in zip(times, sizes) if dv != 0.0]
        self.plant = Plant(self.params, (value('initial_theta'), value('initial_omega')), kicks)
        duration = value('duration')
        self.steps = steps_for(duration, self.params) if duration > 0 else None
        self.book = CommandBook(list(value('command_sources')), self.params)

        self.sample_publisher = self.create_publisher(JointState, JOINT_STATES_TOPIC, SENSOR_QOS)
        self.truth_publisher = self.create_publisher(
            JointState, GROUND_TRUTH_TOPIC, GROUND_TRUTH_QOS
        )
        self.disturbance_publisher = self.create_publisher(JointState, DISTURBANCE_TOPIC, KICK_QOS)
        self.clock_publisher = (
            self.create_publisher(ClockMessage, '/clock', CLOCK_QOS)
            if self.mode == 'lockstep'
            else None
        )
        self.command_subscriptions = {
            source: self.create_subscription(
                JointTrajectory,
                command_topic(source),
                lambda m, s=source: self.on_command(s, m),
                COMMAND_QOS,
                event_callbacks=SubscriptionEventCallbacks(
                    liveliness=lambda info, s=source: self.on_liveliness(s, info)
                )
                if self.mode == 'realtime'
                else None,
            )
            for source in self.book.sources
        }
        self.waiter = (
            None  # lockstep: one wait set over the command topics, built once (see wait_for)
        )
        self.create_subscription(Float64, KICK_TOPIC, self.on_kick, KICK_QOS)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.truth = JointState(name=[JOINT_NAME], position=[0.0], velocity=[0.0], effort=[0.0])
        self.origin_ns = 0  # ROS time of tick 0 (0 in lockstep, system time in realtime)
        self.stats = {'samples': 0, 'stale': [], 'kicks': [], 'switches': []}
        self.awaited = {
            source: 0 for source in self.book.sources
        }  # sample answers waited for, per source
        self.skipped = {
            source: 0 for source in self.book.sources
        }  # samples a near-edge source was not waited on
        self.pending_switch: dict[
            str, tuple[int, int, float]
        ] = {}  # answered before applied: intended, arrival ns, effort
        self.open_switch: dict[str, dict] = {}  # applied as announced, its answer not yet arrived
        self.started_wall = None
        self.tick_wall: list[
            int
        ] = []  # realtime: wall ns (from tick 0's due time) at which each tick ran
        self.last_clock_ns = -CLOCK_PERIOD_NS
        sources = ', '.join(self.book.sources)
        self.get_logger().info(
            f'{self.mode} plant, dt = {self.params.control_period * 1e3:g} ms, start (theta, omega) = '
            f'({self.plant.theta:.4f} rad, {self.plant.omega:+.4f} rad/s), {len(kicks)} kick(s), '
            f'duration {"unbounded" if self.steps is None else f"{duration:g} s"}, sources: {sources}'
        )

    # --- inputs -------------------------------------------------------------------------

    def on_command(self, source: str, message: JointTrajectory) -> None:
        try:
            stamp_ns, effort, next_ns = read_command(message)
        except ValueError as error:
            self.get_logger().warning(f'dropped a malformed command from {source}: {error}')
            return
        state = self.book.sources[source]
        if self.mode == 'realtime':
            record = self.open_switch.get(source)
            if (
                record is not None and stamp_ns >= record['intended_ns']
            ):  # the answer to a switch applied as announced
                record['arrival_error_us'] = (
                    self.get_clock().now().nanoseconds - record['intended_ns']
                ) * 1e-3
                del self.open_switch[source]
            elif (
                state.next_wake_ns is not None and stamp_ns >= state.next_wake_ns
            ):  # answered before its tick came
                arrival = self.get_clock().now().nanoseconds
                self.pending_switch[source] = (state.next_wake_ns, arrival, effort)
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

    def on_liveliness(self, source: str, info) -> None:
        """
        Realtime: a command writer without a sign of life for the lease (its process
        died) must not keep its last command forever.
        """
        state = self.book.sources[source]
        if info.alive_count == 0 and state.ready and not state.stale:
            held = state.command
            self.book.mark_stale(source)
            self.stats['stale'].append(
                {
                    'source': source,
                    't': (self.get_clock().now().nanoseconds - self.origin_ns) * 1e-9,
                    'reason': 'liveliness lost',
                }
            )
            self.get_logger().error(
                f"command source '{source}' is stale: its command publisher lost liveliness (no sign of life for "
                f'{COMMAND_LEASE_S:g} s); its command ({held:+g} N m) is zeroed and the run goes on without it'
            )

    def on_kick(self, message: Float64) -> None:
        if not math.isfinite(message.data):
            self.get_logger().warning(f'refused kick {message.data!r}: not a finite rad/s value')
            return
        self.plant.kick_now(message.data)
        self.get_logger().info(f'run-time kick {message.data:+.3f} rad/s queued for the next tick')

    # --- one tick ---------------------------------------------------------------------

    def publish_clock(self, t_ns: int) -> None:
        self.clock_publisher.publish(ClockMessage(clock=ns_to_time(t_ns)))
        self.last_clock_ns = t_ns

    def begin(self):
        kick, measurement = self.plant.begin_tick()
        stamp = ns_to_time(self.origin_ns + self.plant.t_ns)
        if kick:
            self.stats['kicks'].append({'t': self.plant.t_ns * 1e-9, 'delta_omega': kick})
            self.disturbance_publisher.publish(
                JointState(header=_header(stamp), name=[JOINT_NAME], velocity=[kick])
            )
        return measurement, stamp

    def publish_sample(self, measurement, stamp) -> None:
        self.stats['samples'] += 1
        self.sample_publisher.publish(
            JointState(
                header=_header(stamp),
                name=[JOINT_NAME],
                position=[measurement.theta],
                velocity=[measurement.omega],
            )
        )

    def finish(self, stamp) -> None:
        torque = self.book.torque()
        truth = self.truth
        truth.header.stamp = stamp
        truth.position[0], truth.velocity[0], truth.effort[0] = (
            self.plant.theta,
            self.plant.omega,
            torque,
        )
        self.truth_publisher.publish(truth)
        self.plant.advance(torque)

    def done(self) -> bool:
        return self.steps is not None and self.plant.tick >= self.steps

    # --- lockstep -------------------------------------------------------------------------

    def handshake(self, executor) -> None:
        """
        Wait (wall clock) until every source has seen /clock and answered, and the
        sensor and ground-truth topics are matched: nobody may run on system time.
        """
        wanted_truth = self.get_parameter('wait_for_recorders').value
        last_send = last_log = -math.inf
        start = time.monotonic()
        while True:
            now = time.monotonic()
            if self.clock_publisher is not None and now - last_send >= REPUBLISH_PERIOD:
                self.publish_clock(0)
                last_send = now
            missing = self.book.not_ready()
            sensors = self.sample_publisher.get_subscription_count()
            truth = self.truth_publisher.get_subscription_count()
            if (
                not missing
                and sensors >= len(self.book.sources) + wanted_truth
                and truth >= wanted_truth
            ):
                break
            if now - last_log >= 5.0:
                self.get_logger().info(
                    f'waiting for {", ".join(missing) or "matching"} ({sensors} sensor, {truth}/{wanted_truth} '
                    f'ground-truth subscribers, {now - start:.0f} s)'
                )
                last_log = now
            if stop_requested():
                raise ExternalShutdownException()
            executor.spin_once(timeout_sec=0.02)
        self.get_logger().info(
            f'all sources ready after {time.monotonic() - start:.2f} s: starting'
        )

    def take_commands(self) -> None:
        """Take every command waiting on the command topics, in order, without the executor."""
        for source, subscription in self.command_subscriptions.items():
            handle = subscription.handle
            while True:
                taken = handle.take_message(subscription.msg_type, subscription.raw)
                if taken is None:
                    break
                self.on_command(source, taken[0])

    def wait_for(self, executor, sources: list[str], mark: dict, t_ns: int, sample=None) -> None:
        """
        Wait until each of ``sources`` answered tick t_ns, or declare it stale.

        ``sample`` (theta, omega): the wait is for the answers to that sample; a source
        whose answers received meanwhile say it no longer needs waiting for on it
        (``CommandBook.still_awaited_on_sample``) is dropped from the wait.

        One wait set over the command subscriptions, built once and reused: the
        executor would rebuild one over every entity of the node (parameter services,
        timers, ...) for each message, which was most of a round trip's cost. Kicks and
        parameter services are served by the run loop every few ticks instead.
        """
        timeout = self.get_parameter('stale_timeout').value
        if self.waiter is None:
            self.waiter = _rclpy.WaitSet(
                len(self.command_subscriptions), 0, 0, 0, 0, 0, self.context.handle
            )
        start = last_send = time.monotonic()
        awaited = sources
        while True:
            self.take_commands()
            if (
                sample is not None
            ):  # from the full list each time: a later answer may hold something again
                sources = self.book.still_awaited_on_sample(awaited, sample[0], sample[1], t_ns)
            missing = self.book.waiting_for(sources, mark, t_ns)
            if not missing:
                return
            if not rclpy.ok(context=self.context) or stop_requested():
                raise ExternalShutdownException()
            now = time.monotonic()
            if now - start >= timeout:
                for source in missing:
                    self.book.mark_stale(source)
                    self.stats['stale'].append({'source': source, 't': t_ns * 1e-9})
                    self.get_logger().error(
                        f"command source '{source}' is stale: no answer for t = {t_ns * 1e-9:.3f} s within "
                        f'{timeout:g} s (wall); its command is zeroed and the run goes on without it'
                    )
                return
            if now - last_send >= REPUBLISH_PERIOD:
                self.publish_clock(t_ns)
                last_send = now
            waiter = self.waiter
            waiter.clear_entities()
            for subscription in self.command_subscriptions.values():
                waiter.add_subscription(subscription.handle)
            waiter.wait(int(min(REPUBLISH_PERIOD, max(timeout - (now - start), 0.0)) * 1e9) + 1)

    def run_lockstep(self, executor) -> None:
        self.handshake(executor)
        self.started_wall = time.monotonic()
        while rclpy.ok() and not self.done() and not stop_requested():
            t_ns = self.plant.t_ns
            measurement, stamp = self.begin()
            wakers = self.book.due_wakeups(t_ns)
            # /clock only where a timer may be due, and every 10 ms for everybody's logs:
            # answers to samples are stamped with the sample's time, not the clock's.
            if wakers or t_ns - self.last_clock_ns >= CLOCK_PERIOD_NS:
                self.publish_clock(t_ns)
            if wakers:  # phase 1: timers due at this tick fire on this /clock
                self.wait_for(executor, wakers, self.book.mark(), t_ns)
            if measurement is not None:  # phase 2: the sources due on this sample answer it
                mark = self.book.mark()
                self.publish_sample(measurement, stamp)
                live = self.book.live()
                awaited = self.book.awaited_on_sample(measurement.theta, measurement.omega, t_ns)
                for source in live:
                    if source in awaited:
                        self.awaited[source] += 1
                    else:
                        self.skipped[source] += 1
                self.wait_for(
                    executor, awaited, mark, t_ns, (measurement.theta, measurement.omega)
                )
            if (
                self.plant.tick % SPIN_EVERY_TICKS == 0
            ):  # kicks, parameter services, stray commands
                executor.spin_once(timeout_sec=0.0)
            self.finish(stamp)
        if self.done():
            self.publish_clock(self.plant.t_ns)

    # --- realtime ---------------------------------------------------------------------------

    def run_realtime(self, executor) -> None:
        """
        Ticks on the steady wall clock at 1 kHz, commands applied as they are held.

        Not an rclpy timer driven by the executor: the loop sleeps on one reusable wait
        set over the command topics until the next tick is due, takes commands as they
        come and runs each tick at its time; every SPIN_EVERY_TICKS ticks the executor
        serves the rest (kicks, parameter services, liveliness events).
        """
        self.handshake(executor)
        self.set_realtime_priority(self.get_parameter('realtime_priority').value)
        dt_ns = self.params.control_period_ns
        now = self.get_clock().now().nanoseconds
        self.origin_ns = tick_at_or_after(now, dt_ns) + dt_ns
        self.started_wall = time.monotonic()
        wall_origin = self.wall.now().nanoseconds + (self.origin_ns - now)
        self.waiter = _rclpy.WaitSet(
            len(self.command_subscriptions), 0, 0, 0, 0, 0, self.context.handle
        )
        waiter = self.waiter
        subscriptions = list(self.command_subscriptions.values())
        while rclpy.ok() and not self.done() and not stop_requested():
            self.take_commands()
            elapsed = self.wall.now().nanoseconds - wall_origin
            due = elapsed // dt_ns
            ran = False
            while self.plant.tick <= due and not self.done():
                self.tick_wall.append(self.wall.now().nanoseconds - wall_origin)
                self.apply_switches()
                measurement, stamp = self.begin()
                if measurement is not None:
                    self.publish_sample(measurement, stamp)
                self.finish(stamp)
                ran = True
            if ran and self.plant.tick % SPIN_EVERY_TICKS == 0:
                executor.spin_once(timeout_sec=0.0)
                continue
            wait_ns = self.plant.tick * dt_ns - (self.wall.now().nanoseconds - wall_origin)
            if wait_ns > 0:
                waiter.clear_entities()
                for subscription in subscriptions:
                    waiter.add_subscription(subscription.handle)
                waiter.wait(wait_ns)

    def set_realtime_priority(self, priority: int) -> None:
        """SCHED_FIFO for the thread running the ticks (the DDS threads keep theirs)."""
        if priority <= 0:
            return
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        except (OSError, AttributeError) as error:
            self.get_logger().warning(
                f'realtime_priority {priority} refused ({error}); ticking with normal scheduling'
            )
            return
        self.get_logger().info(f'tick loop under SCHED_FIFO priority {priority}')

    def apply_switches(self) -> None:
        """
        At this tick: announced switches take effect (core CommandBook.apply_announced);
        record how each switch came out as the plant saw it.
        """
        dt_ns = self.params.control_period_ns
        t_abs = self.origin_ns + self.plant.t_ns
        applied_wall = (
            self.origin_ns + self.tick_wall[-1]
        )  # when this tick really ran, on the ROS time axis

        def record(source, intended, effort, via):
            ideal = tick_at_or_after(intended, dt_ns)
            entry = {
                'source': source,
                'kind': 'onset' if effort != 0.0 else 'end',
                'via': via,
                'intended_ns': intended,
                'quantisation_us': (ideal - intended)
                * 1e-3,  # the reference applies it at this tick too
                'applied_tick_delay': (t_abs - ideal) // dt_ns,
                'applied_error_us': (applied_wall - ideal)
                * 1e-3,  # vs the reference's tick, incl. this tick's lateness
                'arrival_error_us': None,
            }
            self.stats['switches'].append(entry)
            return entry

        for source, (intended, arrival, effort) in self.pending_switch.items():
            record(source, intended, effort, 'answer')['arrival_error_us'] = (
                arrival - intended
            ) * 1e-3
        self.pending_switch.clear()
        for source, intended, effort in self.book.apply_announced(t_abs):
            self.open_switch[source] = record(source, intended, effort, 'announced')

    # --- summary ------------------------------------------------------------------------------

    def flush(self) -> float:
        """
        Let the readers acknowledge the last ticks before the plant exits (s waited);
        only when recorders were asked for (``wait_for_recorders``).
        """
        if self.get_parameter('wait_for_recorders').value <= 0:
            return 0.0
        return wait_for_acks(
            (self.truth_publisher, self.sample_publisher, self.disturbance_publisher)
        )

    def summary(self) -> dict:
        wall = time.monotonic() - self.started_wall if self.started_wall else 0.0
        simulated = self.plant.t_ns * 1e-9
        result = {
            'mode': self.mode,
            'ticks': self.plant.tick,
            'simulated_s': simulated,
            'wall_s': wall,
            'speed_ratio': simulated / wall if wall > 0 else None,
            'samples': self.stats['samples'],
            'kicks': self.stats['kicks'],
            'stale': self.stats['stale'],
            'awaited_sample_answers': self.awaited,
            'skipped_sample_answers': self.skipped,
            'final_state': {'theta': self.plant.theta % (2 * math.pi), 'omega': self.plant.omega},
            'final_theta_unwrapped': self.plant.theta,
            'origin_ns': self.origin_ns,
        }
        if self.mode == 'realtime':
            result['switches'] = self.stats['switches']
            if len(self.tick_wall) > 2:
                periods = np.diff(np.asarray(self.tick_wall)) * 1e-3  # us
                lateness = (
                    np.asarray(self.tick_wall)
                    - np.arange(len(self.tick_wall)) * self.params.control_period_ns
                ) * 1e-3
                result['step_period_us'] = {
                    'median': float(np.median(periods)),
                    'p99': float(np.percentile(periods, 99)),
                    'max': float(periods.max()),
                    'std': float(periods.std()),
                }
                result['tick_lateness_us'] = {
                    'median': float(np.median(lateness)),
                    'p99': float(np.percentile(lateness, 99)),
                    'max': float(lateness.max()),
                }
        return result


def _header(stamp) -> Header:
    return Header(stamp=stamp)


def spin_plant(node: PlantNode) -> None:
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        if node.mode == 'lockstep':
            node.run_lockstep(executor)
        else:
            node.run_realtime(executor)
    finally:
        summary = node.summary()  # the run's wall time, not the exit's
        flushed = node.flush()
        node.get_logger().info(
            f'stopped at t = {summary["simulated_s"]:.3f} s after {summary["ticks"]} ticks, '
            f'{summary["samples"]} samples, {len(summary["stale"])} stale source(s); '
            f'{flushed:.1f} s waiting for the readers to acknowledge the last samples'
        )
        print(f'PLANT_SUMMARY {json.dumps(summary)}', flush=True)
        executor.remove_node(node)


def main() -> int:
    return run_node(PlantNode, spin_plant, own_signals=True)  # an interrupted run still flushes


if __name__ == '__main__':
    raise SystemExit(main())
