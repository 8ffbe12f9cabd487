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
The paper's Fig. 4 from a recorded run, plus a phase portrait of the whole run.

(a) phase plane of one excursion: visible window, the denied region outside
it, the feedback region, the trajectory with the burn in red; (b) torque
against time with the protocol's t1 and tau marked; (c) every state of the run.
The state comes from the ground-truth topic when the run has it (the pendulum
is drawn out of view too), else from ``/joint_states`` alone (gaps out of view).
Headless (Agg); PNG, SVG or PDF by the file's suffix.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .run import derived_firings, RecordedRun
from ..core.dynamics import wrap_angle
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable

AFTER_RETURN = 1.0  # s of the catch drawn after the pendulum is back in view


def _state(run: RecordedRun):
    if len(run.truth_ns):
        return run.truth_ns, run.truth_theta, run.truth_omega, 'ground truth'
    return run.sample_ns, run.theta, run.omega, '/joint_states'


def _torque(run: RecordedRun):
    """Applied torque as a step function (t ns, u N m)."""
    if len(run.truth_ns) and np.isfinite(run.truth_torque).any():
        return run.truth_ns, run.truth_torque
    if not run.commands:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    stamps = np.unique(np.concatenate([c.stamp_ns for c in run.commands.values()]))
    total = np.zeros(len(stamps))
    for c in run.commands.values():
        order = np.argsort(c.stamp_ns, kind='stable')
        held = np.searchsorted(c.stamp_ns[order], stamps, side='right') - 1
        total += np.where(held >= 0, c.effort[order][np.maximum(held, 0)], 0.0)
    return stamps, total


def firings_of(run: RecordedRun, params: PendulumParams, table: ProtocolTable) -> list[dict]:
    """(crossing, burn on, burn off, name, t1, tau) of each firing, ns; recorded events first."""
    if run.recorded_firings():
        return [
            {
                'crossing': int(e['crossing_time_ns']),
                'on': int(e['burn_start_ns']),
                'off': int(e['burn_end_ns']),
                'name': e.get('protocol', '?'),
                't1': float(e.get('t1_s', 'nan')),
                'tau': float(e.get('tau_s', 'nan')),
                'speed': float(e.get('boundary_speed_rad_s', 'nan')),
            }
            for e in run.recorded_firings()
        ]
    return [
        {
            'crossing': f.crossing_time_ns,
            'on': f.burn_start_ns,
            'off': f.burn_end_ns,
            'name': f.protocol_name,
            't1': f.t1,
            'tau': f.tau,
            'speed': f.boundary_speed,
        }
        for f in derived_firings(run, params, table)
    ]


def figure_run(
    run: RecordedRun,
    params: PendulumParams,
    table: ProtocolTable,
    firing_number: int | None = None,
):
    import matplotlib

    matplotlib.use('Agg')
    from matplotlib.patches import Polygon, Rectangle
    import matplotlib.pyplot as plt

    t_ns, theta, omega, source = _state(run)
    if len(t_ns) == 0:
        from .reader import RecordingError

        raise RecordingError(f'{run.mcap.path}: no /joint_states or ground truth to plot')
    origin = run.origin_ns
    firings = firings_of(run, params, table)
    chosen = None
    if firings:
        burning = [f for f in firings if f['off'] > f['on']]
        if firing_number is not None:
            chosen = firings[min(max(firing_number, 1), len(firings)) - 1]
        else:
            chosen = (burning or firings)[0]
    figure, axes = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    w = params.visible_half_width
    region = FeedbackRegion.for_params(params)
    wrapped = wrap_angle(theta)
    if chosen is not None:
        later = [r for r in np.flatnonzero(np.diff(run.sample_ns) > 20 * params.control_period_ns)]
        back = [run.sample_ns[k + 1] for k in later if run.sample_ns[k + 1] > chosen['crossing']]
        end = (back[0] if back else t_ns[-1]) + int(AFTER_RETURN * 1e9)
        window = (t_ns >= chosen['crossing'] - int(0.3e9)) & (t_ns <= end)
    else:
        window = np.ones(len(t_ns), dtype=bool)
    # (a) phase plane of the excursion
    ax = axes[0]
    ax.add_patch(Rectangle((0, -8), 2 * np.pi, 16, color='0.85', zorder=0, label='sensor denied'))
    ax.add_patch(
        Rectangle((np.pi - w, -8), 2 * w, 16, color='white', zorder=0, label='visible window')
    )
    ax.add_patch(
        Polygon(
            region.vertices(), closed=True, color='tab:green', alpha=0.35, label='feedback region'
        )
    )
    th, om, tt = wrapped[window], omega[window], t_ns[window]
    jumps = np.flatnonzero(np.abs(np.diff(th)) > np.pi)  # wrap-around: break the line
    th_line = np.insert(th.astype(float), jumps + 1, np.nan)
    om_line = np.insert(om.astype(float), jumps + 1, np.nan)
    ax.plot(th_line, om_line, color='tab:blue', lw=1.2, label=f'trajectory ({source})')
    if chosen is not None:
        burn = (tt >= chosen['on']) & (tt < chosen['off'])
        ax.plot(
            np.insert(np.where(burn, th, np.nan), jumps + 1, np.nan),
            np.insert(np.where(burn, om, np.nan).astype(float), jumps + 1, np.nan),
            color='red',
            lw=2.5,
            label='burn',
        )
    ax.set_xlim(0, 2 * np.pi)
    finite = om[np.isfinite(om)]
    span = max(2.0, float(np.abs(finite).max()) * 1.1) if len(finite) else 6.0
    ax.set_ylim(-span, span)
    ax.set_xlabel('theta (rad)')
    ax.set_ylabel("theta' (rad/s)")
    title = (
        '(a) excursion'
        if chosen is None
        else f"(a) {chosen['name']} at |theta'0| = {chosen['speed']:.2f} rad/s"
    )
    ax.set_title(title)
    ax.legend(loc='lower left', fontsize=7)
    # (b) torque against time
    ax = axes[1]
    u_t, u = _torque(run)
    if chosen is not None:
        keep = (u_t >= chosen['crossing'] - int(0.3e9)) & (u_t <= end)
        u_t, u = u_t[keep], u[keep]
    ax.step((u_t - origin) * 1e-9, u, where='post', color='tab:red', lw=1.2)
    if chosen is not None:
        for x, label in (
            (chosen['crossing'], 'crossing'),
            (chosen['on'], 't_c + t1'),
            (chosen['off'], 't_c + t1 + tau'),
        ):
            ax.axvline((x - origin) * 1e-9, color='0.4', ls='--', lw=0.8)
            ax.annotate(
                label,
                ((x - origin) * 1e-9, params.max_torque * 1.02),
                fontsize=7,
                rotation=90,
                va='bottom',
            )
        ax.set_title(f'(b) torque: t1 = {chosen["t1"]:.3f} s, tau = {chosen["tau"]:.3f} s')
    else:
        ax.set_title('(b) torque')
    ax.set_ylim(-params.max_torque * 1.3, params.max_torque * 1.6)
    ax.set_xlabel('t (s)')
    ax.set_ylabel('u (N m)')
    # (c) the whole run
    ax = axes[2]
    ax.add_patch(Rectangle((np.pi - w, -8), 2 * w, 16, color='0.92', zorder=0))
    ax.add_patch(Polygon(region.vertices(), closed=True, color='tab:green', alpha=0.35))
    ax.plot(wrapped, omega, ',', color='tab:blue')
    ax.set_xlim(0, 2 * np.pi)
    span_all = max(2.0, float(np.nanmax(np.abs(omega))) * 1.1)
    ax.set_ylim(-span_all, span_all)
    ax.set_xlabel('theta (rad)')
    ax.set_ylabel("theta' (rad/s)")
    ax.set_title(
        f'(c) phase portrait, {(t_ns[-1] - t_ns[0]) * 1e-9:.1f} s, {len(firings)} firing(s)'
    )
    return figure


def save_run_figure(figure, path: str | Path) -> None:
    import matplotlib.pyplot as plt

    path = Path(path)
    figure.savefig(path, dpi=120)
    plt.close(figure)


def plot_run_command(
    path: Path,
    out: Path,
    params_path: Path | None,
    table_path: Path | None,
    as_json: bool,
    optimum: bool = False,
) -> int:
    """
    ``pendulum-ros plot RUN --out FILE``: the body of the recording case of cli/plot.py.
    A learning session (learner topics recorded) gets Fig. 5 (.learning_figure), any other run Fig. 4.
    """
    import json

    from .run import load_run, recorded_table
    from ..core.params import load_params
    from ..core.protocols import load_table
    from ..paths import default_params_file, default_table_file

    run = load_run(path)
    params = load_params(params_path or default_params_file())
    from .learning_figure import is_learning_run, plot_learning

    if is_learning_run(run):
        data = plot_learning(run, out, params, table_path, optimum)
        info = {
            'run': str(run.mcap.path),
            'out': str(out),
            'figure': 'fig5',
            'recovery': run.mcap.recovery.describe(),
            'learned_rows': len(data['bars']),
            'trials': len(data['trials']),
            'reference': data['reference'],
        }
    else:
        table = (
            load_table(table_path)
            if table_path
            else (recorded_table(run) or load_table(default_table_file()))
        )
        save_run_figure(figure_run(run, params, table), out)
        info = {
            'run': str(run.mcap.path),
            'out': str(out),
            'recovery': run.mcap.recovery.describe(),
        }
    print(
        json.dumps(info, indent=2) if as_json else f'wrote {out} ({run.mcap.recovery.describe()})'
    )
    from .reader import truncation_status

    return truncation_status(run.mcap, 'pendulum-ros plot')
