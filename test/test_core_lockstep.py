"""The plant's ROS-free lockstep ledger and stepping (pendulum_ros.core.lockstep / .plant)."""
import math

import pytest

from pendulum_ros.core.lockstep import CommandBook, tick_at_or_after
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.plant import Kick, Plant, kick_schedule

PARAMS = PendulumParams()
MS = 1_000_000  # ns


def test_a_wake_up_is_due_at_the_first_tick_at_or_after_it():
    assert tick_at_or_after(5 * MS, MS) == 5 * MS
    assert tick_at_or_after(5 * MS + 1, MS) == 6 * MS
    book = CommandBook(['feedback', 'feedforward'], PARAMS)
    book.receive('feedforward', 3 * MS, 0.0, 420 * MS + 17)
    assert book.due_wakeups(421 * MS) == ['feedforward']
    assert book.due_wakeups(420 * MS) == []
    assert book.next_wake_tick_ns() == 421 * MS


def test_only_an_answer_after_the_mark_and_stamped_for_the_tick_counts():
    book = CommandBook(['feedback', 'feedforward'], PARAMS)
    book.receive('feedback', 0, 0.0, None)
    mark = book.mark()
    assert book.waiting_for(['feedback', 'feedforward'], mark, 7 * MS) == ['feedback', 'feedforward']
    book.receive('feedback', 6 * MS, 1.0, None)  # an answer for an earlier tick
    assert book.waiting_for(['feedback'], mark, 7 * MS) == ['feedback']
    book.receive('feedback', 7 * MS, 2.0, None)
    assert book.waiting_for(['feedback', 'feedforward'], mark, 7 * MS) == ['feedforward']


def test_an_older_answer_never_replaces_a_newer_command():
    book = CommandBook(['feedforward'], PARAMS)
    book.receive('feedforward', 10 * MS, -3.0, None)
    book.receive('feedforward', 9 * MS, 0.0, None)
    assert book.torque() == -3.0


def test_the_sum_is_saturated_and_a_stale_source_is_zeroed_until_it_speaks_again():
    book = CommandBook(['feedback', 'feedforward'], PARAMS)
    assert book.receive('feedback', 0, 2.5, None) == 'ready'
    book.receive('feedforward', 0, 3.0, 5 * MS)
    assert book.torque() == PARAMS.max_torque
    book.mark_stale('feedforward')
    assert book.torque() == 2.5 and book.live() == ['feedback'] and book.due_wakeups(5 * MS) == []
    assert book.receive('feedforward', 9 * MS, 0.0, None) == 'revived'
    assert book.live() == ['feedback', 'feedforward']


def test_sources_must_be_distinct():
    with pytest.raises(ValueError):
        CommandBook(['feedback', 'feedback'], PARAMS)


def test_plant_applies_kicks_at_their_rounded_up_tick_and_senses_only_in_view():
    plant = Plant(PARAMS, (math.pi, 0.0), [Kick(0.0015, 1.0), Kick(0.0015, 0.5)])
    assert kick_schedule([Kick(0.0015, 1.0)], PARAMS.control_period_ns) == {2: 1.0}
    for _ in range(2):
        kick, measurement = plant.begin_tick()
        assert kick == 0.0 and measurement is not None
        plant.advance(0.0)
    kick, measurement = plant.begin_tick()
    assert kick == 1.5 and measurement.omega == plant.omega and measurement.t_ns == 2 * MS
    hanging = Plant(PARAMS, (0.0, 0.0))
    assert hanging.begin_tick()[1] is None
