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
The rclpy adapter on a real publisher and subscription in this process (its own context).

What the nodes rely on: a wait set over the subscriptions wakes when a message is
queued and times out when none is; ``take`` returns the queued messages in order,
exactly what the callback would get, then None; a raw subscription gets the CDR
bytes; a service request wakes a wait set given that service.
"""

import time

from pendulum_ros.nodes.rclpy_adapter import RCLError, SubscriptionWaitSet, take
import pytest
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64

TOPIC = '/adapter_test/values'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
WAIT_NS = 5_000_000_000  # a generous bound for a loaded machine; a ready wait returns at once


@pytest.fixture
def node(isolated_ros_world):
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('adapter_test', context=context)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def matched(publisher, subscription, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if publisher.get_subscription_count() and subscription.get_publisher_count():
            return
        time.sleep(0.01)
    raise AssertionError('publisher and subscription never matched')


def test_a_wait_with_nothing_queued_times_out_and_take_returns_none(node):
    subscription = node.create_subscription(Float64, TOPIC, lambda m: None, QOS)
    waiter = SubscriptionWaitSet(node.context, [subscription])
    start = time.monotonic()
    assert waiter.wait_for_message(50_000_000) is False
    assert time.monotonic() - start >= 0.045  # it did wait (about 50 ms), not return at once
    assert take(subscription) is None


def test_queued_messages_wake_the_wait_and_are_taken_in_order_as_the_callback_gets_them(node):
    by_callback = []
    subscription = node.create_subscription(Float64, TOPIC, by_callback.append, QOS)
    publisher = node.create_publisher(Float64, TOPIC, QOS)
    matched(publisher, subscription)
    waiter = SubscriptionWaitSet(node.context, [subscription])
    for value in (1.5, -2.0, 3.25):
        publisher.publish(Float64(data=value))
    taken = []
    deadline = time.monotonic() + 10.0
    while len(taken) < 3 and time.monotonic() < deadline:
        message = take(subscription)
        if message is None:
            assert waiter.wait_for_message(WAIT_NS), 'the wait timed out with messages queued'
            continue
        taken.append(message)
    assert [m.data for m in taken] == [1.5, -2.0, 3.25]
    assert all(isinstance(m, Float64) for m in taken)
    assert take(subscription) is None and by_callback == []  # taken, so never passed twice
    # The executor hands the next message to the callback: both paths meet the same queue.
    publisher.publish(Float64(data=4.0))
    executor = SingleThreadedExecutor(context=node.context)
    executor.add_node(node)
    while not by_callback and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    assert [m.data for m in by_callback] == [4.0]


def test_a_raw_subscription_takes_the_cdr_bytes(node):
    subscription = node.create_subscription(Float64, TOPIC, lambda m: None, QOS, raw=True)
    publisher = node.create_publisher(Float64, TOPIC, QOS)
    matched(publisher, subscription)
    publisher.publish(Float64(data=0.125))
    waiter = SubscriptionWaitSet(node.context, [subscription])
    start = time.monotonic()
    waiter.wait(WAIT_NS)
    assert time.monotonic() - start < WAIT_NS * 1e-9 / 2  # woken by the message
    data = take(subscription)
    assert isinstance(data, bytes)
    assert deserialize_message(data, Float64).data == 0.125


def test_a_service_request_wakes_a_wait_set_given_the_service(node):
    subscription = node.create_subscription(Float64, TOPIC, lambda m: None, QOS)
    service = node.create_service(SetParameters, '/adapter_test/set', lambda req, res: res)
    client = node.create_client(SetParameters, '/adapter_test/set')
    assert client.wait_for_service(timeout_sec=10.0)
    waiter = SubscriptionWaitSet(node.context, [subscription], [service])
    client.call_async(SetParameters.Request())
    start = time.monotonic()
    assert waiter.wait_for_message(WAIT_NS) is False  # woken, but no message for it
    assert time.monotonic() - start < WAIT_NS * 1e-9 / 2  # by the request, not the timeout


def test_the_public_attributes_the_fast_path_reads_are_what_was_created(node):
    def on_message(message):
        return message

    subscription = node.create_subscription(Float64, TOPIC, on_message, QOS, raw=True)
    service = node.create_service(SetParameters, '/adapter_test/set', lambda req, res: res)
    assert subscription.callback is on_message
    assert subscription.msg_type is Float64 and subscription.raw is True
    assert service in list(node.services)


def test_the_error_of_a_publisher_whose_context_is_gone_is_the_adapters(isolated_ros_world):
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('adapter_test_gone', context=context)
    publisher = node.create_publisher(Float64, TOPIC, QOS)
    rclpy.shutdown(context=context)
    with pytest.raises(RCLError):
        publisher.wait_for_all_acked()
    node.destroy_node()
