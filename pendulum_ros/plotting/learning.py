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
The paper's Fig. 5 from a recorded learning session (``scripts/learn.sh``).

(a) the continuous exploration in the phase plane: every state of the session
(ground truth, else ``/joint_states``), theta wrapped to [0, 2 pi) so the
visible window is in the middle; the feedforward burns (feedforward command
!= 0) in red, the learner's energy servo in view (learner command != 0) in
orange where it adds energy (u theta' > 0) and purple where it removes it;
the visible window and the feedback region shaded. (b) the learned protocols
as bars from t1 to t1 + tau after the crossing, one per learned row (speed
bin), beside an offline reference: the rows of a protocol table (default the
shipped ``config/protocols.yaml``) and, on request, ``optimize_speeds`` at
each row's centre; every designed trial drawn thin at its own speed.
(c) speed range covered by finished bins against the designed trials;
(d) the learner's estimated cost (from the sensor only) of every designed trial.

Everything comes from the recording: the learner's events
(:func:`pendulum_ros.recording.learning.learner_record`) and the arrays of
:func:`pendulum_ros.recording.run.load_run`. :func:`learning_figure` returns
the figure and the plotted data, so tests can check what is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

from matplotlib.patches import Patch, Polygon, Rectangle
import matplotlib.pyplot as plt
import numpy as np

from .run import break_wraps
from ..core.dynamics import wrap_angle
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable
from ..recording.learning import learner_record, learning_curve
from ..recording.reader import RecordingError
from ..recording.run import RecordedRun

LEARNER_SOURCE = 'learner'
FEEDFORWARD_SOURCE = 'feedforward'
BURN_COLOUR = 'red'
ADD_COLOUR = 'tab:orange'
REMOVE_COLOUR = 'tab:purple'
TRAJECTORY_COLOUR = '0.35'


@dataclass
class LearningFigure:
    """Fig. 5 and the data it draws (see :func:`learning_figure`)."""

    figure: object
    data: dict


def learning_figure(
    run: RecordedRun,
    params: PendulumParams,
    reference: ProtocolTable | None,
    reference_name: str = '',
    optimum=None,
) -> LearningFigure:
    """
    Draw Fig. 5 of a recorded learning session.

    ``reference``: an offline protocol table drawn beside the learned rows;
    ``optimum``: (speeds, t1, tau, caught) arrays from ``optimize_speeds`` at
    the learned rows' centres, or None.
    """
    record = learner_record(run)
    curve = learning_curve(record)
    t_ns, theta, omega, source = run.state()
    if len(t_ns) == 0:
        raise RecordingError(f'{run.mcap.path}: no /joint_states or ground truth to plot')
    u_ff = run.held_command(FEEDFORWARD_SOURCE, t_ns)
    u_learner = run.held_command(LEARNER_SOURCE, t_ns)
    burn = u_ff != 0.0
    adding = (u_learner * omega > 0.0) & ~burn
    removing = (u_learner * omega < 0.0) & ~burn
    table = record.table
    rows = list(table) if table is not None else []
    colours = plt.get_cmap('viridis')(np.linspace(0.05, 0.85, max(len(rows), 1)))

    figure = plt.figure(figsize=(14, 10), constrained_layout=True)
    grid = figure.add_gridspec(2, 2, height_ratios=[1.25, 1.0])
    ax_phase = figure.add_subplot(grid[0, 0])
    ax_bars = figure.add_subplot(grid[0, 1])
    ax_cover = figure.add_subplot(grid[1, 0])
    ax_cost = figure.add_subplot(grid[1, 1], sharex=ax_cover)
    summary = record.summary or {}
    span_s = (t_ns[-1] - t_ns[0]) * 1e-9
    heading = (
        f'Fig. 5: online learning, {summary.get("strategy", "?")} '
        f'seed {summary.get("seed", "?")}, '
        f'{summary["range"][0]:g}-{summary["range"][1]:g} rad/s: '
        if summary.get('range')
        else 'Fig. 5: online learning: '
    )
    heading += (
        f'{len(record.trials)} designed trials, {len(record.trips)} trips out of view, '
        f'{span_s:.1f} s simulated' + ('' if record.summary else ' (session not finished)')
    )
    figure.suptitle(heading, fontsize=12)
    _draw_exploration(ax_phase, params, theta, omega, burn, adding, removing, source)
    bars = _draw_protocols(
        ax_bars, rows, colours, record.trials, reference, reference_name, optimum
    )
    _draw_coverage(ax_cover, curve, rows, colours, summary)
    _draw_cost(ax_cost, curve, rows, colours)

    curve_columns = ('covered', 'cost', 'bins_covered', 'bins_finished')
    data = {
        'bars': bars,  # (name, v_min, v_max, t1, tau) per learned row
        'reference': reference_name,
        'optimum': None if optimum is None else [list(map(float, c)) for c in optimum],
        'trials': curve['trial'].tolist(),
        **{key: curve[key].tolist() for key in curve_columns},
        'trips': len(record.trips),
        'summary': record.summary,
        'samples_burning': int(burn.sum()),
        'samples_learner': int((adding | removing).sum()),
        'state_source': source,
    }
    return LearningFigure(figure=figure, data=data)


def _draw_exploration(ax, params, theta, omega, burn, adding, removing, source) -> None:
    """Draw (a), the continuous exploration in the phase plane."""
    w = params.visible_half_width
    region = FeedbackRegion.for_params(params)
    wrapped = wrap_angle(theta)
    finite = np.abs(omega[np.isfinite(omega)])
    span = max(2.0, float(finite.max()) * 1.08) if len(finite) else 6.0
    ax.add_patch(
        Rectangle((0, -span), 2 * np.pi, 2 * span, color='0.88', zorder=0, label='sensor denied')
    )
    window = {'color': 'white', 'zorder': 0, 'label': f'visible window |theta - pi| <= {w:g} rad'}
    ax.add_patch(Rectangle((np.pi - w, -span), 2 * w, 2 * span, **window))
    feedback = {'closed': True, 'color': 'tab:green', 'alpha': 0.4, 'label': 'feedback region'}
    ax.add_patch(Polygon(region.vertices(), zorder=1, **feedback))
    th, om, b, a, r = break_wraps(wrapped, omega, burn, adding, removing)
    trajectory = {'color': TRAJECTORY_COLOUR, 'lw': 0.5, 'alpha': 0.8, 'zorder': 2}
    ax.plot(th, om, rasterized=True, label=f'trajectory ({source})', **trajectory)
    for mask, colour, lw, label in (
        (a > 0.5, ADD_COLOUR, 2.0, "learner adds energy (u theta' > 0)"),
        (r > 0.5, REMOVE_COLOUR, 2.0, "learner removes energy (u theta' < 0)"),
        (b > 0.5, BURN_COLOUR, 2.2, 'feedforward burn (u_ff != 0)'),
    ):
        ax.plot(
            np.where(mask, th, np.nan),
            np.where(mask, om, np.nan),
            color=colour,
            lw=lw,
            zorder=3,
            rasterized=True,
            label=label,
        )
    ax.set_xlim(0, 2 * np.pi)
    ax.set_ylim(-span, span)
    ax.set_xticks(np.linspace(0, 2 * np.pi, 5), ['0', 'pi/2', 'pi (upright)', '3pi/2', '2pi'])
    ax.set_xlabel('theta, wrapped to [0, 2pi) (rad)')
    ax.set_ylabel("theta' (rad/s)")
    ax.set_title('(a) continuous exploration: pump in view, one burn per trip')
    ax.legend(loc='lower left', fontsize=7, framealpha=0.9)


def _draw_protocols(ax, rows, colours, trials, reference, reference_name, optimum) -> list:
    """Draw (b), the learned protocols beside the offline reference; return the bars."""
    bars = []
    low = min([row.v_min for row in rows] or [0.0])
    high = max([row.v_max for row in rows] or [1.0])
    if reference is not None:
        first = True
        for row in reference:
            lo, hi = max(row.v_min, low), min(row.v_max, high)
            if hi <= lo:
                continue
            ax.add_patch(
                Rectangle(
                    (row.t1, lo),
                    max(row.tau, 0.004),
                    hi - lo,
                    facecolor='none',
                    edgecolor='black',
                    hatch='//',
                    lw=1.0,
                    zorder=2,
                    label=f'offline: {reference_name or "reference table"}' if first else None,
                )
            )
            ax.annotate(
                row.name,
                (row.t1, 0.5 * (lo + hi)),
                xytext=(-3, 0),
                textcoords='offset points',
                fontsize=7,
                va='center',
                ha='right',
                style='italic',
            )
            first = False
    for i, row in enumerate(rows):
        inset = 0.12 * (row.v_max - row.v_min)
        height = row.v_max - row.v_min - 2 * inset
        patch = Rectangle(
            (row.t1, row.v_min + inset),
            max(row.tau, 0.004),
            height,
            facecolor=colours[i],
            edgecolor=colours[i],
            alpha=0.85,
            zorder=3,
            gid='learned_protocol',
            label='learned (t1 to t1 + tau per bin)' if i == 0 else None,
        )
        ax.add_patch(patch)
        bars.append((row.name, row.v_min, row.v_max, row.t1, row.tau))
        ax.annotate(
            f'{row.name}: t1 {row.t1:.3f} s, tau {row.tau:.3f} s',
            (row.t1 + max(row.tau, 0.004), 0.5 * (row.v_min + row.v_max)),
            xytext=(4, 0),
            textcoords='offset points',
            fontsize=7,
            va='center',
            zorder=5,
            bbox={'boxstyle': 'round,pad=0.15', 'fc': 'white', 'ec': 'none', 'alpha': 0.7},
        )
    if optimum is not None:
        speeds, t1, tau, caught = (np.asarray(c) for c in optimum)
        for k in range(len(speeds)):
            ax.plot(
                [t1[k], t1[k] + tau[k]],
                [speeds[k]] * 2,
                color='black',
                lw=3.0,
                solid_capstyle='butt',
                zorder=4,
                label='offline optimum at bin centre (optimize_speeds)' if k == 0 else None,
            )
            ax.plot([t1[k]], [speeds[k]], '|', color='black', ms=10, zorder=4)
            if tau[k] == 0.0:
                ax.annotate(
                    'optimum: no burn',
                    (t1[k], speeds[k]),
                    xytext=(4, 0),
                    textcoords='offset points',
                    fontsize=7,
                    va='center',
                )
    for k, trial in enumerate(trials):
        v = abs(float(trial.get('boundary_speed', np.nan)))
        t1k, tauk = float(trial.get('t1', 0.0)), float(trial.get('tau', 0.0))
        colour = '0.2' if trial.get('caught') else 'crimson'
        ax.plot([t1k, t1k + tauk], [v, v], color=colour, lw=0.8, zorder=4, alpha=0.8)
        ax.plot([t1k], [v], 'o' if trial.get('caught') else 'x', color=colour, ms=3, zorder=4)
    ax.plot(
        [], [], 'o-', color='0.2', ms=3, lw=0.8, label="designed trial, caught (at its |theta'0|)"
    )
    ax.plot([], [], 'x-', color='crimson', ms=3, lw=0.8, label='designed trial, not caught')
    right = max(
        [row.t1 + row.tau for row in rows]
        + [float(t.get('t1', 0)) + float(t.get('tau', 0)) for t in trials]
        + (
            [float(np.max(np.asarray(optimum[1]) + np.asarray(optimum[2])))]
            if optimum is not None and len(optimum[0])
            else []
        )
        + [0.5]
    )
    if reference is not None:
        right = max(
            [right]
            + [row.t1 + row.tau for row in reference if min(row.v_max, high) > max(row.v_min, low)]
        )
    ax.set_xlim(-0.02 * right, right * 1.45 + 0.05)  # room on the right for the labels
    ax.set_ylim(low - 0.05 * (high - low), high + 0.05 * (high - low))
    ax.set_xlabel('time after the crossing t - t_c (s)')
    ax.set_ylabel("|theta'0| at the decision boundary (rad/s)")
    ax.set_title(
        '(b) learned protocols: burn from t1 to t1 + tau'
        if rows
        else '(b) no learned table in the recording'
    )
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.11), ncol=2, fontsize=7, frameon=False)
    return bars


def _draw_coverage(ax, curve, rows, colours, summary) -> None:
    """Draw (c), the learning curve: the speed range covered by finished bins."""
    n = len(curve['trial'])
    total = sum(row.v_max - row.v_min for row in rows)
    target = (summary['range'][1] - summary['range'][0]) if summary.get('range') else total
    if n:
        ax.step(
            np.concatenate([[0], curve['trial']]),
            np.concatenate([[0.0], curve['covered']]),
            where='post',
            color='tab:blue',
            lw=1.8,
            label='finished bins',
        )
        for i, k in enumerate(curve['done_at']):
            ax.plot([k], [curve['covered'][k - 1]], 'o', color=colours[i], ms=6, zorder=3)
            ax.annotate(
                rows[i].name,
                (k, curve['covered'][k - 1]),
                xytext=(4, -10),
                textcoords='offset points',
                fontsize=7,
            )
    ax.axhline(target, color='0.4', ls='--', lw=0.9, label=f'range to learn {target:.2f} rad/s')
    ax.set_xlim(0, max(n, 1) + 0.5)
    ax.set_ylim(0, max(target, total, 0.1) * 1.1)
    ax.set_xlabel('designed trial')
    ax.set_ylabel('speed range covered by finished bins (rad/s)')
    ax.set_title('(c) learning curve: range covered (finished = last trial of the bin)')
    twin = ax.twinx()
    if n:
        twin.step(
            np.concatenate([[0], curve['trial']]),
            np.concatenate([[0], curve['bins_covered']]),
            where='post',
            color='tab:gray',
            ls=':',
            lw=1.4,
            label="bins with a protocol (learner's count, incl. tentative)",
        )
    twin.set_ylim(0, max(len(rows), int(curve['bins_covered'].max()) if n else 0, 1) * 1.1)
    twin.yaxis.get_major_locator().set_params(integer=True)
    twin.set_ylabel('bins with a protocol (count)', color='tab:gray')
    lines = ax.get_legend_handles_labels()
    more = twin.get_legend_handles_labels()
    ax.legend(lines[0] + more[0], lines[1] + more[1], loc='lower right', fontsize=7)


def _draw_cost(ax, curve, rows, colours) -> None:
    """Draw (d), the learning curve: the learner's estimated cost per designed trial."""
    n = len(curve['trial'])
    if n:
        for i in range(n):
            row = curve['row'][i]
            colour = colours[row] if row is not None else '0.5'
            ax.plot(
                [curve['trial'][i]],
                [curve['cost'][i]],
                'o' if curve['caught'][i] else 'x',
                color=colour,
                ms=6 if curve['caught'][i] else 7,
                mew=1.6,
                zorder=3,
            )
        ax.plot(curve['trial'], curve['cost'], color='0.7', lw=0.7, zorder=2)
        positive = curve['cost'][np.isfinite(curve['cost']) & (curve['cost'] > 0)]
        if len(positive) and positive.max() / positive.min() > 30:
            ax.set_yscale('log')
    handles = [
        Patch(color=colours[i], label=f'{row.name}: {row.v_min:g}-{row.v_max:g} rad/s')
        for i, row in enumerate(rows)
    ]
    handles += [
        plt.Line2D([], [], ls='', marker='o', color='0.3', label='caught'),
        plt.Line2D([], [], ls='', marker='x', color='0.3', mew=1.6, label='not caught'),
    ]
    ax.legend(handles=handles, loc='best', fontsize=7, ncol=2 if len(handles) > 8 else 1)
    ax.set_xlabel('designed trial')
    ax.set_ylabel('estimated cost J of the trip (from the sensor)')
    ax.set_title("(d) learning curve: the learner's cost estimate per trial")
