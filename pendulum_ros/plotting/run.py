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
"""

from __future__ import annotations

from matplotlib.patches import Polygon, Rectangle
import matplotlib.pyplot as plt
import numpy as np

from ..core.dynamics import wrap_angle
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable
from ..recording.events import firing_windows, visible_stretches
from ..recording.reader import RecordingError
from ..recording.run import RecordedRun

AFTER_RETURN = 1.0  # s of the catch drawn after the pendulum is back in view
RUN_FIGURE_DPI = 120


def break_wraps(theta: np.ndarray, *columns: np.ndarray) -> tuple:
    """Insert NaN where theta wraps around (> pi jump), so lines are not drawn across the plot."""
    jumps = np.flatnonzero(np.abs(np.diff(theta)) > np.pi) + 1
    return tuple(np.insert(c.astype(float), jumps, np.nan) for c in (theta,) + columns)


def figure_run(
    run: RecordedRun,
    params: PendulumParams,
    table: ProtocolTable,
    firing_number: int | None = None,
):
    """
    Draw Fig. 4 of ``run``: (a) one excursion, (b) its torque, (c) the whole run.

    ``firing_number`` (1-based) picks the excursion; default the first firing
    that burns. Raises :class:`~pendulum_ros.recording.reader.RecordingError`
    if the run holds no state to draw.
    """
    t_ns, theta, omega, source = run.state()
    if len(t_ns) == 0:
        raise RecordingError(f'{run.mcap.path}: no /joint_states or ground truth to plot')
    origin = run.origin_ns
    firings = firing_windows(run, params, table)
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
        stretches = visible_stretches(run.sample_ns, params.control_period_ns)
        returns = [run.sample_ns[first] for first, _ in stretches[1:]]  # back into view
        back = [t for t in returns if t > chosen['crossing']]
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
    burn = (tt >= chosen['on']) & (tt < chosen['off']) if chosen is not None else np.zeros(len(tt))
    th_line, om_line, burn_line = break_wraps(th, om, burn)
    ax.plot(th_line, om_line, color='tab:blue', lw=1.2, label=f'trajectory ({source})')
    if chosen is not None:
        burning = burn_line > 0.5
        ax.plot(
            np.where(burning, th_line, np.nan),
            np.where(burning, om_line, np.nan),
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
    u_t, u = run.applied_torque()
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
