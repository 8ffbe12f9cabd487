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
What a trial shows on a plant that is not the model: a catch that holds, a speed nothing catches.

The model promises that a return inside the feedback region is caught, and that
every exit coasts back with its energy. On the true plant neither need hold:

* with ``acceptance='settle'`` a planned trial that returns in the region is a
  catch only once feedback is seen to hold it (:class:`Judging`): the mean of the
  last ``settle_samples`` samples within 0.01 rad and 0.05 rad/s of upright (the
  simulator's catch tolerances), within ``settle_time`` s, without leaving view;
* a trial with no burn that comes back too slow, or not at all, shows that no
  protocol catches its exit speed nor any slower one (a burn only removes
  energy): the learner's *floor* (:func:`too_slow_without_burn`); bins below it are
  retired uncovered (:func:`~.bins.retire_below_floor`). On the model's plant no such
  trial exists (an unburnt trip keeps its energy).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .catch_window import CatchWindow
from .config import LearnerConfig
from .trials import Trial
from ..dynamics import angle_from_upright
from ..sensing import Measurement

SETTLED_ANGLE = 0.01  # rad from upright
SETTLED_RATE = 0.05  # rad/s
#: With the passage estimator the trigger fires on several samples near the edge, each
#: replacing the last: samples this soon after a firing (ns) are the same exit, not a return.
REFIRE_GAP_NS = 200_000_000


@dataclass
class Judging:
    """A returned trial in the feedback region, waiting to be seen held."""

    trial: Trial
    since_ns: int  # the return sample's stamp
    offsets: list[float] = field(default_factory=list)  # theta - pi of each later sample, rad
    rates: list[float] = field(default_factory=list)  # theta' of each later sample, rad/s

    def take(self, m: Measurement, config: LearnerConfig, left_view: bool) -> bool | None:
        """Take a later sample: True once held, False once it left view or ran late, else None."""
        self.offsets.append(float(angle_from_upright(m.theta)))
        self.rates.append(float(m.omega))
        n = int(config.settle_samples)
        if left_view:
            return False
        if len(self.offsets) >= n and (
            abs(float(np.mean(self.offsets[-n:]))) <= SETTLED_ANGLE
            and abs(float(np.mean(self.rates[-n:]))) <= SETTLED_RATE
        ):
            return True
        if m.t_ns - self.since_ns > int(round(config.settle_time * 1e9)):
            return False
        return None


def too_slow_without_burn(trial: Trial, window: CatchWindow, slack: float = 0.0) -> bool:
    """Tell whether an unburnt trial came back too slow (``slack`` J below), or not at all."""
    back = trial.energy_back
    return (
        trial.tau == 0.0
        and not trial.caught
        and (trial.stuck or (back is not None and back < window.low - slack))
    )


def seen_floor(
    trials: list[Trial], window: CatchWindow, slack: float = 0.0, confirmations: int = 1
) -> float:
    """
    Return the floor the trials show (rad/s; 0: none).

    The speed of the ``confirmations``-th fastest unburnt trial that came back ``slack`` J
    below the window, or not at all: with one, the fastest such trial (a noiseless
    sensor); under noise one such trial may be a noisy judgement, and a second one at or
    above its speed confirms it.
    """
    speeds = sorted(
        (abs(t.boundary_speed) for t in trials if too_slow_without_burn(t, window, slack)),
        reverse=True,
    )
    return speeds[confirmations - 1] if len(speeds) >= confirmations else 0.0
