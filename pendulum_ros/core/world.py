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
The uncertain world applied tick by tick: sensor channel, actuator, true dynamics.

:class:`~pendulum_ros.core.plant.Plant` owns one :class:`UncertainWorld` when an
:class:`~pendulum_ros.core.uncertainty.Uncertainty` is active. Per control tick
k (t_k = k dt):

1. sensor: if the true angle is in the window, a sample of the state at t_k is
   taken; it is lost with probability ``sensor_dropout``; otherwise noise is
   added (sigma times 1 + growth |theta - pi|) and it is due at
   t_k + latency + jitter_k, never before the sample taken before it (order
   kept). Every sample due by t_k is delivered at tick k, stamped t_k' (the
   instant it describes).
2. actuator: the command held over [t_k, t_k+1) is the controllers' saturated
   command of tick k - n (n = actuator delay in ticks, 0 N m before the
   start), times ``actuator_gain``, plus torque noise, plus the disturbance
   while the pendulum is out of view.
3. dynamics: one RK4 step of the true plant (mass, length, gravity ratios and
   friction), :func:`~pendulum_ros.core.uncertainty.true_rk4_step`.

The batch kernel (:mod:`pendulum_ros.core.trial_kernel`) performs the same
operations in the same order.
"""

from __future__ import annotations

from collections import deque

from .dynamics import angle_from_upright, rk4_step, wrap_angle
from .params import PendulumParams
from .sensing import is_visible, Measurement
from .uncertainty import (
    disturbance_coefficients,
    STREAMS,
    ticks_of,
    TickStream,
    true_model,
    true_rk4_step,
    Uncertainty,
)


class UncertainWorld:
    """The sensor channel, actuator and true dynamics of one seeded run (``trial`` key)."""

    def __init__(self, params: PendulumParams, uncertainty: Uncertainty, trial=()):
        self.params = params
        self.uncertainty = uncertainty
        seed = uncertainty.seed
        self.streams = {
            name: TickStream(seed, tuple(trial), name)
            for name in STREAMS
            if uncertainty.stream_on(name)
        }
        self.latency_ns = int(round(uncertainty.sensor_latency * 1e9))
        self.in_flight: deque[tuple[int, Measurement]] = deque()  # (due ns, sample)
        self.last_due_ns = -1
        self.delay_ticks = ticks_of(uncertainty.actuator_delay, params.control_period_ns)
        self.commands: deque[float] = deque([0.0] * self.delay_ticks)
        self.disturbance = 0.0  # N m, the filtered process d_k
        self.disturbance_a, self.disturbance_b = disturbance_coefficients(
            uncertainty, params.control_period
        )
        self.gravity_over_length, self.inertia, self.friction = true_model(params, uncertainty)

    def sense(self, tick: int, t_ns: int, theta: float, omega: float) -> list[Measurement]:
        """Take this tick's sample (if visible and not lost); return the samples due now."""
        u = self.uncertainty
        if is_visible(theta, self.params) and not (
            u.sensor_dropout > 0.0 and self.streams['sensor_dropout'].at(tick) < u.sensor_dropout
        ):
            measured_theta = float(wrap_angle(theta))
            measured_omega = float(omega)
            if u.sensor_noise_angle > 0.0 or u.sensor_noise_rate > 0.0:
                scale = 1.0 + u.sensor_noise_growth * abs(float(angle_from_upright(theta)))
                if u.sensor_noise_angle > 0.0:
                    z = self.streams['sensor_noise_angle'].at(tick)
                    measured_theta = measured_theta + u.sensor_noise_angle * scale * z
                if u.sensor_noise_rate > 0.0:
                    z = self.streams['sensor_noise_rate'].at(tick)
                    measured_omega = measured_omega + u.sensor_noise_rate * scale * z
            due_ns = t_ns + self.latency_ns
            if u.sensor_jitter > 0.0:
                jitter = self.streams['sensor_jitter'].at(tick) * u.sensor_jitter
                due_ns += int(round(jitter * 1e9))
            due_ns = max(due_ns, self.last_due_ns)
            self.last_due_ns = due_ns
            self.in_flight.append((due_ns, Measurement(t_ns, measured_theta, measured_omega)))
        delivered = []
        while self.in_flight and self.in_flight[0][0] <= t_ns:
            delivered.append(self.in_flight.popleft()[1])
        return delivered

    def applied_torque(self, tick: int, command: float, theta: float) -> float:
        """Return the torque (N m) the plant feels over this tick for ``command`` (saturated)."""
        u = self.uncertainty
        if self.delay_ticks:
            self.commands.append(command)
            command = self.commands.popleft()
        torque = command
        if u.actuator_gain != 1.0:
            torque = u.actuator_gain * torque
        if u.torque_noise > 0.0:
            torque = torque + u.torque_noise * self.streams['torque_noise'].at(tick)
        if u.disturbance_torque > 0.0:
            z = self.streams['disturbance'].at(tick)
            if tick == 0:
                self.disturbance = u.disturbance_torque * z
            else:
                self.disturbance = self.disturbance_a * self.disturbance + self.disturbance_b * z
            if not is_visible(theta, self.params):
                torque = torque + self.disturbance
        return torque

    def step(self, theta: float, omega: float, torque: float) -> tuple[float, float]:
        """Integrate one control period of the true plant with ``torque`` (N m) held."""
        if not self.uncertainty.true_physics:
            return rk4_step(theta, omega, torque, self.params)
        return true_rk4_step(
            theta,
            omega,
            torque,
            self.gravity_over_length,
            self.inertia,
            self.friction,
            self.params.control_period,
        )
