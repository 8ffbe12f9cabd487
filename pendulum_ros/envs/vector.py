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
SensorDeniedPendulum-v0 for many episodes at once, on the batch core.

:class:`SensorDeniedPendulumVectorEnv` keeps the states of ``num_envs``
episodes as arrays and advances them all with one call of the core's
:func:`~pendulum_ros.core.dynamics.rk4_step` ("batch is just passing arrays"),
observing with :func:`~pendulum_ros.core.sensing.is_visible` and judging each
with the scalar environment's judge. Sub-environment i reset with seed s + i
runs exactly the episode :class:`~pendulum_ros.envs.pendulum.SensorDeniedPendulumEnv`
runs with seed s + i (tested). Finished sub-environments are reset on the next
step (Gymnasium's ``AutoresetMode.NEXT_STEP``).

The model world only: an uncertain world is a per-episode sequential process
(:class:`~pendulum_ros.core.world.UncertainWorld`); run it with
``gymnasium.make_vec(ENV_ID, num_envs, vectorization_mode='sync', uncertainty=...)``.
"""

from __future__ import annotations

import math

from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
import numpy as np

from .pendulum import action_space, default_params, draw_kick, observation_space, TRIAL_KEYS
from ..core.dynamics import angle_from_upright, rk4_step, running_cost, saturate, wrap_angle
from ..core.params import PendulumParams
from ..core.robustness import judge_constants, TrialScenario
from ..core.sensing import is_visible
from ..core.trial_kernel import judge_tick, OUTCOMES


class SensorDeniedPendulumVectorEnv(VectorEnv):
    """
    ``num_envs`` sensor-denied pendulum episodes stepped as arrays.

    Parameters
    ----------
    num_envs : int
        How many episodes run side by side.
    params : PendulumParams, optional
        The model (default: ``config/pendulum.yaml``).
    scenario : TrialScenario, optional
        Kick range (rad/s) and the judge's deadlines (s).
    uncertainty : None
        Refused when given (see the module docstring).

    """

    metadata = {'render_modes': [], 'autoreset_mode': AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        params: PendulumParams | None = None,
        scenario: TrialScenario | None = None,
        uncertainty=None,
    ):
        if uncertainty is not None:
            raise ValueError(
                'the vector environment runs the model world only; for an uncertain world use '
                "gymnasium.make_vec(..., vectorization_mode='sync', uncertainty=...)"
            )
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f'num_envs must be an integer >= 1, got {num_envs!r}')
        self.num_envs = num_envs
        self.params = params or default_params()
        self.scenario = scenario or TrialScenario()
        self.single_observation_space = observation_space(self.params)
        self.single_action_space = action_space(self.params)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.judge_constants = judge_constants(self.params, self.scenario)
        self.generators = [seeding.np_random()[0] for _ in range(num_envs)]
        self.theta = np.full(num_envs, math.pi)  # rad, unwrapped
        self.omega = np.zeros(num_envs)  # rad/s
        self.tick = np.zeros(num_envs, dtype=np.int64)
        self.judge_states = np.zeros((num_envs, 3), dtype=np.int64)
        self.decided = np.zeros(num_envs, dtype=bool)
        self.needs_reset = np.zeros(num_envs, dtype=bool)
        self.outcomes = np.full(num_envs, None, dtype=object)
        self.kicks = np.zeros(num_envs)  # rad/s

    def reset(self, *, seed=None, options=None):
        """Reset every sub-environment; ``seed`` s seeds sub-environment i with s + i."""
        if options:
            raise ValueError(f'the vector environment takes no reset options, got {options!r}')
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f'need {self.num_envs} seeds, got {len(seeds)}')
        for i, each in enumerate(seeds):
            if each is not None:
                self.generators[i] = seeding.np_random(each)[0]
        self.start(np.ones(self.num_envs, dtype=bool))
        return self.observations(), {'time': self.tick * self.params.control_period}

    def start(self, which: np.ndarray) -> None:
        """Begin a new episode in the sub-environments ``which`` (bool mask)."""
        for i in np.flatnonzero(which):
            self.kicks[i] = draw_kick(self.generators[i], self.scenario)
            self.generators[i].integers(TRIAL_KEYS)  # the scalar env's world key, unused here
        self.theta[which] = math.pi
        self.omega[which] = self.kicks[which]
        self.tick[which] = 0
        self.judge_states[which] = 0
        self.decided[which] = False
        self.outcomes[which] = None
        self.judge(which)

    def step(self, actions):
        """Advance every sub-environment one control period (finished ones are reset)."""
        actions = np.asarray(actions, dtype=float).reshape(self.num_envs, -1)
        if actions.shape[1] != 1 or not np.all(np.isfinite(actions)):
            raise ValueError(f'actions must be {self.num_envs} finite torques in N m')
        restart = self.needs_reset.copy()
        running = ~restart
        torque = saturate(actions[:, 0], self.params)
        reward = -running_cost(self.theta, self.omega, torque, self.params)
        reward = np.where(running, reward * self.params.control_period, 0.0)
        theta, omega = rk4_step(self.theta, self.omega, torque, self.params)
        self.theta = np.where(running, theta, self.theta)
        self.omega = np.where(running, omega, self.omega)
        self.tick[running] += 1
        self.judge(running)
        self.start(restart)
        terminated = self.decided & running
        self.needs_reset = terminated.copy()
        infos = {'time': self.tick * self.params.control_period}
        if terminated.any():
            infos['outcome'] = np.where(terminated, self.outcomes, None)
            infos['_outcome'] = terminated
        truncated = np.zeros(self.num_envs, dtype=bool)
        return self.observations(), reward, terminated, truncated, infos

    def judge(self, which: np.ndarray) -> None:
        """Judge the true states of the undecided sub-environments ``which``."""
        offsets = angle_from_upright(self.theta)
        for i in np.flatnonzero(which & ~self.decided):
            verdict = judge_tick(
                self.judge_states[i],
                int(self.tick[i]),
                float(offsets[i]),
                float(self.omega[i]),
                self.judge_constants,
            )
            if verdict >= 0:
                self.decided[i] = True
                self.outcomes[i] = OUTCOMES[verdict]

    def observations(self) -> np.ndarray:
        """Return the (num_envs, 3) observations: theta, theta', visible; zeros out of view."""
        visible = is_visible(self.theta, self.params)
        return np.stack(
            [
                np.where(visible, wrap_angle(self.theta), 0.0),
                np.where(visible, self.omega, 0.0),
                visible.astype(float),
            ],
            axis=1,
        )
