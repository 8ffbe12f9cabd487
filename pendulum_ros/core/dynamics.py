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
Pendulum dynamics, energy and the fixed-step RK4 integrator.

Equation of motion (paper, eq. 1), with x1 = theta (rad), x2 = theta' (rad/s)::

    x1' = x2
    x2' = (g/l) sin(x1) + u / (m l^2)

Energy (J): ``E = 1/2 m l^2 theta'^2 + m g l cos(theta)``; ``E = -m g l`` (10 J
for the defaults) at upright and on the homoclinic orbit.

Every function here accepts floats or numpy arrays of any matching shape, so the
same code advances one trajectory (the plant, the reference simulator) or many
at once (the optimisers): "batch" is just passing arrays.
"""

from __future__ import annotations

import math

import numpy as np

from .params import PendulumParams

TWO_PI = 2.0 * math.pi


def angle_from_upright(theta):
    """Theta - pi wrapped to [-pi, pi), rad; 0 at upright, +-pi hanging down."""
    return theta % TWO_PI - math.pi


def wrap_angle(theta):
    """Theta wrapped to [0, 2 pi), rad, so the visible window is [pi - w, pi + w]."""
    return theta % TWO_PI


def angular_acceleration(theta, torque, params: PendulumParams):
    """Theta'' in rad/s^2 for angle ``theta`` (rad) and torque ``torque`` (N m)."""
    return params.gravity_over_length * np.sin(theta) + torque / params.inertia


def energy(theta, omega, params: PendulumParams):
    """Mechanical energy E = 1/2 m l^2 omega^2 + m g l cos(theta), J."""
    return 0.5 * params.inertia * omega**2 + params.mass * params.gravity * params.length * np.cos(
        theta
    )


def energy_error(theta, omega, params: PendulumParams):
    """E = E - E_upright, J: zero on the homoclinic orbit, the cost's state term."""
    return energy(theta, omega, params) - params.upright_energy


def homoclinic_speed(theta, params: PendulumParams):
    """
    |theta'| in rad/s of the homoclinic orbit (E = E_upright) at angle ``theta``.

    Closed form sqrt(2 (-g/l) (1 + cos theta)); 0.9452 rad/s at the edge of
    the default window (theta = pi -+ 0.3).
    """
    return np.sqrt(2.0 * -params.gravity_over_length * (1.0 + np.cos(theta)))


def saturate(torque, params: PendulumParams):
    """Clip a torque command to the actuator range [-u_max, u_max], N m."""
    return np.clip(torque, -params.max_torque, params.max_torque)


def running_cost(theta, omega, torque, params: PendulumParams):
    """Integrand of the paper's cost, Q e^2 + R u^2 (J per second of the run)."""
    error = energy_error(theta, omega, params)
    return params.energy_weight * error**2 + params.effort_weight * torque**2


def rk4_step(theta, omega, torque, params: PendulumParams, dt: float | None = None):
    """
    Advance (theta, omega) by one step with the torque held constant.

    Classic fourth-order Runge-Kutta with a zero-order hold on ``torque``.

    Parameters
    ----------
    theta, omega : float or ndarray
        Angle (rad, not wrapped: revolutions accumulate) and angular velocity
        (rad/s); arrays advance many trajectories at once.
    torque : float or ndarray
        Torque (N m), broadcast against the state. Not saturated here: the
        caller decides (the plant saturates the sum of its commands).
    params : PendulumParams
        The model (mass, length, gravity).
    dt : float, optional
        Step in s; ``params.control_period`` when omitted.

    Returns
    -------
    tuple
        (theta, omega) after the step, same shapes as the inputs.

    """
    h = params.control_period if dt is None else dt
    a = params.gravity_over_length
    b = torque / params.inertia
    k1_theta = omega
    k1_omega = a * np.sin(theta) + b
    k2_theta = omega + 0.5 * h * k1_omega
    k2_omega = a * np.sin(theta + 0.5 * h * k1_theta) + b
    k3_theta = omega + 0.5 * h * k2_omega
    k3_omega = a * np.sin(theta + 0.5 * h * k2_theta) + b
    k4_theta = omega + h * k3_omega
    k4_omega = a * np.sin(theta + h * k3_theta) + b
    theta_next = theta + h / 6.0 * (k1_theta + 2.0 * k2_theta + 2.0 * k3_theta + k4_theta)
    omega_next = omega + h / 6.0 * (k1_omega + 2.0 * k2_omega + 2.0 * k3_omega + k4_omega)
    return theta_next, omega_next


def rollout(theta, omega, torques, params: PendulumParams):
    """
    Integrate through a sequence of held torques; returns the states after each.

    ``torques`` has shape (steps, *batch) (or (steps,) for one trajectory);
    the result is two arrays of that shape: states at the end of every step.
    """
    torques = np.asarray(torques, dtype=float)
    thetas = np.empty_like(torques)
    omegas = np.empty_like(torques)
    for step, torque in enumerate(torques):
        theta, omega = rk4_step(theta, omega, torque, params)
        thetas[step], omegas[step] = theta, omega
    return thetas, omegas
