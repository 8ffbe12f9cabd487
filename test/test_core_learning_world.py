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
import math

import numpy as np
from pendulum_ros.core.controller import boundary_state
from pendulum_ros.core.dynamics import energy_error, rk4_step
from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.feedback import FeedbackRegion
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.acceptance import seen_floor
from pendulum_ros.core.learning.catch_window import CatchWindow
from pendulum_ros.core.learning.meter import floor_rule, TrialMeter
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.learning.trials import Trial
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table, ProtocolTable
from pendulum_ros.core.robustness import batch_trials, summarise_trials, trial_kicks, TrialScenario
from pendulum_ros.core.sensing import Measurement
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


NOISE = {'sensor_noise_angle': 0.01, 'sensor_noise_rate': 0.1}
NOISY_SETTINGS = EstimatorSettings(
    estimator='passage', noise_angle=0.01, noise_rate=0.1, feedback_filter=True
)


def test_under_noise_the_learner_measures_true_energies_and_its_table_catches_there():
    # The learner sees only the noisy sensor; the plant's own trajectory (ground truth,
    # used here to judge) gives the energy at each exit and return. Measured on the
    # mirror's estimate alone, which misses the pump's braking on the last stretch,
    # exit energies were up to 0.9 J off (0-5 rad/s, seed 1).
    config = LearnerConfig.for_true_plant(
        v_min=4.0, v_max=4.4, seed=1, descent_reserve=0.6, energy_margin=0.15
    )
    result = run_learning_session(
        PARAMS, config, max_sim_time=900.0, uncertainty=Uncertainty(seed=1, **NOISE),
        settings=NOISY_SETTINGS, record_every=1,
    )
    learner, path = result.learner, result.trajectory
    assert learner.finished and learner.summary()['complete']

    def true_energy(t):
        k = int(math.floor((t - path['t'][0]) / PARAMS.control_period + 1e-6))
        return float(energy_error(path['theta'][k], path['omega'][k], PARAMS))

    designed = [t for t in learner.trials if t.purpose != 'free']
    assert len(designed) >= 10
    for trial in designed:  # coasting from the last sample to the crossing: energy kept
        assert abs(trial.energy_out - true_energy(trial.crossing_time - 0.001)) < 0.15
        if trial.energy_back is not None:
            assert abs(trial.energy_back - true_energy(trial.return_time)) < 0.15
    a, w = abs(PARAMS.gravity_over_length), PARAMS.visible_half_width
    kick = [math.sqrt(v * v - 2.0 * a * (1.0 - math.cos(w))) for v in (4.02, 4.38)]
    scenario = TrialScenario(kick_min=kick[0], kick_max=kick[1])  # boundary 4.02-4.38 rad/s
    judged = Uncertainty(seed=0, **NOISE)
    assert catch_rate(learner.minimal_table(), judged, scenario, 300, NOISY_SETTINGS) >= 0.99


def test_under_noise_one_slow_unburnt_return_inside_the_band_retires_nothing():
    # A return below the window's margin but inside the catch band itself is, under a
    # noisy sensor, no proof that no burn catches that speed; two trips that do not come
    # back are. With a noiseless sensor the one trip sets the floor, as before.
    config = LearnerConfig.for_true_plant(energy_margin=0.15)
    region = FeedbackRegion.for_params(PARAMS)
    window = CatchWindow(PARAMS, region, config.energy_margin)
    meter = TrialMeter.for_settings(PARAMS, NOISY_SETTINGS, region)

    def unburnt(speed, back, stuck=False):
        e = window.exit_energy(speed)
        return Trial(0, 'free', 0.0, 0.0, speed, 0.0, 0.0, 0.0, 1.0, e, back, None, False, stuck)

    slow = unburnt(0.787, window.low - 0.5 * config.energy_margin)  # the session's trip
    assert seen_floor([slow], window, *floor_rule(None, config)) == 0.787
    assert seen_floor([slow], window, *floor_rule(meter, config)) == 0.0
    lost = [slow, unburnt(0.1, None, stuck=True), unburnt(0.08, None, stuck=True)]
    assert seen_floor(lost, window, *floor_rule(meter, config)) == 0.08


def test_the_trial_meter_holds_the_torque_it_is_told_also_under_feedback_predict():
    # The meter's model holds what the learner tells it (feedback + pump), never the
    # estimator's own feedback history that feedback_predict keeps.
    params = PendulumParams()
    region = FeedbackRegion.for_params(params)
    estimates = []
    for predict in (False, True):
        settings = EstimatorSettings(
            estimator='passage', noise_angle=0.01, noise_rate=0.1, feedback_predict=predict
        )
        meter = TrialMeter.for_settings(params, settings, region)
        rng = np.random.default_rng(4)
        theta, omega, seen = math.pi + 0.05, 1.0, []
        for k in range(200):
            t_ns = k * params.control_period_ns
            m = Measurement(t_ns, theta + rng.normal(0, 0.01), omega + rng.normal(0, 0.1))
            seen.append(meter.update(m, None))
            meter.hold(0.0, -1.5)  # the pump brakes at 1.5 N m, feedback cancelled
            theta, omega = rk4_step(theta, omega, -1.5, params)
        estimates.append(seen[-1])
    assert estimates[1] == estimates[0]
    assert abs(estimates[0].omega - omega) < 0.1  # and it follows the braked pendulum
