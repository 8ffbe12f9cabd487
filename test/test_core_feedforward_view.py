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
The feedforward burn as the feedback learns it from the trigger's answers (core.feedforward_view).

* the plan an answer carries gives, at every tick from its stamp on, the torque of the
  trigger's firing, and the passage estimator carries the same bits with it as with the
  firing itself (what the in-process session passes);
* the lockstep rule: the answer to the previous sample is awaited whenever the plant
  awaited it, a wake-up's answer stamped alike does not stand in for it, and an answer to
  the next sample that came first does not replace it;
* the answer travels in the command message, read back whole;
* over a whole noisy learning session (the graph test's), a follower estimator fed only
  the trigger's answers by these rules gives the feedback the reference's state at
  every sample.
"""

import math

from pendulum_ros.core.controller import FeedforwardTrigger, Firing
from pendulum_ros.core.estimator import EstimatorSettings, PassageEstimator
from pendulum_ros.core.feedforward_view import (
    declares_near_edge_only,
    FeedforwardPlan,
    FeedforwardView,
    plan_of,
)
from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning import session
from pendulum_ros.core.lockstep import SYNC_EVERY
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import ProtocolTable
from pendulum_ros.core.sensing import Measurement
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.nodes.messages import (
    make_command,
    read_answers_sample,
    read_await_policy,
    read_command,
    read_next_effort,
    read_plan,
)
import pytest

PARAMS = PendulumParams()
MS = 1_000_000  # ns
IN_VIEW = Measurement(1001 * MS, math.pi + 0.01, 0.1)  # mid-window, slow: not near the edge


def firing(start_ns: int, end_ns: int, torque: float = -3.0) -> Firing:
    return Firing(
        protocol_index=1,
        protocol_name='U1',
        boundary_speed=2.5,
        direction=1,
        crossing_time_ns=start_ns - 100 * MS,
        t1=0.1,
        tau=(end_ns - start_ns) * 1e-9,
        burn_start_ns=start_ns,
        burn_end_ns=end_ns,
        torque=torque,
    )


def trigger_holding(f: Firing | None) -> FeedforwardTrigger:
    trigger = FeedforwardTrigger(PARAMS, ProtocolTable([]))
    trigger.firing = f
    return trigger


@pytest.mark.parametrize(
    'stamp_ms', [100, 300, 399, 400, 500, 649, 650, 900]
)  # before, at, during, at the end of and after a burn
@pytest.mark.parametrize('end_ms', [650, 400])  # a burn, and one that does not burn
def test_an_answers_plan_holds_the_firings_torque_at_every_tick_from_its_stamp(stamp_ms, end_ms):
    trigger = trigger_holding(firing(400 * MS + 17, end_ms * MS + 17))
    plan = plan_of(trigger, stamp_ms * MS)
    burn = plan.burn()
    for t_ns in range(stamp_ms * MS, 1000 * MS, MS):
        in_force = burn is not None and burn.burn_start_ns <= t_ns < burn.burn_end_ns
        assert (burn.torque if in_force else 0.0) == trigger.torque_at(t_ns)
        assert plan.torque_at(t_ns) == trigger.torque_at(t_ns)
    assert plan.holds_at(stamp_ms * MS) == trigger.holds_action_at(stamp_ms * MS)


def test_no_firing_is_no_burn():
    plan = plan_of(trigger_holding(None), 5 * MS)
    assert plan == FeedforwardPlan(5 * MS, 0.0) and plan.burn() is None


def test_the_estimator_carries_the_same_bits_with_the_answers_burn_as_with_the_firing():
    settings = EstimatorSettings(estimator='passage', noise_angle=0.01, noise_rate=0.1)
    f = firing(1005 * MS + 5, 1100 * MS + 5, 3.0)  # starts within the 20 ms between samples
    last = Measurement(1000 * MS, math.pi + 0.2, 2.0)
    nxt = Measurement(1020 * MS, math.pi + 0.24, 2.1)
    estimates = []
    for burn in (f, plan_of(trigger_holding(f), last.t_ns).burn(), None):
        estimator = PassageEstimator(PARAMS, settings)
        estimator.update(last)
        estimates.append(estimator.update(nxt, burn))
    by_firing, by_answer, without = estimates
    assert by_firing == by_answer and by_firing.samples == 2  # carried, not restarted
    assert by_firing.omega != without.omega  # the burn is part of the model


def test_the_answer_to_the_previous_sample_is_awaited_not_a_wake_ups_nor_the_next_ones():
    view = FeedforwardView(PARAMS)
    k, s = Measurement(500 * MS, math.pi + 0.5, 2.0), Measurement(501 * MS, math.pi + 0.502, 2.0)
    assert view.owed(k, k.t_ns) and not view.knows(k, k.t_ns)  # answers every sample
    # A wake-up (a burn timer) answered at the same tick, before the sample's answer.
    view.receive(FeedforwardPlan(k.t_ns, -3.0, ((520 * MS, 0.0),)), False, False)
    assert not view.knows(k, k.t_ns)
    f = FeedforwardPlan(k.t_ns, 0.0, ((700 * MS, 3.0), (800 * MS, 0.0)))
    view.receive(FeedforwardPlan(s.t_ns, 0.0), True, False)  # the next sample's came first
    assert not view.knows(k, k.t_ns)
    view.receive(f, True, False)
    assert view.knows(k, k.t_ns) and view.burn_since(k) == f.burn()
    assert view.burn_since(s) is None and view.burn_since(None) is None


def test_a_near_edge_only_trigger_is_awaited_where_the_plant_awaits_it():
    view = FeedforwardView(PARAMS)
    view.receive(FeedforwardPlan(0, 0.0), True, True)  # its answer to sample 0: nothing held
    assert not view.owed(IN_VIEW, IN_VIEW.t_ns) and view.knows(IN_VIEW, IN_VIEW.t_ns)
    sync = Measurement(SYNC_EVERY * MS, IN_VIEW.theta, IN_VIEW.omega)
    assert view.owed(sync, sync.t_ns) and not view.knows(sync, sync.t_ns)
    edge = Measurement(IN_VIEW.t_ns, math.pi + PARAMS.visible_half_width - 0.001, 2.0)
    assert view.owed(edge, edge.t_ns)
    # While the last answer holds a switch to come, every sample is awaited.
    view.receive(FeedforwardPlan(1000 * MS, 0.0, ((1100 * MS, 3.0), (1200 * MS, 0.0))), True, True)
    assert view.owed(IN_VIEW, IN_VIEW.t_ns)
    assert not view.owed(Measurement(1300 * MS, math.pi, 0.0), 1300 * MS)  # all past by then


def test_a_silent_trigger_is_not_waited_for_until_it_answers_again():
    view = FeedforwardView(PARAMS)
    view.silent = True
    assert view.knows(IN_VIEW, IN_VIEW.t_ns)
    view.receive(FeedforwardPlan(0, 0.0), True, False)
    assert not view.silent and not view.knows(IN_VIEW, IN_VIEW.t_ns)


def test_the_whole_plan_travels_in_the_command_message():
    plan = FeedforwardPlan(2 * MS, 0.0, ((420 * MS + 17, -3.0), (540 * MS + 17, 0.0)))
    message = make_command(
        plan.stamp_ns, 0.0, *plan.switches[0], then=plan.switches[1], answers_sample=True
    )
    assert read_plan(message) == plan and read_answers_sample(message)
    assert read_command(message) == (2 * MS, 0.0, 420 * MS + 17)  # what the plant reads
    assert read_next_effort(message) == -3.0 and not read_await_policy(message)
    both = make_command(0, 0.0, near_edge_only=True, answers_sample=True)
    assert read_await_policy(both) and read_answers_sample(both)
    assert not read_answers_sample(make_command(0, 0.0, near_edge_only=True))


class FollowedTrigger(FeedforwardTrigger):
    """The session's trigger, with a follower estimator fed only its answers to samples."""

    def __init__(self, params, table, settings=None, region=None):
        super().__init__(params, table, settings, region)
        self.view = FeedforwardView(params)
        self.follower = PassageEstimator(params, self.settings, region)
        self.previous = None
        self.samples = self.carried_burns = 0

    def on_sample(self, measurement, now_ns=None):
        outcome = super().on_sample(measurement, now_ns)
        burn = self.view.burn_since(self.previous)
        self.follower.update(measurement, burn, now_ns)
        assert self.follower.feedback_state(measurement) == self.estimator.feedback_state(
            measurement
        ), measurement
        if burn is not None and burn.burn_start_ns < measurement.t_ns:
            self.carried_burns += 1  # a burn was in force across the gap
        self.samples += 1
        self.view.receive(plan_of(self, measurement.t_ns), True, False)
        self.previous = measurement
        return outcome


def test_over_a_noisy_learning_session_the_follower_gives_the_feedback_the_reference_state(
    monkeypatch,
):
    world = Uncertainty(seed=1, sensor_noise_angle=0.01, sensor_noise_rate=0.1)
    settings = EstimatorSettings.believing(world, estimator='passage', feedback_filter=True)
    made = []

    def followed(*args, **kwargs):
        made.append(FollowedTrigger(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(session, 'FeedforwardTrigger', followed)
    config = LearnerConfig.for_true_plant(v_min=2.4, v_max=2.8, seed=1)
    result = session.run_learning_session(
        PARAMS, config, max_sim_time=600.0, uncertainty=world, settings=settings
    )
    assert result.learner.summary()['complete']
    (trigger,) = made
    assert trigger.samples > 5000 and trigger.carried_burns > 0


@pytest.mark.parametrize(
    'settings',
    [
        None,
        EstimatorSettings(),
        EstimatorSettings(feedback_predict=True),
        EstimatorSettings(estimator='passage'),
        EstimatorSettings(estimator='passage', noise_angle=0.01, noise_rate=0.1),
        EstimatorSettings(estimator='passage', noise_rate=0.1, feedback_predict=True),
    ],
    ids=['default', 'last_sample', 'predict', 'noiseless passage', 'passage', 'rate only'],
)
def test_the_follower_expects_the_waiting_rule_the_trigger_declares(settings):
    # What the trigger's estimator makes of the settings (None or an estimate that is the
    # sample: it fires only on the raw sample's edge), against the follower's expectation.
    estimator = FeedforwardTrigger(PARAMS, ProtocolTable(()), settings).estimator
    assert declares_near_edge_only(settings) == (estimator is None or estimator.exact)
    assert FeedforwardView(PARAMS, declares_near_edge_only(settings)).near_edge_only == (
        estimator is None or estimator.exact
    )
