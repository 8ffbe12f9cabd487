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
The reference simulator: plant and hybrid controller in one process.

It is the yardstick of the ROS graph: per control step k (t_k = k dt) it

1. applies any velocity kick due at t_k (a disturbance, rad/s),
2. lets the sensor observe the state (a sample only inside the window),
3. asks :class:`~pendulum_ros.core.controller.HybridController` for the
   torque -- the same code the feedback and feedforward nodes run,
4. integrates one RK4 step with that torque held.

The graph in lockstep mode performs exactly these operations in the same
order, so its samples must equal this simulator's.

With an :class:`~pendulum_ros.core.uncertainty.Uncertainty` the plant's world
decides what the controller hears in step 2 (every sample delivered at t_k is
handed over in order, stamped with the instant it describes) and what the
torque does in step 4; the controller keeps the model it believes, ``params``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Sequence

import numpy as np

from .controller import boundary_state, Firing, HybridController, Mode
from .dynamics import angle_from_upright, running_cost, TWO_PI, wrap_angle
from .estimator import EstimatorSettings
from .feedback import FeedbackRegion
from .params import PendulumParams
from .plant import Kick, Plant, steps_for
from .protocols import ProtocolTable
from .uncertainty import Uncertainty

#: A run counts as caught when it ends under feedback this close to upright.
CATCH_ANGLE_TOLERANCE = 0.01  # rad
CATCH_RATE_TOLERANCE = 0.05  # rad/s


@dataclass
class Trajectory:
    """
    Per control step: the state at t_k and the torque held over [t_k, t_k+1).

    Arrays of equal length n: ``t`` (s), ``theta`` (rad, unwrapped),
    ``omega`` (rad/s), ``torque`` (N m, the controllers' saturated command),
    ``mode`` (:class:`Mode` values), ``visible`` (bool: a sensor sample was
    delivered at t_k; without uncertainty, the state at t_k was in view).
    """

    t: np.ndarray
    theta: np.ndarray
    omega: np.ndarray
    torque: np.ndarray
    mode: np.ndarray
    visible: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def to_csv(self) -> str:
        rows = ['t_s,theta_rad,omega_rad_s,torque_Nm,mode,visible']
        for t, theta, omega, torque, mode, visible in zip(
            self.t, self.theta, self.omega, self.torque, self.mode, self.visible
        ):
            rows.append(
                f'{t:.6f},{theta:.12g},{omega:.12g},{torque:.12g},{Mode(mode).name},{int(visible)}'
            )
        return '\n'.join(rows) + '\n'


@dataclass
class SimulationResult:
    trajectory: Trajectory
    firings: list[Firing]
    caught: bool
    catch_time: float | None  # s, start of the final stretch under feedback
    revolutions: int  # net full turns of the pendulum over the run
    excursions: int  # times the pendulum left the visible window
    returns: list[dict]  # each return into view: t (s), theta, omega, in_feedback_region
    cost: float  # J = sum (Q e^2 + R u^2) dt over the run
    final_state: tuple[float, float]  # (theta wrapped to [0, 2 pi) rad, theta' rad/s)
    duration: float  # s
    params: PendulumParams = field(repr=False)
    uncertainty: Uncertainty | None = None  # how the world differed from params, if it did

    def summary(self) -> dict:
        """Summarise the run as a JSON-ready dict (SI units)."""
        return {
            'caught': self.caught,
            'catch_time': self.catch_time,
            'revolutions': self.revolutions,
            'excursions': self.excursions,
            'cost': self.cost,
            'final_state': {'theta': self.final_state[0], 'omega': self.final_state[1]},
            'duration': self.duration,
            'firings': [firing_summary(f) for f in self.firings],
            'returns': self.returns,
        }


def firing_summary(firing: Firing) -> dict:
    return {
        'protocol': firing.protocol_name,
        'protocol_index': firing.protocol_index,
        'boundary_speed': firing.boundary_speed,
        'direction': firing.direction,
        'crossing_time': firing.crossing_time_ns * 1e-9,
        't1': firing.t1,
        'tau': firing.tau,
        'burn_on': firing.burn_start_ns * 1e-9,
        'burn_off': firing.burn_end_ns * 1e-9,
        'late': firing.late_ns * 1e-9,
        'sigma_speed': firing.sigma_speed,
        'sigma_time': firing.sigma_time,
    }


def simulate(
    params: PendulumParams,
    table: ProtocolTable,
    initial_state: tuple[float, float],
    duration: float,
    kicks: Sequence[Kick] = (),
    region: FeedbackRegion | None = None,
    uncertainty: Uncertainty | None = None,
    trial: tuple[int, ...] = (),
    settings: EstimatorSettings | None = None,
) -> SimulationResult:
    """
    Run plant + hybrid controller from ``initial_state`` (rad, rad/s) for ``duration`` s.

    ``uncertainty`` (default none: the plant is the model) is applied by the
    plant with the random streams of ``trial`` (see
    :class:`~pendulum_ros.core.plant.Plant`). ``settings`` choose the
    controllers' estimator (default: the paper's last-sample rule).
    """
    plant = Plant(params, initial_state, kicks, uncertainty, trial)
    steps = steps_for(duration, params)
    controller = HybridController(params, table, region, settings)
    ts = np.empty(steps)
    thetas = np.empty(steps)
    omegas = np.empty(steps)
    torques = np.empty(steps)
    modes = np.empty(steps, dtype=np.int8)
    visible = np.empty(steps, dtype=bool)
    firings: list[Firing] = []
    for k in range(steps):
        t_ns = plant.t_ns
        _, measurement = plant.begin_tick()
        # Late samples can arrive together; each goes to the controllers in order.
        for sample in plant.delivered[:-1]:
            early = controller.update(t_ns, sample)
            if early.sample.fired is not None:
                firings.append(early.sample.fired)
        output = controller.update(t_ns, measurement)
        if output.sample is not None and output.sample.fired is not None:
            firings.append(output.sample.fired)
        ts[k], thetas[k], omegas[k] = t_ns * 1e-9, plant.theta, plant.omega
        torques[k], modes[k], visible[k] = output.torque, output.mode, measurement is not None
        plant.advance(output.torque)
    theta, omega = plant.theta, plant.omega

    trajectory = Trajectory(ts, thetas, omegas, torques, modes, visible)
    result = summarise_run(
        trajectory,
        firings,
        (theta, omega),
        steps * params.control_period,
        params,
        controller.feedback.region,
    )
    if plant.world is not None:
        result.uncertainty = uncertainty
    return result


def simulate_from_boundary(
    params: PendulumParams, table: ProtocolTable, boundary_speed: float, duration: float = 6.0
) -> SimulationResult:
    """Start on the decision boundary leaving at ``boundary_speed`` rad/s (sign = direction)."""
    return simulate(params, table, boundary_state(boundary_speed, params), duration)


def summarise_run(
    trajectory: Trajectory,
    firings: list[Firing],
    final_state: tuple[float, float],
    duration: float,
    params: PendulumParams,
    region: FeedbackRegion | None = None,
) -> SimulationResult:
    """
    Judge a finished run: caught or not, revolutions, excursions, returns, cost.

    ``trajectory`` holds every tick; ``final_state`` (theta unwrapped rad, rad/s)
    is the state after the last one. The graph's rebuilt runs
    (:mod:`pendulum_ros.core.graph_result`) are judged by this same function.
    """
    theta_end, omega_end = final_state
    modes = trajectory.mode
    caught = False
    catch_time = None
    if len(modes) and modes[-1] == Mode.FEEDBACK:
        not_feedback = np.flatnonzero(modes != Mode.FEEDBACK)
        start = not_feedback[-1] + 1 if len(not_feedback) else 0
        settled = (
            abs(angle_from_upright(theta_end)) <= CATCH_ANGLE_TOLERANCE
            and abs(omega_end) <= CATCH_RATE_TOLERANCE
        )
        if settled:
            caught = True
            catch_time = float(trajectory.t[start])
    # Bottoms are at theta = 2 pi n; net turns = how many the run moved across.
    theta_start = trajectory.theta[0] if len(trajectory) else theta_end
    revolutions = abs(int(math.floor(theta_end / TWO_PI)) - int(math.floor(theta_start / TWO_PI)))
    visible = trajectory.visible.astype(np.int8)
    transitions = np.diff(visible)
    excursions = int(np.count_nonzero(transitions == -1))
    region = FeedbackRegion.for_params(params) if region is None else region
    returns = [
        {
            't': float(trajectory.t[k]),
            'theta': float(wrap_angle(trajectory.theta[k])),
            'omega': float(trajectory.omega[k]),
            'in_feedback_region': bool(region.contains(trajectory.theta[k], trajectory.omega[k])),
        }
        for k in np.flatnonzero(transitions == 1) + 1
    ]
    cost = (
        float(np.sum(running_cost(trajectory.theta, trajectory.omega, trajectory.torque, params)))
        * params.control_period
    )
    return SimulationResult(
        trajectory=trajectory,
        firings=firings,
        caught=caught,
        catch_time=catch_time,
        revolutions=revolutions,
        excursions=excursions,
        returns=returns,
        cost=cost,
        final_state=(float(wrap_angle(theta_end)), float(omega_end)),
        duration=duration,
        params=params,
    )


__all__ = [
    'Kick',
    'SimulationResult',
    'Trajectory',
    'simulate',
    'simulate_from_boundary',
    'summarise_run',
]
