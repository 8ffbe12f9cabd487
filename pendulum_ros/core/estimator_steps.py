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
The passage estimator's scalar steps: the model's step with its tangent map, the update.

Plain floats in and out, so that the compiled trial kernel
(:mod:`pendulum_ros.core.passage_kernel`) compiles these very functions and the
reference (:mod:`pendulum_ros.core.estimator`) and the kernel compute the same numbers.
"""

from __future__ import annotations

import math


def tangent_step(theta, omega, p00, p01, p11, torque, a, inertia, dt, q):
    """
    Carry (theta, omega) one RK4 step with ``torque`` held, and P with its tangent map.

    The state's arithmetic is :func:`~pendulum_ros.core.dynamics.rk4_step`'s.
    Returns (theta, omega, p00, p01, p11).
    """
    b = torque / inertia
    k1t = omega
    k1w = a * math.sin(theta) + b
    c1 = a * math.cos(theta)
    # dk1 = A(theta) J1 with J1 = I: rows (0, 1), (c1, 0).
    d1 = (0.0, 1.0, c1, 0.0)
    t2 = theta + 0.5 * dt * k1t
    k2t = omega + 0.5 * dt * k1w
    k2w = a * math.sin(t2) + b
    j2 = (1.0 + 0.5 * dt * d1[0], 0.5 * dt * d1[1], 0.5 * dt * d1[2], 1.0 + 0.5 * dt * d1[3])
    c2 = a * math.cos(t2)
    d2 = (j2[2], j2[3], c2 * j2[0], c2 * j2[1])
    t3 = theta + 0.5 * dt * k2t
    k3t = omega + 0.5 * dt * k2w
    k3w = a * math.sin(t3) + b
    j3 = (1.0 + 0.5 * dt * d2[0], 0.5 * dt * d2[1], 0.5 * dt * d2[2], 1.0 + 0.5 * dt * d2[3])
    c3 = a * math.cos(t3)
    d3 = (j3[2], j3[3], c3 * j3[0], c3 * j3[1])
    t4 = theta + dt * k3t
    k4t = omega + dt * k3w
    k4w = a * math.sin(t4) + b
    j4 = (1.0 + dt * d3[0], dt * d3[1], dt * d3[2], 1.0 + dt * d3[3])
    c4 = a * math.cos(t4)
    d4 = (j4[2], j4[3], c4 * j4[0], c4 * j4[1])
    theta_next = theta + dt / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
    omega_next = omega + dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
    f00 = 1.0 + dt / 6.0 * (d1[0] + 2.0 * d2[0] + 2.0 * d3[0] + d4[0])
    f01 = dt / 6.0 * (d1[1] + 2.0 * d2[1] + 2.0 * d3[1] + d4[1])
    f10 = dt / 6.0 * (d1[2] + 2.0 * d2[2] + 2.0 * d3[2] + d4[2])
    f11 = 1.0 + dt / 6.0 * (d1[3] + 2.0 * d2[3] + 2.0 * d3[3] + d4[3])
    # P <- F P F^T + Q
    m00 = f00 * p00 + f01 * p01
    m01 = f00 * p01 + f01 * p11
    m10 = f10 * p00 + f11 * p01
    m11 = f10 * p01 + f11 * p11
    n00 = m00 * f00 + m01 * f01 + q * dt * dt * dt / 3.0
    n01 = m00 * f10 + m01 * f11 + q * dt * dt / 2.0
    n11 = m10 * f10 + m11 * f11 + q * dt
    return theta_next, omega_next, n00, n01, n11


def model_step(theta, omega, torque, a, inertia, dt):
    """
    Carry (theta, omega) one RK4 step with ``torque`` held: :func:`tangent_step`'s state alone.

    The same operations in the same order, so the same bits, at half the work: what
    carries a late sample to now (``feedback_predict``). Returns (theta, omega).
    """
    b = torque / inertia
    k1w = a * math.sin(theta) + b
    t2 = theta + 0.5 * dt * omega
    k2t = omega + 0.5 * dt * k1w
    k2w = a * math.sin(t2) + b
    t3 = theta + 0.5 * dt * k2t
    k3t = omega + 0.5 * dt * k2w
    k3w = a * math.sin(t3) + b
    t4 = theta + dt * k3t
    k4t = omega + dt * k3w
    k4w = a * math.sin(t4) + b
    theta_next = theta + dt / 6.0 * (omega + 2.0 * k2t + 2.0 * k3t + k4t)
    omega_next = omega + dt / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
    return theta_next, omega_next


def measurement_variances(offset, sigma_angle, sigma_rate, growth):
    """Return the believed (angle, rate) noise variances of a sample at ``offset`` rad."""
    scale = 1.0 + growth * abs(offset)
    return (sigma_angle * scale) ** 2, (sigma_rate * scale) ** 2


def innovation_scores(theta, omega, p00, p11, z_theta, z_omega, r_theta, r_omega):
    """
    Return a sample's innovations over their predicted sigmas, (angle, rate), each ~ N(0, 1).

    (theta, omega, p00, p11): the prediction at the sample's stamp; z the sample, r its
    believed noise variances. Under a right model they are zero-mean: what the bias
    test of the passage estimator sums (a told-nothing torque makes them lean one way).
    """
    e0 = (z_theta - theta + math.pi) % (2.0 * math.pi) - math.pi
    e1 = z_omega - omega
    return e0 / math.sqrt(max(p00 + r_theta, 1e-30)), e1 / math.sqrt(max(p11 + r_omega, 1e-30))


def kalman_update(theta, omega, p00, p01, p11, z_theta, z_omega, r_theta, r_omega, gate):
    """
    Update with one sample (z_theta rad, z_omega rad/s; variances r); -1.0 p00 if gated.

    Returns (theta wrapped to [0, 2 pi), omega, p00, p01, p11). When the normalised innovation
    squared exceeds ``gate`` the sample is refused: p00 = -1.0 asks the caller
    to start a new passage from it.
    """
    s00 = p00 + r_theta
    s01 = p01
    s11 = p11 + r_omega
    det = s00 * s11 - s01 * s01
    e0 = (z_theta - theta + math.pi) % (2.0 * math.pi) - math.pi  # the state is not wrapped
    e1 = z_omega - omega
    if det <= 0.0 or (s11 * e0 * e0 - 2.0 * s01 * e0 * e1 + s00 * e1 * e1) / det > gate:
        return theta, omega, -1.0, 0.0, 0.0
    # The angle, then the rate: sequential scalar updates (R is diagonal).
    s = p00 + max(r_theta, 1e-30)
    k0 = p00 / s
    k1 = p01 / s
    theta = theta + k0 * e0
    omega = omega + k1 * e0
    q00 = p00 - k0 * p00
    q01 = p01 - k0 * p01
    q11 = p11 - k1 * p01
    s = q11 + max(r_omega, 1e-30)
    k0 = q01 / s
    k1 = q11 / s
    e1 = z_omega - omega
    theta = (theta + k0 * e1) % (2.0 * math.pi)
    omega = omega + k1 * e1
    return theta, omega, q00 - k0 * q01, q01 - k0 * q11, q11 - k1 * q11
