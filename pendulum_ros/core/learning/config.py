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
#: How a trial's catch is judged: 'region' -- the return sample lies in the feedback
#: region (the model's promise); 'settle' -- feedback then also holds the pendulum
#: (mean of the last ``settle_samples`` samples within 0.01 rad and 0.05 rad/s of
#: upright, within ``settle_time`` s, without leaving view): what the plant shows.
ACCEPTANCE_RULES = ('region', 'settle')
BOOL_FIELDS = ('distrust_model', 'floor_search', 'correct_model')
#: What :meth:`LearnerConfig.for_noisy_sensor` changes of ``for_true_plant``. Under sensor
#: noise the returns scatter: the descent keeps the fast edge further inside (J) and the
#: window a wider margin (J), measured 98.0 % against 87.9 % with 0.4 J and 0.05 J
#: (bench/bench_learning_world.py, seed 1). No floor search: noisy slow returns kept it
#: probing (61 designed trials at 0.8-1.2 rad/s, seed 1).
NOISY_SENSOR = {'descent_reserve': 0.6, 'energy_margin': 0.15, 'floor_search': False}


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
    # Learning on a plant that is not the model (docs/learning.md, "On the true plant"):
    acceptance: str = 'region'  # 'region': caught = return in the region; 'settle': held too
    settle_time: float = 2.0  # s after the return within which a catch must settle ('settle')
    settle_samples: int = 25  # samples averaged to judge 'settled' ('settle')
    # True: a trip the model says cannot return waits max_trip_time, and a recovery the
    # model got wrong is followed by blind constant-torque swings (learning/recovery.py).
    distrust_model: bool = False
    # J: the cost descent lands a bin's fast edge this much further below the window's
    # top (on a plant that is not the model the top is only the model's promise).
    descent_reserve: float = 0.0
    # True: once an unburnt exit has not come back (a lossy plant), find the slowest
    # catchable exit with few trials: a bin's fast edge first, then the speed the energy
    # lost per passage predicts, then bisection (learning/floor_search.py).
    floor_search: bool = False
    # J, or 0 for off: returns not held for being too fast lower the catch window's top
    # (seen, in the model's energies) to this much below the lowest of them.
    ceiling_reserve: float = 0.0
    # True: the secant's zero-burn point is the energy unburnt trips are seen to lose,
    # and a bin's first burn is scaled by how much the last burn removed against the
    # model's word (learning/seen_plant.py).
    correct_model: bool = False

    def __post_init__(self) -> None:
        strategy_class(self.strategy)
        if self.acceptance not in ACCEPTANCE_RULES:
            raise PendulumError(
                f"learner setting 'acceptance' = {self.acceptance!r} must be one of "
                f'{", ".join(ACCEPTANCE_RULES)}'
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in ('strategy', 'acceptance'):
                continue
            if f.name in BOOL_FIELDS:
                if not isinstance(value, bool):
                    raise PendulumError(
                        f"learner setting '{f.name}' must be true or false, got {value!r}"
                    )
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
        if self.ceiling_reserve < 0:
            raise PendulumError(
                f"learner setting 'ceiling_reserve' = {self.ceiling_reserve:g} J must be >= 0"
            )
        if self.settle_time <= 0 or self.settle_samples < 1 or self.settle_samples != int(
            self.settle_samples
        ):
            raise PendulumError('settle_time must be > 0 s and settle_samples a whole number >= 1')

    @classmethod
    def for_true_plant(cls, **changes) -> 'LearnerConfig':
        """
        Return the configuration for a plant that is not the model.

        Catches judged by settling, the model's "cannot return" not trusted for the
        deadline, a blind recovery after a dead-reckoned one, braking with a reserve
        and the cost descent 0.15 J further inside the window; the slowest catchable exit
        found by a floor search, and the window's top lowered to 0.15 J below the returns
        seen too fast to hold; ``changes`` set any field.
        """
        defaults = {
            'acceptance': 'settle',
            'distrust_model': True,
            'descent_reserve': 0.15,
            'floor_search': True,
            'ceiling_reserve': 0.15,
            'correct_model': True,
        }
        return cls(**{**defaults, **changes})

    @classmethod
    def for_noisy_sensor(cls, **changes) -> 'LearnerConfig':
        """Return :meth:`for_true_plant` with the margins of a noisy sensor (``NOISY_SENSOR``)."""
        return cls.for_true_plant(**{**NOISY_SENSOR, **changes})

    def bins(self) -> list[tuple[float, float]]:
        """Return the bin edges over [v_min, v_max] (rad/s), the last one clipped at v_max."""
        count = max(1, int(math.ceil((self.v_max - self.v_min) / self.bin_width - 1e-9)))
        edges = [min(self.v_min + i * self.bin_width, self.v_max) for i in range(count + 1)]
        return [(round(a, 9), round(b, 9)) for a, b in zip(edges[:-1], edges[1:]) if b > a]
