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
How a realtime run kept time: tick lateness, step period, and when each burn switch took effect.

ROS-free bookkeeping for the realtime plant (in the style of ros2/demos'
pendulum_control statistics). The plant node feeds it what it saw -- when each
tick really ran on the steady wall clock, when each controller's answer arrived,
which announced switches a tick applied -- and prints :meth:`RealtimeStats.summary`
in its final line. Times are integer ns on the ROS time axis unless a name says
``_us`` (microseconds). Nothing here changes what the plant does.
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from .lockstep import tick_at_or_after


def spread(values_us: Sequence[float], with_std: bool = False) -> dict[str, float]:
    """
    Return the median, 99th percentile and maximum of ``values_us`` (and the std if asked).

    Parameters
    ----------
    values_us : sequence of float, length >= 1
        Durations in microseconds.
    with_std : bool
        Also report the standard deviation.

    """
    values = np.asarray(values_us, dtype=float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f'expected a non-empty 1-d sequence of us, got shape {values.shape}')
    result = {
        'median': float(np.median(values)),
        'p99': float(np.percentile(values, 99)),
        'max': float(values.max()),
    }
    if with_std:
        result['std'] = float(values.std())
    return result


class RealtimeStats:
    """
    The timing record of one realtime plant run.

    Parameters
    ----------
    dt_ns : int
        The control period (ns); tick k is due ``k * dt_ns`` after tick 0.

    """

    def __init__(self, dt_ns: int):
        if dt_ns <= 0:
            raise ValueError(f'the control period must be positive, got {dt_ns} ns')
        self.dt_ns = dt_ns
        self.tick_wall_ns: list[int] = []  # when tick k ran, wall ns from tick 0's due time
        self.switches: list[dict] = []
        # An answer at or after its announced switch that came before the switch's tick:
        # source -> (intended ns, arrival ns, effort N m).
        self.answered_early: dict[str, tuple[int, int, float]] = {}
        # A switch applied as announced whose answer has not arrived yet: source -> record.
        self.awaiting_answer: dict[str, dict] = {}

    def tick_ran(self, wall_ns: int) -> None:
        """Note that the next tick ran ``wall_ns`` (ns) after tick 0's due time."""
        self.tick_wall_ns.append(wall_ns)

    @property
    def last_tick_wall_ns(self) -> int:
        """Return when the latest tick ran (ns from tick 0's due time)."""
        return self.tick_wall_ns[-1]

    def answer_arrived(
        self,
        source: str,
        stamp_ns: int,
        arrival_ns: int,
        announced_switch_ns: int | None,
        effort: float,
    ) -> None:
        """
        Note an answer of ``source`` stamped ``stamp_ns`` that arrived at ``arrival_ns``.

        ``announced_switch_ns``: the switch the source had announced before this
        answer (None if none); ``effort`` (N m): the answer's command.
        """
        record = self.awaiting_answer.get(source)
        if record is not None and stamp_ns >= record['intended_ns']:
            record['arrival_error_us'] = (arrival_ns - record['intended_ns']) * 1e-3
            del self.awaiting_answer[source]
        elif announced_switch_ns is not None and stamp_ns >= announced_switch_ns:
            self.answered_early[source] = (announced_switch_ns, arrival_ns, effort)

    def switches_applied(
        self, tick_ns: int, announced: Iterable[tuple[str, int, float]], origin_ns: int = 0
    ) -> None:
        """
        Record the switches the latest tick (at ``tick_ns``) applied.

        ``announced``: (source, intended ns, effort N m) of each announced switch the
        tick applied (``CommandBook.apply_announced``); an answer that arrived early
        is recorded too. ``origin_ns``: ROS time of tick 0, so that the wall time a
        tick ran is on the same axis as ``tick_ns``.
        """
        applied_ns = origin_ns + self.last_tick_wall_ns
        for source, (intended, arrival, effort) in self.answered_early.items():
            entry = self._record(source, intended, effort, 'answer', tick_ns, applied_ns)
            entry['arrival_error_us'] = (arrival - intended) * 1e-3
        self.answered_early.clear()
        for source, intended, effort in announced:
            entry = self._record(source, intended, effort, 'announced', tick_ns, applied_ns)
            self.awaiting_answer[source] = entry

    def _record(
        self, source: str, intended: int, effort: float, via: str, tick_ns: int, applied_ns: int
    ) -> dict:
        ideal = tick_at_or_after(intended, self.dt_ns)  # the reference applies it at this tick
        entry = {
            'source': source,
            'kind': 'onset' if effort != 0.0 else 'end',
            'via': via,
            'intended_ns': intended,
            'quantisation_us': (ideal - intended) * 1e-3,
            'applied_tick_delay': (tick_ns - ideal) // self.dt_ns,
            # vs the reference's tick, including this tick's own lateness
            'applied_error_us': (applied_ns - ideal) * 1e-3,
            'arrival_error_us': None,
        }
        self.switches.append(entry)
        return entry

    def summary(self) -> dict:
        """
        Return the run's figures: every switch, and the step period and tick lateness (us).

        The two spreads are present once more than two ticks ran.
        """
        result: dict = {'switches': self.switches}
        if len(self.tick_wall_ns) > 2:
            wall = np.asarray(self.tick_wall_ns)
            periods_us = np.diff(wall) * 1e-3
            lateness_us = (wall - np.arange(len(wall)) * self.dt_ns) * 1e-3
            result['step_period_us'] = spread(periods_us, with_std=True)
            result['tick_lateness_us'] = spread(lateness_us)
        return result
