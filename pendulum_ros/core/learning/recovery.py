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
Out of view: when a trip's return is overdue, and how the learner brings the pendulum back.

Out of view the learner knows the state only by dead reckoning: the model, the
last sighting (the exit sample) and the torques since, which are all known (the
burn only). A trip whose return has not come by the dead-reckoned return time
plus a margin (capped by ``max_trip_time``) is overdue; the learner then pumps
energy in phase with the predicted velocity until the pendulum must come back.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

from .config import LearnerConfig
from .trials import TrialPlan
from ..controller import Firing
from ..dynamics import energy_error, rk4_step
from ..params import PendulumParams
from ..sensing import is_visible, Measurement

RECOVERY_HORIZON_NS = 20_000_000_000  # ns: the longest recovery planned
BLIND_WAIT_NS = 2_000_000_000  # ns after a dead-reckoned recovery before the blind holds
BLIND_HOLD_NS = 3_000_000_000  # ns of each blind constant-torque hold (about one swing)
BLIND_HOLDS = 20  # holds, alternating in sign, before the recovery gives up
BOOST_CLEARANCE = 0.5  # rad: a boost out of view stops this far before the window
BOOST_SHORTFALL = 0.5  # J short of the plan's exit energy before a free trip is boosted
BOOST_EXTRA = 0.3  # J above the plan's exit energy that a boost aims at


@dataclass
class Trip:
    """A trip out of view in progress."""

    firing: Firing
    exit_sample: Measurement
    energy_out: float  # e0, J
    plan: TrialPlan | None  # None: a free trip
    deadline_ns: int  # overdue when no sample has come by then
    recovery_from_ns: int | None = None  # when the recovery was planned (it is a function of this)
    boost: list[tuple[int, float]] = field(default_factory=list)  # (t_ns, N m) switch points


def burn_torque_at(firing: Firing, t_ns: int) -> float:
    """Return the firing's torque (N m) in force at ``t_ns``."""
    return firing.torque if firing.burn_start_ns <= t_ns < firing.burn_end_ns else 0.0


def expected_trip_ns(
    exit_sample: Measurement,
    firing: Firing,
    params: PendulumParams,
    window_edge: float,
    max_trip_time: float,
) -> int | None:
    """
    Return the dead-reckoned trip time (ns, crossing to return), None if it cannot return.

    ``window_edge`` is the energy error (J) that just reaches the window: below it
    after the burn the pendulum never comes back into view.
    """
    theta, omega = exit_sample.theta, exit_sample.omega
    dt_ns = params.control_period_ns
    t_ns = exit_sample.t_ns
    limit = exit_sample.t_ns + int(max_trip_time * 1e9)
    left = False
    while t_ns < limit:
        theta, omega = rk4_step(theta, omega, burn_torque_at(firing, t_ns), params)
        t_ns += dt_ns
        visible = is_visible(theta, params)
        if left and visible:
            return t_ns - firing.crossing_time_ns
        left |= not visible
        burnt = t_ns >= firing.burn_end_ns
        if burnt and left and energy_error(theta, omega, params) < window_edge:
            return None  # too little energy left to reach the window ever again
    return None


def trip_deadline_ns(
    exit_sample: Measurement,
    firing: Firing,
    params: PendulumParams,
    config: LearnerConfig,
    window_edge: float,
) -> int:
    """
    Return when a trip is overdue (ns): its expected return plus ``overdue_margin``.

    If the model says it cannot return, the end of the burn stands for the return
    (``config.distrust_model`` False) or ``max_trip_time`` does (True: the model
    is not the plant, which may return with more energy than the model says, and
    late); either is capped by ``max_trip_time``.
    """
    expected = expected_trip_ns(exit_sample, firing, params, window_edge, config.max_trip_time)
    if expected is None:
        expected = max(firing.burn_end_ns - firing.crossing_time_ns, 0)
        if config.distrust_model:
            expected = int(config.max_trip_time * 1e9)
    expected = min(expected, int(config.max_trip_time * 1e9))
    return firing.crossing_time_ns + expected + int(round(config.overdue_margin * 1e9))


def recovery_schedule(
    trip: Trip,
    t_ns: int,
    params: PendulumParams,
    target_energy: float,
    blind_fallback: bool = False,
) -> list[tuple[int, float]]:
    """
    Return the recovery planned at ``t_ns``: (t_ns, torque N m) switch points.

    Dead-reckon from the exit sample to ``t_ns``, then pump u_max in phase with the
    predicted theta' until the energy error reaches ``target_energy`` J; the last
    switch point turns the torque off.

    ``blind_fallback``: on a plant that is not the model the dead reckoning may be
    out of phase after a few seconds, and the pendulum may still not come back.
    Then, :data:`BLIND_WAIT_NS` after the pumping, the schedule holds +u_max and
    -u_max in turn for :data:`BLIND_HOLD_NS` each: a constant torque is a tilt of
    the potential, so during a hold the swing reaches u_max times its angle swept
    (several J) further in the torque's direction, whatever its phase -- into view.
    The first sample cancels the rest of the schedule.
    """
    firing = trip.firing
    theta, omega = trip.exit_sample.theta, trip.exit_sample.omega
    dt_ns = params.control_period_ns
    k_ns = trip.exit_sample.t_ns
    while k_ns < t_ns:  # the torques since the last sample are all known: the burn only
        theta, omega = rk4_step(theta, omega, burn_torque_at(firing, k_ns), params)
        k_ns += dt_ns
    schedule: list[tuple[int, float]] = []
    current = None
    limit = k_ns + RECOVERY_HORIZON_NS
    while k_ns < limit and float(energy_error(theta, omega, params)) < target_energy:
        torque = math.copysign(params.max_torque, omega) if omega != 0 else params.max_torque
        if torque != current:
            schedule.append((k_ns, torque))
            current = torque
        theta, omega = rk4_step(theta, omega, torque, params)
        k_ns += dt_ns
    schedule.append((k_ns, 0.0))
    if blind_fallback:
        k_ns += BLIND_WAIT_NS
        for hold in range(BLIND_HOLDS):
            schedule.append((k_ns, params.max_torque * (1.0 if hold % 2 == 0 else -1.0)))
            k_ns += BLIND_HOLD_NS
        schedule.append((k_ns, 0.0))
    return schedule


def boost_schedule(
    exit_sample: Measurement, firing: Firing, params: PendulumParams, planned_energy: float
) -> list[tuple[int, float]]:
    """
    Return a free trip's energy boost out of view: (t_ns, torque N m) switch points.

    Only for an unburnt exit :data:`BOOST_SHORTFALL` J or more short of the plan's
    exit energy ``planned_energy``; the boost aims :data:`BOOST_EXTRA` J above it
    (the pump in view brakes the rest).

    On a lossy plant the pump in view adds at most u_max times the window's width
    per pass, which friction may take again out of view: fast exits are then out of
    the pump's reach. Out of view a torque along theta' adds energy whatever the
    phase (theta' keeps its sign on the way round), so the learner pushes along the
    exit direction from the crossing until the dead-reckoned energy error reaches
    that, stopping :data:`BOOST_CLEARANCE` rad before the far edge of the window at
    the latest.
    """
    energy_out = float(energy_error(exit_sample.theta, exit_sample.omega, params))
    if firing.burns or energy_out >= planned_energy - BOOST_SHORTFALL:
        return []
    target_energy = planned_energy + BOOST_EXTRA
    torque = firing.direction * params.max_torque
    theta, omega = exit_sample.theta, exit_sample.omega
    dt_ns = params.control_period_ns
    k_ns = exit_sample.t_ns
    start = firing.crossing_time_ns
    limit = exit_sample.t_ns + RECOVERY_HORIZON_NS
    while k_ns < limit:
        pushing = k_ns >= start
        if pushing and float(energy_error(theta, omega, params)) >= target_energy:
            break
        ahead = (exit_sample.theta + firing.direction * 2.0 * math.pi) - theta
        if firing.direction * ahead < 2.0 * params.visible_half_width + BOOST_CLEARANCE:
            break  # nearly back at the window's far edge
        theta, omega = rk4_step(theta, omega, torque if pushing else 0.0, params)
        k_ns += dt_ns
    end = max(k_ns, start)
    return [(start, torque), (end, 0.0)] if end > start else []
