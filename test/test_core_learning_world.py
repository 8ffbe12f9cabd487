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

"""Learning on the true plant: an uncertain world the learner sees only through its sensor."""

from dataclasses import asdict

from pendulum_ros.core.controller import boundary_state
from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table, ProtocolTable
from pendulum_ros.core.robustness import batch_trials, summarise_trials, trial_kicks, TrialScenario
from pendulum_ros.core.simulator import simulate
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_table_file

PARAMS = PendulumParams()


def catch_rate(table, uncertainty, scenario, trials=300, settings=None) -> float:
    """Return the instrument's catch rate of ``table`` on the plant ``uncertainty``."""
    kicks = trial_kicks(0, trials, scenario)
    outcomes = batch_trials(PARAMS, table, uncertainty, scenario, kicks, settings=settings)
    return summarise_trials(outcomes)['catch_rate']


def test_with_the_world_off_a_session_is_the_nominal_session_bit_for_bit():
    config = LearnerConfig(v_min=2.4, v_max=2.8, seed=2)
    nominal = run_learning_session(PARAMS, config, max_sim_time=200.0)
    off = run_learning_session(PARAMS, config, max_sim_time=200.0, uncertainty=Uncertainty())
    assert [asdict(t) for t in off.learner.trials] == [asdict(t) for t in nominal.learner.trials]
    assert off.sim_time == nominal.sim_time and nominal.learner.finished


def test_a_learned_table_on_a_mismatched_plant_beats_the_offline_table_there():
    # An actuator that gives 10 % more than it is told: the offline table, designed on
    # the model, over-bleeds; a session on that plant learns protocols that catch.
    world = Uncertainty(seed=1, actuator_gain=1.1)
    config = LearnerConfig.for_true_plant(v_min=3.2, v_max=4.0, seed=1)
    result = run_learning_session(PARAMS, config, max_sim_time=600.0, uncertainty=world)
    learner = result.learner
    assert learner.finished and learner.summary()['complete']
    assert learner.summary()['stuck'] == learner.summary()['recovered']
    scenario = TrialScenario(kick_min=3.15, kick_max=3.8)  # boundary speeds 3.3-3.9 rad/s
    judged = Uncertainty(seed=0, actuator_gain=1.1)
    offline = catch_rate(load_table(default_table_file()), judged, scenario)
    learned = catch_rate(learner.minimal_table(), judged, scenario)
    assert offline < 0.9  # the model's table loses catches on this plant ...
    assert learned >= 0.99  # ... the table learned on it does not


def test_speeds_a_lossy_plant_cannot_bring_back_are_retired_after_a_no_burn_trial():
    # With friction 0.05 N m s/rad a slow exit loses more energy out of view than it has
    # above the window's edge: the learner sees it not come back without a burn, recovers
    # it, and retires every bin at or below that speed uncovered.
    world = Uncertainty(seed=1, friction=0.05)
    config = LearnerConfig.for_true_plant(v_min=0.2, v_max=1.0, seed=1)
    result = run_learning_session(PARAMS, config, max_sim_time=600.0, uncertainty=world)
    learner = result.learner
    summary = learner.summary()
    assert learner.finished and result.sim_time < 600.0
    assert summary['stuck'] >= 1 and summary['stuck'] == summary['recovered']
    floor = summary['uncatchable_below']
    assert 0.2 < floor
    retired = [b for b in learner.bins if b.uncatchable]
    assert retired and all(b.protocol is None for b in retired)
    # Independently, the true plant: no burn (the most energy a return can have) at the
    # floor and below does not come back caught; on the model's plant it does.
    empty = ProtocolTable(())
    for speed in (floor, 0.5 * (0.2 + floor)):
        start = boundary_state(speed, PARAMS)
        assert not simulate(PARAMS, empty, start, 8.0, uncertainty=world).caught
        assert simulate(PARAMS, empty, start, 8.0).caught


def test_a_session_under_sensor_noise_with_the_passage_estimator_finishes_and_is_not_stuck():
    noise = {'sensor_noise_angle': 0.01, 'sensor_noise_rate': 0.1}
    settings = EstimatorSettings(
        estimator='passage', noise_angle=0.01, noise_rate=0.1, feedback_filter=True
    )
    config = LearnerConfig.for_true_plant(v_min=2.4, v_max=2.8, seed=1)
    result = run_learning_session(
        PARAMS, config, max_sim_time=900.0, uncertainty=Uncertainty(seed=1, **noise),
        settings=settings,
    )
    learner = result.learner
    summary = learner.summary()
    assert learner.finished and result.sim_time < 900.0
    assert summary['complete'] and summary['plans_given_up'] == 0
    assert summary['stuck'] == summary['recovered']


def test_a_bin_the_model_says_needs_no_burn_burns_when_feedback_cannot_hold_its_return():
    # With an actuator gain of 0.9 feedback cannot hold the fast end of the region: the
    # unburnt returns of 1.6-1.85 rad/s that the model promises are caught fall out.
    world = Uncertainty(seed=1, actuator_gain=0.9)
    config = LearnerConfig.for_true_plant(v_min=1.6, v_max=2.0, seed=1)
    learner = run_learning_session(PARAMS, config, max_sim_time=600.0, uncertainty=world).learner
    assert learner.finished and learner.summary()['complete']
    below_limit = learner.bins[0]
    assert (below_limit.v_low, below_limit.v_high) == (1.6, 1.85)  # the model's no-burn part
    assert below_limit.protocol[1] > 0.0 and below_limit.verified
    scenario = TrialScenario(kick_min=1.35, kick_max=1.58)  # boundary speeds 1.6-1.84 rad/s
    judged = Uncertainty(seed=0, actuator_gain=0.9)
    offline = catch_rate(load_table(default_table_file()), judged, scenario)
    learned = catch_rate(learner.minimal_table(), judged, scenario)
    assert learned >= 0.99 and offline < learned
