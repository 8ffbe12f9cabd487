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
The participant's side of the start-up handshake (lockstep and realtime alike).

A node on ``use_sim_time`` runs on system time until its first ``/clock``
arrives, so it must not take part before that. The announcer polls on a steady
wall-clock timer (sim time stands still during the handshake) and publishes one
"ready" command (zero effort, no wake-up) once

* its clock is live: realtime, or sim time with a ``/clock`` message seen and the
  node's clock at or past it, and
* its command publisher is matched to the plant and to ``wait_for_recorders``
  more subscribers, and every other publisher it was given (its event topics)
  to ``wait_for_recorders`` subscribers: a recorder started beside the graph
  then records the node's first answers too (the plant, which starts the run,
  only waits for recorders on its own sensor and ground-truth topics).

The plant counts a first answer from a source as its ready signal: a zero
command with no wake-up, or what the node's ``first_answer`` publishes (the
feedforward node's declares its waiting rule; a learner resumed mid-trip
announces its wake-up). After that the
announcer's timer is destroyed; a plant that restarts is not supported.

At the end the same count matters again: a participant run with
``run_node(..., finish=finish_participant)`` stops on SIGINT/SIGTERM without rclpy
shutting the context down first, and, when it waited for recorders, lets them
acknowledge its last commands and events before it exits (:func:`finish_participant`).
"""

from __future__ import annotations

from typing import Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock as ClockMessage

from .lifecycle import request_stop, stop_requested, wait_for_acks
from .messages import make_command, time_to_ns
from .parameters import int_descriptor, read_only_descriptor
from .plant_run import follow_the_plant
from .rclpy_adapter import SubscriptionWaitSet, take
from .timers import node_now_ns
from ..core.topics import CLOCK_TOPIC

POLL_PERIOD = 0.02  # s, wall clock
IDLE_WAIT_NS = 10_000_000  # ns (wall): with no sample for this long, the executor serves the rest
SERVE_EVERY = 50  # samples: parameter services and the rest are served at least this often
RECORDER_WAIT_PARAMETER = 'wait_for_recorders'
PLANT_NODE = 'plant'  # the node name of the plant, the reader a ready command is for
END_WITH_PLANT_PARAMETER = 'end_with_plant'


def declare_recorder_wait(node: Node) -> int:
    """Declare (once) and read ``wait_for_recorders``; declare ``end_with_plant`` too."""
    if not node.has_parameter(END_WITH_PLANT_PARAMETER):
        node.declare_parameter(
            END_WITH_PLANT_PARAMETER,
            False,
            read_only_descriptor('stop (as on SIGTERM) once /pendulum/run says the run ended'),
        )
    if not node.has_parameter(RECORDER_WAIT_PARAMETER):
        node.declare_parameter(
            RECORDER_WAIT_PARAMETER,
            0,
            int_descriptor(
                'report ready only once this many recorders (beyond the plant) subscribe '
                "the node's command and event topics",
                0,
                100,
            ),
        )
    return int(node.get_parameter(RECORDER_WAIT_PARAMETER).value)


class ReadyAnnouncer:
    """
    Report a participant ready to the plant once its clock is live and its readers are there.

    ``first_answer(now_ns)``, if given, publishes the ready command itself (a node that
    may have a wake-up due already, e.g. a learner resumed mid-trip, announces it there);
    by default it is a zero command with no wake-up.
    """

    def __init__(
        self,
        node: Node,
        command_publisher,
        recorded_publishers=(),
        first_answer: Callable[[int], None] | None = None,
    ):
        self.node = node
        self.publisher = command_publisher
        self.recorded_publishers = tuple(recorded_publishers)
        self.first_answer = first_answer
        self.recorders = declare_recorder_wait(node)
        self.sim_time = bool(node.get_parameter('use_sim_time').value)
        self.first_clock_ns: int | None = None
        self.done = False
        self.said_waiting = False
        self.clock_subscription = (
            node.create_subscription(ClockMessage, CLOCK_TOPIC, self.on_clock, 1)
            if self.sim_time
            else None
        )
        self.timer = node.create_timer(
            POLL_PERIOD, self.poll, clock=Clock(clock_type=ClockType.STEADY_TIME)
        )
        if node.get_parameter(END_WITH_PLANT_PARAMETER).value:
            follow_the_plant(node, self.on_run)

    def on_run(self, run: dict) -> None:
        """Stop once the plant's run has ended (``end_with_plant``)."""
        if run['state'] == 'ended' and not stop_requested():
            self.node.get_logger().info(f"the plant's run ended at tick {run['ticks']}: stopping")
            request_stop()

    def on_clock(self, message: ClockMessage) -> None:
        if self.first_clock_ns is None:
            self.first_clock_ns = time_to_ns(message.clock)

    def clock_live(self) -> bool:
        if not self.sim_time:
            return True
        return self.first_clock_ns is not None and node_now_ns(self.node) >= self.first_clock_ns

    def matched(self) -> bool:
        """
        Return True once the plant (by name) and the recorders are matched to the publishers.

        Other readers (markers, a test's recorder) may match first: a ready command sent
        before the plant's reader matched never reaches it, and the plant would wait forever.
        """
        readers = self.node.get_subscriptions_info_by_topic(self.publisher.topic_name)
        if not any(reader.node_name == PLANT_NODE for reader in readers):
            return False
        if self.publisher.get_subscription_count() < max(1 + self.recorders, len(readers)):
            return False
        return all(p.get_subscription_count() >= self.recorders for p in self.recorded_publishers)

    def poll(self) -> None:
        if self.done or not self.clock_live():
            return
        if not self.matched():
            if (
                self.recorders
                and not self.said_waiting
                and self.publisher.get_subscription_count() >= 1
            ):
                self.said_waiting = True  # the plant is there: say once what else is awaited
                self.node.get_logger().info(
                    f'waiting for {self.recorders} recorder(s) on {self.publisher.topic_name} '
                    'before reporting ready'
                )
            return
        self.done = True
        now_ns = node_now_ns(self.node)
        if self.first_answer is not None:
            self.first_answer(now_ns)
        else:
            self.publisher.publish(make_command(now_ns, 0.0))
        self.node.destroy_timer(self.timer)
        if self.clock_subscription is not None:
            self.node.destroy_subscription(self.clock_subscription)

    def flush(self) -> float:
        """
        Wait until the readers acknowledged the last commands and events; return the s waited.

        Only when recorders were asked for: nobody else needs the tail of a run.
        """
        if self.recorders <= 0:
            return 0.0
        return wait_for_acks((self.publisher, *self.recorded_publishers))


def finish_participant(node: Node) -> None:
    """
    Finish a participant (``run_node``'s ``finish``): its ``samples`` and its ``ready``.

    Says, in one line, how many malformed samples were dropped, if any were.
    """
    samples = getattr(node, 'samples', None)
    if samples is not None and samples.dropped:
        node.get_logger().warning(
            f'dropped {samples.dropped} malformed sample(s) on {samples.subscription.topic_name}'
        )
    announcer = getattr(node, 'ready', None)
    if announcer is not None:
        announcer.flush()


def spin_with_sample_fast_path(
    node: Node,
    samples: Subscription,
    needs_executor: Callable[[], bool],
    stop: Callable[[], bool] | None = None,
) -> None:
    """
    Spin ``node``, taking the sensor samples of subscription ``samples`` on a fast path.

    In lockstep the plant waits for the answer to the in-view samples (feedback and
    learner: all of them; feedforward: those it owes), and the executor's wait over
    every entity of the node (parameter services, the clock, events), rebuilt for
    each message, is most of that round trip. So whenever ``needs_executor()`` is
    false, samples are taken straight from their subscription, waiting on one
    reusable wait set (:mod:`.rclpy_adapter`); the executor serves everything else
    when samples pause (IDLE_WAIT_NS) or a service request comes, and every
    SERVE_EVERY samples. While it is true (before the node is ready; while timers
    or service calls are pending, which only the executor serves) the executor
    spins as usual. Either way the samples reach the same callback, in order.
    Returns on shutdown, on a stop signal (:func:`.lifecycle.stop_requested`) or
    once ``stop()``.
    """
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    # A service request (e.g. set_parameters) wakes the wait at once.
    waiter = SubscriptionWaitSet(node.context, [samples], node.services)
    served = 0
    while rclpy.ok() and not stop_requested() and not (stop is not None and stop()):
        if needs_executor():
            executor.spin_once(timeout_sec=IDLE_WAIT_NS * 1e-9)
            continue
        message = take(samples)
        if message is not None:
            samples.callback(message)
            served += 1
            if served < SERVE_EVERY:
                continue
        elif waiter.wait_for_message(IDLE_WAIT_NS):
            continue  # a sample came: take it first
        served = 0
        executor.spin_once(timeout_sec=0.0)
