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
Compiled closed-loop trials: many kicks, the whole hybrid loop, the uncertain world.

:func:`run_trials` steps each trial tick by tick with exactly the floating-point
operations of the reference simulator (:class:`~pendulum_ros.core.plant.Plant`
with its :class:`~pendulum_ros.core.world.UncertainWorld`, and
:class:`~pendulum_ros.core.controller.HybridController`), and stops it as soon
as :func:`judge_tick` decides it. :func:`judge_tick` is the one definition of
the decision rules; the scalar reference (:mod:`pendulum_ros.core.robustness`)
calls the same function on the simulator's trajectory. The tests check that
both agree trial by trial, with uncertainty on.

The kernel is compiled with numba when it is installed (about 20 ns per trial
step); without numba the same functions run as plain Python (slow, same
results).
"""

from __future__ import annotations

import math

import numpy as np

try:  # numba is an accelerator, not a requirement of correctness
    from numba import njit
except ImportError:  # pragma: no cover - exercised only where numba is missing

    def njit(*_args, **_kwargs):
        """Return the function unchanged (no compiler available)."""
        return lambda function: function


TWO_PI = 2.0 * math.pi

#: Trial outcomes (index into OUTCOMES).
CAUGHT, TOO_FAST, TOO_SLOW, NOT_RETURNED, FELL_OUT, SETTLED_LATE = range(6)
OUTCOMES = ('caught', 'too_fast', 'too_slow', 'not_returned', 'fell_out', 'settled_late')

# Layout of the judge's constants (float array) and its per-trial state (int array).
(J_WINDOW, J_REGION_HALF_WIDTH, J_REGION_EDGE_SPEED, J_ANGLE_TOL, J_RATE_TOL) = range(5)
(J_RETURN_TICKS, J_SETTLE_TICKS) = (5, 6)
JUDGE_CONSTANTS = 7
(S_PHASE, S_EXIT_TICK, S_RETURN_TICK) = range(3)
IN_VIEW, OUT_OF_VIEW, ENTERED = range(3)


@njit(cache=True)
def judge_tick(state, k, offset, omega, c):
    """
    Decide a trial at tick ``k`` from the true state, or return -1 to go on.

    Rules, on the true angle from upright ``offset`` = theta mod 2 pi - pi
    (rad, as :func:`~pendulum_ros.core.dynamics.angle_from_upright` computes
    it) and rate omega (rad/s) after the kick:
    before the pendulum first leaves view, a settled state is a catch and
    ``settle_ticks`` without one is settled too late (or fell out, outside the
    feedback region); once out of view, the first visible state is the return:
    inside the feedback region it is entered, else it came back too fast (more
    speed toward upright than the region's band) or too slow, and no return
    within ``return_ticks`` of leaving is not_returned; once entered, a settled
    state (|theta - pi| <= angle tolerance, |omega| <= rate tolerance) is a
    catch, leaving view is fell_out, and ``settle_ticks`` after the return the
    trial is settled too late if still in the region, else fell out.
    ``state`` (int array, zeros at the start) carries the phase between ticks.
    """
    visible = abs(offset) <= c[J_WINDOW]
    slope = -c[J_REGION_EDGE_SPEED] / (2.0 * c[J_REGION_HALF_WIDTH])
    band = omega - slope * offset
    in_region = abs(offset) <= c[J_REGION_HALF_WIDTH] and abs(band) <= 0.5 * c[J_REGION_EDGE_SPEED]
    settled = abs(offset) <= c[J_ANGLE_TOL] and abs(omega) <= c[J_RATE_TOL]
    phase = state[S_PHASE]
    if phase == OUT_OF_VIEW:
        if visible:
            if in_region:
                state[S_PHASE] = ENTERED
                state[S_RETURN_TICK] = k
                return -1
            toward_upright = -1.0 if offset > 0.0 else 1.0
            return TOO_FAST if band * toward_upright > 0.5 * c[J_REGION_EDGE_SPEED] else TOO_SLOW
        return NOT_RETURNED if k - state[S_EXIT_TICK] >= c[J_RETURN_TICKS] else -1
    if phase == IN_VIEW and not visible:
        state[S_PHASE] = OUT_OF_VIEW
        state[S_EXIT_TICK] = k
        return -1
    if settled:
        return CAUGHT
    if not visible:
        return FELL_OUT
    since = k - (state[S_RETURN_TICK] if phase == ENTERED else 0)
    if since >= c[J_SETTLE_TICKS]:
        return SETTLED_LATE if in_region else FELL_OUT
    return -1


@njit(cache=True)
def wrap(theta):
    """
    Return theta mod 2 pi (rad) bit for bit as Python's and numpy's ``%`` give it.

    Both compute fmod (exact) and add 2 pi to a negative remainder (one
    rounding). On [0, 4 pi) the subtraction of 2 pi is exact, and on (-2 pi, 0)
    the remainder is theta itself, so the common cases need no fmod (about 10
    ns per call in the loop).
    """
    if 0.0 <= theta < TWO_PI:
        return theta
    if TWO_PI <= theta < 2.0 * TWO_PI:
        return theta - TWO_PI
    if -TWO_PI < theta < 0.0:
        return theta + TWO_PI
    return theta % TWO_PI


@njit(cache=True)
def rk4(theta, omega, torque, a, inertia, friction, dt):
    """One RK4 step of theta'' = a sin theta + (u - friction theta') / inertia (rad, rad/s)."""
    return rk4_from(theta, omega, math.sin(theta), torque, a, inertia, friction, dt)


@njit(cache=True)
def rk4_from(theta, omega, sin_theta, torque, a, inertia, friction, dt):
    """Return :func:`rk4` given sin(theta) already computed (the loop gets it with the cosine)."""
    b = torque / inertia
    f = friction / inertia
    k1_theta = omega
    k1_omega = a * sin_theta + (b - f * k1_theta)
    k2_theta = omega + 0.5 * dt * k1_omega
    k2_omega = a * math.sin(theta + 0.5 * dt * k1_theta) + (b - f * k2_theta)
    k3_theta = omega + 0.5 * dt * k2_omega
    k3_omega = a * math.sin(theta + 0.5 * dt * k2_theta) + (b - f * k3_theta)
    k4_theta = omega + dt * k3_omega
    k4_omega = a * math.sin(theta + dt * k3_theta) + (b - f * k4_theta)
    theta_next = theta + dt / 6.0 * (k1_theta + 2.0 * k2_theta + 2.0 * k3_theta + k4_theta)
    omega_next = omega + dt / 6.0 * (k1_omega + 2.0 * k2_omega + 2.0 * k3_omega + k4_omega)
    return theta_next, omega_next


# Layout of the loop's float constants.
(
    C_DT,
    C_MODEL_A,
    C_MODEL_INERTIA,
    C_MAX_TORQUE,
    C_K1,
    C_K2,
    C_NOISE_ANGLE,
    C_NOISE_RATE,
    C_NOISE_GROWTH,
    C_JITTER,
    C_DROPOUT,
    C_GAIN,
    C_TORQUE_NOISE,
    C_DISTURBANCE,
    C_DISTURBANCE_A,
    C_DISTURBANCE_B,
    C_TRUE_A,
    C_TRUE_INERTIA,
    C_FRICTION,
    C_HALF_INERTIA,
    C_MGL,
    C_UPRIGHT_ENERGY,
    C_ENERGY_WEIGHT,
    C_EFFORT_WEIGHT,
) = range(24)
LOOP_CONSTANTS = 24
# Layout of the loop's integer constants.
I_DT_NS, I_LATENCY_NS, I_DELAY_TICKS, I_MAX_TICKS, I_QUEUE = range(5)


@njit(cache=True)
def run_trials(kick, randoms, stream_row, c, ic, jc, table, table_ns, reason, decided, cost):
    """
    Run every trial from rest upright, kicked by ``kick[i]`` rad/s at tick 0.

    ``randoms`` (streams on, n, ticks) holds the per-tick numbers of the
    streams in use, ``stream_row[j]`` the row of stream j of
    :data:`~pendulum_ros.core.uncertainty.STREAMS` (-1: off); ``c``/``ic``
    are the loop's float and integer constants, ``jc`` the judge's;
    ``table`` (P, 2) the protocols' v_min, v_max (rad/s) and ``table_ns``
    (P, 2) their t1, tau (integer ns). Writes the outcome index, the deciding
    tick and the cost J up to it per trial.
    """
    dt = c[C_DT]
    dt_ns = ic[I_DT_NS]
    window = jc[J_WINDOW]
    slope = -jc[J_REGION_EDGE_SPEED] / (2.0 * jc[J_REGION_HALF_WIDTH])
    queue = ic[I_QUEUE]
    n_delay = ic[I_DELAY_TICKS]
    protocols = table.shape[0]
    due = np.empty(queue, dtype=np.int64)
    stamp = np.empty(queue, dtype=np.int64)
    q_theta = np.empty(queue)
    q_omega = np.empty(queue)
    commands = np.zeros(max(n_delay, 1))
    judge_state = np.zeros(3, dtype=np.int64)
    for i in range(kick.shape[0]):
        theta = math.pi
        omega = 0.0
        feedback_command = 0.0
        firing = False
        burn_start = 0
        burn_end = 0
        burn_torque = 0.0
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
            # Sensor channel: take, lose, noise, schedule; then deliver what is due.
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
            newest = -1
            while count > 0 and due[head] <= t_ns:
                newest = head
                head = (head + 1) % queue
                count -= 1
            if newest >= 0:
                # HybridController.update on the newest sample (the older ones due
                # now leave no trace: each sample overwrites both controllers' state).
                m_theta, m_omega = q_theta[newest], q_omega[newest]
                m_offset = wrap(m_theta) - math.pi
                if (
                    abs(m_offset) <= jc[J_REGION_HALF_WIDTH]
                    and abs(m_omega - slope * m_offset) <= 0.5 * jc[J_REGION_EDGE_SPEED]
                ):
                    command = -c[C_K1] * m_offset - c[C_K2] * m_omega
                    feedback_command = min(max(command, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])
                else:
                    feedback_command = 0.0
                # The trigger's exit prediction; a sample provably too far from the
                # edge to leave within one step (|step| <= dt (|omega| + dt |g/l|))
                # needs no RK4 step: it cannot be the last one.
                reach = dt * (abs(m_omega) + dt * abs(c[C_MODEL_A])) + 1e-9
                if abs(m_offset) + reach < window:
                    firing = False
                elif (
                    abs(
                        rk4(m_theta, m_omega, 0.0, c[C_MODEL_A], c[C_MODEL_INERTIA], 0.0, dt)[0]
                        % TWO_PI
                        - math.pi
                    )
                    <= window
                ):
                    firing = False
                else:
                    distance = math.copysign(window, m_omega) - m_offset
                    alpha = c[C_MODEL_A] * math.sin(m_theta) + 0.0 / c[C_MODEL_INERTIA]
                    discriminant = m_omega * m_omega + 2.0 * alpha * distance
                    if m_omega == 0.0 or discriminant < 0.0:
                        s = dt
                    else:
                        s = (
                            2.0
                            * distance
                            / (m_omega + math.copysign(math.sqrt(discriminant), m_omega))
                        )
                    s = min(max(s, 0.0), dt)
                    crossing = stamp[newest] + int(np.rint(s * 1e9))
                    speed = abs(m_omega)
                    t1_ns = 0
                    tau_ns = 0
                    for row in range(protocols):
                        last = row == protocols - 1
                        if table[row, 0] <= speed < table[row, 1] or (
                            last and speed == table[row, 1]
                        ):
                            t1_ns, tau_ns = table_ns[row, 0], table_ns[row, 1]
                            break
                    direction = 1.0 if m_omega > 0.0 else -1.0
                    burn_start = crossing + t1_ns
                    burn_end = burn_start + tau_ns
                    burn_torque = -direction * c[C_MAX_TORQUE]
                    firing = True
            feedforward = burn_torque if firing and burn_start <= t_ns < burn_end else 0.0
            command = min(max(feedback_command + feedforward, -c[C_MAX_TORQUE]), c[C_MAX_TORQUE])
            # Side by side, LLVM turns these two into one sincos call (same bits).
            sin_theta = math.sin(theta)
            cos_theta = math.cos(theta)
            error = (c[C_HALF_INERTIA] * omega**2 + c[C_MGL] * cos_theta) - c[C_UPRIGHT_ENERGY]
            total += (c[C_ENERGY_WEIGHT] * error**2 + c[C_EFFORT_WEIGHT] * command**2) * dt
            # Actuator: delay line, gain, noise; the disturbance out of view.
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
