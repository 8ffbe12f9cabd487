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
What every node shares: topic names and QoS, parameters, the command message, main().

The command message (one topic per controller, ``/pendulum/command/<source>``)
is a ``trajectory_msgs/JointTrajectory``, the standard "effort plan" type:

* ``header.stamp``: the time the controller answers (the sample's stamp, or the
  timer deadline it acted on);
* ``points[0]``: ``effort = [u]`` (N m) held from then on, time_from_start 0;
* ``points[1]`` (only if the controller knows it will act without a sample):
  time_from_start = its next switch time minus the stamp, ``effort = [u_next]``.

The second point is the conservative lookahead of the lockstep protocol; it
travels in the same message as the command it qualifies, so no ordering across
topics is ever assumed (DDS gives none).

* ``header.frame_id`` (optional): the source's waiting rule in lockstep.
  Empty (the default): the plant waits for the answer to every sample.
  :data:`AWAIT_NEAR_EDGE`: "my answer to a sample can differ from (0 N m, no
  wake-up) only on a sample from which the pendulum may leave the window within
  one step, or while I hold a non-zero command or a wake-up"; the plant then waits
  for it only on such samples and on sync samples (every ``SYNC_EVERY``-th tick;
  ``core.lockstep.CommandBook.awaited_on_sample``). The source must still process
  every sample, in order, and answer at least those
  (``core.lockstep.near_edge_answer_owed``); it may leave out the others.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from typing import Callable, Iterable

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
import rclpy
from rclpy.duration import Duration as RclpyDuration
from rclpy.exceptions import InvalidHandle, ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from ..core.errors import PendulumError
from ..core.params import load_params, PARAMETER_SPECS, PendulumParams
from ..core.sensing import Measurement
from ..core.topics import (  # noqa: F401 (re-exported for the nodes)
    command_topic,
    EVENTS_TOPIC,
    GROUND_TRUTH_TOPIC,
    JOINT_NAME,
    JOINT_STATES_TOPIC,
    KICK_TOPIC,
    TABLE_TOPIC,
)
from ..paths import default_params_file, use_fastdds_profile



def reliable(
    depth: int, transient_local: bool = False, lease_s: float | None = None
) -> QoSProfile:
    profile = QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if transient_local
        else DurabilityPolicy.VOLATILE,
    )
    if (
        lease_s is not None
    ):  # automatic liveliness: a reader learns within lease_s that the writer's process died
        profile.liveliness = LivelinessPolicy.AUTOMATIC
        profile.liveliness_lease_duration = RclpyDuration(nanoseconds=int(lease_s * 1e9))
    return profile


# Lockstep must lose nothing: reliable everywhere, histories deep enough that a
# burst (free integration publishes ground truth every tick) never overwrites.
SENSOR_QOS = reliable(1000)  # controllers are never behind (lockstep waits); recorders may be
GROUND_TRUTH_QOS = reliable(
    10000
)  # 10 s of ticks: a recorder may lag while the plant integrates freely
# Commands carry a liveliness lease: a realtime plant zeroes the command of a source whose
# process died (it would hold its last command forever otherwise). Publisher and
# subscription must both use this profile (a writer offering no lease is incompatible).
COMMAND_LEASE_S = 0.5
COMMAND_QOS = reliable(100, lease_s=COMMAND_LEASE_S)
CLOCK_QOS = reliable(
    1
)  # rclpy's TimeSource subscribes best-effort depth 1: the plant republishes while it waits
EVENTS_QOS = reliable(100, transient_local=True)  # a late monitor still sees the recent firings
TABLE_QOS = reliable(
    1, transient_local=True
)  # the latest table, also for a late-starting feedforward node
KICK_QOS = reliable(10)


def read_sample(message) -> Measurement | None:
    """
    The core Measurement a sensor JointState carries, or None for a malformed one
    (not exactly one position and velocity, or a non-finite value): the callback
    drops and counts it, never acts on it.
    """
    if len(message.position) != 1 or len(message.velocity) != 1:
        return None
    theta, omega = message.position[0], message.velocity[0]
    if not (math.isfinite(theta) and math.isfinite(omega)):
        return None
    return Measurement(time_to_ns(message.header.stamp), theta, omega)


def status_array(
    stamp_ns: int, source: str, level, message: str, values: dict[str, str]
) -> DiagnosticArray:
    """
    One event as a DiagnosticArray: a readable ``message`` and key/value pairs, named
    ``pendulum/<source>`` (what Foxglove's diagnostics panels and ``ros2 topic echo`` show).
    """
    array = DiagnosticArray()
    array.header.stamp = ns_to_time(stamp_ns)
    array.status.append(
        DiagnosticStatus(
            level=level,
            name=f'pendulum/{source}',
            hardware_id='pendulum_joint',
            message=message,
            values=[KeyValue(key=k, value=v) for k, v in values.items()],
        )
    )
    return array


def ns_to_time(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def time_to_ns(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def ns_to_duration(d_ns: int) -> Duration:
    return Duration(sec=d_ns // 1_000_000_000, nanosec=d_ns % 1_000_000_000)


AWAIT_NEAR_EDGE = (
    'pendulum_ros/await:near_edge'  # header.frame_id of an answer: see the module docstring
)


def make_command(
    stamp_ns: int,
    effort: float,
    next_switch_ns: int | None = None,
    next_effort: float = 0.0,
    *,
    near_edge_only: bool = False,
) -> JointTrajectory:
    """A controller's answer (see the module docstring)."""
    message = JointTrajectory()
    message.header.stamp = ns_to_time(stamp_ns)
    if near_edge_only:
        message.header.frame_id = AWAIT_NEAR_EDGE
    message.joint_names = [JOINT_NAME]
    message.points.append(JointTrajectoryPoint(effort=[float(effort)]))  # N m
    if next_switch_ns is not None:
        message.points.append(
            JointTrajectoryPoint(
                effort=[float(next_effort)],
                time_from_start=ns_to_duration(next_switch_ns - stamp_ns),
            )
        )
    return message


def read_command(message: JointTrajectory) -> tuple[int, float, int | None]:
    """(stamp ns, effort N m, next switch ns or None); ValueError if malformed or non-finite."""
    if len(message.points) not in (1, 2) or len(message.points[0].effort) != 1:
        raise ValueError('expected 1 or 2 points with one effort each')
    effort = float(message.points[0].effort[0])
    if not math.isfinite(effort):
        raise ValueError(f'non-finite effort {effort!r}')
    stamp_ns = time_to_ns(message.header.stamp)
    next_ns = None
    if len(message.points) == 2:
        offset = message.points[1].time_from_start
        next_ns = stamp_ns + offset.sec * 1_000_000_000 + offset.nanosec
    return stamp_ns, effort, next_ns


def read_next_effort(message: JointTrajectory) -> float | None:
    """The announced effort at the next switch (points[1]), None if there is none or it is not finite."""
    if len(message.points) != 2 or len(message.points[1].effort) != 1:
        return None
    effort = float(message.points[1].effort[0])
    return effort if math.isfinite(effort) else None


def read_await_policy(message: JointTrajectory) -> bool:
    """True if the answer declares the source awaited only near the window edge."""
    return message.header.frame_id == AWAIT_NEAR_EDGE


# --- parameters ----------------------------------------------------------------------


def float_descriptor(
    description: str, unit: str, low: float, high: float, read_only: bool = False
) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description=f'{description} [{unit}]',
        floating_point_range=[
            FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
        ],
        read_only=read_only,
    )


def int_descriptor(description: str, low: int, high: int) -> ParameterDescriptor:
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description=description,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )


def plain_descriptor(kind: int, description: str, read_only: bool = False) -> ParameterDescriptor:
    return ParameterDescriptor(type=kind, description=description, read_only=read_only)


def declare_physical_parameters(node: Node) -> PendulumParams:
    """
    Declare the shared physical parameters (config/pendulum.yaml) and build them.

    Defaults are the file's values, so a node started without --params-file uses
    the shipped file; values given on the command line or in another file win.
    Read-only: the physics of a running graph does not change under it.
    """
    defaults = load_params(default_params_file())
    for name, spec in PARAMETER_SPECS.items():
        node.declare_parameter(
            name,
            getattr(defaults, name),
            float_descriptor(
                spec.description, spec.unit, spec.minimum, spec.maximum, read_only=True
            ),
        )
    values = {name: node.get_parameter(name).value for name in PARAMETER_SPECS}
    return PendulumParams(**values)


def add_validator(node: Node, validators: dict[str, Callable[[object], str | None]]) -> None:
    """
    On-set callback: each validator returns None or the reason the value is refused.

    Ranges in the descriptors are checked by rclpy itself before this runs; this
    catches what a range cannot say (a file that does not parse, a list that does
    not match another). A refusal names the parameter; the node keeps running.
    """

    def on_set(parameters) -> SetParametersResult:
        for parameter in parameters:
            check = validators.get(parameter.name)
            reason = check(parameter.value) if check else None
            if reason:
                node.get_logger().warning(
                    f"refused parameter '{parameter.name}' = {parameter.value!r}: {reason}"
                )
                return SetParametersResult(successful=False, reason=f'{parameter.name}: {reason}')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


# --- main ----------------------------------------------------------------------------


FLUSH_BUDGET = 3.5  # s (wall) for all of a node's publishers together, see wait_for_acks


def wait_for_acks(publishers: Iterable, budget: float = FLUSH_BUDGET) -> float:
    """
    Wait until every reader has acknowledged what ``publishers`` sent (s waited).

    A reliable writer that goes away takes its unacknowledged samples with it, so a
    recorder could miss the last messages of a run. Readers acknowledge in answer to
    the writer's heartbeat: every 0.1 s with config/fastdds.xml, every 3 s with Fast
    DDS's defaults. The heartbeats of the publishers run concurrently, hence one
    budget for all. Stops early, without error, once the context is gone.
    """
    start = time.monotonic()
    for publisher in publishers:
        left = budget - (time.monotonic() - start)
        try:
            if left <= 0 or not publisher.wait_for_all_acked(
                RclpyDuration(nanoseconds=int(left * 1e9))
            ):
                break
        except (InvalidHandle, _rclpy.RCLError):
            break
    return time.monotonic() - start


_stop_signals: list[int] = []


def stop_requested() -> bool:
    """A SIGINT or SIGTERM arrived (only for nodes run with ``run_node(own_signals=True)``)."""
    return bool(_stop_signals)


def run_node(
    factory: Callable[[], Node],
    spin: Callable[[Node], None] | None = None,
    finish: Callable[[Node], None] | None = None,
    own_signals: bool | None = None,
) -> int:
    """
    Init rclpy, make the node, spin it (or run ``spin(node)``), always destroy it;
    no traceback on Ctrl-C. Fast DDS gets the package's profile (config/fastdds.xml)
    unless one was chosen.

    By default rclpy's own handlers turn SIGINT/SIGTERM into a shutdown of the
    context, at any point of the node's work. With ``own_signals`` (implied by a
    ``finish``) a signal only sets :func:`stop_requested`, on which ``spin`` must
    return or raise ``ExternalShutdownException`` soon (the participants' loops look
    every 10 ms, the plant's at least every 0.1 s of waiting); the context stays
    up until the node is destroyed. So ``finish(node)`` (run when ``spin`` returned)
    can still let the readers acknowledge the node's last messages, which is
    impossible once rclpy has shut down, and no publish or wait of the node ever
    meets a context shut down under it.
    """
    if own_signals is None:
        own_signals = finish is not None
    if own_signals:  # first: a signal during rclpy.init or the node's construction is kept too
        for number in (signal.SIGINT, signal.SIGTERM):
            signal.signal(number, lambda received, _frame: _stop_signals.append(received))
    use_fastdds_profile()
    if own_signals:
        rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    else:
        rclpy.init(args=sys.argv)
    node = None
    try:
        node = factory()
        (spin or rclpy.spin)(node)
        if finish is not None:
            finish(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (
        PendulumError,
        ParameterException,
    ) as error:  # a bad start-up value: one line, no traceback
        print(f'{sys.argv[0]}: error: {error}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0
