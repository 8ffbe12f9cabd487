"""The plant's ROS-free lockstep ledger and stepping (pendulum_ros.core.lockstep / .plant)."""
import math

import pytest

import numpy as np

from pendulum_ros.core.dynamics import rk4_step
from pendulum_ros.core.lockstep import SYNC_EVERY, CommandBook, may_leave_window, tick_at_or_after
from pendulum_ros.core.sensing import is_visible, predicted_exit_time_ns, Measurement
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


def test_the_one_step_reach_test_covers_every_torque_and_the_trigger():
    """Whenever one RK4 step (any |u| <= u_max) leaves the window, or the trigger
    would fire, the conservative reach test says the pendulum may leave."""
    rng = np.random.default_rng(4)
    w = PARAMS.visible_half_width
    theta = math.pi + rng.uniform(-w, w, 20000)
    theta[:2000] = math.pi + np.copysign(w, rng.uniform(-1, 1, 2000)) - rng.uniform(0, 1e-3, 2000) * np.sign(rng.uniform(-1, 1, 2000))
    omega = rng.uniform(-8, 8, 20000)
    for torque in (-PARAMS.max_torque, 0.0, PARAMS.max_torque):
        nxt, _ = rk4_step(theta, omega, torque, PARAMS)
        leaves = ~is_visible(nxt, PARAMS) & is_visible(theta, PARAMS)
        for k in np.nonzero(leaves)[0]:
            assert may_leave_window(float(theta[k]), float(omega[k]), PARAMS)
    for k in range(20000):
        if not is_visible(theta[k], PARAMS):
            continue
        if predicted_exit_time_ns(Measurement(0, float(theta[k] % (2 * math.pi)), float(omega[k])), PARAMS) is not None:
            assert may_leave_window(float(theta[k]), float(omega[k]), PARAMS)
    assert not may_leave_window(math.pi, 0.0, PARAMS)  # at rest upright it cannot
    assert not may_leave_window(math.pi + 0.29, 3.0, PARAMS)  # 10 mrad from the edge at 3 rad/s: not in one step
    assert may_leave_window(math.pi + 0.298, 3.0, PARAMS)


def test_a_near_edge_source_is_awaited_only_near_the_edge_or_while_it_holds_something():
    book = CommandBook(['feedback', 'feedforward', 'learner'], PARAMS)
    for source in book.sources:
        book.receive(source, 0, 0.0, None, near_edge_only=(source == 'feedforward'))
    # upright, nothing held: the near-edge source is skipped, the others (default) awaited
    assert book.awaited_on_sample(math.pi, 0.0) == ['feedback', 'learner']
    assert book.awaited_on_sample(math.pi + 0.2999, 1.0) == ['feedback', 'feedforward', 'learner']
    book.receive('feedforward', MS, 0.0, 400 * MS, near_edge_only=True)  # a pending wake-up: awaited
    assert 'feedforward' in book.awaited_on_sample(math.pi, 0.0)
    book.receive('feedforward', 2 * MS, -3.0, None, near_edge_only=True)  # a held burn: awaited
    assert 'feedforward' in book.awaited_on_sample(math.pi, 0.0)
    book.receive('feedforward', 3 * MS, 0.0, None, near_edge_only=True)
    book.mark_stale('learner')
    assert book.awaited_on_sample(math.pi, 0.0) == ['feedback']
    # ...but at least every SYNC_EVERY samples, so its backlog stays bounded
    waits = [('feedforward' in book.awaited_on_sample(math.pi, 0.0)) for _ in range(3 * SYNC_EVERY)]
    assert sum(waits) == 3 and all(waits[k] for k in range(SYNC_EVERY - 2, 3 * SYNC_EVERY, SYNC_EVERY))


def test_a_source_that_does_not_declare_itself_is_awaited_on_every_sample():
    book = CommandBook(['learner'], PARAMS)
    book.receive('learner', 0, 0.0, None)
    assert all(book.awaited_on_sample(math.pi, 0.0) == ['learner'] for _ in range(3 * SYNC_EVERY))
