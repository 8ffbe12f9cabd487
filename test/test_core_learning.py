"""The online learner in one process: it learns, recovers, resumes, and refuses bad state."""

import json
import math

import numpy as np
import pytest

from pendulum_ros.core.controller import boundary_state
from pendulum_ros.core.dynamics import energy_error
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.learning import (
    BinState,
    BisectStrategy,
    CatchWindow,
    LearnerConfig,
    LearnerStateError,
    OnlineLearner,
    PaperStrategy,
    TrialPlan,
    estimate_trial_cost,
)
from pendulum_ros.core.learning_session import run_learning_session
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.simulator import simulate_from_boundary

PARAMS = PendulumParams()
SHORT = LearnerConfig(v_min=1.6, v_max=2.8, seed=3)


@pytest.fixture(scope="module")
def short_session():
    return run_learning_session(PARAMS, SHORT, max_sim_time=400.0)


def test_a_short_session_completes_with_a_table_that_catches_its_whole_range_both_ways(short_session):
    learner = short_session.learner
    assert learner.finished and learner.summary()["complete"]
    table = learner.minimal_table()
    assert table.coverage == (1.6, 2.8)
    missed = [
        round(direction * speed, 2)
        for speed in np.arange(1.6, 2.8 + 1e-9, 0.05)
        for direction in (1, -1)
        if not simulate_from_boundary(PARAMS, table, direction * speed, duration=5.0).caught
    ]
    assert missed == []


def test_every_bin_protocol_was_verified_at_both_edges_in_opposite_directions(short_session):
    verifies = [t for t in short_session.learner.trials if t.purpose == "verify"]
    for state in short_session.learner.bins:
        mine = [t for t in verifies if (t.v_low, t.v_high) == (state.v_low, state.v_high)]
        assert {int(math.copysign(1, t.boundary_speed)) for t in mine} == {1, -1}
        assert all(t.caught for t in mine)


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


class OverBleedFirst(BisectStrategy):
    """Proposes a burn far too long for its first trial, then behaves."""

    def propose(self, state, rng):
        if not any(t.tau == 0.8 for t in state.trials):
            return TrialPlan(state.v_low, state.v_high, 0.5 * (state.v_low + state.v_high), 0.1, 0.8, "search")
        return super().propose(state, rng)


def test_an_over_bleeding_trial_is_detected_recovered_and_learning_goes_on():
    config = LearnerConfig(v_min=2.0, v_max=2.4, seed=1)
    learner = OnlineLearner(PARAMS, config, strategy=OverBleedFirst(PARAMS, config, CatchWindow(PARAMS, _region(), config.energy_margin)))
    result = run_learning_session(PARAMS, config, max_sim_time=200.0, learner=learner)
    first = next(t for t in result.learner.trials if t.tau == 0.8)
    assert first.stuck and first.recovered and not first.caught
    # The pendulum really had been stuck: with that burn the batch model never sees it again.
    assert not evaluate_protocols(first.boundary_speed, first.t1, first.tau, PARAMS, horizon=6.0).returned
    later = [t for t in result.learner.trials if t.index > first.index and t.purpose != "free"]
    assert later and result.learner.finished and result.learner.summary()["recovered"] == 1


def _region():
    from pendulum_ros.core.feedback import FeedbackRegion

    return FeedbackRegion.for_params(PARAMS)


def test_a_killed_learner_resumes_from_its_file_without_repeating_a_stored_trial(tmp_path):
    state = tmp_path / "learner.json"
    config = LearnerConfig(v_min=1.6, v_max=2.8, seed=5)
    first = run_learning_session(PARAMS, config, state_path=state, stop=lambda l: len(l.trials) >= 6).learner
    stored = json.loads(state.read_text())["trials"]
    assert len(stored) == 6
    resumed = OnlineLearner.resume(state, PARAMS, config)
    # It plans exactly what the original would have planned next ...
    assert resumed.plan == first.plan and resumed.table == first.table
    assert [b.protocol for b in resumed.bins] == [b.protocol for b in first.bins]
    # ... and, continuing, keeps the stored trials and finishes.
    finished = run_learning_session(PARAMS, config, learner=resumed, state_path=state, max_sim_time=400.0).learner
    assert [t.__dict__ for t in finished.trials[:6]] == stored
    assert finished.finished and finished.summary()["complete"]
    assert len(json.loads(state.read_text())["trials"]) == len(finished.trials)


def test_a_corrupt_or_mismatched_state_file_is_refused_and_left_untouched(tmp_path):
    state = tmp_path / "learner.json"
    state.write_text('{"format": "pendulum_ros/learner_state/1", "trials": [')
    with pytest.raises(LearnerStateError, match="corrupt learner state"):
        OnlineLearner.resume(state, PARAMS, SHORT)
    assert state.read_text().endswith("[")
    OnlineLearner(PARAMS, SHORT).save(state)
    with pytest.raises(LearnerStateError, match="another learner configuration"):
        OnlineLearner.resume(state, PARAMS, LearnerConfig(v_min=1.6, v_max=2.8, seed=4))
    with pytest.raises(LearnerStateError, match="other physical parameters"):
        OnlineLearner.resume(state, PARAMS.replace(max_torque=2.5), SHORT)
    with pytest.raises(LearnerStateError, match="cannot read"):
        OnlineLearner.resume(tmp_path / "missing.json", PARAMS, SHORT)


@pytest.mark.parametrize("speed, t1, tau", [(2.1, 0.62, 0.08), (3.0, 0.52, 0.18), (4.8, 0.18, 0.55), (3.0, 0.0, 0.3)])
def test_the_cost_estimated_from_the_sensor_is_within_half_a_percent_of_the_true_cost(speed, t1, tau):
    outcome = evaluate_protocols(speed, t1, tau, PARAMS)
    theta, omega = boundary_state(speed, PARAMS)
    e0 = energy_error(theta, omega, PARAMS)
    e1 = energy_error(outcome.return_theta, outcome.return_omega, PARAMS)
    estimate = estimate_trial_cost(e0, e1, t1, tau, float(outcome.return_time), PARAMS)
    assert estimate == pytest.approx(float(outcome.cost), rel=5e-3)


def test_the_paper_strategy_builds_tau_up_from_zero_for_each_t1_of_its_grid():
    config = LearnerConfig(strategy="paper")
    strategy = PaperStrategy(PARAMS, config, CatchWindow(PARAMS, _region(), 0.05))
    state = BinState(2.0, 2.4)
    plan = strategy.propose(state, np.random.default_rng(0))
    assert (plan.t1, plan.tau) == (0.2, 0.0)
    assert strategy.T1_GRID == (0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6)


def test_bad_learner_settings_are_refused_by_name():
    with pytest.raises(Exception, match="strategy 'greedy' is unknown"):
        LearnerConfig(strategy="greedy")
    with pytest.raises(Exception, match="v_min < v_max"):
        LearnerConfig(v_min=3.0, v_max=2.0)
    with pytest.raises(Exception, match="'seed' must be a finite number"):
        LearnerConfig(seed=math.nan)
