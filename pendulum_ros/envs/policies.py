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
Baselines for the environments: the paper's Algorithm 1 as a policy.

:class:`Algorithm1Policy` acts on ``SensorDeniedPendulum-v0``'s observations
alone: it counts the steps for its clock (one step = one control period) and
feeds each visible observation to
:class:`~pendulum_ros.core.controller.HybridController` -- the same code the
reference simulator and the nodes run -- as the sample of that step. It catches
every kick the protocol table covers, which makes it the baseline an RL agent
has to beat on cost (the episode's return is -J).

:class:`TablePolicy` is the same table as a policy for
:class:`~pendulum_ros.envs.protocol_choice.ProtocolChoice`: at each decision
it picks the table's (t1, tau) for the boundary speed.
"""

from __future__ import annotations

import numpy as np

from ..core.controller import HybridController
from ..core.params import PendulumParams
from ..core.protocols import load_table, ProtocolTable
from ..core.sensing import Measurement
from ..paths import default_table_file


def shipped_table() -> ProtocolTable:
    """Return the shipped protocol table (``config/protocols.yaml``)."""
    return load_table(default_table_file())


class Algorithm1Policy:
    """
    Algorithm 1 (feedback in view, the timed burn out of view) on observations.

    Call :meth:`reset` at each episode's start and the policy with each
    observation; it returns the torque as an action array of shape (1,).
    """

    def __init__(self, params: PendulumParams, table: ProtocolTable | None = None):
        self.params = params
        self.table = table or shipped_table()
        self.reset()

    def reset(self) -> None:
        """Forget the episode: a new controller, the clock back at 0."""
        self.controller = HybridController(self.params, self.table)
        self.tick = 0

    def __call__(self, observation) -> np.ndarray:
        """Return the torque (N m) for this step's observation (theta, theta', visible)."""
        t_ns = self.tick * self.params.control_period_ns
        theta, omega, visible = (float(v) for v in observation)
        measurement = Measurement(t_ns, theta, omega) if visible else None
        self.tick += 1
        return np.array([self.controller.update(t_ns, measurement).torque])


class TablePolicy:
    """A protocol table as a decision rule: (t1, tau) in s of the row for |theta'_0|."""

    def __init__(self, table: ProtocolTable | None = None):
        self.table = table or shipped_table()

    def __call__(self, observation) -> np.ndarray:
        """Return (t1, tau) (s) for the boundary speed observation[1]; no burn if uncovered."""
        index = self.table.lookup(float(observation[1]))
        if index is None:
            return np.zeros(2)
        row = self.table[index]
        return np.array([row.t1, row.tau])
