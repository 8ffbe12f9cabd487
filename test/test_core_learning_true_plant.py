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

"""The learner corrects the model from its trials: the floor, the window's top, the burns."""

import math

from pendulum_ros.core.energy_budget import burn_time_to_remove
from pendulum_ros.core.feedback import FeedbackRegion
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.bins import FLOOR_RESOLUTION
from pendulum_ros.core.learning.catch_window import CatchWindow
from pendulum_ros.core.learning.floor_search import floor_probe, Unburnt
from pendulum_ros.core.learning.seen_plant import SeenPlant
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.learning.trials import Trial
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.robustness import (
    batch_trials,
    summarise_trials,
    trial_kicks,
    TrialScenario,
)
from pendulum_ros.core.uncertainty import Uncertainty

PARAMS = PendulumParams()


def catch_rate(table, uncertainty, scenario, trials=300) -> float:
    """Return the instrument's catch rate of ``table`` on the plant ``uncertainty``."""
    outcomes = batch_trials(PARAMS, table, uncertainty, scenario, trial_kicks(0, trials, scenario))
    return summarise_trials(outcomes)['catch_rate']


def test_the_floor_search_brackets_a_sharp_floor_to_its_resolution_in_a_few_probes():
    # A made-up lossy plant: every unburnt trip loses 0.494 J; exits at 0.987 rad/s and
    # faster come back caught, slower ones are lost. The search starts from what a
    # session has seen: 0.805 rad/s lost, 1.195 rad/s caught.
    inertia, edge, loss, floor = 1.0, -0.4466, 0.494, 0.987

    def outcome(speed):
        e0 = 0.5 * inertia * speed**2 + edge
        caught = speed >= floor
        return Unburnt(speed, caught, not caught, e0, e0 - loss if caught else None)

    seen = [outcome(0.805), outcome(1.195)]
    probes = 0
    while True:
        lost = max(u.speed for u in seen if u.lost)
        v_low = round(math.ceil(lost / FLOOR_RESOLUTION - 1e-9) * FLOOR_RESOLUTION, 6)
        speed = floor_probe(seen, v_low, 1.2, 0.005, inertia)
        if speed is None:
            break
        assert v_low <= speed < 1.2
        seen.append(outcome(speed))
        probes += 1
        assert probes <= 6  # a walk in 0.01 rad/s steps from 0.81 would take 18
    highest_lost = max(u.speed for u in seen if u.lost)
    lowest_caught = min(u.speed for u in seen if u.caught)
    assert highest_lost < floor <= lowest_caught
    assert lowest_caught - max(highest_lost, v_low) <= FLOOR_RESOLUTION


def test_no_probe_on_a_plant_that_lost_no_unburnt_exit():
    caught = [Unburnt(1.0, True, False, 0.05, 0.05)]
    assert floor_probe(caught, 0.8, 1.2, 0.005, 1.0) is None
    assert floor_probe([], 0.0, 0.4, 0.005, 1.0) is None


def test_a_bins_first_burn_is_scaled_by_what_the_last_burn_removed_against_the_model():
    config = LearnerConfig.for_true_plant()
    window = CatchWindow(PARAMS, FeedbackRegion.for_params(PARAMS), config.energy_margin)
    seen = SeenPlant(PARAMS, config, window)
    target = 4.0  # J
    assert seen.first_tau(target, 3.0) == burn_time_to_remove(target, 3.0, PARAMS)
    # A burn of 0.2 s at 2.8 rad/s removed half of what the model says it removes.
    said = 0.2 / burn_time_to_remove(1.0, 2.8, PARAMS)
    burn = Trial(0, 'search', 2.8, 3.2, 2.8, 2.8, 0.3, 0.2, 0.0, 4.0, 4.0 - 0.5 * said, 1.3, True)
    seen.record(burn, held_too_fast=False)
    assert math.isclose(
        seen.first_tau(target, 3.0), 2.0 * burn_time_to_remove(target, 3.0, PARAMS)
    )
    # On the model's configuration nothing is corrected.
    nominal = SeenPlant(PARAMS, LearnerConfig(), window)
    nominal.record(burn, held_too_fast=False)
    assert nominal.first_tau(target, 3.0) == burn_time_to_remove(target, 3.0, PARAMS)


def test_on_a_lossy_plant_the_slowest_catchable_exit_is_found_in_few_trials():
    # Friction 0.02 N m s/rad: no unburnt exit below about 0.99 rad/s comes back. The
    # learner used to walk its floor up 0.01 rad/s per stuck trip (28 designed trials
    # for 0.8-1.2 rad/s); the floor search needs a third of that.
    world = Uncertainty(seed=1, friction=0.02)
    config = LearnerConfig.for_true_plant(v_min=0.8, v_max=1.2, seed=1)
    result = run_learning_session(PARAMS, config, max_sim_time=600.0, uncertainty=world)
    learner = result.learner
    summary = learner.summary()
    assert learner.finished and result.sim_time < 600.0
    assert summary['stuck'] == summary['recovered']
    assert summary['trials'] <= 15
    assert 0.97 < summary['uncatchable_below'] < 1.0
    scenario = TrialScenario(kick_min=0.35, kick_max=0.7)  # boundary speeds 1.0-1.18 rad/s
    judged = Uncertainty(seed=0, friction=0.02)
    assert catch_rate(learner.minimal_table(), judged, scenario) >= 0.99


def test_on_a_longer_pendulum_the_learner_learns_the_windows_top_and_needs_fewer_trials():
    # Length ratio 1.1: feedback holds returns only up to about 1.0 J of the model's
    # energy, not the window's 1.27 J. The descent used to creep towards the model's top
    # one control period per trial and each bin was split (35 designed trials for
    # 3.2-4.0 rad/s); with the top seen and the burns corrected it needs far fewer.
    world = Uncertainty(seed=1, length_ratio=1.1)
    config = LearnerConfig.for_true_plant(v_min=3.2, v_max=4.0, seed=1)
    result = run_learning_session(PARAMS, config, max_sim_time=600.0, uncertainty=world)
    learner = result.learner
    summary = learner.summary()
    assert learner.finished and summary['complete']
    assert summary['stuck'] == summary['recovered']
    assert summary['trials'] <= 20
    assert learner.strategy.top() < learner.window.high - 0.2  # J: the seen top
    scenario = TrialScenario(kick_min=3.15, kick_max=3.8)  # boundary speeds 3.3-3.9 rad/s
    judged = Uncertainty(seed=0, length_ratio=1.1)
    assert catch_rate(learner.minimal_table(), judged, scenario) >= 0.99
