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
Feedforward protocol tables: which timed burn to fire at the decision boundary.

A table is a sorted list of rows (v_min, v_max, t1, tau). When the pendulum
leaves the visible window with speed |theta'_0|, the row with
v_min <= |theta'_0| < v_max is chosen (the last row also includes its v_max)
and the torque -u_max sign(theta'_0) is applied for t1 <= t < t1 + tau, t
measured from the crossing. A row with tau = 0 is "no burn" (the paper's U0).
Speeds outside every row are uncovered: nothing is fired.

File format (YAML, ``config/protocols.yaml``)::

    format: pendulum_ros/protocol_table/1
    source: free text saying where the numbers came from
    protocols:
      - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}   # rad/s, rad/s, s, s
      - ...

Unknown keys, missing keys, non-finite numbers, negative times, rows out of
order or overlapping are refused with a :class:`TableError` naming the row
and field.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Iterable, Sequence

import yaml

from .errors import TableError
from .files import atomic_write_text
from .yaml_files import load_yaml_file

TABLE_FORMAT = 'pendulum_ros/protocol_table/1'

#: Physical limits a row must respect. A boundary speed above 50 rad/s or a
#: protocol longer than 10 s is not a pendulum this benchmark can catch.
MAX_BOUNDARY_SPEED = 50.0  # rad/s
MAX_PROTOCOL_DURATION = 10.0  # s, t1 + tau

_ROW_KEYS = ('name', 'v_min', 'v_max', 't1', 'tau')
_TOP_KEYS = {'format', 'source', 'protocols'}


@dataclass(frozen=True)
class Protocol:
    """
    One timed bang-bang burn for boundary speeds v_min <= |theta'_0| < v_max.

    v_min, v_max in rad/s; t1 (delay from the crossing) and tau (duration) in s.
    """

    name: str
    v_min: float
    v_max: float
    t1: float
    tau: float

    @property
    def burns(self) -> bool:
        return self.tau > 0.0


@dataclass(frozen=True)
class ProtocolTable:
    """A validated, sorted, non-overlapping sequence of :class:`Protocol` rows."""

    protocols: tuple[Protocol, ...]
    source: str = ''

    def __post_init__(self) -> None:
        object.__setattr__(self, 'protocols', tuple(self.protocols))
        validate_rows(self.protocols)

    def __len__(self) -> int:
        return len(self.protocols)

    def __iter__(self):
        return iter(self.protocols)

    def __getitem__(self, index: int) -> Protocol:
        return self.protocols[index]

    @property
    def coverage(self) -> tuple[float, float]:
        """(lowest v_min, highest v_max) in rad/s; gaps inside are possible."""
        if not self.protocols:
            return (0.0, 0.0)
        return (self.protocols[0].v_min, self.protocols[-1].v_max)

    def lookup(self, boundary_speed: float) -> int | None:
        """Index of the row for |theta'_0| = ``boundary_speed`` (rad/s), or None."""
        speed = abs(boundary_speed)
        for index, row in enumerate(self.protocols):
            last = index == len(self.protocols) - 1
            if row.v_min <= speed < row.v_max or (last and speed == row.v_max):
                return index
        return None

    def to_dict(self) -> dict[str, Any]:
        return {
            'format': TABLE_FORMAT,
            'source': self.source,
            'protocols': [
                {'name': p.name, 'v_min': p.v_min, 'v_max': p.v_max, 't1': p.t1, 'tau': p.tau}
                for p in self.protocols
            ],
        }


def validate_rows(rows: Sequence[Protocol]) -> None:
    """Raise :class:`TableError` naming the first bad row and field."""
    previous: Protocol | None = None
    for index, row in enumerate(rows):
        where = f'protocol row {index} ({row.name!r})'
        if not isinstance(row.name, str) or not row.name:
            raise TableError(f"protocol row {index}: 'name' must be a non-empty string")
        if not row.name.isprintable() or len(row.name) > 64:  # it is printed in every story
            raise TableError(
                f"{where}: 'name' must be at most 64 printable characters "
                '(no escape codes, tabs or newlines)'
            )
        for field in ('v_min', 'v_max', 't1', 'tau'):
            value = getattr(row, field)
            if (
                isinstance(value, bool)
                or not isinstance(value, (int, float))
                or not math.isfinite(value)
            ):
                raise TableError(f"{where}: '{field}' must be a finite number, got {value!r}")
        if row.v_min < 0.0:
            raise TableError(
                f"{where}: 'v_min' = {row.v_min:g} rad/s must be >= 0 (speeds are |theta'|)"
            )
        if row.v_max <= row.v_min:
            raise TableError(
                f"{where}: 'v_max' = {row.v_max:g} must exceed 'v_min' = {row.v_min:g} rad/s"
            )
        if row.v_max > MAX_BOUNDARY_SPEED:
            raise TableError(
                f"{where}: 'v_max' = {row.v_max:g} rad/s exceeds the limit {MAX_BOUNDARY_SPEED:g}"
            )
        if row.t1 < 0.0:
            raise TableError(f"{where}: 't1' = {row.t1:g} s must be >= 0")
        if row.tau < 0.0:
            raise TableError(f"{where}: 'tau' = {row.tau:g} s must be >= 0")
        if row.t1 + row.tau > MAX_PROTOCOL_DURATION:
            raise TableError(
                f'{where}: t1 + tau = {row.t1 + row.tau:g} s exceeds the limit '
                f'{MAX_PROTOCOL_DURATION:g} s'
            )
        if previous is not None:
            if row.v_min < previous.v_min:
                raise TableError(
                    f'{where}: rows must be sorted by v_min ({row.v_min:g} < {previous.v_min:g})'
                )
            if row.v_min < previous.v_max:
                raise TableError(
                    f'{where}: overlaps row {index - 1} ({previous.name!r}): '
                    f'v_min = {row.v_min:g} '
                    f'< previous v_max = {previous.v_max:g} rad/s'
                )
        previous = row
    names = [row.name for row in rows]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise TableError(f'protocol names must be unique; repeated: {", ".join(duplicates)}')


def table_from_dict(document: Any, source_name: str = 'table') -> ProtocolTable:
    """Build a table from the parsed YAML/JSON document (see the module docstring)."""
    if not isinstance(document, dict):
        raise TableError(f'{source_name}: expected a mapping with keys {sorted(_TOP_KEYS)}')
    unknown = sorted(set(document) - _TOP_KEYS)
    if unknown:
        raise TableError(f'{source_name}: unknown key(s) {", ".join(map(repr, unknown))}')
    if document.get('format', TABLE_FORMAT) != TABLE_FORMAT:
        raise TableError(
            f"{source_name}: 'format' is {document['format']!r}, expected {TABLE_FORMAT!r}"
        )
    rows = document.get('protocols')
    if not isinstance(rows, list):
        raise TableError(f"{source_name}: 'protocols' must be a list of rows")
    protocols = []
    for index, row in enumerate(rows):
        if not isinstance(row, dict):
            raise TableError(f'{source_name}: protocol row {index} must be a mapping')
        unknown = sorted(set(row) - set(_ROW_KEYS))
        if unknown:
            raise TableError(
                f'{source_name}: protocol row {index}: '
                f'unknown key(s) {", ".join(map(repr, unknown))}'
            )
        missing = [key for key in _ROW_KEYS if key not in row]
        if missing:
            raise TableError(
                f'{source_name}: protocol row {index}: '
                f'missing key(s) {", ".join(map(repr, missing))}'
            )
        protocols.append(Protocol(**{key: row[key] for key in _ROW_KEYS}))
    try:
        return ProtocolTable(tuple(protocols), source=str(document.get('source', '')))
    except TableError as error:
        raise TableError(f'{source_name}: {error}') from None


def load_table(path: str | Path) -> ProtocolTable:
    """Read and validate a protocol table file (YAML; JSON is valid YAML too)."""
    path = Path(path)
    document = load_yaml_file(path, TableError, what='protocol table')
    return table_from_dict(document, source_name=str(path))


def table_to_yaml(table: ProtocolTable) -> str:
    """Write the table as YAML text, one row per line, with units in the header."""
    source = yaml.safe_dump(table.source, default_style=None, width=10_000)
    lines = [
        '# Feedforward protocol table of pendulum_ros (see pendulum_ros/core/protocols.py).',
        "# v_min, v_max: |theta'| at the decision boundary, rad/s; t1: delay after the",
        "# crossing, s; tau: burn duration, s (torque -u_max sign(theta'_0)).",
        f'format: {TABLE_FORMAT}',
        f'source: {source.strip().removesuffix("...").strip()}',
        'protocols:',
    ]
    for p in table.protocols:
        lines.append(
            f'  - {{name: {p.name}, v_min: {p.v_min!r}, v_max: {p.v_max!r}, '
            f't1: {p.t1!r}, tau: {p.tau!r}}}'
        )
    return '\n'.join(lines) + '\n'


def save_table(table: ProtocolTable, path: str | Path) -> None:
    """Write the table as YAML atomically (nothing half-written on failure)."""
    atomic_write_text(path, table_to_yaml(table))


def make_table(
    rows: Iterable[tuple[float, float, float, float]], source: str = '', prefix: str = 'U'
) -> ProtocolTable:
    """Table from (v_min, v_max, t1, tau) tuples, named U0, U1, ... in order."""
    return ProtocolTable(
        tuple(
            Protocol(f'{prefix}{i}', float(a), float(b), float(t1), float(tau))
            for i, (a, b, t1, tau) in enumerate(rows)
        ),
        source=source,
    )
