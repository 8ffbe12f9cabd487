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
The messages a controller exchanges with the plant: samples in, commands out.

The command message (one topic per controller, ``/pendulum/command/<source>``)
is a ``trajectory_msgs/JointTrajectory``, the standard "effort plan" type:

* ``header.stamp``: the time the controller answers (the sample's stamp, or the
  timer deadline it acted on);
* ``points[0]``: ``effort = [u]`` (N m) held from then on, time_from_start 0;
* ``points[1]`` (only if the controller knows it will act without a sample):
  time_from_start = its next switch time minus the stamp, ``effort = [u_next]``.

* ``points[2]`` (feedforward only, after ``points[1]``): the switch after that, the
  same way. With it an answer carries the trigger's whole plan (a firing switches at
  most twice), which the feedback node's filter models (``core.feedforward_view``).

The second point is the conservative lookahead of the lockstep protocol; it
travels in the same message as the command it qualifies, so no ordering across
topics is ever assumed (DDS gives none).

* ``header.frame_id`` (optional): space-separated tags.
  :data:`AWAIT_NEAR_EDGE`, the source's waiting rule in lockstep: "my answer to a
  sample can differ from (0 N m, no wake-up) only on a sample from which the
  pendulum may leave the window within one step, or while I hold a non-zero command
  or a wake-up"; the plant then waits for it only on such samples and on sync samples
  (every ``SYNC_EVERY``-th tick; ``core.lockstep.CommandBook.awaited_on_sample``).
  The source must still process every sample, in order, and answer at least those
  (``core.lockstep.near_edge_answer_owed``); it may leave out the others. Without it
  the plant waits for the answer to every sample.
  :data:`ANSWERS_SAMPLE`: the answer is to the sample of its stamp (not to a wake-up).

The sample (``/joint_states``, ``sensor_msgs/JointState``): ``header.stamp`` is the
instant it describes. A lockstep plant delivering it later (sensor latency, jitter)
says when in ``header.frame_id``: :data:`DELIVERED_PREFIX` followed by the tick (ns of
sim time) it went out at, the receiver's clock on arrival, which ``/clock`` cannot
give (published only every few ticks, and on another topic: no order with the
sample). Absent on a sample delivered at its own tick and in realtime, where the
receiver's clock is its own (:func:`read_delivered_ns`).
"""

from __future__ import annotations

import math
from typing import Callable

from builtin_interfaces.msg import Duration, Time
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from .qos import SENSOR_QOS
from ..core.feedforward_view import FeedforwardPlan
from ..core.sensing import Measurement
from ..core.topics import JOINT_NAME, JOINT_STATES_TOPIC

NS_PER_S = 1_000_000_000
# header.frame_id of an answer that declares the near-edge waiting rule (module docstring).
AWAIT_NEAR_EDGE = 'pendulum_ros/await:near_edge'
# header.frame_id tag of an answer to the sample of its stamp (module docstring).
ANSWERS_SAMPLE = 'pendulum_ros/answer:sample'
# header.frame_id of a sample delivered after its stamp in lockstep, before the tick (ns).
DELIVERED_PREFIX = 'pendulum_ros/delivered:'


def ns_to_time(t_ns: int) -> Time:
    """Return the ``builtin_interfaces/Time`` of ``t_ns`` (ns)."""
    return Time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)


def time_to_ns(stamp: Time) -> int:
    """Return a ``builtin_interfaces/Time`` in ns."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def ns_to_duration(d_ns: int) -> Duration:
    """Return the ``builtin_interfaces/Duration`` of ``d_ns`` (ns)."""
    return Duration(sec=d_ns // NS_PER_S, nanosec=d_ns % NS_PER_S)


def duration_ns(offset: Duration) -> int:
    """Return a ``builtin_interfaces/Duration`` in ns."""
    return offset.sec * NS_PER_S + offset.nanosec


def read_sample(message: JointState) -> Measurement | None:
    """
    Return the core Measurement a sensor JointState carries, or None for a malformed one.

    Malformed: not exactly one position and velocity, or a non-finite value. The
    caller drops and counts it, never acts on it.
    """
    if len(message.position) != 1 or len(message.velocity) != 1:
        return None
    theta, omega = message.position[0], message.velocity[0]
    if not (math.isfinite(theta) and math.isfinite(omega)):
        return None
    return Measurement(time_to_ns(message.header.stamp), theta, omega)


def sample_message(m: Measurement, origin_ns: int = 0, tick_ns: int | None = None) -> JointState:
    """
    Return the sensor message of sample ``m``, stamped ``origin_ns`` + its instant.

    ``tick_ns`` (same origin): when it is delivered (lockstep), said if later than ``m``.
    """
    message = JointState(name=[JOINT_NAME], position=[m.theta], velocity=[m.omega])
    message.header.stamp = ns_to_time(origin_ns + m.t_ns)
    if tick_ns is not None and tick_ns > m.t_ns:
        message.header.frame_id = f'{DELIVERED_PREFIX}{origin_ns + tick_ns}'
    return message


def read_delivered_ns(message: JointState) -> int | None:
    """Return the tick (ns) a lockstep plant says it delivered the sample at, or None."""
    frame = message.header.frame_id
    if not frame.startswith(DELIVERED_PREFIX):
        return None
    digits = frame[len(DELIVERED_PREFIX):]
    if not digits.isdigit() or int(digits) < time_to_ns(message.header.stamp):
        return None  # malformed, or before the instant it describes: not believed
    return int(digits)


class SampleInput:
    """
    A controller's subscription of ``/joint_states``: well-formed samples reach ``on_measurement``.

    A malformed or non-finite sample is dropped and counted in :attr:`dropped`.
    :attr:`subscription` is what ``participant.spin_with_sample_fast_path`` takes from.
    ``with_delivery``: ``on_measurement(measurement, delivered_ns)`` with the tick the
    plant says it delivered the sample at (:func:`read_delivered_ns`, None if unsaid).
    """

    def __init__(
        self, node: Node, on_measurement: Callable[..., None], with_delivery: bool = False
    ):
        self.on_measurement = on_measurement
        self.with_delivery = with_delivery
        self.dropped = 0
        self.subscription = node.create_subscription(
            JointState, JOINT_STATES_TOPIC, self.on_message, SENSOR_QOS
        )

    def on_message(self, message: JointState) -> None:
        """Pass a well-formed sample on; count a malformed one."""
        measurement = read_sample(message)
        if measurement is None:
            self.dropped += 1
            return
        if self.with_delivery:
            self.on_measurement(measurement, read_delivered_ns(message))
        else:
            self.on_measurement(measurement)


def make_command(
    stamp_ns: int,
    effort: float,
    next_switch_ns: int | None = None,
    next_effort: float = 0.0,
    *,
    near_edge_only: bool = False,
    then: tuple[int, float] | None = None,
    answers_sample: bool = False,
) -> JointTrajectory:
    """Return a controller's answer; ``then``: (ns, N m) points[2] (module docstring)."""
    message = JointTrajectory()
    message.header.stamp = ns_to_time(stamp_ns)
    tags = (AWAIT_NEAR_EDGE, near_edge_only), (ANSWERS_SAMPLE, answers_sample)
    message.header.frame_id = ' '.join(tag for tag, said in tags if said)
    message.joint_names = [JOINT_NAME]
    message.points.append(JointTrajectoryPoint(effort=[float(effort)]))  # N m
    switches = [] if next_switch_ns is None else [(next_switch_ns, next_effort)]
    if switches and then is not None:
        switches.append(then)
    for switch_ns, value in switches:
        message.points.append(
            JointTrajectoryPoint(
                effort=[float(value)],  # N m
                time_from_start=ns_to_duration(switch_ns - stamp_ns),
            )
        )
    return message


def read_command(message: JointTrajectory) -> tuple[int, float, int | None]:
    """
    Return (stamp ns, effort N m, next switch ns or None) of a command.

    Raises ValueError if it is malformed or its effort is not finite.
    """
    if len(message.points) not in (1, 2, 3) or len(message.points[0].effort) != 1:
        raise ValueError('expected 1 or 2 points (3 with the switch after) of one effort each')
    effort = float(message.points[0].effort[0])
    if not math.isfinite(effort):
        raise ValueError(f'non-finite effort {effort!r}')
    stamp_ns = time_to_ns(message.header.stamp)
    next_ns = None
    if len(message.points) >= 2:
        next_ns = stamp_ns + duration_ns(message.points[1].time_from_start)
    return stamp_ns, effort, next_ns


def read_next_effort(message: JointTrajectory) -> float | None:
    """Return the effort announced for the next switch (points[1]); None if none or not finite."""
    if len(message.points) < 2 or len(message.points[1].effort) != 1:
        return None
    effort = float(message.points[1].effort[0])
    return effort if math.isfinite(effort) else None


def read_plan(message: JointTrajectory) -> FeedforwardPlan | None:
    """Return the whole plan an answer carries (every point), None if malformed."""
    try:
        stamp_ns, effort, _ = read_command(message)
    except ValueError:
        return None
    switches = []
    for point in message.points[1:]:
        if len(point.effort) != 1 or not math.isfinite(point.effort[0]):
            return None
        switches.append((stamp_ns + duration_ns(point.time_from_start), float(point.effort[0])))
    return FeedforwardPlan(stamp_ns, effort, tuple(switches))


def read_await_policy(message: JointTrajectory) -> bool:
    """Return True if the answer declares its source awaited only near the window edge."""
    return AWAIT_NEAR_EDGE in message.header.frame_id.split()


def read_answers_sample(message: JointTrajectory) -> bool:
    """Return True if the answer is to the sample of its stamp (not to a wake-up)."""
    return ANSWERS_SAMPLE in message.header.frame_id.split()
