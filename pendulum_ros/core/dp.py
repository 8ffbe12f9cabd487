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
The full-information benchmark (paper, Fig. 1): optimal bang-bang policy by DP.

Value iteration with a semi-Lagrangian scheme on a grid over (theta, theta')::

    V(x) <- min_{u in {-u_max, 0, u_max}}  c(x, u) dt_dp + V(phi(x, u, dt_dp))

phi is the flow over one DP step with u held (RK4 substeps), V at the landing
point is interpolated bilinearly (periodic in theta, clamped in theta'), and
c = Q e^2 + R u^2 is the paper's running cost (trapezoid in e over the step).
The cost is undiscounted and the feedback region is an absorbing target
(V = 0 there: the feedback takes over). Without the target V never converges:
nodes beside the homoclinic orbit pay a small e^2 forever under interpolation.
The landing indices and weights do not change between iterations, so they are
computed once and each iteration is a few gathers.

Saved as NPZ (``save_npz``):

| array      | shape              | meaning                                           |
|------------|--------------------|---------------------------------------------------|
| ``theta``  | (n_theta,)         | grid angles, rad, 2 pi i / n_theta (periodic)     |
| ``omega``  | (n_omega,)         | grid rates, rad/s, linspace(-omega_max, omega_max)|
| ``value``  | (n_theta, n_omega) | cost-to-go V, J                                   |
| ``policy`` | (n_theta, n_omega) | optimal torque at the node, N m, in {-3, 0, 3}    |
| ``dt``     | ()                 | DP step, s                                        |
| ``iterations``, ``residual`` | () | sweeps done and final max |dV|, J             |
| ``params`` | ()                 | JSON of the PendulumParams used                   |
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path

import numpy as np

from .dynamics import energy_error, rk4_step, TWO_PI
from .errors import PendulumError
from .feedback import feedback_law, FeedbackRegion
from .files import atomic_output
from .params import params_from_mapping, PendulumParams
from .progress import Progress, silent

#: The two Fig. 1 starts (the paper shows them but does not print numbers): at
#: the bottom, one with far too little energy (pumped up over several swings),
#: one with far too much (bled down).
FIG1_STARTS = {'low_energy': (0.0, 2.0), 'high_energy': (0.0, 7.5)}  # (rad, rad/s)


@dataclass(frozen=True)
class DPSettings:
    n_theta: int = 201
    n_omega: int = 201
    omega_max: float = 9.0  # rad/s
    dt: float = 0.02  # s, DP step
    substeps: int = 2  # RK4 substeps per DP step
    tolerance: float = 1e-4  # J, stop when max |V_new - V| is below this
    max_iterations: int = 20_000

    def __post_init__(self) -> None:
        ok = (
            isinstance(self.n_theta, int)
            and self.n_theta >= 8
            and isinstance(self.n_omega, int)
            and self.n_omega >= 5
            and all(math.isfinite(v) and v > 0 for v in (self.omega_max, self.dt, self.tolerance))
            and isinstance(self.substeps, int)
            and self.substeps >= 1
            and isinstance(self.max_iterations, int)
            and self.max_iterations >= 1
        )
        if not ok:
            raise PendulumError(f'DP settings out of range: {self}')


@dataclass
class DPResult:
    theta: np.ndarray
    omega: np.ndarray
    value: np.ndarray
    policy: np.ndarray
    dt: float
    iterations: int
    residual: float
    params: PendulumParams

    def torque(self, theta, omega):
        """Return the policy's command in N m at given states: the nearest grid node's action."""
        step = TWO_PI / self.theta.size
        i = np.rint(np.mod(theta, TWO_PI) / step).astype(int) % self.theta.size
        span = self.omega[-1] - self.omega[0]
        j = np.clip(
            np.rint((omega - self.omega[0]) / span * (self.omega.size - 1)).astype(int),
            0,
            self.omega.size - 1,
        )
        return self.policy[i, j]

    def summary(self) -> dict:
        u = self.params.max_torque
        return {
            'grid': [int(self.theta.size), int(self.omega.size)],
            'omega_max': float(self.omega[-1]),
            'dt': self.dt,
            'iterations': self.iterations,
            'residual': self.residual,
            'fraction_on': float(np.mean(self.policy != 0)),
            'fraction_plus': float(np.mean(self.policy == u)),
            'fraction_minus': float(np.mean(self.policy == -u)),
            'asymmetric_nodes': int(np.count_nonzero(self.policy != -mirror(self.policy))),
        }


def mirror(array: np.ndarray) -> np.ndarray:
    """Array at the mirrored node (theta, theta') -> (-theta, -theta') of the DP grid."""
    n_theta = array.shape[0]
    return array[(-np.arange(n_theta)) % n_theta][:, ::-1]


def _landing(theta, omega, torque, params, settings):
    h = settings.dt / settings.substeps
    th, om = theta, omega
    for _ in range(settings.substeps):
        th, om = rk4_step(th, om, torque, params, dt=h)
    return th, om


def solve(
    params: PendulumParams,
    settings: DPSettings = DPSettings(),
    progress: Progress | None = None,
) -> DPResult:
    """Value iteration to convergence (``settings.tolerance``) or ``max_iterations``."""
    report = progress or silent
    n_t, n_w = settings.n_theta, settings.n_omega
    theta = TWO_PI * np.arange(n_t) / n_t
    omega = np.linspace(-settings.omega_max, settings.omega_max, n_w)
    grid_t, grid_w = np.meshgrid(theta, omega, indexing='ij')
    actions = np.array([-params.max_torque, 0.0, params.max_torque])
    e0 = energy_error(grid_t, grid_w, params)
    d_w = omega[1] - omega[0]
    stage = np.empty((3, n_t * n_w))
    index = np.empty((3, 4, n_t * n_w), dtype=np.int64)
    weight = np.empty((3, 4, n_t * n_w))
    for a, u in enumerate(actions):
        th, om = _landing(grid_t, grid_w, u, params, settings)
        e1 = energy_error(th, om, params)
        stage[a] = (
            (params.energy_weight * 0.5 * (e0**2 + e1**2) + params.effort_weight * u**2)
            * settings.dt
        ).ravel()
        ft = np.mod(th, TWO_PI) / (TWO_PI / n_t)
        fw = np.clip((om - omega[0]) / d_w, 0.0, n_w - 1.000001)
        it, iw = np.floor(ft).astype(np.int64), np.floor(fw).astype(np.int64)
        wt, ww = ft - it, fw - iw
        it0, it1 = it % n_t, (it + 1) % n_t
        index[a] = np.stack(
            [it0 * n_w + iw, it1 * n_w + iw, it0 * n_w + iw + 1, it1 * n_w + iw + 1]
        ).reshape(4, -1)
        weight[a] = np.stack([(1 - wt) * (1 - ww), wt * (1 - ww), (1 - wt) * ww, wt * ww]).reshape(
            4, -1
        )
    # The feedback region is absorbing (V = 0): there the feedback takes over.
    # Without it V grows without bound, because grid nodes next to the
    # homoclinic orbit pay a small e^2 forever under interpolation.
    target = FeedbackRegion.for_params(params).contains(grid_t, grid_w).ravel()
    value = np.zeros(n_t * n_w)
    residual = math.inf
    iterations = 0
    for iterations in range(1, settings.max_iterations + 1):
        q = stage + np.einsum('akn,akn->an', weight, value[index])
        new = np.where(target, 0.0, q.min(axis=0))
        residual = float(np.max(np.abs(new - value)))
        value = new
        if residual < settings.tolerance:
            break
        if iterations % 500 == 0:
            report(f'dp: iteration {iterations}, max |dV| = {residual:.3g} J')
    report(f'dp: {iterations} iterations, max |dV| = {residual:.3g} J')
    q = stage + np.einsum('akn,akn->an', weight, value[index])
    policy = _symmetric_argmin(q, actions, n_t, n_w)
    return DPResult(
        theta, omega, value.reshape(n_t, n_w), policy, settings.dt, iterations, residual, params
    )


def _symmetric_argmin(q: np.ndarray, actions: np.ndarray, n_t: int, n_w: int) -> np.ndarray:
    """
    Optimal action per node, ties broken so that the policy is odd under the mirror.

    Values within a relative 1e-9 count as equal. Among equal actions u = 0
    wins; between +-u_max the one pushing with the motion (sign theta') is
    kept on one half-plane and the mirror image on the other.
    """
    best = q.min(axis=0)
    tie = np.abs(q - best) <= 1e-9 * np.maximum(1.0, np.abs(best))
    grid_t, grid_w = np.meshgrid(np.arange(n_t), np.arange(n_w), indexing='ij')
    upper = (grid_w.ravel() > (n_w - 1) / 2) | (
        (grid_w.ravel() == (n_w - 1) / 2) & (grid_t.ravel() < n_t / 2)
    )
    policy = np.where(
        tie[1],
        0.0,
        np.where(
            tie[0] & tie[2],
            np.where(upper, actions[2], actions[0]),
            np.where(tie[0], actions[0], actions[2]),
        ),
    )
    return policy.reshape(n_t, n_w)


def save_npz(result: DPResult, path: str | Path) -> None:
    """Write the result atomically (temporary file in the same folder, then rename)."""
    with atomic_output(path, suffix='.npz') as temporary:
        np.savez_compressed(
            temporary,
            theta=result.theta,
            omega=result.omega,
            value=result.value,
            policy=result.policy,
            dt=result.dt,
            iterations=result.iterations,
            residual=result.residual,
            params=json.dumps(result.params.to_dict()),
        )


def load_npz(path: str | Path) -> DPResult:
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            result = DPResult(
                theta=data['theta'],
                omega=data['omega'],
                value=data['value'],
                policy=data['policy'],
                dt=float(data['dt']),
                iterations=int(data['iterations']),
                residual=float(data['residual']),
                params=params_from_mapping(json.loads(str(data['params'])), source=str(path)),
            )
    except (OSError, ValueError, KeyError) as error:
        raise PendulumError(f'{path}: not a readable DP result ({error})') from None
    if (
        result.policy.shape != (result.theta.size, result.omega.size)
        or result.value.shape != result.policy.shape
    ):
        raise PendulumError(f'{path}: DP arrays have inconsistent shapes')
    return result


@dataclass
class PolicyRun:
    """A run under the DP policy (outside the feedback region) and saturated feedback (inside)."""

    t: np.ndarray  # s
    theta: np.ndarray  # rad, unwrapped
    omega: np.ndarray  # rad/s
    torque: np.ndarray  # N m held over [t_k, t_k+1)
    entered_region_at: float | None  # s, first time in the feedback region
    caught: bool  # ended at upright under feedback
    cost: float  # J, sum (Q e^2 + R u^2) dt until the region is entered (or the end)

    def summary(self) -> dict:
        return {
            'start': [float(self.theta[0]), float(self.omega[0])],
            'entered_feedback_region_at': self.entered_region_at,
            'caught': self.caught,
            'cost_until_region': self.cost,
            'control_on_fraction': float(np.mean(self.torque != 0)),
            'swings': int(np.count_nonzero(np.diff(np.sign(self.omega)) != 0)),
        }


def simulate_policy(
    result: DPResult,
    params: PendulumParams,
    start: tuple[float, float],
    duration: float = 20.0,
    region: FeedbackRegion | None = None,
) -> PolicyRun:
    """
    Full-information run from ``start`` (rad, rad/s) at the control period, RK4.

    The DP policy acts until the state first enters the feedback region; from
    then on the saturated feedback law holds it (no sensing limits: this is
    the full-information benchmark).
    """
    region = region or FeedbackRegion.for_params(params)
    steps = int(math.ceil(duration / params.control_period))
    theta, omega = float(start[0]), float(start[1])
    ts, thetas, omegas, torques = (np.empty(steps) for _ in range(4))
    entered = None
    cost = 0.0
    for k in range(steps):
        if entered is None and region.contains(theta, omega):
            entered = k * params.control_period
        u = (
            float(feedback_law(theta, omega, params))
            if entered is not None
            else float(result.torque(theta, omega))
        )
        ts[k], thetas[k], omegas[k], torques[k] = k * params.control_period, theta, omega, u
        if entered is None:
            e = float(energy_error(theta, omega, params))
            cost += (
                params.energy_weight * e * e + params.effort_weight * u * u
            ) * params.control_period
        theta, omega = (float(v) for v in rk4_step(theta, omega, u, params))
    offset = (theta % TWO_PI) - math.pi
    caught = entered is not None and abs(offset) < 0.01 and abs(omega) < 0.05
    return PolicyRun(ts, thetas, omegas, torques, entered, caught, cost)
