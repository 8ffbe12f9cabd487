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

"""The online learner in one process: it learns, recovers, resumes, and refuses bad state."""

import dataclasses
import json
import math

from learning_strategies import OVERBLEED, OVERBLEED_STRATEGY, OverBleedFirstStrategy
import numpy as np
from pendulum_ros.core.controller import boundary_state
from pendulum_ros.core.dynamics import energy_error
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.learning import (
    BinState,
    BisectStrategy,
    CatchWindow,
    DESCENT_AIM,
    estimate_trial_cost,
    LearnerConfig,
    LearnerStateError,
    OnlineLearner,
    PaperStrategy,
    strategy_class,
    Trial,
    VERIFY_WINDOW,
)
from pendulum_ros.core.learning.bisect_strategy import MAX_DESCENT_TRIALS
from pendulum_ros.core.learning.report import cost_against_optimum, format_bin_costs
from pendulum_ros.core.learning.session import run_learning_session
from pendulum_ros.core.learning.session_end import Ending, MAX_TRIPS_AFTER_DONE, SessionEnd
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.sensing import Measurement
from pendulum_ros.core.simulator import simulate_from_boundary
import pytest

PARAMS = PendulumParams()
SHORT = LearnerConfig(v_min=1.6, v_max=2.8, seed=3)
_OPTIMA: dict = {}  # optima of bins and speeds, shared by the tests of this module


@pytest.fixture(scope='module')
def short_session():
    return run_learning_session(PARAMS, SHORT, max_sim_time=400.0)


def test_a_short_session_completes_with_a_table_that_catches_its_whole_range_both_ways(
    short_session,
):
    learner = short_session.learner
    assert learner.finished and learner.summary()['complete']
    table = learner.minimal_table()
    assert table.coverage == (1.6, 2.8)
    missed = [
        round(direction * speed, 2)
        for speed in np.arange(1.6, 2.8 + 1e-9, 0.05)
        for direction in (1, -1)
        if not simulate_from_boundary(PARAMS, table, direction * speed, duration=5.0).caught
    ]
    assert missed == []


def test_every_bin_protocol_was_seen_to_catch_both_edges_in_opposite_directions(short_session):
    learner = short_session.learner
    for state in learner.bins:
        assert state.verified
        slow, fast = learner.strategy._edges(state)
        checks = [
            t
            for t in learner.trials
            if t.purpose in ('verify', 'descend')
            and (t.v_low, t.v_high) == (state.v_low, state.v_high)
            and (t.t1, t.tau) == state.protocol
            and t.caught
        ]
        assert {(t.target_speed, int(math.copysign(1, t.boundary_speed))) for t in checks} == {
            (slow, 1),
            (fast, -1),
        }
        assert all(abs(abs(t.boundary_speed) - t.target_speed) <= VERIFY_WINDOW for t in checks)


def test_the_learned_table_costs_within_ten_percent_of_the_best_single_protocol_per_bin(
    short_session,
):
    # Ground truth judges the finished table (the learner never saw it): true mean cost
    # over five speeds of every configured 0.4 rad/s bin, against the best one protocol.
    costs = cost_against_optimum(
        short_session.learner.minimal_table(), PARAMS, bins=SHORT.bins(), cache=_OPTIMA
    )
    assert [(c.v_low, c.v_high) for c in costs] == [(1.6, 2.0), (2.0, 2.4), (2.4, 2.8)]
    assert all(c.caught for c in costs)
    assert max(c.excess for c in costs) <= 0.10, format_bin_costs(costs)
    # No table beats the per-speed optima (a check of the yardstick itself).
    assert all(c.cost >= c.per_speed_cost * (1 - 1e-3) for c in costs)


def test_a_bin_whose_slow_part_needs_no_burn_is_split_there_and_burns_only_above(short_session):
    learner = short_session.learner
    limit = learner.window.max_coasting_exit_speed()  # rad/s: coasting returns inside up to here
    assert 1.6 < limit < 2.0
    table = learner.minimal_table()
    for speed in np.arange(1.61, 2.0, 0.01):
        protocol = table[table.lookup(speed)]
        assert (protocol.tau == 0.0) == (speed < math.floor(limit * 100) / 100), speed
    # ... and the no-burn speeds really are caught without a burn, with energy to spare.
    window = CatchWindow(PARAMS, learner.region, 0.0)
    assert window.exit_energy(limit) == pytest.approx(learner.window.high)
    outcome = evaluate_protocols(np.array([1.61, limit - 0.005]), 0.0, 0.0, PARAMS, horizon=6.0)
    assert outcome.caught.all()


def _trial(index, purpose, speed, t1, tau, e0, e1, caught, state, target=None):
    return Trial(
        index=index,
        purpose=purpose,
        v_low=state.v_low,
        v_high=state.v_high,
        boundary_speed=-speed,
        target_speed=speed if target is None else target,
        t1=t1,
        tau=tau,
        crossing_time=0.0,
        energy_out=e0,
        energy_back=e1,
        return_time=1.5,
        caught=caught,
    )


def test_cost_descent_shrinks_the_burn_about_its_centre_until_the_fast_edge_lands_just_inside():
    config = LearnerConfig(v_min=2.0, v_max=2.4)
    strategy = BisectStrategy(PARAMS, config, CatchWindow(PARAMS, _region(), config.energy_margin))
    window = strategy.window
    state = BinState(2.0, 2.4, protocol=(0.60, 0.08))
    slow, fast = strategy._edges(state)
    e0 = window.exit_energy(fast)
    rng = np.random.default_rng(0)
    # The search's protocol first meets the fast edge, swinging the negative way.
    first = strategy._verify_or_finish(state, rng)
    assert (first.purpose, first.target_speed, first.direction, first.t1, first.tau) == (
        'verify',
        fast,
        -1,
        0.60,
        0.08,
    )
    # It removed 1.5 J, returning well below the window's top: descend about the same
    # centre, 0.64 s.
    state.trials.append(_trial(0, 'verify', fast, 0.60, 0.08, e0, e0 - 1.5, True, state))
    step = strategy._verify_or_finish(state, rng)
    goal = e0 - (window.high - DESCENT_AIM)
    assert step.purpose == 'descend' and step.target_speed == fast
    assert step.tau == pytest.approx(0.08 * goal / 1.5, abs=1e-4)  # secant through (0, 0)
    assert step.t1 + step.tau / 2 == pytest.approx(0.64, abs=1e-4)
    # That one overshot (too little removed, not caught): the next lies between the two.
    state.trials.append(
        _trial(1, 'descend', fast, step.t1, step.tau, e0, window.high + 0.2, False, state)
    )
    again = strategy._verify_or_finish(state, rng)
    assert again.purpose == 'descend' and step.tau < again.tau < 0.08
    # Landing within DESCENT_BAND of the top ends the descent; the slow edge checks the winner.
    state.trials.append(
        _trial(2, 'descend', fast, again.t1, again.tau, e0, window.high - 0.02, True, state)
    )
    slow_check = strategy._verify_or_finish(state, rng)
    assert (slow_check.purpose, slow_check.target_speed, slow_check.direction) == (
        'verify',
        slow,
        1,
    )
    assert (slow_check.t1, slow_check.tau) == (again.t1, again.tau)
    # If the slow edge fails with it, the search's own protocol is checked there instead.
    state.trials.append(
        _trial(
            3,
            'verify',
            slow,
            again.t1,
            again.tau,
            1.5,
            window.low - 0.1,
            False,
            state,
            target=slow,
        )
    )
    fallback = strategy._verify_or_finish(state, rng)
    assert (fallback.target_speed, fallback.t1, fallback.tau) == (slow, 0.60, 0.08)
    state.trials.append(_trial(4, 'verify', slow, 0.60, 0.08, 1.5, 0.0, True, state, target=slow))
    assert strategy._verify_or_finish(state, rng) is None
    assert state.done and state.verified and state.protocol == (0.60, 0.08)


@pytest.mark.parametrize('true_plant', [False, True])
def test_a_stuck_first_trip_at_the_fast_edge_sends_the_search_protocol_there_again(true_plant):
    # Nothing measured at the fast edge: there is no secant yet (it raised IndexError,
    # with correct_model ValueError, and the session died); the verification is repeated.
    make = LearnerConfig.for_true_plant if true_plant else LearnerConfig
    config = make(v_min=2.0, v_max=2.4)
    strategy = BisectStrategy(PARAMS, config, CatchWindow(PARAMS, _region(), config.energy_margin))
    state = BinState(2.0, 2.4, protocol=(0.60, 0.08))
    _, fast = strategy._edges(state)
    rng = np.random.default_rng(0)
    strategy._verify_or_finish(state, rng)
    stuck = _trial(0, 'verify', fast, 0.60, 0.08, strategy.window.exit_energy(fast), None,
                   False, state)
    state.trials.append(dataclasses.replace(stuck, stuck=True))
    again = strategy._verify_or_finish(state, rng)
    assert (again.target_speed, again.t1, again.tau) == (fast, 0.60, 0.08)
    plans = []
    for index in range(1, 10):  # stuck every time: the bin still ends, not in a loop
        state.trials.append(dataclasses.replace(stuck, index=index))
        plans.append(strategy._verify_or_finish(state, rng))
        if plans[-1] is None:
            break
    assert plans[-1] is None and state.done and len(plans) == MAX_DESCENT_TRIALS


def test_from_rest_upright_the_first_slow_trial_starts_within_seconds():
    # A slow exit has less energy than resting upright; the pump must still push off
    # (the upright equilibrium does not tip over by itself: once it took 190 s of drift).
    config = LearnerConfig(v_min=0.0, v_max=0.8, seed=1)
    result = run_learning_session(
        PARAMS, config, max_sim_time=30.0, stop=lambda learner: len(learner.trials) >= 1
    )
    first = result.learner.trials[0]
    assert first.purpose == 'search' and abs(first.boundary_speed) < 0.4
    assert first.crossing_time < 5.0


def test_a_trial_learns_only_from_the_crossing_and_return_samples(short_session):
    # Each trial's energies are those of real visible samples: e0 is the energy of the
    # last sample, at most one control step (|theta'| dt rad) inside the edge, where the
    # potential differs from the edge's by at most m g l sin(w) |theta'| dt.
    window = CatchWindow(PARAMS, short_session.learner.region, 0.0)
    for trial in short_session.learner.trials:
        speed = abs(trial.boundary_speed)
        within_a_step = 10.0 * math.sin(0.3) * speed * PARAMS.control_period + 1e-9
        assert trial.energy_out == pytest.approx(window.exit_energy(speed), abs=within_a_step)
        if trial.caught:
            assert window.low <= trial.energy_back <= window.high


#: A session whose first trial burns far too long (test/learning_strategies.py), injected by name.
OVER_BLEED = LearnerConfig(v_min=2.0, v_max=2.4, seed=1, strategy=OVERBLEED_STRATEGY)
OVERBLEED_TAU = OVERBLEED[1]  # s


def test_an_over_bleeding_trial_is_detected_recovered_and_learning_goes_on():
    result = run_learning_session(PARAMS, OVER_BLEED, max_sim_time=200.0)
    first = next(t for t in result.learner.trials if t.tau == OVERBLEED_TAU)
    assert first.stuck and first.recovered and not first.caught
    # The pendulum really had been stuck: with that burn the batch model never sees it again.
    assert not evaluate_protocols(
        first.boundary_speed, first.t1, first.tau, PARAMS, horizon=6.0
    ).returned
    later = [t for t in result.learner.trials if t.index > first.index and t.purpose != 'free']
    assert later and result.learner.finished and result.learner.summary()['recovered'] == 1


def _region():
    from pendulum_ros.core.feedback import FeedbackRegion

    return FeedbackRegion.for_params(PARAMS)


def test_a_killed_learner_resumes_from_its_file_without_repeating_a_stored_trial(tmp_path):
    state = tmp_path / 'learner.json'
    config = LearnerConfig(v_min=1.6, v_max=2.8, seed=5)
    first = run_learning_session(
        PARAMS, config, state_path=state, stop=lambda learner: len(learner.trials) >= 6
    ).learner
    stored = json.loads(state.read_text())['trials']
    assert len(stored) == 6
    resumed = OnlineLearner.resume(state, PARAMS, config)
    # It plans exactly what the original would have planned next ...
    assert resumed.plan == first.plan and resumed.table == first.table
    assert [b.protocol for b in resumed.bins] == [b.protocol for b in first.bins]
    # ... and, continuing, keeps the stored trials and finishes.
    finished = run_learning_session(
        PARAMS, config, learner=resumed, state_path=state, max_sim_time=400.0
    ).learner
    assert [t.__dict__ for t in finished.trials[:6]] == stored
    assert finished.finished and finished.summary()['complete']
    assert len(json.loads(state.read_text())['trials']) == len(finished.trials)


@pytest.mark.parametrize('moment', ['out of view, before the deadline', 'during the recovery'])
def test_a_learner_restarted_out_of_view_recovers_the_trip_as_if_never_stopped(moment):
    """
    Kill the learner while the over-bleeding trip is out of view; it recovers the trip.

    The pendulum never comes back by itself: the restarted learner, knowing only its
    state document, still recovers it, and the session is the uninterrupted one trial
    for trial.
    """
    reference = run_learning_session(PARAMS, OVER_BLEED, max_sim_time=200.0).learner
    restarts = []

    def restart(learner, t_ns):
        trip = learner.trip
        if restarts or trip is None or trip.firing.tau != OVERBLEED_TAU:
            return False
        due = (
            trip.recovery_from_ns is not None
            if moment == 'during the recovery'
            else t_ns > trip.exit_sample.t_ns + 50_000_000
        )
        if due and (moment == 'during the recovery' or trip.recovery_from_ns is None):
            restarts.append((t_ns, json.loads(json.dumps(learner.state_document()))['trip']))
            return True
        return False

    restarted = run_learning_session(
        PARAMS, OVER_BLEED, max_sim_time=200.0, restart=restart
    ).learner
    assert len(restarts) == 1
    kept = restarts[0][1]
    assert kept is not None and kept['firing']['tau'] == OVERBLEED_TAU
    assert (kept['recovery_from_ns'] is not None) == (moment == 'during the recovery')
    assert [t.__dict__ for t in restarted.trials] == [t.__dict__ for t in reference.trials]
    first = next(t for t in restarted.trials if t.tau == OVERBLEED_TAU)
    assert first.stuck and first.recovered and restarted.finished


def test_a_state_document_without_the_trip_record_still_loads_and_a_broken_one_is_refused(
    tmp_path,
):
    config = OVER_BLEED
    stopped = run_learning_session(
        PARAMS, config, max_sim_time=200.0, stop=lambda learner: len(learner.trials) >= 1
    ).learner
    document = json.loads(json.dumps(stopped.state_document()))
    del document['trip']  # a file from before trips were kept
    assert len(OnlineLearner.from_document(document, PARAMS, config).trials) == 1
    document['trip'] = {
        'exit_sample': {'t_ns': 1, 'theta': 3.0},
        'firing': {},
        'recovery_from_ns': None,
    }
    state = tmp_path / 'learner.json'
    state.write_text(json.dumps(document))
    with pytest.raises(LearnerStateError, match='corrupt record of the trip in progress'):
        OnlineLearner.resume(state, PARAMS, config)


def test_a_corrupt_or_mismatched_state_file_is_refused_and_left_untouched(tmp_path):
    state = tmp_path / 'learner.json'
    state.write_text('{"format": "pendulum_ros/learner_state/1", "trials": [')
    with pytest.raises(LearnerStateError, match='corrupt learner state'):
        OnlineLearner.resume(state, PARAMS, SHORT)
    assert state.read_text().endswith('[')
    OnlineLearner(PARAMS, SHORT).save(state)
    with pytest.raises(LearnerStateError, match='another learner configuration'):
        OnlineLearner.resume(state, PARAMS, LearnerConfig(v_min=1.6, v_max=2.8, seed=4))
    with pytest.raises(LearnerStateError, match='other physical parameters'):
        OnlineLearner.resume(state, PARAMS.replace(max_torque=2.5), SHORT)
    with pytest.raises(LearnerStateError, match='cannot read'):
        OnlineLearner.resume(tmp_path / 'missing.json', PARAMS, SHORT)


@pytest.mark.parametrize(
    'speed, t1, tau', [(2.1, 0.62, 0.08), (3.0, 0.52, 0.18), (4.8, 0.18, 0.55), (3.0, 0.0, 0.3)]
)
def test_the_cost_estimated_from_the_sensor_is_within_half_a_percent_of_the_true_cost(
    speed, t1, tau
):
    outcome = evaluate_protocols(speed, t1, tau, PARAMS)
    theta, omega = boundary_state(speed, PARAMS)
    e0 = energy_error(theta, omega, PARAMS)
    e1 = energy_error(outcome.return_theta, outcome.return_omega, PARAMS)
    estimate = estimate_trial_cost(e0, e1, t1, tau, float(outcome.return_time), PARAMS)
    assert estimate == pytest.approx(float(outcome.cost), rel=5e-3)


def test_a_strategy_is_named_built_in_or_by_import_path():
    assert strategy_class('bisect') is BisectStrategy
    assert strategy_class('paper') is PaperStrategy
    learner = OnlineLearner(PARAMS, OVER_BLEED)
    assert type(learner.strategy) is OverBleedFirstStrategy
    assert learner.strategy.config is OVER_BLEED and learner.strategy.window is learner.window
    assert (learner.plan.t1, learner.plan.tau) == OVERBLEED  # its first proposal


def test_the_paper_strategy_builds_tau_up_from_zero_for_each_t1_of_its_grid():
    config = LearnerConfig(strategy='paper')
    strategy = PaperStrategy(PARAMS, config, CatchWindow(PARAMS, _region(), 0.05))
    state = BinState(2.0, 2.4)
    plan = strategy.propose(state, np.random.default_rng(0))
    assert (plan.t1, plan.tau) == (0.2, 0.0)
    assert strategy.T1_GRID == (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6)


def test_bad_learner_settings_are_refused_by_name():
    with pytest.raises(Exception, match="strategy 'greedy' is unknown"):
        LearnerConfig(strategy='greedy')
    with pytest.raises(Exception, match="strategy 'no_such_module:X': cannot import"):
        LearnerConfig(strategy='no_such_module:X')
    with pytest.raises(Exception, match="'learning_strategies:OVERBLEED'.* not a Strategy"):
        LearnerConfig(strategy='learning_strategies:OVERBLEED')
    with pytest.raises(Exception, match='v_min < v_max'):
        LearnerConfig(v_min=3.0, v_max=2.0)
    with pytest.raises(Exception, match="'seed' must be a finite number"):
        LearnerConfig(seed=math.nan)


def test_a_session_ends_at_the_first_catch_after_every_bin_is_done_or_gives_up(short_session):
    learner = short_session.learner
    upright = Measurement(0, math.pi, 0.0)
    in_view_too_fast = Measurement(0, math.pi + 0.29, 1.5)  # outside the feedback region
    assert SessionEnd().judge(learner, upright) is Ending.CAUGHT
    end = SessionEnd()
    assert end.judge(learner, in_view_too_fast) is None
    end.finished_at_trial -= MAX_TRIPS_AFTER_DONE  # as if that many trials went by since
    assert end.judge(learner, in_view_too_fast) is Ending.GIVEN_UP
    assert SessionEnd().judge(OnlineLearner(PARAMS, SHORT), upright) is None  # bins not done
