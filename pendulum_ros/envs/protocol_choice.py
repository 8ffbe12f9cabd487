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
The paper's structure as an options-style action: pick a protocol at the boundary.

:class:`ProtocolChoice` wraps ``SensorDeniedPendulum-v0`` so that the agent acts
only at decision points, as the paper's controller does: on the last visible
sample before the pendulum leaves the window (predicted exactly as the
feedforward trigger predicts it, :func:`~pendulum_ros.core.sensing.predicted_exit_time_ns`)
it picks a protocol (t1, tau) in s. The wrapper then runs Algorithm 1 with that
protocol (:class:`~pendulum_ros.core.controller.HybridController`: the burn
-u_max sign(theta'_0) on [t_c + t1, t_c + t1 + tau) out of view, saturated
feedback in view) until the next decision point or the episode's end. One
wrapper step is one option: its reward is the sum of the control steps' rewards
(the first step's also carries the steps before the first decision, so the
episode's return is still -J) and ``info['steps']`` counts them.

Observation: the decision sample (theta, theta', 1), the inner environment's
observation space. Action: (t1, tau) in [0, 1.2] x [0, 1.5] s, the offline
optimiser's bounds (:class:`~pendulum_ros.core.optimize_settings.OptimizeSettings`).
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces
import numpy as np

from ..core.controller import HybridController
from ..core.optimize_settings import OptimizeSettings
from ..core.protocols import make_table, MAX_BOUNDARY_SPEED, ProtocolTable
from ..core.sensing import Measurement, predicted_exit_time_ns

NO_PROTOCOLS = ProtocolTable(())


class ProtocolChoice(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Turn the torque-per-step environment into one decision (t1, tau) per boundary crossing."""

    def __init__(self, env: gym.Env):
        gym.utils.RecordConstructorArgs.__init__(self)  # gym.make can rebuild the wrapper
        gym.Wrapper.__init__(self, env)
        settings = OptimizeSettings()
        self.params = env.unwrapped.params
        self.action_space = spaces.Box(
            low=np.zeros(2),
            high=np.array([settings.t1_max, settings.tau_max]),  # s, s
            dtype=np.float64,
        )
        self.controller = HybridController(self.params, NO_PROTOCOLS)
        self.tick = 0
        self.observation = None
        self.ended: tuple | None = None  # the 5-tuple of an episode that ended in reset
        self.carried = 0.0  # reward of the steps before the first decision

    def reset(self, *, seed=None, options=None):
        """Reset the inner episode and run it to the first decision point."""
        observation, info = self.env.reset(seed=seed, options=options)
        self.controller = HybridController(self.params, NO_PROTOCOLS)
        self.tick = 0
        self.ended = None
        result = self.run_to_decision(observation)
        observation, self.carried, terminated, truncated, step_info = result
        if terminated or truncated:
            # No decision before the trial was decided: the first step only reports it.
            self.ended = result
        return observation, {**info, **step_info}

    def step(self, action):
        """Burn (t1, tau) s from this crossing; run to the next decision or the end."""
        # The reward of the steps before the first decision comes with the first step,
        # so that an episode's return is still -J.
        carried, self.carried = self.carried, 0.0
        if self.ended is not None:
            observation, _, terminated, truncated, info = self.ended
            return observation, carried, terminated, truncated, {**info, 'steps': 0}
        values = np.asarray(action, dtype=float).reshape(-1)
        if values.shape != (2,) or not np.all(np.isfinite(values)) or np.any(values < 0.0):
            raise ValueError(f'action must be (t1, tau), two finite times >= 0 s, got {action!r}')
        t1, tau = (float(v) for v in np.minimum(values, self.action_space.high))
        # The one protocol covers every boundary speed the table format allows.
        self.controller.trigger.set_table(make_table([(0.0, MAX_BOUNDARY_SPEED, t1, tau)]))
        observation, reward, terminated, truncated, info = self.run_to_decision(
            self.observation, self.act(self.observation)
        )
        return observation, carried + reward, terminated, truncated, info

    def run_to_decision(self, observation, torque: float | None = None):
        """
        Control with Algorithm 1 until a decision point or the episode's end.

        ``torque`` (N m), when given, is the decision sample's own command: it
        is applied first, so the decision sample itself is not asked again.
        """
        total, steps = 0.0, 0
        terminated = truncated = False
        info: dict = {}
        while not (terminated or truncated):
            if torque is None:
                if self.is_decision(observation):
                    break
                torque = self.act(observation)
            observation, reward, terminated, truncated, info = self.env.step(np.array([torque]))
            self.tick += 1
            total += reward
            steps += 1
            torque = None
        self.observation = observation
        return observation, total, terminated, truncated, {**info, 'steps': steps}

    def measurement(self, observation) -> Measurement | None:
        """Return this tick's observation as a sensor sample (None out of view)."""
        theta, omega, visible = (float(v) for v in observation)
        if not visible:
            return None
        return Measurement(self.tick * self.params.control_period_ns, theta, omega)

    def is_decision(self, observation) -> bool:
        """Tell whether this observation is the last visible sample before the window edge."""
        measurement = self.measurement(observation)
        if measurement is None:
            return False
        return predicted_exit_time_ns(measurement, self.params) is not None

    def act(self, observation) -> float:
        """Return Algorithm 1's torque (N m) for this tick's observation."""
        measurement = self.measurement(observation)
        t_ns = self.tick * self.params.control_period_ns
        return self.controller.update(t_ns, measurement).torque
