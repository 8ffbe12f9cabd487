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
Catch rate against each swept uncertainty field, from a sweep document.

The document is what ``pendulum-ros robustness --json`` writes
(:func:`pendulum_ros.core.catch_rate.sweep_document`). One column per axis:
on top the catch rate against that axis's values, one curve per protocol
table (and, with more than one axis, per value of the other axes), each with
its 95 % Wilson interval as a shaded band; below, why the other trials failed,
as the share of trials per failure reason stacked in one bar per grid point
and curve (one curve: a colour per reason; several: the curve's colour and a
hatch per reason). Axis labels carry the fields' units
(:data:`pendulum_ros.core.uncertainty.UNCERTAINTY_SPECS`).

Every curve's line has the gid ``catch:<curve>`` and its band ``band:<curve>``,
so a test can read back from the figure what was drawn.
"""

from __future__ import annotations

import itertools
from pathlib import Path

from matplotlib.patches import Patch
import matplotlib.pyplot as plt
from matplotlib.ticker import PercentFormatter
import numpy as np

from ..core.trial_kernel import OUTCOMES
from ..core.uncertainty import UNCERTAINTY_SPECS

FAILURES = OUTCOMES[1:]
FAILURE_COLOURS = {
    'too_fast': 'tab:red',
    'too_slow': 'tab:blue',
    'not_returned': 'tab:purple',
    'fell_out': 'tab:orange',
    'settled_late': 'tab:olive',
    'undecided': '0.6',
}
# With several curves a bar takes its curve's colour and the reasons their hatches.
FAILURE_HATCHES = {
    'too_fast': '',
    'too_slow': '..',
    'not_returned': '//',
    'fell_out': 'xx',
    'settled_late': '\\\\',
    'undecided': 'oo',
}
# A positive axis spanning this factor or more is drawn on a log scale (noise sigmas).
LOG_SPAN = 20.0


def axis_label(field: str) -> str:
    """Return ``field (unit)`` for a swept uncertainty field, the unit from its spec."""
    unit = UNCERTAINTY_SPECS[field].unit
    return f'{field} ({unit})' if unit else field


def table_labels(tables: list[str]) -> dict[str, str]:
    """Return a short legend name per table: the file name when those are distinct."""
    names = [Path(table).name for table in tables]
    if len(set(names)) == len(names):
        return dict(zip(tables, names))
    return {table: table for table in tables}


def curves_along(document: dict, axis: str) -> list[tuple[str, list[dict]]]:
    """
    Return the curves against ``axis``: (label, points in axis order) per curve.

    A curve is one table at one combination of the other axes' values.
    """
    axes = document['axes']
    others = [name for name in axes if name != axis]
    labels = table_labels(document['tables'])
    curves = []
    for table in document['tables']:
        for combination in itertools.product(*(axes[name] for name in others)):
            fixed = dict(zip(others, combination))
            points = [
                point
                for point in document['points']
                if point['table'] == table
                and all(point['values'][name] == value for name, value in fixed.items())
            ]
            points.sort(key=lambda point: point['values'][axis])
            label = ', '.join(
                ([labels[table]] if len(document['tables']) > 1 or not fixed else [])
                + [f'{name} = {value:g}' for name, value in fixed.items()]
            )
            curves.append((label, points))
    return curves


def draw_catch_rate(ax, document: dict, axis: str, curves) -> None:
    """Draw each curve's catch rate against ``axis`` with its Wilson band."""
    for index, (label, points) in enumerate(curves):
        colour = f'C{index % 10}'
        x = np.array([point['values'][axis] for point in points])
        rate = np.array([point['catch_rate'] for point in points])
        low = np.array([point['catch_rate_low'] for point in points])
        high = np.array([point['catch_rate_high'] for point in points])
        band = ax.fill_between(x, low, high, color=colour, alpha=0.2, linewidth=0)
        band.set_gid(f'band:{label}')
        (line,) = ax.plot(x, rate, 'o-', color=colour, label=label, markersize=4)
        line.set_gid(f'catch:{label}')
    values = np.asarray(document['axes'][axis], dtype=float)
    if values.min() > 0 and values.max() / values.min() >= LOG_SPAN:
        ax.set_xscale('log')
    ax.set_ylim(-0.02, 1.02)
    ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
    ax.set_xlabel(axis_label(axis))
    ax.set_ylabel(f'catch rate ({document["confidence"]:.0%} Wilson band)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize='small')


def draw_failures(ax, document: dict, axis: str, curves) -> None:
    """Draw the share of each failure reason, one stacked bar per grid point and curve."""
    values = list(document['axes'][axis])
    width = 0.8 / len(curves)
    reasons = list(FAILURES)
    if any(point.get('undecided') for point in document['points']):
        reasons.append('undecided')
    drawn = set()
    by_curve = len(curves) > 1  # colour = curve, hatch = reason; else colour = reason
    for index, (_, points) in enumerate(curves):
        offset = (index - (len(curves) - 1) / 2) * width
        for point in points:
            position = values.index(point['values'][axis]) + offset
            bottom = 0.0
            counts = dict(point['outcomes'], undecided=point.get('undecided', 0))
            for reason in reasons:
                share = counts[reason] / point['trials'] if point['trials'] else 0.0
                if share > 0:
                    ax.bar(
                        position,
                        share,
                        width * 0.9,
                        bottom=bottom,
                        color=f'C{index % 10}' if by_curve else FAILURE_COLOURS[reason],
                        hatch=FAILURE_HATCHES[reason] if by_curve else None,
                        edgecolor='white' if by_curve else 'none',
                        linewidth=0.6 if by_curve else 0,
                    )
                    drawn.add(reason)
                    bottom += share
    ax.set_xticks(range(len(values)), [f'{value:g}' for value in values])
    ax.set_xlim(-0.6, len(values) - 0.4)
    ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0))
    ax.set_xlabel(axis_label(axis) + (', one bar per curve in its colour' if by_curve else ''))
    ax.set_ylabel('failed, by reason')
    ax.set_ylim(0, 1.0)
    ax.grid(alpha=0.3, axis='y')
    if drawn:
        handles = [
            Patch(facecolor='0.45', edgecolor='white', hatch=FAILURE_HATCHES[reason], label=reason)
            if by_curve
            else Patch(color=FAILURE_COLOURS[reason], label=reason)
            for reason in reasons
            if reason in drawn
        ]
        ax.legend(handles=handles, fontsize='small')
    else:
        ax.text(0.5, 0.5, 'no failures', ha='center', va='center', transform=ax.transAxes)


def figure_catch_rate(document: dict):
    """
    Draw a catch-rate sweep: catch rate and failure reasons against each swept axis.

    Parameters
    ----------
    document : dict
        A sweep document (:func:`pendulum_ros.core.catch_rate.load_sweep`).

    Returns
    -------
    matplotlib.figure.Figure
        One column per axis; the catch-rate panel on top (lines ``catch:<curve>``,
        bands ``band:<curve>``), the failure panel below.

    """
    axes = list(document['axes'])
    figure, panels = plt.subplots(
        2,
        len(axes),
        figsize=(6.0 * len(axes), 7.0),
        squeeze=False,
        gridspec_kw={'height_ratios': [3, 2]},
    )
    for column, axis in enumerate(axes):
        curves = curves_along(document, axis)
        draw_catch_rate(panels[0, column], document, axis, curves)
        draw_failures(panels[1, column], document, axis, curves)
    scenario = document['scenario']
    figure.suptitle(
        f'catch rate under uncertainty: {document["trials"]} trials per point, seed '
        f'{document["seed"]}, kicks {scenario["kick_min"]:g}-{scenario["kick_max"]:g} rad/s'
    )
    figure.tight_layout()
    return figure
