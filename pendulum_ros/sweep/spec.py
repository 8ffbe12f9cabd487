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
A sweep's spec file: the experiment kind, its fixed settings and the grid's axes.

A spec is a YAML mapping (read through :func:`~pendulum_ros.core.yaml_files.load_yaml_file`)::

    kind: robustness          # robustness | learning | optimize | graph
    seed: 1                   # the cells' seed unless 'seed' is an axis (default 0)
    timeout: 600              # s a cell may take before it counts as failed (default 3600)
    settings: {trials: 2000}  # fixed values of the kind's fields
    axes:                     # the grid: the Cartesian product, in this order
      sensor_noise_angle: [0, 0.005, 0.01]
      friction: [0, 0.02]
      seed: {from: 1, to: 10} # whole numbers from..to, both included

Every field is checked when the spec is read, and every cell's combination of
values is checked by the kind (the same checks as the command line's), so a bad
spec is refused before anything runs, in one line naming the field.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import itertools
import math
from pathlib import Path
import re
from typing import Any, Callable

from ..core.errors import ParameterError
from ..core.yaml_files import load_yaml_file

SPEC_KEYS = ('kind', 'name', 'seed', 'timeout', 'settings', 'axes')
MAX_CELLS = 100_000
DEFAULT_TIMEOUT = 3600.0  # s per cell
NAME_PATTERN = re.compile(r'[A-Za-z0-9][A-Za-z0-9_.-]{0,63}')


@dataclass(frozen=True)
class Field:
    """One field of a kind: its converter (raises ValueError with the reason), default, unit."""

    convert: Callable[[Any, Path], Any]
    default: Any
    doc: str


def number(low: float = -math.inf, high: float = math.inf, above: bool = False):
    """Return a converter to a finite float in [low, high] (or (low, high] with ``above``)."""

    def convert(value, _base):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f'{value!r} is not a number')
        value = float(value)
        if not math.isfinite(value) or value > high or value < low or (above and value == low):
            bound = f'{"> " if above else ">= "}{low:g}' if low > -math.inf else ''
            bound += (' and ' if bound and high < math.inf else '') + (
                f'<= {high:g}' if high < math.inf else ''
            )
            raise ValueError(f'{value!r} is out of range (must be {bound or "finite"})')
        return value

    return convert


def whole(low: int = 0, high: int = 2**31 - 1):
    """Return a converter to a whole number in [low, high]."""

    def convert(value, _base):
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise ValueError(f'{value!r} must be a whole number in {low}..{high}')
        return int(value)

    return convert


def text(value, _base):
    """Convert a non-empty string."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f'{value!r} must be a non-empty string')
    return value


def choice(*options: str):
    """Return a converter to one of ``options``."""

    def convert(value, _base):
        if value not in options:
            raise ValueError(f'{value!r} must be one of {", ".join(options)}')
        return value

    return convert


def flag(value, _base):
    """Convert true or false."""
    if not isinstance(value, bool):
        raise ValueError(f'{value!r} must be true or false')
    return value


def existing_file(value, base: Path):
    """Convert a path (relative to the spec's folder) of an existing file; return it absolute."""
    if not isinstance(value, str) or not value:
        raise ValueError(f'{value!r} must be a file name')
    path = (base / value).expanduser().resolve()
    if not path.is_file():
        raise ValueError(f'{value!r}: no such file ({path})')
    return str(path)


def number_pair(low: float, high: float):
    """Return a converter to [a, b] with low < a <= b < high."""

    def convert(value, _base):
        if not isinstance(value, list) or len(value) != 2:
            raise ValueError(f'{value!r} must be a list [LOW, HIGH]')
        a, b = (number()(v, _base) for v in value)
        if not low < a <= b < high:
            raise ValueError(f'{value!r} needs {low:g} < LOW <= HIGH < {high:g}')
        return [a, b]

    return convert


@dataclass(frozen=True)
class Cell:
    """One point of the grid: its index (grid order), coordinates and seed."""

    index: int
    coords: dict
    seed: int

    @property
    def name(self) -> str:
        """Return the cell's folder name under ``cells/``."""
        return f'{self.index:05d}'


@dataclass(frozen=True)
class SweepSpec:
    """A checked spec: kind, name, seed, timeout (s), settings and axes (converted values)."""

    kind: str
    name: str
    seed: int
    timeout: float
    settings: dict
    axes: dict = field(default_factory=dict)

    def cells(self) -> list[Cell]:
        """Return every cell, in grid order (the last axis varies fastest)."""
        names = list(self.axes)
        cells = []
        for index, values in enumerate(itertools.product(*self.axes.values())):
            coords = dict(zip(names, values))
            cells.append(Cell(index, coords, int(coords.get('seed', self.seed))))
        return cells

    def cell_values(self, cell: Cell) -> dict:
        """Return the cell's complete field values: settings, then its coordinates, and seed."""
        return {**self.settings, **cell.coords, 'seed': cell.seed}

    def to_dict(self) -> dict:
        """Return the spec as a mapping that :func:`spec_from_mapping` reads back."""
        return {
            'kind': self.kind,
            'name': self.name,
            'seed': self.seed,
            'timeout': self.timeout,
            'settings': dict(self.settings),
            'axes': {name: list(values) for name, values in self.axes.items()},
        }


def _axis_values(source: str, name: str, raw, spec_field: Field, base: Path) -> list:
    if isinstance(raw, dict):
        if set(raw) != {'from', 'to'} or not all(
            isinstance(raw[k], int) and not isinstance(raw[k], bool) for k in raw
        ):
            raise ParameterError(
                f'{source}: axes.{name}: a range must be {{from: N, to: M}} of whole numbers'
            )
        if not 0 <= raw['to'] - raw['from'] < MAX_CELLS:
            raise ParameterError(f'{source}: axes.{name}: need from <= to, at most {MAX_CELLS}')
        raw = list(range(raw['from'], raw['to'] + 1))
    if not isinstance(raw, list) or not raw:
        raise ParameterError(f'{source}: axes.{name}: must be a non-empty list of values')
    values = []
    for item in raw:
        try:
            values.append(spec_field.convert(item, base))
        except ValueError as error:
            raise ParameterError(f'{source}: axes.{name}: {error}') from None
    if len({repr(v) for v in values}) != len(values):
        raise ParameterError(f'{source}: axes.{name}: values must be distinct')
    return values


def spec_from_mapping(document, source: str, base: Path, kinds: dict) -> SweepSpec:
    """
    Check a spec mapping and return it converted; refuse it in one line naming the field.

    ``kinds`` maps each kind's name to its object (``fields``, ``check(values)``);
    ``base`` is the folder relative file names are taken from.
    """
    if not isinstance(document, dict):
        raise ParameterError(f'{source}: a sweep spec must be a mapping with kind and axes')
    unknown = [str(k) for k in document if k not in SPEC_KEYS]
    if unknown:
        raise ParameterError(
            f'{source}: unknown key {unknown[0]!r} (allowed: {", ".join(SPEC_KEYS)})'
        )
    kind = document.get('kind')
    if kind not in kinds:
        raise ParameterError(f'{source}: kind: {kind!r} must be one of {", ".join(kinds)}')
    fields = kinds[kind].fields
    name = document.get('name', Path(source).stem)
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ParameterError(f'{source}: name: {name!r} must be 1-64 of A-Z a-z 0-9 _ . -')
    try:
        seed = whole()(document.get('seed', 0), base)
    except ValueError as error:
        raise ParameterError(f'{source}: seed: {error}') from None
    try:
        timeout = number(0.0, 30 * 86400.0, above=True)(
            document.get('timeout', DEFAULT_TIMEOUT), base
        )
    except ValueError as error:
        raise ParameterError(f'{source}: timeout: {error}') from None
    raw_settings = document.get('settings', {})
    raw_axes = document.get('axes')
    for key, value in (('settings', raw_settings), ('axes', raw_axes)):
        if not isinstance(value, dict):
            raise ParameterError(f'{source}: {key}: must be a mapping of field: value')
    settings = {}
    for key, value in raw_settings.items():
        if key not in fields or key == 'seed':
            raise ParameterError(
                f'{source}: settings.{key}: not a field of kind {kind} '
                f'(fields: {", ".join(f for f in fields if f != "seed")})'
            )
        try:
            settings[key] = fields[key].convert(value, base)
        except ValueError as error:
            raise ParameterError(f'{source}: settings.{key}: {error}') from None
    if isinstance(kinds[kind].figures, dict) and 'scenario' in raw_axes:
        raise ParameterError(f'{source}: axes.scenario: scenario is a setting, not an axis')
    axes = {}
    for key, raw in raw_axes.items():
        if key not in fields:
            raise ParameterError(
                f'{source}: axes.{key}: not a field of kind {kind} (fields: {", ".join(fields)})'
            )
        if key in settings:
            raise ParameterError(f'{source}: axes.{key}: also given in settings')
        axes[key] = _axis_values(source, key, raw, fields[key], base)
    count = math.prod(len(v) for v in axes.values())
    if count > MAX_CELLS:
        raise ParameterError(f'{source}: axes: {count} cells is over the limit of {MAX_CELLS}')
    defaults = {k: f.default for k, f in fields.items() if f.default is not None and k != 'seed'}
    spec = SweepSpec(kind, name, seed, timeout, {**defaults, **settings}, axes)
    for cell in spec.cells():
        try:
            kinds[kind].check(spec.cell_values(cell))
        except (ParameterError, ValueError) as error:
            where = ', '.join(f'{k}={v}' for k, v in cell.coords.items()) or 'settings'
            message = ' '.join(str(error).split())
            raise ParameterError(f'{source}: cell {where}: {message}') from None
    return spec


def load_spec(path: str | Path, kinds: dict) -> SweepSpec:
    """Read and check the spec file ``path`` (:func:`spec_from_mapping`)."""
    path = Path(path)
    document = load_yaml_file(path, ParameterError, 'sweep spec')
    return spec_from_mapping(document, str(path), path.resolve().parent, kinds)
