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

"""The plant's ROS-free lockstep ledger and stepping (pendulum_ros.core.lockstep / .plant)."""

import math

import numpy as np
from pendulum_ros.core.dynamics import rk4_step
from pendulum_ros.core.lockstep import (
    CommandBook,
    may_leave_window,
    near_edge_answer_owed,
    SYNC_EVERY,
    tick_at_or_after,
)
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.plant import Kick, kick_schedule, Plant
from pendulum_ros.core.sensing import is_visible, Measurement, predicted_exit_time_ns
import pytest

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
    assert book.waiting_for(['feedback', 'feedforward'], mark, 7 * MS) == [
        'feedback',
        'feedforward',
    ]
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
    """
    Check that the reach test says 'may leave' whenever a step or the trigger says so.

    Whenever one RK4 step (any |u| <= u_max) leaves the window, or the trigger
    would fire, the conservative reach test says the pendulum may leave.
    """
    rng = np.random.default_rng(4)
    w = PARAMS.visible_half_width
    theta = math.pi + rng.uniform(-w, w, 20000)
    theta[:2000] = (
        math.pi
        + np.copysign(w, rng.uniform(-1, 1, 2000))
        - rng.uniform(0, 1e-3, 2000) * np.sign(rng.uniform(-1, 1, 2000))
    )
    omega = rng.uniform(-8, 8, 20000)
    for torque in (-PARAMS.max_torque, 0.0, PARAMS.max_torque):
        nxt, _ = rk4_step(theta, omega, torque, PARAMS)
        leaves = ~is_visible(nxt, PARAMS) & is_visible(theta, PARAMS)
        for k in np.nonzero(leaves)[0]:
            assert may_leave_window(float(theta[k]), float(omega[k]), PARAMS)
    for k in range(20000):
        if not is_visible(theta[k], PARAMS):
            continue
        if (
            predicted_exit_time_ns(
                Measurement(0, float(theta[k] % (2 * math.pi)), float(omega[k])), PARAMS
            )
            is not None
        ):
            assert may_leave_window(float(theta[k]), float(omega[k]), PARAMS)
    assert not may_leave_window(math.pi, 0.0, PARAMS)  # at rest upright it cannot
    assert not may_leave_window(
        math.pi + 0.29, 3.0, PARAMS
    )  # 10 mrad from the edge at 3 rad/s: not in one step
    assert may_leave_window(math.pi + 0.298, 3.0, PARAMS)


def test_a_near_edge_source_is_awaited_only_near_the_edge_or_while_it_holds_something():
    book = CommandBook(['feedback', 'feedforward', 'learner'], PARAMS)
    for source in book.sources:
        book.receive(source, 0, 0.0, None, near_edge_only=(source == 'feedforward'))
    # upright, nothing held: the near-edge source is skipped, the others (default) awaited
    assert book.awaited_on_sample(math.pi, 0.0, MS) == ['feedback', 'learner']
    assert book.awaited_on_sample(math.pi + 0.2999, 1.0, MS) == [
        'feedback',
        'feedforward',
        'learner',
    ]
    book.receive(
        'feedforward', MS, 0.0, 400 * MS, near_edge_only=True
    )  # a pending wake-up: awaited
    assert 'feedforward' in book.awaited_on_sample(math.pi, 0.0, MS)
    book.receive('feedforward', 2 * MS, -3.0, None, near_edge_only=True)  # a held burn: awaited
    assert 'feedforward' in book.awaited_on_sample(math.pi, 0.0, MS)
    book.receive('feedforward', 3 * MS, 0.0, None, near_edge_only=True)
    book.mark_stale('learner')
    assert book.awaited_on_sample(math.pi, 0.0, MS) == ['feedback']
    # ...but on every sync sample (tick index a multiple of SYNC_EVERY), so its backlog
    # stays bounded
    waits = [
        k
        for k in range(1, 3 * SYNC_EVERY + 1)
        if 'feedforward' in book.awaited_on_sample(math.pi, 0.0, k * MS)
    ]
    assert waits == [SYNC_EVERY, 2 * SYNC_EVERY, 3 * SYNC_EVERY]


@pytest.mark.parametrize(
    'late_burn', [False, True], ids=['catching table', 'U2 burns after the return']
)
def test_a_near_edge_source_that_answers_only_owed_samples_never_leaves_the_plant_waiting(
    late_burn,
):
    """
    Check that a source answering only the samples it owes never leaves the plant waiting.

    The feedforward source answers only the samples it owes (near_edge_answer_owed) and
    its wake-ups; answers the plant does not wait for reach it as late as possible (only
    when it next waits). Over kicks both ways (U1, U2, U4, U6, U7), and with a U2 whose burn
    is still pending when the pendulum comes back (cancelled on a sample), the plant never
    waits on a sample the source does not answer, and holds the torque of the reference
    simulation every tick.
    """
    import dataclasses

    from graph_harness import CATCHING_TABLE
    from pendulum_ros.core.controller import FeedforwardTrigger
    from pendulum_ros.core.feedback import FeedbackController
    from pendulum_ros.core.protocols import load_table
    from pendulum_ros.core.sensing import observe
    from pendulum_ros.core.simulator import Kick as SimKick
    from pendulum_ros.core.simulator import simulate

    table = load_table(CATCHING_TABLE)
    if late_burn:
        rows = tuple(
            dataclasses.replace(p, t1=2.5, tau=0.1) if p.name == 'U2' else p
            for p in table.protocols
        )
        table = dataclasses.replace(table, protocols=rows)
    kicks = [
        SimKick(0.5 + 2.5 * i, size) for i, size in enumerate([3.0, -2.2, 3.8, -4.4, 1.9, -3.0])
    ]
    reference = simulate(PARAMS, table, (math.pi, 0.0), 16.0, kicks)
    trigger, feedback = FeedforwardTrigger(PARAMS, table), FeedbackController(PARAMS)
    book = CommandBook(['feedback', 'feedforward'], PARAMS)
    book.receive('feedback', 0, 0.0, None)
    book.receive('feedforward', 0, 0.0, None, near_edge_only=True)
    in_flight = []  # feedforward answers sent but not yet delivered to the plant
    held = cancelled = False
    awaited_samples = skipped_answers = 0

    def send(t_ns):
        nonlocal held
        in_flight.append((t_ns, trigger.torque_at(t_ns), trigger.next_switch_ns(t_ns)))
        held = trigger.holds_action_at(t_ns)

    def deliver():
        for stamp, torque, switch in in_flight:
            book.receive('feedforward', stamp, torque, switch, near_edge_only=True)
        in_flight.clear()

    traj = reference.trajectory
    for k, t in enumerate(traj.t):
        t_ns = int(round(t * 1e9))
        if 'feedforward' in book.due_wakeups(t_ns):
            send(t_ns)
            deliver()
        m = observe(t_ns, float(traj.theta[k]), float(traj.omega[k]), PARAMS)
        if m is not None:
            awaited = book.awaited_on_sample(m.theta, m.omega, t_ns)
            cancelled |= (
                trigger.on_sample(m).cancelled is not None and trigger.firing is None and held
            )
            owed = near_edge_answer_owed(
                m.theta, m.omega, t_ns, PARAMS, trigger.holds_action_at(t_ns), held
            )
            if 'feedforward' in awaited:
                assert owed, (
                    f'the plant waits at t = {t:.3f} s for an answer the source leaves out'
                )
                awaited_samples += 1
            if owed:
                send(t_ns)
            else:
                skipped_answers += 1
            if 'feedforward' in awaited:
                deliver()
            book.receive('feedback', t_ns, feedback.command(m.theta, m.omega), None)
        assert book.torque() == traj.torque[k], f'torque differs at t = {t:.3f} s'
    fired = {f.protocol_name for f in reference.firings}
    assert fired == {'U1', 'U2', 'U4', 'U6', 'U7'} if not late_burn else 'U2' in fired
    assert cancelled == late_burn  # the late U2 burn was pending at the return: cancelled there
    assert awaited_samples > 0 and skipped_answers > 10 * awaited_samples


def test_a_revived_near_edge_source_is_dropped_from_a_wait_its_newer_answer_ends():
    """
    Drop a revived near-edge source from a wait once its newer answer holds nothing.

    A source that was stale speaks again with an answer from before (a wake-up the plant
    has passed): the plant awaits it on the next sample. Once its newer answer, stamped
    before that sample, says it holds nothing, a sample that is neither near the edge nor
    a sync sample no longer waits for it; near the edge, or on a sync sample, it still does.
    """
    book = CommandBook(['feedback', 'feedforward'], PARAMS)
    book.receive('feedback', 0, 0.0, None)
    book.receive('feedforward', 0, 0.0, None, near_edge_only=True)
    book.mark_stale('feedforward')
    book.receive(
        'feedforward', 5 * MS, 0.0, 9 * MS, near_edge_only=True
    )  # revived: a wake-up now past
    t = 21 * MS
    awaited = book.awaited_on_sample(math.pi, 0.0, t)
    assert awaited == ['feedback', 'feedforward']
    book.receive(
        'feedforward', 9 * MS, 0.0, None, near_edge_only=True
    )  # its answer at that wake-up
    assert book.still_awaited_on_sample(awaited, math.pi, 0.0, t) == ['feedback']
    assert (
        book.still_awaited_on_sample(awaited, math.pi + 0.2999, 1.0, t) == awaited
    )  # near the edge
    assert (
        book.still_awaited_on_sample(awaited, math.pi, 0.0, SYNC_EVERY * MS) == awaited
    )  # a sync sample


def test_a_source_that_does_not_declare_itself_is_awaited_on_every_sample():
    book = CommandBook(['learner'], PARAMS)
    book.receive('learner', 0, 0.0, None)
    assert all(
        book.awaited_on_sample(math.pi, 0.0, k * MS) == ['learner'] for k in range(3 * SYNC_EVERY)
    )


@pytest.mark.parametrize(
    'world',
    [
        {
            'sensor_latency': 0.02,
            'sensor_noise_angle': 0.002,
            'sensor_noise_rate': 0.02,
            'friction': 0.01,
        },
        {
            'sensor_latency': 0.03,
            'sensor_jitter': 0.01,
            'sensor_dropout': 0.05,
            'mass_ratio': 1.05,
        },
    ],
)
def test_with_late_samples_the_book_holds_the_reference_torque_every_tick(world):
    """
    Check the lockstep rules when samples are delivered after their stamps.

    The plant's loop in process: wake-ups due at the tick, then every sample delivered
    at it (stamped earlier, waited for with its stamp), then every wake-up due by the
    tick (answered on the clock at the tick). The feedforward source answers only what
    it owes; the book must hold the reference simulator's torque every tick, the plant
    must never wait for an answer the source leaves out, and a burn must start at a
    switch announced for an instant already past.
    """
    import dataclasses

    from graph_harness import CATCHING_TABLE
    from pendulum_ros.core.controller import FeedforwardTrigger
    from pendulum_ros.core.feedback import FeedbackController
    from pendulum_ros.core.protocols import load_table
    from pendulum_ros.core.simulator import simulate
    from pendulum_ros.core.uncertainty import Uncertainty

    shipped = load_table(CATCHING_TABLE)  # burns start at the crossing: before the news of it
    rows = tuple(dataclasses.replace(row, t1=0.0) for row in shipped.protocols)
    table = dataclasses.replace(shipped, protocols=rows)
    uncertainty = Uncertainty(seed=3, **world)
    kicks = [Kick(0.5 + 2.5 * i, size) for i, size in enumerate([3.0, -2.2, 3.8, -4.4])]
    reference = simulate(PARAMS, table, (math.pi, 0.0), 11.0, kicks, uncertainty=uncertainty)
    plant = Plant(PARAMS, (math.pi, 0.0), kicks, uncertainty)
    trigger, feedback = FeedforwardTrigger(PARAMS, table), FeedbackController(PARAMS)
    book = CommandBook(['feedback', 'feedforward'], PARAMS, late_samples=True)
    book.receive('feedback', 0, 0.0, None)
    book.receive('feedforward', 0, 0.0, None, near_edge_only=True)
    in_flight = []
    held = False
    late_switches = 0

    def send(t_ns):
        nonlocal held
        in_flight.append((t_ns, trigger.torque_at(t_ns), trigger.next_switch_ns(t_ns)))
        held = trigger.holds_action_at(t_ns)

    def deliver():
        for stamp, torque, switch in in_flight:
            book.receive('feedforward', stamp, torque, switch, near_edge_only=True)
        in_flight.clear()

    torques = reference.trajectory.torque
    for k in range(len(torques)):
        t_ns = plant.t_ns
        plant.begin_tick()
        if 'feedforward' in book.due_wakeups(t_ns):
            send(t_ns)
            deliver()
        for m in plant.delivered:
            assert m.t_ns <= t_ns
            awaited = book.awaited_on_sample(m.theta, m.omega, m.t_ns)
            trigger.on_sample(m)
            owed = near_edge_answer_owed(
                m.theta, m.omega, m.t_ns, PARAMS, trigger.holds_action_at(m.t_ns), held
            )
            if 'feedforward' in awaited:
                assert owed, f'the plant waits at t = {t_ns * 1e-9:.3f} s for an answer left out'
            if owed:
                send(m.t_ns)
            if 'feedforward' in awaited:
                deliver()
            book.receive('feedback', m.t_ns, feedback.command(m.theta, m.omega), None)
        while book.wakeups_due_by(t_ns):
            late_switches += any(tick < t_ns for _, tick in book.wakeups_due_by(t_ns))
            send(t_ns)
            deliver()
        assert book.torque() == torques[k], f'torque differs at t = {t_ns * 1e-9:.3f} s'
        plant.advance(book.torque())
    assert len(reference.firings) >= 2
    assert late_switches > 0  # some burn switched at an instant already past when announced


def test_late_samples_are_taken_in_arrival_order():
    book = CommandBook(['feedforward'], PARAMS, late_samples=True)
    book.receive('feedforward', 10 * MS, -3.0, None)
    book.receive('feedforward', 9 * MS, 0.0, 12 * MS)
    assert book.torque() == 0.0
    assert book.wakeups_due_by(11 * MS) == []
    assert book.wakeups_due_by(12 * MS) == [('feedforward', 12 * MS)]
