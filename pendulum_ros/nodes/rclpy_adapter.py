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
The one place that reaches past rclpy's public API: taking messages without an executor.

Why: in lockstep every in-view tick is a round trip plant -> controllers -> plant.
rclpy's executor rebuilds a wait set over every entity of a node (parameter
services, timers, the clock, events) for each message, which was most of the cost
of that round trip. The nodes' fast paths instead wait on one wait set over just
the subscriptions they need, built once, and take each message straight from its
subscription.

Checked with the wheel ros-jazzy-rclpy 7.1.6 (pinned in requirements.txt); the
rclpy distribution that wheel installs reports 7.1.5
(``importlib.metadata.version('rclpy')``). Both numbers name the same code.

What it relies on that is not public API:

* ``rclpy.impl.implementation_singleton.rclpy_implementation.WaitSet``, built
  ``WaitSet(subscriptions, guard_conditions, timers, clients, services, events,
  context_handle)``, with ``clear_entities()``, ``add_subscription(handle)``,
  ``add_service(handle)``, ``wait(timeout_ns)`` and
  ``get_ready_entities('subscription')``;
* ``Context.handle`` (the C context the wait set belongs to);
* ``Subscription.handle.take_message(msg_type, raw)``, which returns
  ``(message, info)`` or None when nothing is queued (``raw``: the CDR bytes);
* ``rclpy_implementation.RCLError``, what a publisher of a context already shut
  down raises (:data:`RCLError`).

Public attributes the fast paths rely on (documented rclpy, but read here
rather than through the executor): ``Subscription.msg_type`` and
``Subscription.raw`` (what :func:`take` asks for), ``Subscription.callback``
(``participant.spin_with_sample_fast_path`` calls it with each taken sample) and
``Node.services`` (the node's services, given to the wait set so that a
parameter request wakes it).

The message taken is exactly what the executor would have passed to the
subscription's callback; the callers call that callback themselves, so a message
takes the same path either way. test/test_rclpy_adapter.py checks each use on a
real publisher and subscription; if an rclpy release changes them, that test
fails first.
"""

from __future__ import annotations

from typing import Iterable

from rclpy.context import Context
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.service import Service
from rclpy.subscription import Subscription

RCLError = rclpy_implementation.RCLError


def take(subscription: Subscription):
    """Return the oldest message queued on ``subscription``, or None if none is."""
    taken = subscription.handle.take_message(subscription.msg_type, subscription.raw)
    return None if taken is None else taken[0]


class SubscriptionWaitSet:
    """
    One reusable wait set over a fixed list of subscriptions (and services).

    A wait returns when a message is queued on one of the subscriptions, a
    request on one of the services, or after the timeout; :meth:`wait_for_message`
    also says whether a message is there (at the cost of one more call).
    """

    def __init__(
        self,
        context: Context,
        subscriptions: Iterable[Subscription],
        services: Iterable[Service] = (),
    ):
        self.subscriptions = list(subscriptions)
        self.services = list(services)
        self.wait_set = rclpy_implementation.WaitSet(
            len(self.subscriptions), 0, 0, 0, len(self.services), 0, context.handle
        )

    def wait(self, timeout_ns: int) -> None:
        """Wait up to ``timeout_ns`` (ns) for a message or a request."""
        wait_set = self.wait_set
        wait_set.clear_entities()
        for subscription in self.subscriptions:
            wait_set.add_subscription(subscription.handle)
        for service in self.services:
            wait_set.add_service(service.handle)
        wait_set.wait(timeout_ns)

    def wait_for_message(self, timeout_ns: int) -> bool:
        """Wait as :meth:`wait`; return True if a subscription has a message."""
        self.wait(timeout_ns)
        return bool(self.wait_set.get_ready_entities('subscription'))
