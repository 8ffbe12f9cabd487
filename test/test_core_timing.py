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
The realtime plant's timing record (core.timing), on hand-made tick and answer times.

Every expected figure is worked out by hand from the times fed in.
"""

from pendulum_ros.core.timing import RealtimeStats, spread
import pytest

DT_NS = 1_000_000  # 1 ms ticks


def test_spread_of_known_values():
    figures = spread(list(range(1, 101)), with_std=True)  # 1..100 us
    assert figures['median'] == 50.5
    assert figures['max'] == 100.0
    assert figures['p99'] == pytest.approx(99.01)  # numpy's linear interpolation
    assert figures['std'] == pytest.approx(28.866070, rel=1e-6)  # sqrt((100**2 - 1) / 12)
    assert set(spread([3.0])) == {'median', 'p99', 'max'}


def test_spread_refuses_an_empty_sequence():
    with pytest.raises(ValueError, match='non-empty'):
        spread([])


def test_tick_lateness_and_step_period_from_the_wall_times_of_the_ticks():
    stats = RealtimeStats(DT_NS)
    late_us = [0, 10, 0, 250, 20]  # how late each tick ran behind its due time
    for k, late in enumerate(late_us):
        stats.tick_ran(k * DT_NS + late * 1000)
    summary = stats.summary()
    assert summary['tick_lateness_us'] == {
        'median': 10.0,
        'p99': pytest.approx(240.8),
        'max': 250.0,
    }
    periods = [1010.0, 990.0, 1250.0, 770.0]  # differences of the wall times, us
    assert summary['step_period_us']['median'] == 1000.0
    assert summary['step_period_us']['max'] == 1250.0
    assert summary['step_period_us']['std'] == pytest.approx(
        (sum((p - 1005.0) ** 2 for p in periods) / 4) ** 0.5
    )


def test_no_spreads_before_three_ticks():
    stats = RealtimeStats(DT_NS)
    stats.tick_ran(0)
    stats.tick_ran(DT_NS)
    assert stats.summary() == {'switches': []}


def test_an_announced_switch_is_measured_against_the_reference_tick_and_its_answer_arrival():
    stats = RealtimeStats(DT_NS)
    origin = 5_000_000_000  # ROS time of tick 0
    intended = origin + 420_300_000  # a burn onset between two ticks
    # Tick 421 (the first at or after the onset) ran 80 us late and applied it as announced.
    stats.tick_ran(421 * DT_NS + 80_000)
    stats.switches_applied(origin + 421 * DT_NS, [('feedforward', intended, -3.0)], origin)
    # The node's own answer at the switch arrives 150 us after the intended time.
    stats.answer_arrived('feedforward', intended, intended + 150_000, None, -3.0)
    (entry,) = stats.summary()['switches']
    assert entry['kind'] == 'onset' and entry['via'] == 'announced'
    assert entry['quantisation_us'] == pytest.approx(700.0)  # 420.3 ms -> tick at 421 ms
    assert entry['applied_tick_delay'] == 0
    assert entry['applied_error_us'] == pytest.approx(80.0)
    assert entry['arrival_error_us'] == pytest.approx(150.0)


def test_an_answer_that_came_before_its_tick_is_recorded_at_that_tick_as_applied_via_answer():
    stats = RealtimeStats(DT_NS)
    intended = 200 * DT_NS  # a burn end exactly on tick 200
    stats.answer_arrived('feedforward', intended, intended - 30_000, intended, 0.0)
    assert stats.summary()['switches'] == []  # nothing applied yet
    stats.tick_ran(202 * DT_NS + 5_000)  # the loop fell behind: tick 202 applies it
    stats.switches_applied(202 * DT_NS, [], 0)
    (entry,) = stats.summary()['switches']
    assert (entry['kind'], entry['via']) == ('end', 'answer')
    assert entry['applied_tick_delay'] == 2
    assert entry['applied_error_us'] == pytest.approx(2005.0)
    assert entry['arrival_error_us'] == pytest.approx(-30.0)
    stats.switches_applied(203 * DT_NS, [], 0)  # recorded once, not at every later tick
    assert len(stats.summary()['switches']) == 1


def test_an_answer_stamped_before_the_announced_switch_is_not_a_switch():
    stats = RealtimeStats(DT_NS)
    stats.answer_arrived('feedback', 10 * DT_NS, 10 * DT_NS, 50 * DT_NS, 1.0)
    stats.tick_ran(11 * DT_NS)
    stats.switches_applied(11 * DT_NS, [], 0)
    assert stats.summary()['switches'] == []


def test_a_period_that_is_not_positive_is_refused():
    with pytest.raises(ValueError, match='positive'):
        RealtimeStats(0)
