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
Catch rate over a grid of uncertainty fields, for one or more protocol tables.

A sweep is the Cartesian product of its axes (``field=v1,v2,...``), each point
put over a base :class:`~pendulum_ros.core.uncertainty.Uncertainty`, every
point and table run on the same seed and trials
(:mod:`pendulum_ros.core.robustness`). Written as JSON (format
:data:`SWEEP_FORMAT`, everything needed to redo it) and CSV (one row per
table and point), atomically.
"""

from __future__ import annotations

import csv
from dataclasses import asdict, fields
import io
import itertools
import json
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import ParameterError
from .estimator import EstimatorSettings
from .files import atomic_write_text, json_text
from .params import PendulumParams
from .protocols import ProtocolTable
from .robustness import (
    batch_trials,
    instrument_settings,
    reference_trial,
    summarise_trials,
    trial_kicks,
    TrialOutcomes,
    TrialScenario,
)
from .trial_kernel import OUTCOMES
from .uncertainty import Uncertainty, UNCERTAINTY_SPECS

SWEEP_FORMAT = 'pendulum_ros/catch_rate_sweep/1'
SWEEP_KEYS = ('axes', 'tables', 'trials', 'seed', 'scenario', 'confidence', 'points')
POINT_KEYS = (
    'table',
    'values',
    'trials',
    'catch_rate',
    'catch_rate_low',
    'catch_rate_high',
    'outcomes',
)
GRID_FIELDS = tuple(field.name for field in fields(Uncertainty) if field.name != 'seed')


def parse_axis(text: str) -> tuple[str, list[float]]:
    """
    Parse ``FIELD=V1,V2,...`` into (field, values); refuse a bad one in one line.

    Every value is checked against the field's range (the same check as the
    parameter file's).
    """
    field, sep, values_text = text.partition('=')
    field = field.strip()
    if not sep or field not in GRID_FIELDS:
        raise ParameterError(
            f'grid axis {text!r} must be FIELD=V1,V2,... with FIELD one of '
            f'{", ".join(GRID_FIELDS)}'
        )
    values = []
    for part in values_text.split(','):
        try:
            value = float(part)
        except ValueError:
            raise ParameterError(f"grid axis '{field}': {part!r} is not a number") from None
        Uncertainty(**{field: value})  # one-line ParameterError naming field and range
        values.append(value)
    if not values or len(set(values)) != len(values):
        raise ParameterError(f"grid axis '{field}' needs distinct values")
    return field, values


def sweep(
    params: PendulumParams,
    tables: Sequence[tuple[str, ProtocolTable]],
    base: Uncertainty,
    axes: Sequence[tuple[str, list[float]]],
    trials: int,
    scenario: TrialScenario,
    engine: str = 'kernel',
    estimator: EstimatorSettings | None = None,
) -> list[dict]:
    """
    Run ``trials`` trials per table and grid point; return one summary dict per pair.

    ``engine`` is ``kernel`` (the compiled batch) or ``reference`` (every trial
    through the reference simulator: slow, for checking). ``estimator``
    (default: the last-sample rule) is used at every point believing that
    point's sensor noise (:func:`~pendulum_ros.core.robustness.instrument_settings`).
    """
    names = [name for name, _ in axes]
    if len(set(names)) != len(names):
        raise ParameterError('each grid field may appear only once')
    kicks = trial_kicks(base.seed, trials, scenario)
    points = []
    for values in itertools.product(*(values for _, values in axes)):
        uncertainty = base.replace(**dict(zip(names, values)))
        settings = instrument_settings(estimator, uncertainty)
        for table_name, table in tables:
            if engine == 'kernel':
                outcomes = batch_trials(
                    params, table, uncertainty, scenario, kicks, settings=settings
                )
            else:
                rows = [
                    reference_trial(params, table, uncertainty, scenario, kick, i, settings)
                    for i, kick in enumerate(kicks)
                ]
                outcomes = TrialOutcomes(*(np.asarray(column) for column in zip(*rows)))
            point = {'table': table_name, 'values': dict(zip(names, values))}
            point.update(summarise_trials(outcomes))
            points.append(point)
    return points


def sweep_document(
    params, tables, base, axes, trials, scenario, points, command='', estimator=None
) -> dict:
    """Return the JSON document of a sweep: settings, units, the estimator and the points."""
    document = {
        'format': SWEEP_FORMAT,
        'command': command,
        'params': params.to_dict(),
        'tables': [name for name, _ in tables],
        'base_uncertainty': base.to_dict(),
        'axes': dict(axes),
        'units': {name: UNCERTAINTY_SPECS[name].unit for name, _ in axes},
        'trials': trials,
        'seed': base.seed,
        'scenario': asdict(scenario),
        'outcomes': list(OUTCOMES),
        'confidence': 0.95,
        'points': points,
    }
    if estimator is not None:
        document['estimator'] = asdict(estimator)  # the noise fields: each point's sensor's
    return document


def sweep_csv(document: dict) -> str:
    """Return the sweep as CSV: table, one column per axis, the summary, failure counts."""
    axes = list(document['axes'])
    columns = ['table', *axes, 'trials', 'caught', 'catch_rate', 'catch_rate_low']
    columns += ['catch_rate_high', 'mean_cost_caught', *OUTCOMES[1:]]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator='\n')
    writer.writerow(columns)
    for point in document['points']:
        row = [point['table'], *(point['values'][name] for name in axes)]
        row += [point[key] for key in columns[1 + len(axes):1 + len(axes) + 6]]
        row += [point['outcomes'][name] for name in OUTCOMES[1:]]
        writer.writerow(['' if value is None else value for value in row])
    return out.getvalue()


def write_sweep(document: dict, json_path: Path | None, csv_path: Path | None) -> None:
    """Write the sweep's JSON and/or CSV, each atomically."""
    if json_path is not None:
        atomic_write_text(json_path, json_text(document) + '\n')
    if csv_path is not None:
        atomic_write_text(csv_path, sweep_csv(document))


def load_sweep(path: str | Path) -> dict:
    """
    Read a sweep's JSON document; refuse in one line a file that is not one.

    Refused: an unreadable file, text that is not JSON, another format, and a
    sweep document without the keys a reader needs (``axes``, ``tables``,
    ``points``, each point's ``table``, ``values``, rates and counts).
    """
    try:
        document = json.loads(Path(path).read_text())
    except OSError as error:
        raise ParameterError(f'{path}: cannot read the sweep: {error.strerror}') from None
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ParameterError(f'{path}: not JSON ({error})') from None
    except RecursionError:  # '[' * 100000: the decoder recurses once per level
        raise ParameterError(f'{path}: not a catch-rate sweep (nested too deep)') from None
    if not isinstance(document, dict) or document.get('format') != SWEEP_FORMAT:
        raise ParameterError(f'{path}: not a catch-rate sweep ({SWEEP_FORMAT})')
    missing = [key for key in SWEEP_KEYS if key not in document]
    if missing:
        raise ParameterError(f'{path}: sweep lacks {", ".join(missing)}')
    axes, points = document['axes'], document['points']
    if not isinstance(axes, dict) or not axes or not isinstance(points, list):
        raise ParameterError(f'{path}: sweep needs a non-empty axes mapping and a points list')
    unknown = [name for name in axes if name not in GRID_FIELDS]
    if unknown:
        raise ParameterError(f'{path}: sweep axes {", ".join(unknown)} are not uncertainty fields')
    for index, point in enumerate(points):
        if (
            not isinstance(point, dict)
            or any(key not in point for key in POINT_KEYS)
            or not isinstance(point['values'], dict)
            or set(point['values']) != set(axes)
        ):
            raise ParameterError(
                f'{path}: sweep point {index} needs {", ".join(POINT_KEYS)} '
                f'and a value for each axis ({", ".join(axes)})'
            )
    return document
