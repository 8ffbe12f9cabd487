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
The strategy interface: what an exploration strategy is given and must answer.

A strategy proposes the next trial of one bin at a time, as a pure function of the
trials it has seen, and says when the bin is done and with which protocol. The
built-in ones are :class:`~.paper_strategy.PaperStrategy` and
:class:`~.bisect_strategy.BisectStrategy`; others are named by import path (see
:mod:`.strategies`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .catch_window import CatchWindow
from .trials import BinState, Trial, TrialPlan
from ..params import PendulumParams

if TYPE_CHECKING:  # the configuration names the strategy, so it imports this module
    from .config import LearnerConfig

#: Free trips measured farther than this from a speed (rad/s) say nothing of its bottom time.
BOTTOM_TIME_REACH = 0.5  # rad/s


class Strategy:
    """
    Propose trials for one bin at a time; a pure function of the trials seen.

    A subclass implements :meth:`propose`; it may override :meth:`record`.
    ``verifies`` says whether it checks bin edges (the learner then splits a bin
    whose edges fail).
    """

    verifies = False

    def __init__(self, params: PendulumParams, config: LearnerConfig, window: CatchWindow):
        self.params = params
        self.config = config
        self.window = window
        self.free_trips: list[tuple[float, float]] = []  # (|theta'_0|, trip time) of unburnt trips

    def observe_free_trip(self, speed: float, trip_time: float) -> None:
        """Remember an unburnt trip: its exit speed (rad/s) and trip time (s)."""
        self.free_trips.append((abs(speed), trip_time))

    def bottom_time(self, speed: float) -> float | None:
        """
        Return the time (s) from the crossing to the bottom of the swing, from free trips.

        An unburnt trip is symmetric about the bottom, so the bottom comes at
        half the trip time; interpolate between the measured speeds.
        """
        trips = sorted(t for t in self.free_trips if t[0] > self.window_speed_floor())
        if not trips:
            return None
        speeds = np.array([s for s, _ in trips])
        halves = np.array([t / 2 for _, t in trips])
        nearest = np.min(np.abs(speeds - speed))
        if nearest > BOTTOM_TIME_REACH:
            return None
        return float(np.interp(speed, speeds, halves))

    def window_speed_floor(self) -> float:
        """Return the homoclinic exit speed (rad/s): slower exits fall back, not round."""
        return math.sqrt(max(0.0, -2.0 * self.window.edge / self.params.inertia))

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        """Return the next trial of ``state``, or None when the bin is done (``state.done``)."""
        raise NotImplementedError

    def record(self, state: BinState, trial: Trial) -> None:
        """Take a trial of ``state``'s bin into account."""
        state.trials.append(trial)


def search_speed(state: BinState, rng: np.random.Generator) -> float:
    """Return a speed (rad/s) in the middle half of the bin, drawn from the seeded generator."""
    width = state.v_high - state.v_low
    return float(max(state.v_low + width * rng.uniform(0.25, 0.75), 0.05))
