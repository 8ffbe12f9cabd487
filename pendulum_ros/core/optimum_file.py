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
The optimiser's results: per-speed records and their CSV file.

A result file is CSV with ``#`` comment lines (format, source, units) and the
columns ``theta_dot0, t1, tau, cost, caught`` (rad/s, s, s, J, 0/1); floats are
written with ``repr`` so that a file read back gives the very same numbers.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .errors import PendulumError
from .files import atomic_write_text

if TYPE_CHECKING:
    from .optimize_settings import OptimizeSettings

RESULT_FORMAT = 'pendulum_ros/optimize_result/1'
RESULT_COLUMNS = ('theta_dot0', 't1', 'tau', 'cost', 'caught')


class ResultFileError(PendulumError):
    """An optimisation result file is unreadable or malformed."""


@dataclass
class SpeedResult:
    """The optimised protocol of one boundary speed (exact evaluator's figures)."""

    speed: float  # rad/s
    t1: float  # s
    tau: float  # s
    cost: float  # J over the trip (without penalty)
    caught: bool
    surrogate_value: float  # basin hopping's best objective value
    map_minimum: float  # the cost map's global minimum
    hopping_found_map_minimum: bool  # basin hopping reached the map's minimum cell


@dataclass
class SweepResult:
    rows: list[SpeedResult]
    settings: OptimizeSettings
    seed: int
    source: str = ''

    def column(self, name: str) -> np.ndarray:
        return np.array([getattr(r, name) for r in self.rows])

    def to_csv(self) -> str:
        lines = [
            f'# format: {RESULT_FORMAT}',
            f'# source: {self.source}',
            '# theta_dot0 rad/s at the decision boundary; t1, tau s; '
            'cost J = sum (Q e^2 + R u^2) dt over the trip',
            ','.join(RESULT_COLUMNS),
        ]
        for r in self.rows:
            lines.append(f'{r.speed!r},{r.t1!r},{r.tau!r},{r.cost!r},{int(r.caught)}')
        return '\n'.join(lines) + '\n'

    def summary(self) -> dict:
        return {
            'format': RESULT_FORMAT,
            'seed': self.seed,
            'count': len(self.rows),
            'caught': int(sum(r.caught for r in self.rows)),
            'fastest_no_burn_optimum': fastest_no_burn_optimum(self),
            'hopping_found_map_minimum': int(sum(r.hopping_found_map_minimum for r in self.rows)),
            'rows': [
                {
                    'theta_dot0': r.speed,
                    't1': r.t1,
                    'tau': r.tau,
                    'cost': r.cost,
                    'caught': r.caught,
                }
                for r in self.rows
            ],
        }


def fastest_no_burn_optimum(result: SweepResult) -> float | None:
    """Return the highest speed (rad/s) of the sweep whose optimum is no burn, None if none."""
    speeds = [r.speed for r in result.rows if r.tau == 0.0 and r.caught]
    return max(speeds) if speeds else None


def save_result(result: SweepResult, path: str | Path) -> None:
    atomic_write_text(path, result.to_csv())


def load_result(path: str | Path) -> list[tuple[float, float, float, float, bool]]:
    """Rows (theta_dot0, t1, tau, cost, caught) of a result CSV; ResultFileError if malformed."""
    path = Path(path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as error:
        reason = getattr(error, 'strerror', None) or error
        raise ResultFileError(f'{path}: cannot read optimisation result ({reason})') from None
    lines = [line for line in text.splitlines() if line.strip() and not line.startswith('#')]
    if not lines or lines[0].strip() != ','.join(RESULT_COLUMNS):
        raise ResultFileError(f'{path}: expected a CSV header {",".join(RESULT_COLUMNS)!r}')
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        fields_ = line.split(',')
        try:
            if len(fields_) != len(RESULT_COLUMNS):
                raise ValueError
            speed, t1, tau, cost = (float(v) for v in fields_[:4])
            caught = {'0': False, '1': True}[fields_[4].strip()]
        except (ValueError, KeyError):
            raise ResultFileError(
                f'{path}: data row {number - 1} is malformed: {line!r}'
            ) from None
        if (
            not all(math.isfinite(v) for v in (speed, t1, tau, cost))
            or speed == 0
            or t1 < 0
            or tau < 0
        ):
            raise ResultFileError(
                f'{path}: data row {number - 1} has a non-finite or out-of-range value: {line!r}'
            )
        rows.append((speed, t1, tau, cost, caught))
    if not rows:
        raise ResultFileError(f'{path}: no data rows')
    return rows
