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
The paper's Fig. 1 (the DP policy over the phase plane) and Fig. 3 (protocols from the boundary).

Drawn from core results: a :class:`~pendulum_ros.core.dp.DPResult` with its
policy runs, and an optimisation sweep with the protocol table.
"""

from __future__ import annotations

import math

from matplotlib.colors import ListedColormap
import matplotlib.pyplot as plt
import numpy as np

from ..core.dp import DPResult, PolicyRun
from ..core.dynamics import homoclinic_speed
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable
from ..core.simulator import SimulationResult

BURN_COLOUR = 'red'


def _segments_with_burn(ax, x, y, on, **kwargs):
    """Plot a line black where the torque is off and red where it is on."""
    on = np.asarray(on, dtype=bool)
    ax.plot(x, np.where(on, np.nan, y), color='black', lw=1.0, **kwargs)
    ax.plot(x, np.where(on, y, np.nan), color=BURN_COLOUR, lw=1.6)


def _centred(theta):
    """Theta wrapped to [0, 2 pi): the bottom at the edges, upright (pi) in the middle."""
    return np.mod(theta, 2 * math.pi)


def figure_policy(result: DPResult, runs: dict[str, PolicyRun], params: PendulumParams):
    """Fig. 1: the DP policy over the phase plane, the homoclinic orbit and two runs."""
    fig, ax = plt.subplots(figsize=(7.5, 5.0))
    cmap = ListedColormap(['tab:green', 'white', 'tab:blue'])
    u = params.max_torque
    ax.pcolormesh(
        result.theta, result.omega, result.policy.T, cmap=cmap, vmin=-u, vmax=u, shading='nearest'
    )
    theta = np.linspace(0, 2 * math.pi, 400)
    speed = homoclinic_speed(theta, params)
    ax.plot(theta, speed, 'k--', lw=0.8, label='homoclinic orbit')
    ax.plot(theta, -speed, 'k--', lw=0.8)
    for name, run in runs.items():
        wrapped = _centred(run.theta)
        jumps = np.abs(np.diff(wrapped)) > math.pi
        th = np.where(np.append(jumps, False), np.nan, wrapped)
        _segments_with_burn(ax, th, run.omega, run.torque != 0)
        ax.plot(wrapped[0], run.omega[0], 'o', color='black', ms=5)
        ax.annotate(
            name.replace('_', ' '),
            (wrapped[0], run.omega[0]),
            textcoords='offset points',
            xytext=(6, 6),
        )
    ax.set_xlim(0, 2 * math.pi)
    ax.set_ylim(result.omega[0], result.omega[-1])
    ax.set_xlabel(r'$\theta$ (rad), $\pi$ upright')
    ax.set_ylabel(r'$\dot\theta$ (rad/s)')
    ax.set_title('Optimal bang-bang policy (blue u = +3 N m, green u = -3 N m); control on in red')
    ax.legend(loc='lower right')
    return fig


def figure_protocols(
    speeds,
    t1,
    tau,
    caught,
    table: ProtocolTable,
    trajectories: list[SimulationResult],
    params: PendulumParams,
):
    """Draw Fig. 3: (a) trips from the boundary, (b) t1 and tau against theta'_0, (c/d) the set."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    ax = axes[0, 0]
    w = params.visible_half_width
    ax.axvspan(math.pi - w, math.pi + w, color='0.85', label='visible')
    ax.axvspan(3 * math.pi - w, 3 * math.pi + w, color='0.85')
    for result in trajectories:
        tr = result.trajectory
        theta = tr.theta if tr.omega[0] > 0 else 4 * math.pi - tr.theta
        keep = (theta >= math.pi - w) & (theta <= 3 * math.pi + w)
        _segments_with_burn(
            ax,
            np.where(keep, theta, np.nan),
            np.abs(tr.omega) * np.sign(tr.omega[0]),
            tr.mode == 3,
        )
    region = FeedbackRegion.for_params(params)
    v = region.vertices()
    for shift in (0.0, 2 * math.pi):
        ax.fill(
            np.append(v[:, 0], v[0, 0]) + shift,
            np.append(v[:, 1], v[0, 1]),
            color='tab:purple',
            alpha=0.4,
        )
    ax.set_xlabel(r'$\theta$ (rad), unwrapped; sensor-denied between the grey windows')
    ax.set_ylabel(r'$\dot\theta$ (rad/s)')
    ax.set_title('(a) trips from the decision boundary, burns in red')
    ax.legend(loc='upper right')

    ax = axes[0, 1]
    speeds, t1, tau, caught = (np.asarray(a) for a in (speeds, t1, tau, caught))
    burn = tau > 0
    ax.plot(speeds[burn], t1[burn], 'o-', label=r'$t_1$')
    ax.plot(speeds, tau, 's-', label=r'$\tau$')
    if np.any(~caught):
        ax.plot(speeds[~caught], tau[~caught], 'x', color='red', label='not caught')
    ax.set_xlabel(r'$\dot\theta_0$ at the decision boundary (rad/s)')
    ax.set_ylabel('time (s)')
    ax.set_title(r'(b) optimal start time $t_1$ and duration $\tau$')
    ax.legend()

    ax = axes[1, 0]
    for i, p in enumerate(table):
        if p.burns:
            ax.barh(i, p.tau, left=p.t1, color=BURN_COLOUR)
        ax.text(
            max(p.t1 + p.tau, 0.0) + 0.02,
            i,
            f'{p.v_min:.2f}-{p.v_max:.2f} rad/s',
            va='center',
            fontsize=8,
        )
    ax.set_yticks(range(len(table)), [p.name for p in table])
    ax.set_xlabel('time after the decision-boundary crossing (s)')
    ax.set_title(f'(c) minimal set: {len(table)} protocols, burn on in red')

    ax = axes[1, 1]
    for i, p in enumerate(table):
        ax.barh(
            0,
            p.v_max - p.v_min,
            left=p.v_min,
            color=plt.cm.viridis(i / max(len(table) - 1, 1)),
            edgecolor='black',
        )
        ax.text(
            0.5 * (p.v_min + p.v_max),
            0,
            p.name,
            ha='center',
            va='center',
            fontsize=8,
            color='white',
        )
    ax.set_yticks([])
    ax.set_xlabel(r'$|\dot\theta_0|$ (rad/s)')
    ax.set_title('(d) which protocol fires for which boundary speed')
    fig.tight_layout()
    return fig
