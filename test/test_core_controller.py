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

"""Algorithm 1 as state machines: when the trigger fires, what it burns, what cancels it."""

import math

from pendulum_ros.core.controller import (
    boundary_state,
    FeedforwardTrigger,
    Firing,
    HybridController,
    Mode,
)
from pendulum_ros.core.dynamics import rk4_step
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import make_table
from pendulum_ros.core.sensing import Measurement, observe
import pytest

PARAMS = PendulumParams()
TABLE = make_table([(0.0, 1.8, 0.0, 0.0), (1.8, 4.0, 0.43, 0.17)])


@pytest.mark.parametrize('speed', [3.0, -3.0])
def test_the_last_visible_sample_fires_the_protocol_for_its_speed_against_the_motion(speed):
    trigger = FeedforwardTrigger(PARAMS, TABLE)
    theta, omega = boundary_state(speed, PARAMS)
    outcome = trigger.on_sample(Measurement(7_000_000, theta, omega))
    firing = outcome.fired
    assert firing.protocol_name == 'U1' and firing.protocol_index == 1
    assert firing.boundary_speed == pytest.approx(3.0) and firing.direction == int(
        math.copysign(1, speed)
    )
    assert firing.torque == -math.copysign(3.0, speed)
    assert 7_000_000 <= firing.crossing_time_ns <= 7_000_010
    assert firing.burn_start_ns == firing.crossing_time_ns + 430_000_000
    assert firing.burn_end_ns == firing.burn_start_ns + 170_000_000


def test_the_burn_torque_is_on_exactly_over_its_half_open_interval():
    trigger = FeedforwardTrigger(PARAMS, TABLE)
    firing = trigger.on_sample(Measurement(0, *boundary_state(3.0, PARAMS))).fired
    assert trigger.torque_at(firing.burn_start_ns - 1) == 0.0
    assert trigger.torque_at(firing.burn_start_ns) == -3.0
    assert trigger.torque_at(firing.burn_end_ns - 1) == -3.0
    assert trigger.torque_at(firing.burn_end_ns) == 0.0
    assert trigger.next_switch_ns(0) == firing.burn_start_ns
    assert trigger.next_switch_ns(firing.burn_start_ns) == firing.burn_end_ns
    assert trigger.next_switch_ns(firing.burn_end_ns) is None


def test_samples_that_do_not_leave_the_window_fire_nothing_and_a_visible_sample_cancels_a_firing():
    trigger = FeedforwardTrigger(PARAMS, TABLE)
    assert trigger.on_sample(Measurement(0, math.pi, 2.0)).fired is None
    firing = trigger.on_sample(Measurement(0, *boundary_state(3.0, PARAMS))).fired
    outcome = trigger.on_sample(Measurement(10, math.pi - 0.29, 1.0))
    assert outcome.cancelled == firing and outcome.fired is None
    assert trigger.torque_at(firing.burn_start_ns) == 0.0


def test_an_uncovered_speed_fires_an_event_but_no_burn():
    trigger = FeedforwardTrigger(PARAMS, TABLE)
    firing = trigger.on_sample(Measurement(0, *boundary_state(5.0, PARAMS))).fired
    assert firing.protocol_index is None and not firing.burns
    assert trigger.next_switch_ns(0) is None


def test_a_new_table_applies_from_the_next_crossing_never_to_the_burn_in_progress():
    trigger = FeedforwardTrigger(PARAMS, TABLE)
    firing = trigger.on_sample(Measurement(0, *boundary_state(3.0, PARAMS))).fired
    trigger.set_table(make_table([(0.0, 10.0, 0.0, 0.0)]))
    assert trigger.firing == firing and trigger.torque_at(firing.burn_start_ns + 1) == -3.0
    later = trigger.on_sample(Measurement(2_000_000_000, *boundary_state(3.0, PARAMS))).fired
    assert later.protocol_name == 'U0' and not later.burns


def test_the_hybrid_controller_walks_through_the_modes_of_algorithm_1():
    controller = HybridController(PARAMS, TABLE)
    theta, omega = math.pi, 2.8  # kicked upright: visible, outside the feedback region
    modes, dt_ns = [], PARAMS.control_period_ns
    for k in range(3000):
        output = controller.update(k * dt_ns, observe(k * dt_ns, theta, omega, PARAMS))
        modes.append(output.mode)
        theta, omega = rk4_step(theta, omega, output.torque, PARAMS)
    order = [m for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]]
    assert order == [
        Mode.COAST_IN_VIEW,
        Mode.FEEDFORWARD_WAIT,
        Mode.FEEDFORWARD_BURN,
        Mode.COAST_OUT_OF_VIEW,
        Mode.FEEDBACK,
    ]


def test_the_feedback_command_is_held_between_samples_like_the_plant_holds_it():
    controller = HybridController(PARAMS, TABLE)
    controller.update(0, Measurement(0, math.pi + 0.001, 0.0))
    held = controller.feedback_command
    assert held == pytest.approx(-1.0)
    assert controller.update(1_000_000, None).torque == pytest.approx(held)


def test_a_firing_names_the_switches_still_ahead_and_none_without_a_burn():
    firing = Firing(2, 'U2', 2.0, 1, 1_000, 0.1, 0.2, 5_000, 9_000, 3.0)
    assert firing.switches_after(1_000) == [5_000, 9_000]
    assert firing.switches_after(5_000) == [9_000]  # at a switch: only the later one
    assert firing.switches_after(9_000) == []
    coast = Firing(0, 'U0', 0.5, -1, 1_000, 0.0, 0.0, 1_000, 1_000, 0.0)
    assert not coast.burns and coast.switches_after(0) == []
