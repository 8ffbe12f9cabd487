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
Lockstep bookkeeping of the plant: who must answer at a tick, what torque it holds.

The plant node runs the control loop over ROS; this class is its ROS-free
ledger, one entry per command source (a controller node), so that the rules
are unit-testable:

* Each source's answer carries the time it answers (``stamp_ns``), its effort
  command from then on, and the earliest time it may act next without a
  sample (``next_wake_ns``, the conservative lookahead; ``None``: only on a
  sample). Command and announcement travel in one message, so their order
  needs no cross-topic guarantee.
* At tick t a source is *due* if it announced a wake-up falling on t (rounded
  up to a tick: the reference applies a switch at the first tick at or after
  it), and every live source is due when the plant publishes a sample at t.
* A due source is done with t once an answer stamped >= t has arrived after
  the plant started waiting (:meth:`mark` / :meth:`answered_since`).
* A source may declare itself *near-edge only* (with every answer): its answer
  to a sample can differ from (0 N m, no wake-up) only on a sample from which
  the pendulum may leave the window within one step (:func:`may_leave_window`,
  a bound that holds for any torque), or while it holds a non-zero command or a
  wake-up. On other samples the plant need not wait for it: the answer, if
  any, is (0, no wake-up), which is what the plant holds already. So the
  applied torques, and the run, are the same as if it had waited. On a *sync
  sample* (:func:`is_sync_sample`, every ``SYNC_EVERY``-th tick) the plant waits
  anyway, so the source's backlog stays far below the sensor topic's depth
  (nothing is ever dropped). Default: awaited on every sample.
* Such a source still processes every sample in order, but need only answer the
  samples the plant may wait on (:func:`near_edge_answer_owed`: near the edge,
  sync samples, and while it holds something or its last answer did); leaving
  the rest out saves a message per sample on both sides. The plant's view of
  whether the source holds something is its last answer received, and it never
  lags at a decision: every answer that changes it is one the plant waited for
  (a firing is on a near-edge sample, a burn's start and end on announced
  wake-ups, a cancellation on a sample while the plant saw it holding), and a
  topic delivers in order.
* A source that does not answer within the plant's wall-clock timeout is
  declared stale: its command is zeroed and nobody waits for it, until it
  speaks again.
* The plant applies the saturated sum of the held commands in source order
  (:func:`~pendulum_ros.core.controller.applied_torque`).

Late samples (sensor latency or jitter: a sample delivered at tick t is stamped
s < t, the instant it describes). The rules above hold with the sample's stamp in
place of the tick: the plant waits for answers stamped >= s, and the near-edge and
sync rules are functions of the sample (values and stamp), which plant and source
both know. Two things change, and the book is built with ``late_samples=True``:

* Answers are taken in arrival order, whatever their stamps: a source answers a
  timer wake-up stamped with the clock (t) and then a later-delivered sample
  stamped s < t; the second is its newer state (one topic delivers in order).
* An answer to a sample stamped s reports the torque at s and its next switch,
  which may lie in (s, t]: a wake-up already due. The reference applies the
  torque in force at t, so after the samples the plant waits, source by source,
  for the answer to every wake-up due by t (:meth:`CommandBook.wakeups_due_by`),
  which the source gives on the clock at t, until none is due.

A node that acts on another source's decision (the feedback's passage filter models
the feedforward burn in force) may not take it from another topic: DDS orders no two
topics. It reads that source's answers, and before it acts on a sample it holds the
answer to the previous sample whenever the plant waited for it, which the plant did
before it published this sample (:mod:`.feedforward_view`, the same waiting rule).
"""

from __future__ import annotations

from dataclasses import dataclass

from .controller import applied_torque
from .dynamics import angle_from_upright
from .params import PendulumParams

#: A near-edge source is waited for on every sample at a multiple of this many ticks
#: (the sensor topic's depth is 1000).
SYNC_EVERY = 200  # ticks
ROUNDING_MARGIN = 1e-9  # rad: the reach bound is widened by this against rounding


@dataclass
class SourceState:
    name: str
    command: float = 0.0  # N m, held until the next answer
    stamp_ns: int | None = None  # time of the latest answer
    next_wake_ns: int | None = None  # announced earliest next action (ns), None: only on samples
    received: int = 0  # answers received so far
    ready: bool = False  # has answered at least once (start-up handshake)
    stale: bool = False
    near_edge_only: bool = (
        False  # declared by the source in its latest answer (see the module docstring)
    )
    next_command: float | None = (
        None  # N m from next_wake_ns on, as announced (points[1]), if known
    )

    def holds_action(self) -> bool:
        """Tell whether it holds a non-zero command or a wake-up (its next answer may matter)."""
        return self.command != 0.0 or self.next_wake_ns is not None


def may_leave_window(theta: float, omega: float, params: PendulumParams) -> bool:
    """
    Tell whether the pendulum may be out of view one control step later, whatever the torque.

    Seen at (theta rad, omega rad/s), with any torque |u| <= u_max applied.

    Conservative: with |theta''| <= a = |g/l| + u_max/(m l^2), both the exact solution
    and one RK4 step satisfy |theta(t+dt) - theta - omega dt| <= a dt^2 / 2 (each RK4
    stage velocity is omega plus at most a dt), so if
    |theta - pi| + |omega| dt + a dt^2 / 2 < w it stays in view.
    """
    dt = params.control_period
    reach = abs(params.gravity_over_length) + params.max_torque / params.inertia
    bound = abs(angle_from_upright(theta)) + abs(omega) * dt + 0.5 * reach * dt * dt
    return bound + ROUNDING_MARGIN >= params.visible_half_width


def is_sync_sample(t_ns: int, dt_ns: int) -> bool:
    """
    Tell whether every near-edge source is awaited on a sample at ``t_ns``.

    True when the tick index is a multiple of SYNC_EVERY: a function of the time
    alone, so that plant and source agree without a message; an in-view stretch has
    one every SYNC_EVERY samples.
    """
    return (t_ns // dt_ns) % SYNC_EVERY == 0


def near_edge_sample(theta: float, omega: float, t_ns: int, params: PendulumParams) -> bool:
    """
    Tell whether a near-edge-only source is awaited on a sample whatever it holds.

    A sync sample (:func:`is_sync_sample`), or one from which the pendulum may leave
    the window within one step (:func:`may_leave_window`).
    """
    return is_sync_sample(t_ns, params.control_period_ns) or may_leave_window(
        theta, omega, params
    )


def near_edge_answer_owed(
    theta: float, omega: float, t_ns: int, params: PendulumParams, holds: bool, held: bool
) -> bool:
    """
    Tell whether a near-edge-only source must answer its sample (theta, omega, t_ns).

    ``holds``: its answer to it carries a non-zero command or a wake-up; ``held``: its
    previous answer did. True on every sample the plant may wait on it (see the module
    docstring), so a source that answers exactly these never leaves the plant waiting.
    """
    return holds or held or near_edge_sample(theta, omega, t_ns, params)


def tick_at_or_after(t_ns: int, dt_ns: int) -> int:
    """Return the first tick time (integer ns, multiple of dt) at or after ``t_ns``."""
    return -(-t_ns // dt_ns) * dt_ns


class CommandBook:
    """The plant's ledger of command sources (see the module docstring)."""

    def __init__(self, sources: list[str], params: PendulumParams, late_samples: bool = False):
        """
        Start a ledger of ``sources`` (names, in summing order).

        ``late_samples``: the plant delivers samples after their stamps (module
        docstring); answers are then taken in arrival order.
        """
        if len(set(sources)) != len(sources) or not sources:
            raise ValueError(f'command sources must be distinct and non-empty, got {sources!r}')
        self.params = params
        self.dt_ns = params.control_period_ns
        self.late_samples = late_samples
        self.sources = {name: SourceState(name) for name in sources}

    def receive(
        self,
        source: str,
        stamp_ns: int,
        command: float,
        next_wake_ns: int | None,
        near_edge_only: bool = False,
        next_command: float | None = None,
    ) -> str | None:
        """
        Record an answer; return 'ready' (a first answer), 'revived' (a stale source) or None.

        An answer older than the held one is ignored, unless the book takes late
        samples (then the newest arrival is the source's state). ``near_edge_only``: the
        source's declared waiting rule (module docstring).
        """
        state = self.sources[source]
        event = None
        if not state.ready:
            state.ready, event = True, 'ready'
        elif state.stale:
            event = 'revived'
        state.stale = False
        state.received += 1
        if not self.late_samples and state.stamp_ns is not None and stamp_ns < state.stamp_ns:
            return event
        state.stamp_ns = stamp_ns
        state.command = float(command)
        state.next_wake_ns = next_wake_ns
        state.near_edge_only = bool(near_edge_only)
        state.next_command = (
            None if next_command is None or next_wake_ns is None else float(next_command)
        )
        return event

    def apply_announced(self, t_ns: int) -> list[tuple[str, int, float]]:
        """
        Apply the announced switches due at ``t_ns`` (realtime only); return them.

        Each announced switch (the answer's next switch and its effort) takes
        effect at the first tick at or after it -- the tick the reference
        applies it at -- without waiting for the source's own answer at that time, which
        can only arrive later (timer wake-up and delivery). The answer then confirms it
        and brings the following switch. Returns [(source, switch ns, effort)] applied.
        """
        applied = []
        for name, state in self.sources.items():
            wake = state.next_wake_ns
            if state.stale or wake is None or state.next_command is None:
                continue
            if tick_at_or_after(wake, self.dt_ns) <= t_ns:
                applied.append((name, wake, state.next_command))
                state.command, state.next_wake_ns, state.next_command = (
                    state.next_command,
                    None,
                    None,
                )
        return applied

    def awaited_on_sample(self, theta: float, omega: float, t_ns: int) -> list[str]:
        """
        Return the live sources the plant must wait for on a sample (theta, omega) at t_ns.

        All, except near-edge-only sources while the pendulum cannot leave the window
        within one step, they hold nothing and it is not a sync sample (module docstring).
        """
        near_edge = None
        awaited = []
        for name, state in self.sources.items():
            if state.stale:
                continue
            if state.near_edge_only and not state.holds_action():
                if near_edge is None:
                    near_edge = near_edge_sample(theta, omega, t_ns, self.params)
                if not near_edge:
                    continue
            awaited.append(name)
        return awaited

    def still_awaited_on_sample(
        self, sources: list[str], theta: float, omega: float, t_ns: int
    ) -> list[str]:
        """
        Return those of ``sources`` still to be waited for after the answers received.

        ``sources`` were awaited on the sample at t_ns when it went out. A near-edge
        source awaited only because it held something, whose latest answer now holds
        nothing, is dropped when the sample is neither near the edge nor a sync sample:
        its answer to it, if any, is (0, no wake-up). In a healthy run the view never
        changes while the plant waits (module docstring); this keeps a source revived
        with an old answer (one that was stale, then spoke again) from stalling the
        plant a second time.
        """
        if not any(self.sources[name].near_edge_only for name in sources):
            return sources
        now = set(self.awaited_on_sample(theta, omega, t_ns))
        return [name for name in sources if name in now]

    def live(self) -> list[str]:
        return [name for name, state in self.sources.items() if not state.stale]

    def not_ready(self) -> list[str]:
        return [name for name, state in self.sources.items() if not state.ready]

    def wake_tick_ns(self, source: str) -> int | None:
        wake = self.sources[source].next_wake_ns
        return None if wake is None else tick_at_or_after(wake, self.dt_ns)

    def due_wakeups(self, t_ns: int) -> list[str]:
        """Live sources whose announced wake-up falls on tick ``t_ns``."""
        return [name for name in self.live() if self.wake_tick_ns(name) == t_ns]

    def wakeups_due_by(self, t_ns: int) -> list[tuple[str, int]]:
        """
        Return [(source, wake-up tick ns)] of the live sources with a wake-up due by ``t_ns``.

        With late samples an answer can announce a switch at or before the tick the
        plant is at (module docstring); without, every wake-up lies ahead.
        """
        due = []
        for name in self.live():
            tick = self.wake_tick_ns(name)
            if tick is not None and tick <= t_ns:
                due.append((name, tick))
        return due

    def next_wake_tick_ns(self) -> int | None:
        """
        Return the earliest announced wake-up tick (ns) of any live source.

        How far the plant may integrate without waiting while nothing is visible.
        """
        ticks = [
            tick for tick in (self.wake_tick_ns(name) for name in self.live()) if tick is not None
        ]
        return min(ticks) if ticks else None

    def mark(self) -> dict[str, int]:
        """Answer counters now; pass to :meth:`answered_since` while waiting."""
        return {name: state.received for name, state in self.sources.items()}

    def answered_since(self, source: str, mark: dict[str, int], t_ns: int) -> bool:
        state = self.sources[source]
        return (
            state.received > mark[source] and state.stamp_ns is not None and state.stamp_ns >= t_ns
        )

    def waiting_for(self, sources: list[str], mark: dict[str, int], t_ns: int) -> list[str]:
        """Of ``sources``, the live ones that have not answered tick ``t_ns`` yet."""
        return [
            name
            for name in sources
            if not self.sources[name].stale and not self.answered_since(name, mark, t_ns)
        ]

    def mark_stale(self, source: str) -> None:
        state = self.sources[source]
        state.stale = True
        state.command = 0.0
        state.next_wake_ns = None
        state.next_command = None

    def torque(self) -> float:
        """Return the saturated sum of the held commands (N m), summed in source order."""
        return applied_torque((state.command for state in self.sources.values()), self.params)
