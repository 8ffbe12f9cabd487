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
Compiled closed-loop trials with the passage estimator deciding.

:func:`run_passage_trials` is :func:`~pendulum_ros.core.trial_kernel.run_trials`
with the controllers of ``estimator = passage``: every delivered sample, in
order, updates the passage estimator and then the trigger and the feedback
controller, exactly as :class:`~pendulum_ros.core.controller.HybridController`
does. The estimator's arithmetic is not copied: the functions of
:mod:`pendulum_ros.core.estimator` are compiled here as they are, so the
kernel and the reference simulator compute the same numbers (the tests check it
trial by trial). The world (sensor channel, actuator, true dynamics) and the
judge are the trial kernel's.
"""

from __future__ import annotations

import math
import types

import numpy as np

from . import estimator as python_estimator
from .trial_kernel import (
    C_DISTURBANCE,
    C_DISTURBANCE_A,
    C_DISTURBANCE_B,
    C_DROPOUT,
    C_DT,
    C_EFFORT_WEIGHT,
    C_ENERGY_WEIGHT,
    C_FRICTION,
    C_GAIN,
    C_HALF_INERTIA,
    C_JITTER,
    C_K1,
    C_K2,
    C_MAX_TORQUE,
    C_MGL,
    C_MODEL_A,
    C_MODEL_INERTIA,
    C_NOISE_ANGLE,
    C_NOISE_GROWTH,
    C_NOISE_RATE,
    C_TORQUE_NOISE,
    C_TRUE_A,
    C_TRUE_INERTIA,
    C_UPRIGHT_ENERGY,
    I_DELAY_TICKS,
    I_DT_NS,
    I_LATENCY_NS,
    I_MAX_TICKS,
    I_QUEUE,
    J_REGION_EDGE_SPEED,
    J_REGION_HALF_WIDTH,
    J_WINDOW,
    judge_tick,
    njit,
    rk4_from,
    wrap,
)

tangent_step = njit(cache=True)(python_estimator.tangent_step)
model_step = njit(cache=True)(python_estimator.model_step)
kalman_update = njit(cache=True)(python_estimator.kalman_update)
innovation_scores = njit(cache=True)(python_estimator.innovation_scores)
BIAS_WINDOW = python_estimator.BIAS_WINDOW  # samples (a global: frozen into the kernel)
measurement_variances = njit(cache=True)(python_estimator.measurement_variances)
energy_speed = njit(cache=True)(python_estimator.energy_speed)


def _with_compiled_globals(function):
    """Return ``function`` seeing the compiled estimator functions as its globals."""
    namespace = dict(function.__globals__, tangent_step=tangent_step)
    return types.FunctionType(function.__code__, namespace, function.__name__)


crossing_ahead = njit(cache=True)(_with_compiled_globals(python_estimator.crossing_ahead))

# Layout of the estimator's constants (float array).
(E_NOISE_ANGLE, E_NOISE_RATE, E_NOISE_GROWTH, E_PROCESS, E_MARGIN, E_CERTAINTY) = range(6)
(E_GAP_NS, E_GATE, E_FILTER, E_PREDICT, E_EXACT, E_BIAS_GATE) = (6, 7, 8, 9, 10, 11)
ESTIMATOR_CONSTANTS = 12


def estimator_constants(settings) -> np.ndarray:
    """Return an :class:`~pendulum_ros.core.estimator.EstimatorSettings` as the kernel's array."""
    return np.array(
        [
            settings.noise_angle,
            settings.noise_rate,
            settings.noise_growth,
            settings.process_noise,
            settings.margin,
            settings.certainty,
            float(int(round(settings.reset_gap * 1e9))),
            settings.gate,
            1.0 if settings.feedback_filter else 0.0,
            1.0 if settings.feedback_predict else 0.0,
            # The last-sample rule: PassageEstimator.exact.
            1.0 if not settings.passage or settings.noise_angle == settings.noise_rate == 0.0
            else 0.0,
            settings.bias_gate,
        ]
    )


@njit(cache=True)
def region_command(theta, omega, c, jc):
    """Return (in region, the feedback command N m) of FeedbackController on (theta, omega)."""
    offset = wrap(theta) - math.pi
    slope = -jc[J_REGION_EDGE_SPEED] / (2.0 * jc[J_REGION_HALF_WIDTH])
    inside = (
        abs(offset) <= jc[J_REGION_HALF_WIDTH]
        and abs(omega - slope * offset) <= 0.5 * jc[J_REGION_EDGE_SPEED]
    )
    if not inside:
        return False, 0.0
    command = -c[C_K1] * offset - c[C_K2] * omega
    return True, min(max(command, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])


@njit(cache=True)
def lookup(speed, table, table_ns):
    """Return the (t1, tau) ns of the protocol for ``speed`` rad/s; (0, 0) when uncovered."""
    protocols = table.shape[0]
    for row in range(protocols):
        last = row == protocols - 1
        if table[row, 0] <= speed < table[row, 1] or (last and speed == table[row, 1]):
            return table_ns[row, 0], table_ns[row, 1]
    return 0, 0


@njit(cache=True)
def run_passage_trials(
    kick, randoms, stream_row, c, ic, jc, ec, table, table_ns, reason, decided, cost
):
    """
    Run every trial from rest upright, kicked by ``kick[i]`` rad/s at tick 0.

    Arguments as :func:`~pendulum_ros.core.trial_kernel.run_trials`, and
    ``ec`` the estimator's constants (:func:`estimator_constants`).
    """
    dt = c[C_DT]
    dt_ns = ic[I_DT_NS]
    window = jc[J_WINDOW]
    a = c[C_MODEL_A]
    inertia = c[C_MODEL_INERTIA]
    q = ec[E_PROCESS]
    queue = ic[I_QUEUE]
    n_delay = ic[I_DELAY_TICKS]
    due = np.empty(queue, dtype=np.int64)
    stamp = np.empty(queue, dtype=np.int64)
    q_theta = np.empty(queue)
    q_omega = np.empty(queue)
    commands = np.zeros(max(n_delay, 1))
    judge_state = np.zeros(3, dtype=np.int64)
    exact = ec[E_EXACT] > 0.0
    predict = ec[E_PREDICT] > 0.0
    bias_limit = ec[E_BIAS_GATE] * math.sqrt(BIAS_WINDOW)
    held_at = np.zeros(ic[I_MAX_TICKS])  # the feedback command the plant held at each tick
    for i in range(kick.shape[0]):
        theta = math.pi
        omega = 0.0
        feedback_command = 0.0
        firing = False
        locked = False
        burn_start = 0
        burn_end = 0
        burn_torque = 0.0
        # The estimator: state, covariance, stamp, samples so far, held torque.
        e_theta = 0.0
        e_omega = 0.0
        p00 = 0.0
        p01 = 0.0
        p11 = 0.0
        e_t = 0
        e_count = 0
        bias_angle = 0.0  # PassageEstimator.bias: the window's innovation scores, their count
        bias_rate = 0.0
        bias_count = 0
        held = 0.0
        head = 0
        count = 0
        last_due = -1
        commands[:] = 0.0
        slot = 0
        disturbance = 0.0
        judge_state[:] = 0
        total = 0.0
        reason[i] = -1
        decided[i] = ic[I_MAX_TICKS]
        for k in range(ic[I_MAX_TICKS]):
            t_ns = k * dt_ns
            if k == 0:
                omega += kick[i]
            wrapped = wrap(theta)
            offset = wrapped - math.pi
            verdict = judge_tick(judge_state, k, offset, omega, jc)
            if verdict >= 0:
                reason[i] = verdict
                decided[i] = k
                break
            visible = abs(offset) <= window
            # Sensor channel: the trial kernel's, unchanged. Written out in both kernels on
            # purpose: as a shared njit helper (inlined by numba or left to LLVM) both ran
            # 2-3x slower, with the same bits. The kernel == reference tests hold both.
            if visible and not (
                c[C_DROPOUT] > 0.0 and randoms[stream_row[3], i, k] < c[C_DROPOUT]
            ):
                measured_theta = wrapped
                measured_omega = omega
                if c[C_NOISE_ANGLE] > 0.0 or c[C_NOISE_RATE] > 0.0:
                    scale = 1.0 + c[C_NOISE_GROWTH] * abs(offset)
                    if c[C_NOISE_ANGLE] > 0.0:
                        measured_theta = (
                            measured_theta
                            + c[C_NOISE_ANGLE] * scale * randoms[stream_row[0], i, k]
                        )
                    if c[C_NOISE_RATE] > 0.0:
                        measured_omega = (
                            measured_omega + c[C_NOISE_RATE] * scale * randoms[stream_row[1], i, k]
                        )
                when = t_ns + ic[I_LATENCY_NS]
                if c[C_JITTER] > 0.0:
                    when += int(np.rint(randoms[stream_row[2], i, k] * c[C_JITTER] * 1e9))
                when = max(when, last_due)
                last_due = when
                tail = (head + count) % queue
                due[tail], stamp[tail] = when, t_ns
                q_theta[tail], q_omega[tail] = measured_theta, measured_omega
                count += 1
            while count > 0 and due[head] <= t_ns:
                z_theta, z_omega, z_t = q_theta[head], q_omega[head], stamp[head]
                head = (head + 1) % queue
                count -= 1
                # PassageEstimator.update
                fresh = exact or e_count == 0 or z_t <= e_t or z_t - e_t > ec[E_GAP_NS]
                if not fresh:
                    step_ns = e_t
                    for _ in range((z_t - e_t) // dt_ns):
                        torque = held_at[step_ns // dt_ns] if predict else held
                        if firing and burn_start <= step_ns < burn_end:
                            torque = torque + burn_torque
                        torque = min(max(torque, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])
                        e_theta, e_omega, p00, p01, p11 = tangent_step(
                            e_theta, e_omega, p00, p01, p11, torque, a, inertia, dt, q
                        )
                        step_ns += dt_ns
                    r_theta, r_omega = measurement_variances(
                        e_theta % (2.0 * math.pi) - math.pi,
                        ec[E_NOISE_ANGLE], ec[E_NOISE_RATE], ec[E_NOISE_GROWTH],
                    )
                    score_angle, score_rate = 0.0, 0.0
                    if bias_limit > 0.0:  # on the prediction, before the update
                        score_angle, score_rate = innovation_scores(
                            e_theta, e_omega, p00, p11, z_theta, z_omega, r_theta, r_omega
                        )
                    e_theta, e_omega, p00, p01, p11 = kalman_update(
                        e_theta, e_omega, p00, p01, p11, z_theta, z_omega, r_theta, r_omega,
                        ec[E_GATE],
                    )
                    fresh = p00 < 0.0
                    if not fresh and bias_limit > 0.0:  # PassageEstimator._biased
                        bias_angle += score_angle
                        bias_rate += score_rate
                        bias_count += 1
                        if bias_count == BIAS_WINDOW:
                            fresh = max(abs(bias_angle), abs(bias_rate)) > bias_limit
                            bias_angle, bias_rate, bias_count = 0.0, 0.0, 0
                if fresh:
                    r_theta, r_omega = measurement_variances(
                        z_theta - math.pi, ec[E_NOISE_ANGLE], ec[E_NOISE_RATE], ec[E_NOISE_GROWTH]
                    )
                    e_theta, e_omega, p00, p01, p11 = z_theta, z_omega, r_theta, 0.0, r_omega
                    e_count = 1
                    bias_angle, bias_rate, bias_count = 0.0, 0.0, 0
                else:
                    e_count += 1
                e_t = z_t
                f_theta, f_omega = (e_theta, e_omega) if ec[E_FILTER] > 0.0 else (z_theta, z_omega)
                if predict:  # carried to now with the torques held since (PassageEstimator._carry)
                    step_ns = z_t
                    for _ in range((t_ns - z_t) // dt_ns):
                        torque = held_at[step_ns // dt_ns]
                        if firing and burn_start <= step_ns < burn_end:
                            torque = torque + burn_torque
                        torque = min(max(torque, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])
                        f_theta, f_omega = model_step(f_theta, f_omega, torque, a, inertia, dt)
                        step_ns += dt_ns
                in_region, held = region_command(f_theta, f_omega, c, jc)
                # FeedforwardTrigger.on_sample (the last-sample rule; passage: certainty,
                # then margin firing)
                keep = False
                if exact:  # predicted_exit_time_ns on the sample: the crossing within a step
                    found, j, s, _, _, _ = crossing_ahead(
                        z_theta, z_omega, 0.0, 0.0, 0.0, a, inertia, dt, 0.0, window, 1
                    )
                    speed = z_omega
                    keep = True
                    if found:
                        crossing = z_t + int(np.rint(s * 1e9))
                        t1_ns, tau_ns = lookup(abs(speed), table, table_ns)
                        direction = 1.0 if speed > 0.0 else -1.0
                        burn_start = crossing + t1_ns
                        burn_end = burn_start + tau_ns
                        burn_torque = -direction * c[C_MAX_TORQUE]
                    firing = found
                elif ec[E_CERTAINTY] > 0.0:
                    if fresh or region_command(e_theta, e_omega, c, jc)[0]:
                        locked = False
                    keep = locked
                if not keep:
                    found = False
                    j, s, speed = 0, 0.0, 0.0
                    if ec[E_CERTAINTY] > 0.0:
                        sigma = energy_speed(e_theta, e_omega, p00, p01, p11, a, window)[1]
                        outward = (e_theta % (2.0 * math.pi) - math.pi) * e_omega > 0.0
                        if outward and sigma <= ec[E_CERTAINTY]:
                            found, j, s, speed, _, _ = crossing_ahead(
                                e_theta, e_omega, p00, p01, p11, a, inertia, dt, q, window,
                                python_estimator.CERTAINTY_STEPS,
                            )
                            locked = found
                    if not found:
                        n_theta, _, n00, _, _ = tangent_step(
                            e_theta, e_omega, p00, p01, p11, 0.0, a, inertia, dt, q
                        )
                        edge = abs(n_theta % (2.0 * math.pi) - math.pi)
                        if edge > window - ec[E_MARGIN] * math.sqrt(max(n00, 0.0)):
                            found, j, s, speed, _, _ = crossing_ahead(
                                e_theta, e_omega, p00, p01, p11, a, inertia, dt, q, window,
                                python_estimator.LOOKAHEAD_STEPS,
                            )
                    if found:
                        crossing = e_t + j * dt_ns + int(np.rint(s * 1e9))
                        t1_ns, tau_ns = lookup(abs(speed), table, table_ns)
                        direction = 1.0 if speed > 0.0 else -1.0
                        burn_start = crossing + t1_ns
                        burn_end = burn_start + tau_ns
                        burn_torque = -direction * c[C_MAX_TORQUE]
                    firing = found
                feedback_command = held
            held_at[k] = feedback_command
            feedforward = burn_torque if firing and burn_start <= t_ns < burn_end else 0.0
            command = min(max(feedback_command + feedforward, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])
            sin_theta = math.sin(theta)
            cos_theta = math.cos(theta)
            error = (c[C_HALF_INERTIA] * omega**2 + c[C_MGL] * cos_theta) - c[C_UPRIGHT_ENERGY]
            total += (c[C_ENERGY_WEIGHT] * error**2 + c[C_EFFORT_WEIGHT] * command**2) * dt
            # Actuator: the trial kernel's, unchanged.
            if n_delay > 0:
                delayed = commands[slot]
                commands[slot] = command
                slot = (slot + 1) % n_delay
                command = delayed
            torque = command
            if c[C_GAIN] != 1.0:
                torque = c[C_GAIN] * torque
            if c[C_TORQUE_NOISE] > 0.0:
                torque = torque + c[C_TORQUE_NOISE] * randoms[stream_row[4], i, k]
            if c[C_DISTURBANCE] > 0.0:
                if k == 0:
                    disturbance = c[C_DISTURBANCE] * randoms[stream_row[5], i, k]
                else:
                    disturbance = (
                        c[C_DISTURBANCE_A] * disturbance
                        + c[C_DISTURBANCE_B] * randoms[stream_row[5], i, k]
                    )
                if not visible:
                    torque = torque + disturbance
            theta, omega = rk4_from(
                theta, omega, sin_theta, torque, c[C_TRUE_A], c[C_TRUE_INERTIA], c[C_FRICTION], dt
            )
        cost[i] = total
