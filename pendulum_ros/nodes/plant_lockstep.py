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
The lockstep plant's loop: sim time advances only once every due source answered.

The start (:func:`handshake`, also the realtime loop's) waits until every source
has seen ``/clock`` and answered, and the recorders are matched. Then per tick:
phase 1, the wake-ups due at this tick fire on its ``/clock`` and are waited for;
phase 2, the sample (if visible) is published and the sources due on it
(``CommandBook.awaited_on_sample``) are waited for. A source that does not answer
within ``stale_timeout`` (wall) is declared stale: its command is zeroed and the run
goes on without it.

The answers are taken from the command subscriptions on one wait set built once
(:mod:`.rclpy_adapter`): the executor would rebuild one over every entity of the
node (parameter services, timers, ...) for each message, which was most of a
round trip's cost. Kicks and parameter services are served every few ticks instead.
"""

from __future__ import annotations

import math
import time

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .lifecycle import stop_requested
from .rclpy_adapter import SubscriptionWaitSet, take

CLOCK_PERIOD_NS = 10_000_000  # ns of sim time between /clock messages while integrating freely
REPUBLISH_PERIOD = 0.1  # s wall: /clock is re-sent while waiting (rclpy subscribes best-effort)
SPIN_EVERY_TICKS = 20  # ticks: kicks and parameter services are served this often
HANDSHAKE_POLL = 0.02  # s wall between looks at the graph during the start-up handshake
HANDSHAKE_LOG_PERIOD = 5.0  # s wall between "waiting for" lines


def handshake(node, executor: SingleThreadedExecutor) -> None:
    """
    Wait (wall clock) until every source answered and the recorders are matched.

    In lockstep the plant re-sends ``/clock`` at 0 meanwhile: a source may only answer
    once it runs on sim time (nobody may run on system time).
    """
    wanted_truth = node.get_parameter('wait_for_recorders').value
    last_send = last_log = -math.inf
    start = time.monotonic()
    while True:
        now = time.monotonic()
        if node.clock_publisher is not None and now - last_send >= REPUBLISH_PERIOD:
            node.publish_clock(0)
            last_send = now
        missing = node.book.not_ready()
        sensors = node.sample_publisher.get_subscription_count()
        truth = node.truth_publisher.get_subscription_count()
        if (
            not missing
            and sensors >= len(node.book.sources) + wanted_truth
            and truth >= wanted_truth
        ):
            break
        if now - last_log >= HANDSHAKE_LOG_PERIOD:
            node.get_logger().info(
                f'waiting for {", ".join(missing) or "matching"} ({sensors} sensor, '
                f'{truth}/{wanted_truth} ground-truth subscribers, {now - start:.0f} s)'
            )
            last_log = now
        if stop_requested():
            raise ExternalShutdownException()
        executor.spin_once(timeout_sec=HANDSHAKE_POLL)
    node.get_logger().info(f'all sources ready after {time.monotonic() - start:.2f} s: starting')


def take_commands(node) -> None:
    """Hand every command waiting on the command topics, in order, to ``node.on_command``."""
    for source, subscription in node.command_subscriptions.items():
        message = take(subscription)
        while message is not None:
            node.on_command(source, message)
            message = take(subscription)


class LockstepLoop:
    """The plant node's lockstep run (``node``: a ``plant.PlantNode``)."""

    def __init__(self, node, executor: SingleThreadedExecutor):
        self.node = node
        self.book = node.book
        self.executor = executor
        self.commands = SubscriptionWaitSet(node.context, node.command_subscriptions.values())

    def run(self) -> None:
        """Tick until the duration is done, the context is gone or a stop signal came."""
        node, book = self.node, self.book
        handshake(node, self.executor)
        node.started_wall = time.monotonic()
        while rclpy.ok() and not node.done() and not stop_requested():
            t_ns = node.plant.t_ns
            measurement, stamp = node.begin()
            wakers = book.due_wakeups(t_ns)
            # /clock only where a timer may be due, and every 10 ms for everybody's logs:
            # answers to samples are stamped with the sample's time, not the clock's.
            if wakers or t_ns - node.last_clock_ns >= CLOCK_PERIOD_NS:
                node.publish_clock(t_ns)
            if wakers:  # phase 1: timers due at this tick fire on this /clock
                self.wait_for(wakers, book.mark(), t_ns)
            if measurement is not None:  # phase 2: the sources due on this sample answer it
                mark = book.mark()
                node.publish_sample(measurement, stamp)
                sample = (measurement.theta, measurement.omega)
                awaited = book.awaited_on_sample(*sample, t_ns)
                for source in book.live():
                    counts = node.awaited if source in awaited else node.skipped
                    counts[source] += 1
                self.wait_for(awaited, mark, t_ns, sample)
            if node.plant.tick % SPIN_EVERY_TICKS == 0:  # kicks, parameters, stray commands
                self.executor.spin_once(timeout_sec=0.0)
            node.finish(stamp)
        if node.done():
            node.publish_clock(node.plant.t_ns)

    def wait_for(self, sources: list[str], mark: dict, t_ns: int, sample=None) -> None:
        """
        Wait until each of ``sources`` answered tick ``t_ns``, or declare it stale.

        ``sample`` (theta, omega): the wait is for the answers to that sample; a source
        whose answers received meanwhile say it no longer needs waiting for on it
        (``CommandBook.still_awaited_on_sample``) is dropped from the wait.
        """
        node, book = self.node, self.book
        timeout = node.get_parameter('stale_timeout').value
        start = last_send = time.monotonic()
        awaited = sources
        while True:
            take_commands(node)
            if sample is not None:  # from the full list: a later answer may hold again
                sources = book.still_awaited_on_sample(awaited, sample[0], sample[1], t_ns)
            missing = book.waiting_for(sources, mark, t_ns)
            if not missing:
                return
            if not rclpy.ok(context=node.context) or stop_requested():
                raise ExternalShutdownException()
            now = time.monotonic()
            if now - start >= timeout:
                for source in missing:
                    self.declare_stale(source, t_ns, timeout)
                return
            if now - last_send >= REPUBLISH_PERIOD:
                node.publish_clock(t_ns)
                last_send = now
            left = min(REPUBLISH_PERIOD, max(timeout - (now - start), 0.0))  # s
            self.commands.wait(int(left * 1e9) + 1)

    def declare_stale(self, source: str, t_ns: int, timeout: float) -> None:
        """Zero a source that did not answer tick ``t_ns`` within ``timeout`` s (wall)."""
        self.book.mark_stale(source)
        self.node.stats['stale'].append({'source': source, 't': t_ns * 1e-9})
        self.node.get_logger().error(
            f"command source '{source}' is stale: no answer for t = {t_ns * 1e-9:.3f} s within "
            f'{timeout:g} s (wall); its command is zeroed and the run goes on without it'
        )


def run_lockstep(node, executor: SingleThreadedExecutor) -> None:
    """Run the plant node ``node`` in lockstep."""
    LockstepLoop(node, executor).run()
