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

"""What the online learner learns and how: :class:`LearnerConfig` (SI units)."""

from __future__ import annotations

from dataclasses import dataclass, fields
import math

from .strategies import strategy_class
from ..errors import PendulumError

BIN_WIDTH = 0.4  # rad/s, the paper's


@dataclass(frozen=True)
class LearnerConfig:
    """
    What to learn and how; SI units.

    ``strategy`` is ``'bisect'``, ``'paper'`` or ``'package.module:ClassName'``
    (see :mod:`pendulum_ros.core.learning.strategies`); a name that does not
    resolve is refused here.
    """

    v_min: float = 0.0  # rad/s, lowest boundary speed to cover
    v_max: float = 5.0  # rad/s, highest
    bin_width: float = BIN_WIDTH  # rad/s
    strategy: str = 'bisect'
    seed: int = 0
    energy_margin: float = 0.05  # J kept inside the catch window on both sides
    edge_inset: float = 0.005  # rad/s: verification speeds sit this far inside a bin
    pump_tolerance: float = 0.002  # J: how close the in-view servo gets to its target
    recovery_energy: float = 0.3  # J above upright a recovery pumps to
    overdue_margin: float = 0.5  # s past the expected return before recovering
    max_trip_time: float = 6.0  # s: a trip longer than this is overdue whatever the model says
    min_bin_width: float = 0.05  # rad/s: bins are split no finer than this

    def __post_init__(self) -> None:
        strategy_class(self.strategy)
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == 'strategy':
                continue
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise PendulumError(
                    f"learner setting '{f.name}' must be a finite number, got {value!r}"
                )
        if not 0.0 <= self.v_min < self.v_max:
            raise PendulumError(
                'learning range must have 0 <= v_min < v_max, '
                f'got {self.v_min:g}..{self.v_max:g} rad/s'
            )
        if self.bin_width <= 0 or self.min_bin_width <= 0:
            raise PendulumError('bin_width and min_bin_width must be > 0 rad/s')

    def bins(self) -> list[tuple[float, float]]:
        """Return the bin edges over [v_min, v_max] (rad/s), the last one clipped at v_max."""
        count = max(1, int(math.ceil((self.v_max - self.v_min) / self.bin_width - 1e-9)))
        edges = [min(self.v_min + i * self.bin_width, self.v_max) for i in range(count + 1)]
        return [(round(a, 9), round(b, 9)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
