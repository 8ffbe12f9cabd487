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
A trial of the online learner: what it plans for a trip out of view, and what it measured.

A trial's outcome, measured from the visible samples only:

* e0 -- energy error E - E_upright at the last sample before the crossing;
* e1 -- energy error at the first sample back in view;
* the trip time T (crossing to return) and the burn (t1, tau), known;
* caught -- whether the return sample lies in the feedback region.

Its cost is estimated from those alone (:func:`estimate_trial_cost`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ..params import PendulumParams


@dataclass(frozen=True)
class TrialPlan:
    """What the next trip out of view should test."""

    v_low: float  # rad/s: the protocol row covers [v_low, v_high)
    v_high: float
    target_speed: float  # rad/s, |theta'_0| the pump aims for
    t1: float  # s
    tau: float  # s
    purpose: str  # 'search', 'verify' or 'descend'
    direction: int = 0  # required swing direction of the exit (+1 or -1), 0 for either


@dataclass
class Trial:
    """One trip out of view, as the learner measured it (JSON-ready)."""

    index: int
    purpose: str  # 'search', 'verify', 'descend' or 'free' (a trip with no planned burn)
    v_low: float
    v_high: float
    boundary_speed: float  # signed theta'_0 at the crossing, rad/s
    target_speed: float  # |theta'_0| the plan aimed for, rad/s (0 for a free trip)
    t1: float
    tau: float
    crossing_time: float  # s
    energy_out: float  # e0, J
    energy_back: float | None = None  # e1, J (None if it never came back by itself)
    return_time: float | None = None  # s
    caught: bool = False
    stuck: bool = False  # overdue: the learner had to bring it back
    recovered: bool = False
    estimated_cost: float | None = None

    @property
    def trip_time(self) -> float | None:
        """Return the time from the crossing to the return (s), None if it never returned."""
        return None if self.return_time is None else self.return_time - self.crossing_time

    @property
    def energy_removed(self) -> float | None:
        """Return e0 - e1 (J), None if it never came back by itself."""
        return None if self.energy_back is None else self.energy_out - self.energy_back


@dataclass
class BinState:
    """One row of the table being learned: its speed range, trials and protocol."""

    v_low: float
    v_high: float
    trials: list[Trial] = field(default_factory=list)
    protocol: tuple[float, float] | None = None  # (t1, tau): found by the search, final once done
    verified: bool = False
    done: bool = False
    split_at: float | None = None  # rad/s: a done bin the strategy wants split here
    uncatchable: bool = False  # done and uncovered: too slow for any protocol (learner floor)


def estimate_trial_cost(
    e0: float, e1: float, t1: float, tau: float, trip_time: float, params: PendulumParams
) -> float:
    """
    Estimate the paper's cost of one trip from what the sensor saw (J).

    Coasting keeps the energy error constant: e0 before the burn, e1 after
    it. Across the burn e is taken as linear from e0 to e1, whose square
    integrates to tau (e0^2 + e0 e1 + e1^2) / 3. The burn costs R u_max^2 tau.
    docs/learning.md reports how close that is to the true cost.
    """
    burn = min(tau, max(trip_time - t1, 0.0))
    before = min(t1, trip_time)
    after = max(trip_time - t1 - burn, 0.0)
    energy_term = e0**2 * before + burn * (e0**2 + e0 * e1 + e1**2) / 3.0 + e1**2 * after
    return params.energy_weight * energy_term + params.effort_weight * params.max_torque**2 * burn


def free_trips_in_a_row(trials: list[Trial], abandoned: list[int]) -> int:
    """Count the free trips since the last planned trial (or the last plan given up)."""
    count = 0
    start = abandoned[-1] if abandoned else 0
    for trial in reversed(trials[start:]):
        if trial.purpose != 'free':
            break
        count += 1
    return count
