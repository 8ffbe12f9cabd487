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
Partial sensing: the state is measured only inside the visible window.

Observation (what a sensor sample carries when there is one):

| element | meaning                         | unit  | range              |
|---------|---------------------------------|-------|--------------------|
| theta   | angle, wrapped                  | rad   | [pi - w, pi + w]   |
| omega   | angular velocity                | rad/s | unbounded          |

Outside the window there is no measurement at all (``observe`` returns
``None``; the plant node publishes nothing). The decision boundary is the edge
of the window; its crossing time is estimated from the last visible sample.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from .dynamics import angle_from_upright, angular_acceleration, rk4_step, wrap_angle
from .errors import StateError
from .params import PendulumParams


@dataclass(frozen=True)
class Measurement:
    """One sensor sample: time (integer ns), angle (rad, in [0, 2 pi)), rate (rad/s)."""

    t_ns: int
    theta: float
    omega: float


def check_state(theta: float, omega: float) -> None:
    """Raise :class:`StateError` unless both components are finite numbers."""
    for name, value in (('theta', theta), ('omega', omega)):
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise StateError(f"state component '{name}' must be a finite number, got {value!r}")


def is_visible(theta, params: PendulumParams):
    """Tell where the sensor sees the pendulum: True where |theta - pi| (wrapped) <= w."""
    return abs(angle_from_upright(theta)) <= params.visible_half_width


def observe(t_ns: int, theta: float, omega: float, params: PendulumParams) -> Measurement | None:
    """Measure like the sensor: a :class:`Measurement` inside the visible window, else None."""
    if not is_visible(theta, params):
        return None
    return Measurement(int(t_ns), float(wrap_angle(theta)), float(omega))


def predicted_exit_time_ns(measurement: Measurement, params: PendulumParams) -> int | None:
    """
    Estimated decision-boundary crossing time if this is the last visible sample.

    The pendulum coasts while in view and outside the feedback region (both
    controllers command zero there), so the model tells from the sample alone
    whether the next sample, one control period later, will still be visible:
    one RK4 step with zero torque, exactly what the plant integrates. If it
    will not, the sample is the last one before the sensor goes dark and the
    crossing time of the window edge |theta - pi| = w is returned (integer ns,
    in [t, t + dt]); otherwise ``None``.

    The crossing time within the step solves x1(s) = x1 + omega s +
    1/2 alpha s^2 = +-w (x1 = theta - pi, alpha the unforced acceleration; +w
    for omega > 0, -w for omega < 0), exact to O(dt^3) -- about 1e-11 s for the
    defaults, far below the 1 ms resolution of the burn.
    """
    theta_next, _ = rk4_step(measurement.theta, measurement.omega, 0.0, params)
    if is_visible(theta_next, params):
        return None
    dt = params.control_period
    omega = measurement.omega
    distance = math.copysign(params.visible_half_width, omega) - angle_from_upright(
        measurement.theta
    )
    alpha = float(angular_acceleration(measurement.theta, 0.0, params))
    discriminant = omega * omega + 2.0 * alpha * distance
    if omega == 0.0 or discriminant < 0.0:
        s = dt  # degenerate (turning point at the edge): the step's end is the best bound
    else:
        # First root s >= 0 of 1/2 alpha s^2 + omega s - distance = 0, in the
        # cancellation-free form 2 d / (omega + sign(omega) sqrt(D)).
        s = 2.0 * distance / (omega + math.copysign(math.sqrt(discriminant), omega))
    s = min(max(s, 0.0), dt)
    return measurement.t_ns + int(round(s * 1e9))
