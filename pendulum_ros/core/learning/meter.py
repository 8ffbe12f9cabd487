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
What the learner measures a trial on under a noisy sensor: its own passage estimate.

The learner mirrors the feedforward trigger, and with the passage estimator the
mirror's filter holds, between two samples, the torque the feedback and the trigger
command. In view the learner pumps, and its pump torque is not among them: braking
on the last stretch before the edge, which the mirror's filter does not see, left its
exit energies up to 0.7 J off the true ones under (0.01 rad, 0.1 rad/s) of noise
(bench/bench_learning_world.py, seed 1), and the search and the descent learned from
them. The :class:`TrialMeter` runs the same filter
(:class:`~pendulum_ros.core.estimator.PassageEstimator`, the same settings) told the
torque the plant really holds -- the feedback command, plus the learner's, saturated
(:func:`~pendulum_ros.core.controller.applied_torque`) -- and the learner takes its
estimate for the pump, the exit and return energies and the catch. The mirror's own
estimate still times and chooses the burns, as the feedforward node's does.
"""

from __future__ import annotations

from dataclasses import replace

from .config import LearnerConfig
from ..controller import applied_torque, Firing
from ..dynamics import angle_from_upright
from ..estimator import EstimatorSettings, PassageEstimator
from ..feedback import FeedbackRegion
from ..params import PendulumParams
from ..sensing import Measurement


#: Under noise the floor (:func:`~.acceptance.seen_floor`) is raised only by this many
#: unburnt trials that came back below the catch band itself (not its margin) or not at all.
FLOOR_CONFIRMATIONS = 2


class TrialMeter:
    """The learner's passage estimate, with the torque the plant holds between samples."""

    def __init__(
        self, params: PendulumParams, settings: EstimatorSettings, region: FeedbackRegion
    ):  # fmt: skip
        self.params = params
        # The meter is told the torque itself (hold): without feedback_predict's history,
        # which would hold the estimator's own feedback command instead.
        told = replace(settings, feedback_predict=False)
        self.estimator = PassageEstimator(params, told, region)

    @classmethod
    def for_settings(
        cls, params: PendulumParams, settings: EstimatorSettings | None, region: FeedbackRegion
    ) -> 'TrialMeter | None':
        """Return a meter under a noisy passage estimator, else None (the mirror's sample)."""
        if settings is None or not settings.passage:
            return None
        if settings.noise_angle == 0.0 and settings.noise_rate == 0.0:
            return None  # a noiseless sensor: the estimate is the sample itself
        return cls(params, settings, region)

    def update(self, sample: Measurement, burn: Firing | None) -> Measurement:
        """Take a sample (``burn``: the firing in force before it); return the estimate."""
        estimate = self.estimator.update(sample, burn)
        return Measurement(sample.t_ns, estimate.theta, estimate.omega)

    @staticmethod
    def exit_only(firing: Firing | None, estimate: Measurement) -> Firing | None:
        """
        Return ``firing`` if the estimate moves outward, else None (no exit).

        A noisy first sample back in view can lie beyond the edge: the passage trigger
        then fires as at an exit, and the next sample cancels it. Taken for an exit, it
        ended the judging of one return in four as "not held" (4.0-4.4 rad/s, seed 1).
        """
        if firing is None or angle_from_upright(estimate.theta) * estimate.omega > 0.0:
            return firing
        return None

    def hold(self, feedback_command: float, learner_command: float) -> None:
        """Tell the filter the torque held from this sample on: the commands' saturated sum."""
        self.estimator.hold(applied_torque((feedback_command, learner_command), self.params))


def floor_rule(meter: TrialMeter | None, config: LearnerConfig) -> tuple[float, int]:
    """
    Return (slack J, confirmations) of the learner's floor (:func:`~.acceptance.seen_floor`).

    A noiseless sensor (no meter): (0, 1), the window's own bottom and one trial. Under
    noise a single "too slow" judgement below the window's margin retired 0-0.8 rad/s in
    a session (seed 1): there the trip must come back below the catch band itself
    (``config.energy_margin`` J lower), or not at all, and a second trip must confirm.
    """
    if meter is None:
        return 0.0, 1
    return config.energy_margin, FLOOR_CONFIRMATIONS
