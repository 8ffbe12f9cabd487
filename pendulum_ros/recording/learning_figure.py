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

Everything comes from the recording: the learner's events on
``/pendulum/learner/events`` (one per stored trip, with the Trial fields as JSON
values, then one ``finished`` with the summary and the learned table YAML) and
the columnar arrays of :func:`.run.load_run`. :func:`learning_figure` returns
the figure and the plotted data, so tests can check what is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
from pathlib import Path

import numpy as np

from .run import RecordedRun
from ..core.topics import command_topic, LEARNER_EVENTS_TOPIC
from ..core.dynamics import wrap_angle
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable, table_from_dict

LEARNER_COMMAND_TOPIC = command_topic('learner')
LEARNER_SOURCE = 'learner'
FEEDFORWARD_SOURCE = 'feedforward'
BURN_COLOUR = 'red'
ADD_COLOUR = 'tab:orange'
REMOVE_COLOUR = 'tab:purple'
TRAJECTORY_COLOUR = '0.35'


def is_learning_run(run: RecordedRun) -> bool:
    """A learning session: the recording has the learner's command or event topic."""
    topics = run.mcap.topics()
    return LEARNER_COMMAND_TOPIC in topics or LEARNER_EVENTS_TOPIC in topics


@dataclass
class LearnerRecord:
    """What the learner published: trip events (Trial fields), the final summary and table."""

    trips: list[dict] = field(
        default_factory=list
    )  # every stored trip, free ones included, in order
    summary: dict | None = (
        None  # the 'finished' event's summary (None: the session did not finish)
    )
    table: ProtocolTable | None = (
        None  # the learned table (finished event, else the recorded table topic)
    )

    @property
    def trials(self) -> list[dict]:
        """The designed trials (search/verify), the learner's "trials"."""
        return [t for t in self.trips if t.get('purpose') != 'free']


def learner_record(run: RecordedRun) -> LearnerRecord:
    """Decode ``/pendulum/learner/events`` (a few messages: the reference decoder is fine)."""
    import yaml

    from .cdr import decoder_for
    from .run import recorded_table

    record = LearnerRecord()
    mcap = run.mcap
    channels = [c for c in mcap.channels.values() if c.topic == LEARNER_EVENTS_TOPIC]
    ids = {c.id for c in channels}
    messages = sorted((m for m in mcap.messages if m.channel_id in ids), key=lambda m: m.log_time)
    decoders = {}
    for message in messages:
        channel = mcap.channels[message.channel_id]
        decode = decoders.get(channel.id)
        if decode is None:
            schema = mcap.schemas[channel.schema_id]
            decode = decoders[channel.id] = decoder_for(schema.name, schema.data.decode())
        for status in decode(message.data).get('status', []):
            values = {kv['key']: kv['value'] for kv in status.get('values', [])}
            kind = values.get('event')
            if kind == 'trial':
                trip = {}
                for key, text in values.items():
                    try:
                        trip[key] = json.loads(text)
                    except ValueError:
                        trip[key] = text
                trip['event'] = 'trial'
                record.trips.append(trip)
            elif kind == 'finished':
                record.summary = json.loads(values.get('summary', 'null'))
                if values.get('table_yaml'):
                    record.table = table_from_dict(
                        yaml.safe_load(values['table_yaml']), 'learned table (finished event)'
                    )
    seen, unique = set(), []
    for trip in record.trips:  # a restarted learner may republish nothing twice, but be safe
        if trip.get('index') not in seen:
            seen.add(trip.get('index'))
            unique.append(trip)
    record.trips = sorted(unique, key=lambda t: t.get('index', 0))
    if record.table is None:
        record.table = recorded_table(run)
    return record


def held_command(run: RecordedRun, source: str, t_ns: np.ndarray) -> np.ndarray:
    """
    The command ``source`` holds at each time of ``t_ns`` (N m; 0 before its first answer).
    Commands are in log-time order; a stable sort by stamp keeps the later answer of a tick last.
    """
    commands = run.commands.get(source)
    if commands is None or len(commands.stamp_ns) == 0:
        return np.zeros(len(t_ns))
    order = np.argsort(commands.stamp_ns, kind='stable')
    held = np.searchsorted(commands.stamp_ns[order], t_ns, side='right') - 1
    return np.where(held >= 0, commands.effort[order][np.maximum(held, 0)], 0.0)


def _row_of(table: ProtocolTable | None, speed: float) -> int | None:
    if table is None:
        return None
    for i, row in enumerate(table):
        if row.v_min - 1e-9 <= speed < row.v_max + 1e-9:
            return i
    return None


def learning_curve(record: LearnerRecord) -> dict:
    """
    Per designed trial n = 1..N: speed range covered by finished bins (rad/s) and cost.

    A bin is finished at the last designed trial that tested it (its (v_low, v_high)
    equal the learned row's): with ``bisect`` that is its last verification.
    ``bins_covered`` is the count the learner itself published with each trip: bins
    that have a protocol, tentative ones included (set at the first good search,
    before the edges are verified; a bin split after a failed verification loses it).
    """
    trials = record.trials
    n = len(trials)
    number = np.arange(1, n + 1)
    done_at = []
    if record.table is not None:
        for row in record.table:
            hits = [
                k
                for k, t in enumerate(trials)
                if abs(t.get('v_low', -1) - row.v_min) < 1e-9
                and abs(t.get('v_high', -1) - row.v_max) < 1e-9
            ]
            done_at.append(hits[-1] + 1 if hits else n)
    covered = np.zeros(n)
    for k, row in zip(done_at, record.table or []):
        covered[number >= k] += row.v_max - row.v_min
    cost = np.array(
        [np.nan if t.get('estimated_cost') is None else float(t['estimated_cost']) for t in trials]
    )
    return {
        'trial': number,
        'covered': covered,
        'bins_covered': np.array([int(t.get('bins_covered', 0)) for t in trials]),
        'cost': cost,
        'caught': np.array([bool(t.get('caught')) for t in trials]),
        'recovered': np.array([bool(t.get('recovered')) for t in trials]),
        'speed': np.array([abs(float(t.get('boundary_speed', np.nan))) for t in trials]),
        'row': [
            _row_of(record.table, 0.5 * (t.get('v_low', 0) + t.get('v_high', 0))) for t in trials
        ],
        'done_at': done_at,
        'bins_finished': np.array([sum(1 for k in done_at if k <= m) for m in number], dtype=int),
    }


@dataclass
class LearningFigure:
    figure: object
    data: dict


def _break_wraps(theta: np.ndarray, *columns: np.ndarray):
    """Insert NaN where theta wraps around (> pi jump), so lines are not drawn across the plot."""
    jumps = np.flatnonzero(np.abs(np.diff(theta)) > np.pi) + 1
    return tuple(np.insert(c.astype(float), jumps, np.nan) for c in (theta,) + columns)


def learning_figure(
    run: RecordedRun,
    params: PendulumParams,
    reference: ProtocolTable | None,
    reference_name: str = '',
    optimum=None,
) -> LearningFigure:
    """
    Fig. 5 of a recorded learning session. ``reference``: an offline protocol table
    drawn beside the learned rows; ``optimum``: (speeds, t1, tau, caught) arrays from
    ``optimize_speeds`` at the learned rows' centres, or None.
    """
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.patches import Patch, Polygon, Rectangle
    import matplotlib.pyplot as plt

    record = learner_record(run)
    curve = learning_curve(record)
    if len(run.truth_ns):
        t_ns, theta, omega, source = run.truth_ns, run.truth_theta, run.truth_omega, 'ground truth'
    else:
        t_ns, theta, omega, source = run.sample_ns, run.theta, run.omega, '/joint_states'
    if len(t_ns) == 0:
        from .reader import RecordingError

        raise RecordingError(f'{run.mcap.path}: no /joint_states or ground truth to plot')
    u_ff = held_command(run, FEEDFORWARD_SOURCE, t_ns)
    u_learner = held_command(run, LEARNER_SOURCE, t_ns)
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
        f'Fig. 5: online learning, {summary.get("strategy", "?")} seed {summary.get("seed", "?")}, '
        f'{summary["range"][0]:g}-{summary["range"][1]:g} rad/s: '
        if summary.get('range')
        else 'Fig. 5: online learning: '
    )
    heading += (
        f'{len(record.trials)} designed trials, {len(record.trips)} trips out of view, {span_s:.1f} s simulated'
        + ('' if record.summary else ' (session not finished)')
    )
    figure.suptitle(heading, fontsize=12)

    # (a) the exploration in the phase plane
    ax = ax_phase
    w = params.visible_half_width
    region = FeedbackRegion.for_params(params)
    wrapped = wrap_angle(theta)
    finite = np.abs(omega[np.isfinite(omega)])
    span = max(2.0, float(finite.max()) * 1.08) if len(finite) else 6.0
    ax.add_patch(
        Rectangle((0, -span), 2 * np.pi, 2 * span, color='0.88', zorder=0, label='sensor denied')
    )
    ax.add_patch(
        Rectangle(
            (np.pi - w, -span),
            2 * w,
            2 * span,
            color='white',
            zorder=0,
            label=f'visible window |theta - pi| <= {w:g} rad',
        )
    )
    ax.add_patch(
        Polygon(
            region.vertices(),
            closed=True,
            color='tab:green',
            alpha=0.4,
            zorder=1,
            label='feedback region',
        )
    )
    th, om, b, a, r = _break_wraps(wrapped, omega, burn, adding, removing)
    ax.plot(
        th,
        om,
        color=TRAJECTORY_COLOUR,
        lw=0.5,
        alpha=0.8,
        zorder=2,
        rasterized=True,
        label=f'trajectory ({source})',
    )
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

    # (b) learned protocols against the offline reference
    ax = ax_bars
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
            bbox=dict(boxstyle='round,pad=0.15', fc='white', ec='none', alpha=0.7),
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
    for k, trial in enumerate(record.trials):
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
        + [float(t.get('t1', 0)) + float(t.get('tau', 0)) for t in record.trials]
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

    # (c) learning curve: range covered
    ax = ax_cover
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

    # (d) learning curve: estimated cost per trial
    ax = ax_cost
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

    data = {
        'bars': bars,  # (name, v_min, v_max, t1, tau) per learned row
        'reference': reference_name,
        'optimum': None if optimum is None else [list(map(float, c)) for c in optimum],
        'trials': curve['trial'].tolist(),
        'covered': curve['covered'].tolist(),
        'cost': curve['cost'].tolist(),
        'bins_covered': curve['bins_covered'].tolist(),
        'bins_finished': curve['bins_finished'].tolist(),
        'trips': len(record.trips),
        'summary': record.summary,
        'samples_burning': int(burn.sum()),
        'samples_learner': int((adding | removing).sum()),
        'state_source': source,
    }
    return LearningFigure(figure=figure, data=data)


def optimum_at_row_centres(table: ProtocolTable, params: PendulumParams):
    """``optimize_speeds`` at each row's centre speed: (speeds, t1, tau, caught)."""
    from ..core.optimize import optimize_speeds

    speeds = np.array([0.5 * (row.v_min + row.v_max) for row in table])
    sweep = optimize_speeds(speeds, params)
    return speeds, sweep.column('t1'), sweep.column('tau'), sweep.column('caught').astype(bool)


def plot_learning(
    run: RecordedRun,
    out: Path,
    params: PendulumParams,
    reference_path: Path | None,
    optimum: bool = False,
) -> dict:
    """Fig. 5 of ``run`` written to ``out``; the figure's data (see :func:`learning_figure`)."""
    from ..core.protocols import load_table
    from ..paths import default_table_file
    from ..plotting import save_figure

    path = reference_path or default_table_file()
    reference = load_table(path)
    name = f'{"shipped " if reference_path is None else ""}table {Path(path).name} (rows clipped to the range)'
    record_table = learner_record(run).table
    best = (
        optimum_at_row_centres(record_table, params)
        if optimum and record_table is not None and len(record_table)
        else None
    )
    result = learning_figure(run, params, reference, name, best)
    save_figure(result.figure, out)
    return result.data
