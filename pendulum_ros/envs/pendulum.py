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
SensorDeniedPendulum-v0: the benchmark as a Gymnasium environment.

One episode is one trial of the catch-rate instrument
(:mod:`~pendulum_ros.core.robustness`): the pendulum rests upright, a kick at
t = 0 gives it a speed in [``kick_min``, ``kick_max``] rad/s in a random
direction, and the agent has to bring it back and hold it upright while it sees
the state only inside the visible window. One step is one control period
(1 ms): the plant (:class:`~pendulum_ros.core.plant.Plant`, in the uncertain
world when one is given) integrates the agent's torque held over the period.

Observation (float64), see :func:`observation_of`:

| index | element  | unit  | when visible        | when not visible |
|-------|----------|-------|---------------------|------------------|
| 0     | theta    | rad   | in [pi - w, pi + w] | 0                |
| 1     | theta'   | rad/s | unbounded           | 0                |
| 2     | visible  | 1     | 1                   | 0                |

Action: the torque u in [-u_max, u_max] N m (clipped there). Reward: the
negated integrand of the paper's cost, -(Q e^2 + R u^2) dt
(:func:`~pendulum_ros.core.dynamics.running_cost` at the step's state and the
clipped torque), so an episode's return is -J. The episode terminates when
:func:`~pendulum_ros.core.trial_kernel.judge_tick`, the instrument's one judge,
decides the trial from the true state: caught (settled upright) or lost
(``info['outcome']`` names how, e.g. ``too_fast``, ``not_returned``).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
from gymnasium import spaces
import numpy as np

from ..core.dynamics import angle_from_upright, running_cost, saturate
from ..core.params import load_params, PendulumParams
from ..core.plant import Kick, Plant
from ..core.robustness import judge_constants, TrialScenario
from ..core.sensing import Measurement
from ..core.trial_kernel import CAUGHT, judge_tick, OUTCOMES
from ..core.uncertainty import Uncertainty
from ..paths import default_params_file

ENV_ID = 'SensorDeniedPendulum-v0'
OBSERVATION_SIZE = 3  # theta (rad), theta' (rad/s), visible (1)
TRIAL_KEYS = 2**31  # range of the key of an episode's uncertain world streams


def default_params() -> PendulumParams:
    """Return the benchmark's parameters from the shipped ``config/pendulum.yaml``."""
    return load_params(default_params_file())


def observation_space(params: PendulumParams) -> spaces.Box:
    """Return the observation space: (theta rad, theta' rad/s, visible), zeros out of view."""
    return spaces.Box(
        low=np.array([0.0, -np.inf, 0.0]),
        high=np.array([2.0 * math.pi, np.inf, 1.0]),  # rad, rad/s, 1
        dtype=np.float64,
    )


def action_space(params: PendulumParams) -> spaces.Box:
    """Return the action space: the torque in [-u_max, u_max] N m, shape (1,)."""
    return spaces.Box(-params.max_torque, params.max_torque, shape=(1,), dtype=np.float64)


def observation_of(measurement: Measurement | None) -> np.ndarray:
    """Return the observation of one sensor sample (None: out of view, all zeros)."""
    if measurement is None:
        return np.zeros(OBSERVATION_SIZE)
    return np.array([measurement.theta, measurement.omega, 1.0])


def draw_kick(generator: np.random.Generator, scenario: TrialScenario) -> float:
    """Return a signed kick (rad/s): uniform speed in the scenario's range, either direction."""
    speed, direction = generator.random(2)
    speed = scenario.kick_min + (scenario.kick_max - scenario.kick_min) * speed
    return float(speed if direction < 0.5 else -speed)


def checked_kick(value: Any) -> float:
    """Return ``options['kick']`` as a finite float (rad/s) or raise ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"reset option 'kick' must be a finite number of rad/s, got {value!r}")
    return float(value)


def checked_torque(action: Any, params: PendulumParams) -> float:
    """Return the action's torque clipped to [-u_max, u_max] N m; refuse a non-finite one."""
    values = np.asarray(action, dtype=float).reshape(-1)
    if values.shape != (1,) or not np.isfinite(values[0]):
        raise ValueError(f'action must be one finite torque in N m, got {action!r}')
    return float(saturate(values[0], params))


class SensorDeniedPendulumEnv(gym.Env):
    """
    The sensor-denied inverted pendulum, one kicked trial per episode.

    Parameters
    ----------
    params : PendulumParams, optional
        The model (default: ``config/pendulum.yaml``).
    uncertainty : Uncertainty, optional
        How the world differs from ``params`` (default: not at all). Its random
        streams are keyed by a number drawn from the episode's seed.
    scenario : TrialScenario, optional
        Kick range (rad/s) and the judge's deadlines (s).

    """

    metadata = {'render_modes': []}

    def __init__(
        self,
        params: PendulumParams | None = None,
        uncertainty: Uncertainty | None = None,
        scenario: TrialScenario | None = None,
    ):
        self.params = params or default_params()
        self.uncertainty = uncertainty
        self.scenario = scenario or TrialScenario()
        self.observation_space = observation_space(self.params)
        self.action_space = action_space(self.params)
        self.judge_constants = judge_constants(self.params, self.scenario)
        self.plant: Plant | None = None
        self.judge_state = np.zeros(3, dtype=np.int64)
        self.kick = 0.0  # rad/s, this episode's
        self.outcome: str | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """
        Start an episode: upright at rest, kicked at t = 0; return (observation, info).

        ``options={'kick': v}`` gives the kick (rad/s, sign = direction) instead
        of drawing it.
        """
        super().reset(seed=seed)
        options = options or {}
        unknown = sorted(set(options) - {'kick'})
        if unknown:
            raise ValueError(f'unknown reset option(s) {unknown}; allowed: kick')
        kick = draw_kick(self.np_random, self.scenario)
        trial = (int(self.np_random.integers(TRIAL_KEYS)),)
        if 'kick' in options:
            kick = checked_kick(options['kick'])
        self.kick = kick
        self.plant = Plant(self.params, (math.pi, 0.0), [Kick(0.0, kick)], self.uncertainty, trial)
        self.judge_state[:] = 0
        self.outcome = None
        _, measurement = self.plant.begin_tick()
        self.judge()
        return observation_of(measurement), {'time': 0.0, 'kick': kick}

    def step(self, action):
        """Hold the torque over one control period; return the Gymnasium 5-tuple."""
        if self.plant is None:
            raise RuntimeError('call reset() before step()')
        torque = checked_torque(action, self.params)
        plant = self.plant
        reward = -float(running_cost(plant.theta, plant.omega, torque, self.params))
        reward *= self.params.control_period
        plant.advance(torque)
        _, measurement = plant.begin_tick()
        terminated = self.judge()
        info: dict[str, Any] = {'time': plant.t_ns * 1e-9}
        if terminated:
            info['outcome'] = self.outcome
        return observation_of(measurement), reward, terminated, False, info

    def judge(self) -> bool:
        """Judge the true state at this tick; True once the trial is decided (kept after)."""
        if self.outcome is None:
            plant = self.plant
            offset = float(angle_from_upright(plant.theta))
            verdict = judge_tick(
                self.judge_state, plant.tick, offset, plant.omega, self.judge_constants
            )
            if verdict >= 0:
                self.outcome = OUTCOMES[verdict]
        return self.outcome is not None

    @property
    def caught(self) -> bool:
        """Return True when this episode ended caught: settled upright, by the judge's rule."""
        return self.outcome == OUTCOMES[CAUGHT]
