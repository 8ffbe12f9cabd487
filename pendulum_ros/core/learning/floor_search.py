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
On a lossy plant: find the slowest catchable exit speed (the floor) with few trials.

An unburnt exit that does not come back (or comes back too slow) shows that no
protocol catches it or any slower exit: the learner's floor
(:func:`~.acceptance.too_slow_without_burn`, :func:`~.bins.retire_below_floor`).
Walking the floor up bin edge by bin edge costs a stuck, recovered trip per step.
With ``LearnerConfig.floor_search`` the strategy probes instead, with unburnt
trials (:func:`floor_probe`):

* while no unburnt exit above the floor has been seen caught, the bin's fast
  edge: if it does not come back either, the whole bin retires at once;
* then the exit speed the energy lost per passage predicts: an unburnt trip loses
  what friction takes on the way round, and comes back into view only with the
  window edge's energy or more, so the slowest catchable exit has
  e0 = e_edge + loss, |theta'_0| = sqrt(2 loss / (m l^2)) (:func:`predicted_floor`);
* kept at least an eighth of the bracket (the highest speed seen lost, the lowest
  seen caught) inside it, so a wrong prediction still halves the bracket in a few
  probes; the search ends once the bracket is :data:`~.bins.FLOOR_RESOLUTION` wide.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from .bins import FLOOR_RESOLUTION

#: A probe sits at least this fraction of the floor's bracket inside it.
PROBE_INSET_FRACTION = 0.125


@dataclass(frozen=True)
class Unburnt:
    """An unburnt designed trial's outcome: exit speed (rad/s), caught or lost, energies (J)."""

    speed: float
    caught: bool
    lost: bool  # came back too slow or not at all (acceptance.too_slow_without_burn)
    energy_out: float
    energy_back: float | None  # None: it did not come back by itself


def predicted_floor(unburnt: list[Unburnt], highest_lost: float, inertia: float) -> float | None:
    """
    Return the slowest exit speed (rad/s) predicted to come back, None if nothing says.

    From the energy the slowest caught unburnt trip above ``highest_lost`` (rad/s)
    lost on its way round: sqrt(2 loss / inertia), ``inertia`` the model's m l^2.
    """
    caught = [
        u for u in unburnt if u.caught and u.energy_back is not None and u.speed > highest_lost
    ]
    if not caught:
        return None
    slowest = min(caught, key=lambda u: u.speed)
    loss = slowest.energy_out - slowest.energy_back
    return math.sqrt(2.0 * loss / inertia) if loss > 0.0 else None


def floor_probe(
    unburnt: list[Unburnt], v_low: float, v_high: float, edge_inset: float, inertia: float
) -> float | None:
    """
    Return the exit speed (rad/s) of the next unburnt probe in bin [v_low, v_high), or None.

    None: no unburnt exit has been lost (the plant keeps its energy), or the floor
    is known to :data:`~.bins.FLOOR_RESOLUTION` at this bin's slow edge.
    """
    lost = [u.speed for u in unburnt if u.lost]
    if not lost:
        return None
    highest_lost = max(lost)
    fast = v_high - edge_inset
    above = [u.speed for u in unburnt if u.caught and u.speed > highest_lost]
    if not above:
        tried = any(abs(u.speed - fast) < 0.5 * FLOOR_RESOLUTION for u in unburnt)
        return None if tried else fast
    low, high = max(v_low, highest_lost), min(above)
    if high - low <= FLOOR_RESOLUTION:
        return None
    guess = predicted_floor(unburnt, highest_lost, inertia)
    if guess is None:
        guess = 0.5 * (low + high)
    inset = max(0.5 * FLOOR_RESOLUTION, PROBE_INSET_FRACTION * (high - low))
    return float(min(max(guess, low + inset), high - inset, fast))
