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
The messages the nodes exchange, written and read back without DDS.

Commands (JointTrajectory), sensor samples (JointState) and the graph's events
(DiagnosticArray): each reader returns what its writer was given, and refuses or
drops what is malformed.
"""

from dataclasses import asdict
import math

from pendulum_ros.core.controller import Firing
from pendulum_ros.core.learning import Trial
from pendulum_ros.core.sensing import Measurement
from pendulum_ros.nodes.events import (
    firing_event,
    read_firing_event,
    read_trial_event,
    status_array,
    trial_event,
)
from pendulum_ros.nodes.messages import (
    AWAIT_NEAR_EDGE,
    DELIVERED_PREFIX,
    make_command,
    ns_to_time,
    read_await_policy,
    read_command,
    read_delivered_ns,
    read_next_effort,
    read_sample,
    sample_message,
    time_to_ns,
)
import pytest
from sensor_msgs.msg import JointState


def test_time_conversions_round_trip_whole_and_fractional_seconds():
    for t_ns in (0, 999_999_999, 1_000_000_000, 1_234_567_890_123):
        stamp = ns_to_time(t_ns)
        assert 0 <= stamp.nanosec < 1_000_000_000 and time_to_ns(stamp) == t_ns


def test_a_late_sample_says_the_tick_it_was_delivered_at_and_an_on_time_one_nothing():
    late = sample_message(Measurement(436_000_000, 3.2, -1.5), 10**18, tick_ns=456_000_000)
    assert read_sample(late) == Measurement(10**18 + 436_000_000, 3.2, -1.5)
    assert read_delivered_ns(late) == 10**18 + 456_000_000
    on_time = sample_message(Measurement(456_000_000, 3.2, -1.5), tick_ns=456_000_000)
    assert on_time.header.frame_id == '' and read_delivered_ns(on_time) is None
    assert read_delivered_ns(sample_message(Measurement(5, 0.0, 0.0))) is None  # realtime


@pytest.mark.parametrize(
    'frame', [f'{DELIVERED_PREFIX}12x', f'{DELIVERED_PREFIX}-5', f'{DELIVERED_PREFIX}4']
)
def test_a_delivery_tick_that_is_malformed_or_before_the_stamp_is_not_believed(frame):
    message = sample_message(Measurement(5, 0.0, 0.0))
    message.header.frame_id = frame
    assert read_delivered_ns(message) is None and read_sample(message) is not None


def test_a_command_with_a_next_switch_reads_back_as_written():
    message = make_command(2_500_000_000, -3.0, 2_700_000_001, 0.0, near_edge_only=True)
    assert read_command(message) == (2_500_000_000, -3.0, 2_700_000_001)
    assert read_next_effort(message) == 0.0
    assert read_await_policy(message) and message.header.frame_id == AWAIT_NEAR_EDGE


def test_a_plain_command_has_no_next_switch_and_the_default_waiting_rule():
    message = make_command(1_000_000, 1.25)
    assert read_command(message) == (1_000_000, 1.25, None)
    assert read_next_effort(message) is None and not read_await_policy(message)


def test_a_malformed_or_non_finite_command_is_refused_with_its_reason():
    empty = make_command(0, 0.0)
    empty.points = []
    with pytest.raises(ValueError, match='1 or 2 points'):
        read_command(empty)
    with pytest.raises(ValueError, match='non-finite'):
        read_command(make_command(0, math.nan))
    assert read_next_effort(make_command(0, 0.0, 5, math.inf)) is None


def test_a_sample_is_read_and_a_malformed_one_dropped():
    good = JointState(position=[3.0], velocity=[-0.5])
    good.header.stamp = ns_to_time(7_000_000)
    sample = read_sample(good)
    assert (sample.t_ns, sample.theta, sample.omega) == (7_000_000, 3.0, -0.5)
    assert read_sample(JointState(position=[3.0], velocity=[])) is None
    assert read_sample(JointState(position=[math.nan], velocity=[0.0])) is None


FIRING = Firing(
    protocol_index=3,
    protocol_name='U3',
    boundary_speed=2.718281828,
    direction=-1,
    crossing_time_ns=1_000_000_123,
    t1=0.43,
    tau=0.17,
    burn_start_ns=1_430_000_123,
    burn_end_ns=1_600_000_123,
    torque=3.0,
)


def test_a_firing_event_reads_back_as_the_same_firing_bit_for_bit():
    event = firing_event(FIRING, 'fired', 999_000_000)
    assert read_firing_event(event) == (999_000_000, FIRING)
    assert event.status[0].name == 'pendulum/feedforward'
    assert 'U3 at' in event.status[0].message and 'burn +3 N m' in event.status[0].message


def test_a_firing_of_no_protocol_reads_back_and_other_events_are_not_firings():
    nothing = Firing(None, '', 7.0, 1, 5, 0.0, 0.0, 5, 5, 0.0)
    assert read_firing_event(firing_event(nothing, 'fired', 4)) == (4, nothing)
    table = status_array(0, 'feedforward', b'\x00', 'table accepted', {'event': 'table_accepted'})
    assert read_firing_event(table) is None and read_trial_event(table) is None


def test_a_trial_event_carries_every_trial_field_and_the_coverage():
    trial = Trial(
        index=4,
        purpose='search',
        v_low=2.0,
        v_high=2.4,
        boundary_speed=-2.2,
        target_speed=2.2,
        t1=0.35,
        tau=0.1,
        crossing_time=12.5,
        energy_out=9.1,
        energy_back=9.9,
        return_time=14.25,
        caught=True,
    )
    event = trial_event(trial, 3, 12)
    values = {kv.key: kv.value for kv in event.status[0].values}
    assert (values['bins_covered'], values['bins']) == ('3', '12')
    assert read_trial_event(event) == asdict(trial)
    assert (
        read_trial_event(event)['index'] == 4 and time_to_ns(event.header.stamp) == 14_250_000_000
    )
    assert read_firing_event(event) is None
