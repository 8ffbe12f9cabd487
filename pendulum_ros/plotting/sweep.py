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
The headline figure of a sweep folder, from its results table.

* ``robustness``: catch rate against the first numeric axis, one curve per
  combination of the other axes, each with its 95 % Wilson band; with exactly
  two numeric axes (besides ``seed``) a heat map of the catch rate instead;
* ``graph`` with the ``start`` scenario: the share of caught runs, the same way;
* ``learning`` and ``graph`` with ``learn``: the distribution of the designed
  trials to a finished table, one box (and its points) per combination of the
  axes other than ``seed``;
* ``optimize``: t1 and tau against the boundary speed, one curve per
  combination of the other axes.

Failed cells are left out and counted in the title. Every curve's line has the
gid ``curve:<label>``, a heat map the gid ``heatmap``, a box the gid
``box:<label>``, so a test can read back what was drawn.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from ..core.errors import ParameterError


def _numeric(rows: list[dict], name: str) -> bool:
    return all(isinstance(r[name], (int, float)) and not isinstance(r[name], bool) for r in rows)


def _groups(rows: list[dict], names: list[str]) -> dict:
    """Return {label: rows} for every combination of ``names`` present (first-seen order)."""
    groups: dict = {}
    for row in rows:
        label = ', '.join(
            f'{n}={row[n]:g}' if _numeric([row], n) else f'{n}={row[n]}' for n in names
        )
        groups.setdefault(label, []).append(row)
    return groups


def _curves(axis, rows, x_name, others, metric, band=None):
    for label, group in _groups(rows, others).items():
        xs = sorted({r[x_name] for r in group})
        ys = [np.mean([float(r[metric]) for r in group if r[x_name] == x]) for x in xs]
        (line,) = axis.plot(xs, ys, 'o-', label=label or metric)
        line.set_gid(f'curve:{label or metric}')
        if band is not None:
            low = [min(r[band[0]] for r in group if r[x_name] == x) for x in xs]
            high = [max(r[band[1]] for r in group if r[x_name] == x) for x in xs]
            axis.fill_between(xs, low, high, alpha=0.2, color=line.get_color())
    axis.set_xlabel(x_name)
    if others:
        axis.legend(fontsize='small')


def _rate_figure(rows, axes, metric, band, title):
    numeric = [a for a in axes if _numeric(rows, a)]
    if len(numeric) == 2 and len(axes) == 2:
        figure, axis = plt.subplots(figsize=(6.4, 4.8))
        xs = sorted({r[numeric[0]] for r in rows})
        ys = sorted({r[numeric[1]] for r in rows})
        grid = np.full((len(ys), len(xs)), np.nan)
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                values = [
                    float(r[metric]) for r in rows if r[numeric[0]] == x and r[numeric[1]] == y
                ]
                grid[i, j] = np.mean(values) if values else np.nan
        image = axis.imshow(
            grid, origin='lower', aspect='auto', vmin=0.0, vmax=1.0, cmap='viridis'
        )
        image.set_gid('heatmap')
        axis.set_xticks(range(len(xs)), [f'{x:g}' for x in xs])
        axis.set_yticks(range(len(ys)), [f'{y:g}' for y in ys])
        axis.set_xlabel(numeric[0])
        axis.set_ylabel(numeric[1])
        figure.colorbar(image, ax=axis, label=metric.replace('_', ' '))
        axis.set_title(title)
        return figure, f'{metric} heat map'
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    x_name = numeric[0] if numeric else None
    if x_name is None:
        axis.bar(range(len(rows)), [float(r[metric]) for r in rows], gid='curve:cells')
        axis.set_xlabel('cell')
    else:
        _curves(axis, rows, x_name, [a for a in axes if a != x_name], metric, band)
    axis.set_ylim(-0.02, 1.02)
    axis.set_ylabel(metric.replace('_', ' '))
    axis.set_title(title)
    return figure, f'{metric} curves'


def _trials_figure(rows, axes, title):
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    groups = _groups(rows, axes)
    data = [[float(r['trials']) for r in group] for group in groups.values()]
    boxes = axis.boxplot(data, patch_artist=True)
    # Tick labels set apart: boxplot's keyword is labels up to matplotlib 3.8 (3.6 in a
    # ROS 2 Jazzy install) and tick_labels from 3.9 on.
    axis.set_xticks(range(1, len(data) + 1), [label or 'all' for label in groups])
    for box, label in zip(boxes['boxes'], groups):
        box.set_gid(f'box:{label or "all"}')
        box.set_alpha(0.4)
    for k, values in enumerate(data, start=1):
        axis.plot(np.full(len(values), k), values, 'k.', alpha=0.6)
    axis.set_ylabel('designed trials to a finished table')
    axis.set_title(title)
    return figure, 'trials-to-finish distribution'


def _optimize_figure(rows, axes, title):
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 6.0), sharex=True)
    others = [a for a in axes if a != 'speed']
    x_name = 'speed' if 'speed' in axes else next(a for a in axes if _numeric(rows, a))
    _curves(top, rows, x_name, [a for a in others if a != x_name], 't1')
    _curves(bottom, rows, x_name, [a for a in others if a != x_name], 'tau')
    top.set_ylabel('t1, s')
    bottom.set_ylabel('tau, s')
    top.set_title(title)
    return figure, 't1 and tau curves'


def figure_sweep(spec: dict, rows: list[dict]):
    """Return (figure, what it shows) for a sweep's spec mapping and results rows."""
    ok = [r for r in rows if r['status'] == 'ok']
    if not ok:
        raise ParameterError('the sweep has no finished ok cell to draw')
    axes = [name for name in spec['axes'] if name != 'seed']
    kind, scenario = spec['kind'], spec['settings'].get('scenario')
    failed = len(rows) - len(ok)
    title = f'{spec["name"]}: {len(ok)} cells' + (
        f' ({failed} failed, not shown)' if failed else ''
    )
    if kind == 'robustness':
        return _rate_figure(ok, axes, 'catch_rate', ('catch_rate_low', 'catch_rate_high'), title)
    if kind == 'graph' and scenario == 'start':
        for row in ok:
            row['caught_share'] = 1.0 if row['caught'] else 0.0
        return _rate_figure(ok, axes, 'caught_share', None, title)
    if kind == 'optimize':
        return _optimize_figure(ok, axes, title)
    return _trials_figure(ok, axes, title)
