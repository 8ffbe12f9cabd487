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
The realtime plant's loop: ticks on the steady wall clock at 1 kHz, commands as they are held.

Not an rclpy timer driven by the executor: the loop sleeps on one reusable wait
set over the command topics (:mod:`.rclpy_adapter`) until the next tick is due,
takes commands as they come and runs each tick at its time; every
``SPIN_EVERY_TICKS`` ticks the executor serves the rest (kicks, parameter
services, liveliness events). A command writer that loses liveliness (its process
died) has its command zeroed (:func:`on_liveliness`). How each tick and each burn
switch came out in time goes to the node's ``core.timing.RealtimeStats`` (the node
keeps it: its command callback notes when each answer arrived).
"""

from __future__ import annotations

import os
import time
from typing import TYPE_CHECKING

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor

from .lifecycle import stop_requested
from .plant_run import publish_run
from .plant_start import handshake, SPIN_EVERY_TICKS, take_commands
from .qos import COMMAND_LEASE_S
from .rclpy_adapter import SubscriptionWaitSet
from .timers import node_now_ns
from ..core.lockstep import tick_at_or_after

if TYPE_CHECKING:
    from .plant import PlantNode


class RealtimeLoop:
    """The plant node's realtime run on the steady wall clock (it waits for nobody)."""

    def __init__(self, node: PlantNode, executor: SingleThreadedExecutor):
        self.node = node
        self.executor = executor
        self.commands = SubscriptionWaitSet(node.context, node.command_subscriptions.values())
        self.started_wall: float | None = None  # time.monotonic() at tick 0

    def figures(self) -> dict:
        """Return the loop's counts for the plant's summary (no answer is waited for)."""
        sources = self.node.book.sources
        return {
            'awaited_sample_answers': dict.fromkeys(sources, 0),
            'skipped_sample_answers': dict.fromkeys(sources, 0),
        }

    def run(self) -> None:
        """Tick on the wall clock until the duration is done or a stop signal came."""
        node, executor = self.node, self.executor
        handshake(node, executor)
        set_realtime_priority(node, node.get_parameter('realtime_priority').value)
        dt_ns = node.params.control_period_ns
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        now = node_now_ns(node)
        node.origin_ns = tick_at_or_after(now, dt_ns) + dt_ns
        self.started_wall = time.monotonic()
        wall_origin = wall.now().nanoseconds + (node.origin_ns - now)
        publish_run(node, 'running')
        plant = node.plant
        while rclpy.ok() and not node.done() and not stop_requested():
            take_commands(node)
            due = (wall.now().nanoseconds - wall_origin) // dt_ns
            ran = False
            while plant.tick <= due and not node.done():
                node.timing.tick_ran(wall.now().nanoseconds - wall_origin)
                apply_switches(node)
                stamp = node.begin_tick()
                for sample in plant.delivered:  # late ones only now: a real delay
                    node.publish_sample(sample)
                node.end_tick(stamp)
                ran = True
            if ran and plant.tick % SPIN_EVERY_TICKS == 0:
                executor.spin_once(timeout_sec=0.0)
                continue
            wait_ns = plant.tick * dt_ns - (wall.now().nanoseconds - wall_origin)
            if wait_ns > 0:
                self.commands.wait(wait_ns)
        publish_run(node, 'ended')


def apply_switches(node: PlantNode) -> None:
    """At this tick let announced switches take effect, and record how each came out."""
    tick_ns = node.origin_ns + node.plant.t_ns
    applied = node.book.apply_announced(tick_ns)
    node.timing.switches_applied(tick_ns, applied, node.origin_ns)


def set_realtime_priority(node: PlantNode, priority: int) -> None:
    """Put the thread running the ticks under SCHED_FIFO (the DDS threads keep theirs)."""
    if priority <= 0:
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (OSError, AttributeError) as error:
        node.get_logger().warning(
            f'realtime_priority {priority} refused ({error}); ticking with normal scheduling'
        )
        return
    node.get_logger().info(f'tick loop under SCHED_FIFO priority {priority}')


def on_liveliness(node: PlantNode, source: str, info) -> None:
    """Zero the command of ``source`` once its writer lost liveliness (its process died)."""
    state = node.book.sources[source]
    if info.alive_count == 0 and state.ready and not state.stale:
        held = state.command
        node.book.mark_stale(source)
        t = (node_now_ns(node) - node.origin_ns) * 1e-9  # s since tick 0
        node.stats['stale'].append({'source': source, 't': t, 'reason': 'liveliness lost'})
        node.get_logger().error(
            f"command source '{source}' is stale: its command publisher lost liveliness "
            f'(no sign of life for {COMMAND_LEASE_S:g} s); its command ({held:+g} N m) '
            'is zeroed and the run goes on without it'
        )
