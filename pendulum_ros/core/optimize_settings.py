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

"""What the offline optimiser searches and how: :class:`OptimizeSettings` (SI units)."""

from __future__ import annotations

from dataclasses import dataclass
import math

from .errors import PendulumError


@dataclass(frozen=True)
class OptimizeSettings:
    """
    Search space and optimiser settings (SI units).

    ``energy_margin`` shrinks the catch band of return energies on both sides
    (J): protocols found with a margin land well inside the feedback region and
    so catch a wider interval of speeds (used by the minimal set).
    """

    t1_max: float = 1.2  # s, latest burn start
    tau_max: float = 1.5  # s, longest burn
    miss_penalty: float = 1e4  # added to J when the return misses the feedback region
    shaping: float = 1e3  # per J of return-energy distance to the catch band (surrogate only)
    energy_margin: float = 0.0  # J
    hops: int = 20  # basin-hopping iterations per speed
    hop_step: float = 0.05  # s, basin-hopping step size
    temperature: float = 10.0  # basin-hopping acceptance temperature, units of J
    simplex_size: float = 0.02  # s, edge of Nelder-Mead's initial simplex
    refine_radius: int = 2  # exact re-evaluation of +-this many cells around the winners
    horizon: float = 6.0  # s, exact evaluation gives up after this long out of view

    def __post_init__(self) -> None:
        checks = {
            't1_max': self.t1_max > 0,
            'tau_max': self.tau_max > 0,
            'miss_penalty': self.miss_penalty > 0,
            'shaping': self.shaping >= 0,
            'energy_margin': self.energy_margin >= 0,
            'hops': self.hops >= 0,
            'hop_step': self.hop_step > 0,
            'temperature': self.temperature > 0,
            'simplex_size': self.simplex_size > 0,
            'refine_radius': self.refine_radius >= 0,
            'horizon': self.horizon > 0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and ok):
                raise PendulumError(f"optimiser setting '{name}' = {value!r} is out of range")
