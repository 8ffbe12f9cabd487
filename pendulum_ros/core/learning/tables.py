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
The protocol tables of the online learner: the working table of a trial, and the learned ones.

While learning, the trigger's table burns only for the planned trial (no burn
everywhere else); once every bin is done it gets the learned table.
"""

from __future__ import annotations

from typing import Iterable

from .trials import BinState, TrialPlan
from ..protocols import MAX_BOUNDARY_SPEED, Protocol, ProtocolTable

#: A verification burns only for exits within this much of its target speed: a pass
#: that leaves slower (the pump could not reach the target in one pass) is a free trip,
#: not a check of the bin's edge.
VERIFY_WINDOW = 0.01  # rad/s


def burn_range(plan: TrialPlan) -> tuple[float, float]:
    """Return the exit speeds (rad/s) for which the working table fires the plan's (t1, tau)."""
    if plan.purpose in ('verify', 'descend'):
        return (
            max(plan.v_low, plan.target_speed - VERIFY_WINDOW),
            min(plan.v_high, plan.target_speed + VERIFY_WINDOW),
        )
    return (plan.v_low, plan.v_high)


def named_table(rows: Iterable[tuple[float, float, float, float]], source: str) -> ProtocolTable:
    """Return a table of (v_min, v_max, t1, tau) rows named U0, U1, ... in order."""
    protocols = tuple(
        Protocol(f'U{i}', float(a), float(b), float(t1), float(tau))
        for i, (a, b, t1, tau) in enumerate(rows)
    )
    return ProtocolTable(protocols, source=source)


def working_table(plan: TrialPlan | None, bins: list[BinState]) -> ProtocolTable:
    """
    Return the table the trigger uses for ``plan``: no burn except on the plan's row.

    The plan's row is kept even when tau = 0, so that the firing, and the trial,
    carry the planned t1. With no plan (done, or not started) it is the learned
    rows with no burn elsewhere: a pendulum still swinging after the last trial is
    then caught by what was learned.
    """
    rows = []
    if plan is None:
        edge = 0.0
        for state in bins:
            if state.protocol is None:
                continue
            if state.v_low > edge:
                rows.append((edge, state.v_low, 0.0, 0.0))
            rows.append((state.v_low, state.v_high, *state.protocol))
            edge = state.v_high
        rows.append((edge, MAX_BOUNDARY_SPEED, 0.0, 0.0))
    else:
        low, high = burn_range(plan)
        if low > 0:
            rows.append((0.0, low, 0.0, 0.0))
        rows.append((low, high, plan.t1, plan.tau))
        rows.append((high, MAX_BOUNDARY_SPEED, 0.0, 0.0))
    return named_table(rows, 'learner working table')


def learned_table(bins: list[BinState], source: str) -> ProtocolTable:
    """Return one row per bin with its learned protocol (uncovered bins left out)."""
    rows = [(b.v_low, b.v_high, *b.protocol) for b in bins if b.protocol is not None]
    return named_table(rows, source)


def merged_table(bins: list[BinState], source: str) -> ProtocolTable:
    """Return the learned rows with adjacent equal protocols merged (no-burn bins: one U0)."""
    rows: list[list[float]] = []
    for state in bins:
        if state.protocol is None:
            continue
        t1, tau = state.protocol
        previous = rows[-1] if rows else None
        adjacent = previous is not None and previous[1] == state.v_low
        same = previous is not None and (
            previous[3] == tau == 0.0 or (previous[2], previous[3]) == (t1, tau)
        )
        if adjacent and same:
            previous[1] = state.v_high
        else:
            rows.append([state.v_low, state.v_high, 0.0 if tau == 0.0 else t1, tau])
    return named_table([tuple(r) for r in rows], source)
