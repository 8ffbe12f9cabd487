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

After the start-up handshake (:mod:`.plant_start`), per tick: phase 1, the
wake-ups due at this tick fire on its ``/clock`` and are waited for; phase 2, the
sample (if visible) is published and the sources due on it
(``CommandBook.awaited_on_sample``) are waited for. A source that does not answer
within ``stale_timeout`` (wall) is declared stale: its command is zeroed and the run
goes on without it.

The answers are taken from the command subscriptions on one wait set built once
(:mod:`.rclpy_adapter`): the executor would rebuild one over every entity of the
node (parameter services, timers, ...) for each message, which was most of a
round trip's cost. Kicks and parameter services are served every few ticks instead.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from .lifecycle import stop_requested
from .plant_run import publish_run
from .plant_start import handshake, REPUBLISH_PERIOD, SPIN_EVERY_TICKS, take_commands
from .rclpy_adapter import SubscriptionWaitSet

if TYPE_CHECKING:
    from .plant import PlantNode

CLOCK_PERIOD_NS = 10_000_000  # ns of sim time between /clock messages while integrating freely


class LockstepLoop:
    """The plant node's lockstep run; it counts the sample answers it waited for."""

    def __init__(self, node: PlantNode, executor: SingleThreadedExecutor):
        self.node = node
        self.book = node.book
        self.executor = executor
        self.commands = SubscriptionWaitSet(node.context, node.command_subscriptions.values())
        self.started_wall: float | None = None  # time.monotonic() at tick 0
        self.awaited = dict.fromkeys(self.book.sources, 0)  # sample answers waited for
        self.skipped = dict.fromkeys(self.book.sources, 0)  # samples a near-edge one was not

    def figures(self) -> dict:
        """Return the loop's counts for the plant's summary."""
        return {'awaited_sample_answers': self.awaited, 'skipped_sample_answers': self.skipped}

    def run(self) -> None:
        """Tick until the duration is done, the context is gone or a stop signal came."""
        node, book = self.node, self.book
        handshake(node, self.executor)
        publish_run(node, 'running')
        self.started_wall = time.monotonic()
        while rclpy.ok() and not node.done() and not stop_requested():
            t_ns = node.plant.t_ns
            stamp = node.begin_tick()
            wakers = book.due_wakeups(t_ns)
            # /clock only where a timer may be due, and every 10 ms for everybody's logs:
            # answers to samples are stamped with the sample's time, not the clock's.
            if wakers or t_ns - node.last_clock_ns >= CLOCK_PERIOD_NS:
                node.publish_clock(t_ns)
            if wakers:  # phase 1: timers due at this tick fire on this /clock
                self.wait_for(wakers, book.mark(), t_ns)
            for measurement in node.plant.delivered:  # phase 2: the sources due on it answer
                mark = book.mark()
                node.publish_sample(measurement)
                sample, stamp_ns = (measurement.theta, measurement.omega), measurement.t_ns
                awaited = book.awaited_on_sample(*sample, stamp_ns)
                for source in book.live():
                    counts = self.awaited if source in awaited else self.skipped
                    counts[source] += 1
                self.wait_for(awaited, mark, stamp_ns, sample)
            self.wait_for_passed_switches(t_ns)
            if node.plant.tick % SPIN_EVERY_TICKS == 0:  # kicks, parameters, stray commands
                self.executor.spin_once(timeout_sec=0.0)
            node.end_tick(stamp)
        if node.done():
            node.publish_clock(node.plant.t_ns)
        publish_run(node, 'ended')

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
            if now - last_send >= REPUBLISH_PERIOD:  # never back: a late sample's t < clock
                node.publish_clock(max(t_ns, node.last_clock_ns))
                last_send = now
            left = min(REPUBLISH_PERIOD, max(timeout - (now - start), 0.0))  # s
            self.commands.wait(int(left * 1e9) + 1)

    def wait_for_passed_switches(self, t_ns: int) -> None:
        """
        Wait for the answer to every wake-up due by tick ``t_ns`` (late samples only).

        An answer to a late sample can announce a switch at or before this tick
        (``CommandBook.wakeups_due_by``); its source answers it on the clock at
        ``t_ns``, so the torque held is the one in force at ``t_ns``, as in the reference.
        """
        book = self.book
        while due := book.wakeups_due_by(t_ns):
            if self.node.last_clock_ns < t_ns:
                self.node.publish_clock(t_ns)
            for source, wake_ns in due:
                self.wait_for([source], book.mark(), wake_ns)

    def declare_stale(self, source: str, t_ns: int, timeout: float) -> None:
        """Zero a source that did not answer tick ``t_ns`` within ``timeout`` s (wall)."""
        self.book.mark_stale(source)
        self.node.stats['stale'].append({'source': source, 't': t_ns * 1e-9})
        self.node.get_logger().error(
            f"command source '{source}' is stale: no answer for t = {t_ns * 1e-9:.3f} s within "
            f'{timeout:g} s (wall); its command is zeroed and the run goes on without it'
        )
