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
The story of a run: the text ``pendulum-ros simulate`` and the monitor node print.

Kicks, exits with the protocol fired, returns into view, then one outcome line
(caught or not, revolutions, excursions, cost, final state). Times in s, angles
in rad, rates in rad/s, torques in N m.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .plant import Kick
from .protocols import ProtocolTable
from .simulator import SimulationResult


def run_story(
    result: SimulationResult,
    kicks: Sequence[Kick],
    table: ProtocolTable,
    table_path: str | Path,
    label: str = 'reference simulation',
) -> str:
    """
    Tell a run: a header line, what happened in time order, then the outcome.

    ``label`` names where the run comes from (``reference simulation`` for the
    in-process simulator, ``graph run`` for the node graph's topics); the rest of
    the text is the same for both, so the two can be compared line by line.
    """
    params = result.params
    low, high = table.coverage
    lines = [
        f'{label}: {result.duration:.2f} s at dt = {params.control_period * 1e3:g} ms, '
        f'K = [{params.feedback_gain_angle:g}, {params.feedback_gain_rate:g}], '
        f'table {table_path} ({len(table)} protocols, {low:.2f}-{high:.2f} rad/s)'
    ]
    if result.uncertainty is not None:
        lines.append(f'  uncertainty: {result.uncertainty.describe()}')
    events = [(k.t, f'kick {k.delta_omega:+.3f} rad/s') for k in kicks]
    for f in result.firings:
        crossing = f.crossing_time_ns * 1e-9
        if f.protocol_index is None:
            what = 'no protocol covers this speed: nothing fired'
        elif not f.burns:
            what = f'fired {f.protocol_name} (no burn)'
        else:
            what = (
                f'fired {f.protocol_name}: burn {f.torque:+.0f} N m for '
                f'{f.t1:.3f} <= t - t_c < {f.t1 + f.tau:.3f} s '
                f'(t1 = {f.t1:.3f} s, tau = {f.tau:.3f} s)'
            )
        sign = '+' if f.direction > 0 else '-'
        events.append(
            (crossing, f"left view at |theta'0| = {f.boundary_speed:.3f} rad/s ({sign}); {what}")
        )
    for r in result.returns:
        where = (
            'inside the feedback region'
            if r['in_feedback_region']
            else 'outside the feedback region'
        )
        events.append(
            (
                r['t'],
                f"back in view at theta = {r['theta']:.3f} rad, "
                f"theta' = {r['omega']:+.3f} rad/s, {where}",
            )
        )
    for t, text in sorted(events, key=lambda e: e[0]):
        lines.append(f'  t = {t:7.3f} s  {text}')
    theta, omega = result.final_state
    outcome = f'caught at t = {result.catch_time:.3f} s' if result.caught else 'NOT caught'
    lines.append(
        f'{outcome}; {result.revolutions} revolution(s), '
        f'{result.excursions} excursion(s) out of view; '
        f"cost J = {result.cost:.2f}; final theta = {theta:.5f} rad, theta' = {omega:+.5f} rad/s"
    )
    return '\n'.join(lines)
