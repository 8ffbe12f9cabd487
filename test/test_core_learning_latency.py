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
Learning under sensor latency: the learner, the feedback and the trigger see 20 ms old samples.

The feedback acts on each sample carried to the tick it acts at
(``EstimatorSettings.feedback_predict``) and the learner's pump dead-reckons the
late sample with the torques the plant held since (``pump.latency_pump``). Judged
by the plant itself: the exit speeds the trigger fired on (noiseless samples, so
the true ones) and the catch-rate instrument on the same plant.
"""

import math

import numpy as np
from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.learning.tables import VERIFY_WINDOW
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.robustness import batch_trials, summarise_trials, trial_kicks, TrialScenario
from pendulum_ros.core.uncertainty import Uncertainty

PARAMS = PendulumParams()
LATE = EstimatorSettings(feedback_predict=True)


def kick_for(boundary_speed: float) -> float:
    """Return the kick at upright (rad/s) that coasts to the window edge at ``boundary_speed``."""
    gain = 2.0 * -PARAMS.gravity_over_length * (1.0 - math.cos(PARAMS.visible_half_width))
    return math.sqrt(boundary_speed**2 - gain)


def test_under_latency_the_pump_hits_its_verification_speeds_and_the_table_catches_there():
    # 1.6-2.0 rad/s holds the no-burn limit (1.85 rad/s), where a return near the
    # region's fast corner loses its catch to 20 ms of blind coasting: the bin must
    # be learned (verified at its edges) on this plant, not taken from the model.
    world = Uncertainty(seed=1, sensor_latency=0.02)
    config = LearnerConfig.for_true_plant(seed=1, v_min=1.6, v_max=2.0)
    result = run_learning_session(
        PARAMS, config, max_sim_time=600.0, uncertainty=world, settings=LATE
    )
    learner = result.learner
    summary = learner.summary()
    assert learner.finished and summary['complete']
    # Every bin verified at both edges, no plan given up after missing its speed.
    assert summary['bins_unverified'] == 0 and summary['plans_given_up'] == 0
    checks = [t for t in learner.trials if t.purpose in ('verify', 'descend')]
    assert len(checks) >= 4
    missed = [abs(abs(t.boundary_speed) - t.target_speed) for t in checks]
    assert max(missed) <= 0.5 * VERIFY_WINDOW
    # The instrument on the same plant, kicks whose boundary speeds lie in the range.
    scenario = TrialScenario(kick_min=kick_for(1.61), kick_max=kick_for(1.99))
    kicks = trial_kicks(0, 400, scenario)
    speeds = np.sqrt(kicks**2 + 1.0 - kick_for(1.0) ** 2)  # back from kick to edge speed
    assert speeds.min() > 1.6 and speeds.max() < 2.0
    outcomes = batch_trials(
        PARAMS, learner.minimal_table(), Uncertainty(seed=0, sensor_latency=0.02), scenario,
        kicks, settings=LATE,
    )  # fmt: skip
    assert summarise_trials(outcomes)['catch_rate'] >= 0.99
