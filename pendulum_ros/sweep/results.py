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
The sweep's tidy results table: one row per cell, as CSV and Parquet.

Columns: ``cell`` (index in grid order), one per axis, ``seed``, the kind's
figures (:attr:`~pendulum_ros.sweep.kinds.Kind.figures`), then ``status``
(``ok``, ``failed`` or ``unfinished``), ``error``, ``wall_s`` (the cell's wall
time on its worker, s), ``worker`` (the Dask worker's address), ``domain_id``
(graph cells: the ROS domain it ran on), ``started`` and ``finished`` (Unix
time, s). Both files are written atomically.
"""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
import tempfile

from .cell import KINDS
from .spec import SweepSpec
from ..core.errors import ParameterError
from ..core.files import atomic_write_text

META_COLUMNS = ('status', 'error', 'wall_s', 'worker', 'domain_id', 'started', 'finished')
SWEEP_FORMAT = 'pendulum_ros/sweep/1'
SWEEP_FILE = 'sweep.json'
CSV_FILE = 'results.csv'
PARQUET_FILE = 'results.parquet'


def columns_of(spec: SweepSpec) -> list[str]:
    """Return the table's columns for ``spec``."""
    axes = [name for name in spec.axes if name != 'seed']
    return ['cell', *axes, 'seed', *KINDS[spec.kind].columns(spec.settings), *META_COLUMNS]


def table_rows(spec: SweepSpec, results: dict) -> list[dict]:
    """Return one row per cell of ``spec`` (grid order), from {cell index: result}."""
    columns = columns_of(spec)
    rows = []
    for cell in spec.cells():
        result = results.get(cell.index)
        row = dict.fromkeys(columns)
        row.update({**cell.coords, 'cell': cell.index, 'seed': cell.seed})
        if result is None:
            row['status'] = 'unfinished'
        else:
            row.update(result['figures'])
            row.update({key: result.get(key) for key in META_COLUMNS})
        rows.append(row)
    return rows


def rows_csv(columns: list[str], rows: list[dict]) -> str:
    """Return the rows as CSV text (empty field for a missing value)."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator='\n')
    writer.writerow(columns)
    for row in rows:
        writer.writerow(['' if row[name] is None else row[name] for name in columns])
    return out.getvalue()


def write_results(sweep_dir: Path, spec: SweepSpec, rows: list[dict]) -> None:
    """Write ``results.csv`` and ``results.parquet`` into the sweep folder, each atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = columns_of(spec)
    atomic_write_text(Path(sweep_dir) / CSV_FILE, rows_csv(columns, rows))
    arrays = {}
    for name in columns:
        values = [row[name] for row in rows]
        if any(isinstance(v, float) for v in values) and all(
            v is None or isinstance(v, (int, float)) and not isinstance(v, bool) for v in values
        ):
            values = [None if v is None else float(v) for v in values]
        arrays[name] = pa.array(values)
    handle, temporary = tempfile.mkstemp(prefix=f'.{PARQUET_FILE}.', dir=sweep_dir)
    os.close(handle)
    try:
        pq.write_table(pa.table(arrays), temporary)
        os.chmod(temporary, 0o644)
        os.replace(temporary, Path(sweep_dir) / PARQUET_FILE)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def write_sweep_file(sweep_dir: Path, spec: SweepSpec) -> None:
    """Write ``sweep.json``: the checked spec (every path absolute), what --resume reads."""
    document = {'format': SWEEP_FORMAT, 'spec': spec.to_dict(), 'cells': len(spec.cells())}
    atomic_write_text(Path(sweep_dir) / SWEEP_FILE, json.dumps(document, indent=1) + '\n')


def read_sweep_file(sweep_dir: Path) -> dict:
    """Return the spec mapping of a sweep folder; refuse a folder that is not one, in one line."""
    path = Path(sweep_dir) / SWEEP_FILE
    try:
        document = json.loads(path.read_text())
    except OSError as error:
        raise ParameterError(f'{sweep_dir}: not a sweep folder ({path.name}: {error.strerror})')
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ParameterError(f'{path}: not JSON ({" ".join(str(error).split())})') from None
    if not isinstance(document, dict) or document.get('format') != SWEEP_FORMAT:
        raise ParameterError(f'{path}: not a sweep file ({SWEEP_FORMAT})')
    if not isinstance(document.get('spec'), dict):
        raise ParameterError(f'{path}: the sweep file has no spec mapping')
    return document['spec']


def load_results(sweep_dir: Path) -> list[dict]:
    """Return the rows of a sweep folder's ``results.parquet``; refuse a missing one."""
    import pyarrow
    import pyarrow.parquet as pq

    path = Path(sweep_dir) / PARQUET_FILE
    try:
        return pq.read_table(path).to_pylist()
    except (OSError, pyarrow.ArrowException) as error:
        raise ParameterError(f'{path}: cannot read the results table ({error})') from None
