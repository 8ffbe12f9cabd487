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
In view: the learner's energy servo, which sets up the next trial's exit speed.

In view the learner adds or removes energy with u = +-u_max sign(theta') until
the next exit's energy is the planned one. Its command is relative: it cancels
the feedback command (which it can compute), so the plant's saturated sum is the
pump torque.
"""

from __future__ import annotations

import math

from .catch_window import CatchWindow
from .trials import TrialPlan
from ..dynamics import angle_from_upright, energy_error, rk4_step
from ..feedback import CommandHistory, FeedbackController
from ..params import PendulumParams
from ..sensing import is_visible, Measurement

AT_REST_SPEED = 0.05  # rad/s: slower than this the pendulum is taken as at rest (held)
NEAR_TOP_ANGLE = 0.1  # rad from upright: the pendulum is near the top
UPRIGHT_ANGLE = 0.05  # rad from upright: close enough to push off the planned way
UPRIGHT_SPEED = 0.1  # rad/s: slow enough to push off the planned way
#: The brake reserve on a plant that is not the model (``LearnerConfig.distrust_model``):
#: braking starts where 0.8 u_max would do, so a gain down to 0.8 still brakes in time.
BRAKE_RESERVE = 0.8
BRAKE_RESERVE_SPEED = 1.0  # rad/s: planned exits slower than this brake without the reserve


def pump_command(
    m: Measurement,
    plan: TrialPlan | None,
    feedback: FeedbackController,
    window: CatchWindow,
    params: PendulumParams,
    tolerance: float,
    brake_reserve: float = 1.0,
    feedback_command: float | None = None,
    lead_ns: int = 0,
) -> float:
    """
    Return the learner's relative command (N m) that steers toward the plan's exit energy.

    The energy at the exit is the energy now plus the work u * (angle) still done
    before the edge. Energy is added at once; it is removed as late as possible, on
    the last stretch before the edge, where the pendulum moves fastest -- braking
    near the top could stall it (u_max = 3 N m beats gravity everywhere in the
    window, so late braking never does). ``tolerance`` (J) is close enough.
    ``brake_reserve`` (<= 1) starts braking where ``brake_reserve`` u_max would
    just remove the excess by the edge: below 1 leaves room for an actuator that
    gives less than it is told (the later samples then brake less).
    ``feedback_command`` (N m): what the feedback node commands, when it does not act
    on ``m`` itself (a filtered feedback); default ``feedback.command`` of ``m``.
    ``lead_ns``: how old ``m`` is when the command acts (sensor latency); the pump
    stops if the pendulum may leave view within that time and one period.
    """
    if feedback_command is None:
        feedback_command = feedback.command(m.theta, m.omega)
    if plan is None:
        return 0.0  # done: leave the pendulum to feedback
    target = window.exit_energy(plan.target_speed)
    work = target - float(energy_error(m.theta, m.omega, params))
    u_max = params.max_torque
    step_angle = abs(m.omega) * params.control_period  # rad swept this step
    offset = angle_from_upright(m.theta)
    direction = plan.direction
    if direction and feedback.in_region(m.theta, m.omega) and m.omega * direction <= AT_REST_SPEED:
        # The plan wants the other swing direction: let feedback bring the pendulum
        # near upright, then push off the planned way.
        if abs(offset) < UPRIGHT_ANGLE and abs(m.omega) < UPRIGHT_SPEED:
            return direction * u_max - feedback_command
        return 0.0
    if abs(m.omega) < AT_REST_SPEED and (work > 0.0 or abs(offset) < NEAR_TOP_ANGLE):
        # Nearly at rest (held by feedback): push off -- the planned way when
        # near the top, else toward the far edge, where there is room to gain energy.
        # Near the top it pushes even when the planned exit has less energy than
        # resting upright (a slow exit, below the homoclinic speed): upright is an
        # equilibrium, and waiting for it to tip over by itself took minutes.
        near_top = abs(offset) < NEAR_TOP_ANGLE
        push = (direction or 1) if near_top else -math.copysign(1.0, offset)
        pump = push * u_max
    elif abs(work) <= tolerance or m.omega == 0.0:
        pump = 0.0
    elif work > 0.0:
        pump = math.copysign(min(u_max, work / step_angle), m.omega)
    else:
        ahead = params.visible_half_width - offset * math.copysign(1.0, m.omega)
        # The reserve only for fast exits: braking early on a slow one could stall it.
        reserve = brake_reserve if plan.target_speed >= BRAKE_RESERVE_SPEED else 1.0
        if reserve * u_max * (ahead - step_angle) <= -work:
            pump = -math.copysign(min(u_max, -work / step_angle), m.omega)
        else:
            pump = 0.0
    theta_next, omega_next = rk4_step(m.theta, m.omega, pump, params)
    for _ in range(max(0, lead_ns) // params.control_period_ns):
        if not is_visible(theta_next, params):
            break
        theta_next, omega_next = rk4_step(theta_next, omega_next, pump, params)
    if not is_visible(theta_next, params):
        pump = 0.0  # never push it across the edge: the trigger's exit estimate assumes no torque
    return pump - feedback_command


def latency_pump(
    m: Measurement,
    plan: TrialPlan | None,
    feedback: FeedbackController,
    window: CatchWindow,
    params: PendulumParams,
    tolerance: float,
    brake_reserve: float,
    feedback_command: float | None,
    lead_ns: int,
    held_pump: float | CommandHistory,
) -> tuple[float, CommandHistory]:
    """
    Return (relative command N m, the torques held) for a sample ``lead_ns`` old.

    A late sample (sensor latency) shows the pendulum where it was ``lead_ns`` ago:
    the pump dead-reckons it to now with the torque the plant held since and
    steers from there, so that a servo behind the sensor does not overshoot its
    target or push across the edge. ``held_pump`` is what this function returned
    the last time (a :class:`~pendulum_ros.core.feedback.CommandHistory` of the
    total torque: the pump's, or the feedback's where the pump gave none; a float
    at the start). With ``lead_ns`` = 0 the command is :func:`pump_command`'s.
    """
    history = held_pump if isinstance(held_pump, CommandHistory) else CommandHistory()
    if feedback_command is None:
        feedback_command = feedback.command(m.theta, m.omega)
    dt_ns = params.control_period_ns
    now_ns = m.t_ns + max(0, lead_ns)
    last_ns = history.entries[-1][0]
    if last_ns < now_ns - dt_ns:
        # Not called since (the trigger fired, a catch was judged): feedback alone held it.
        history.hold(max(last_ns + dt_ns, m.t_ns), feedback_command)
    seen = m
    if lead_ns > 0:
        theta, omega = m.theta, m.omega
        for torque in history.torques(m.t_ns, lead_ns // dt_ns, dt_ns):
            theta, omega = rk4_step(theta, omega, torque, params)
        seen = Measurement(now_ns, float(theta), float(omega))
        if not is_visible(seen.theta, params):
            history.hold(now_ns, 0.0)
            return -feedback_command, history  # it has left view by now: no torque
    command = pump_command(
        seen, plan, feedback, window, params, tolerance, brake_reserve, feedback_command
    )
    history.hold(now_ns, command + feedback_command)
    return command, history
