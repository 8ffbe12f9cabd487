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
A recorded learning session (``scripts/learn.sh``): the learner's trips, summary and table.

The learner publishes one event per stored trip on ``/pendulum/learner/events``
(the Trial fields as JSON values), then one ``finished`` with the summary and
the learned table's YAML. :func:`learner_record` reads them back,
:func:`learning_curve` turns them into the learning curve of Fig. 5
(:mod:`pendulum_ros.plotting.learning` draws it).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json

import numpy as np

from .reader import iter_decoded
from .run import recorded_table, RecordedRun, status_entries
from ..core.errors import TableError
from ..core.protocols import ProtocolTable, table_from_dict
from ..core.topics import command_topic, LEARNER_EVENTS_TOPIC
from ..core.yaml_files import load_yaml_text

LEARNER_COMMAND_TOPIC = command_topic('learner')


def is_learning_run(run: RecordedRun) -> bool:
    """Tell a learning session: the recording has the learner's command or event topic."""
    topics = run.mcap.topics()
    return LEARNER_COMMAND_TOPIC in topics or LEARNER_EVENTS_TOPIC in topics


@dataclass
class LearnerRecord:
    """What the learner published: trip events (Trial fields), the final summary and table."""

    # every stored trip, free ones included, in order
    trips: list[dict] = field(default_factory=list)
    # the 'finished' event's summary (None: the session did not finish)
    summary: dict | None = None
    # the learned table (finished event, else the recorded table topic)
    table: ProtocolTable | None = None

    @property
    def trials(self) -> list[dict]:
        """Return the designed trips (search and verify), leaving out the free ones."""
        return [t for t in self.trips if t.get('purpose') != 'free']


def learner_record(run: RecordedRun) -> LearnerRecord:
    """Decode ``/pendulum/learner/events`` (a few messages: the reference decoder is fine)."""
    record = LearnerRecord()
    for _, _, value in iter_decoded(run.mcap, {LEARNER_EVENTS_TOPIC}):
        for values in status_entries(value):
            values.pop('message')
            kind = values.get('event')
            if kind == 'trial':
                trip = {}
                for key, text in values.items():
                    try:
                        trip[key] = json.loads(text)
                    except ValueError:
                        trip[key] = text
                trip['event'] = 'trial'
                record.trips.append(trip)
            elif kind == 'finished':
                record.summary = json.loads(values.get('summary', 'null'))
                if values.get('table_yaml'):
                    source = 'learned table (finished event)'
                    document = load_yaml_text(values['table_yaml'], source, TableError)
                    record.table = table_from_dict(document, source)
    seen, unique = set(), []
    for trip in record.trips:  # a restarted learner may republish nothing twice, but be safe
        if trip.get('index') not in seen:
            seen.add(trip.get('index'))
            unique.append(trip)
    record.trips = sorted(unique, key=lambda t: t.get('index', 0))
    if record.table is None:
        record.table = recorded_table(run)
    return record


def _row_of(table: ProtocolTable | None, speed: float) -> int | None:
    if table is None:
        return None
    for i, row in enumerate(table):
        if row.v_min - 1e-9 <= speed < row.v_max + 1e-9:
            return i
    return None


def learning_curve(record: LearnerRecord) -> dict:
    """
    Per designed trial n = 1..N: speed range covered by finished bins (rad/s) and cost.

    A bin is finished at the last designed trial that tested it (its (v_low, v_high)
    equal the learned row's): with ``bisect`` that is its last verification.
    ``bins_covered`` is the count the learner itself published with each trip: bins
    that have a protocol, tentative ones included (set at the first good search,
    before the edges are verified; a bin split after a failed verification loses it).
    """
    trials = record.trials
    n = len(trials)
    number = np.arange(1, n + 1)
    done_at = []
    if record.table is not None:
        for row in record.table:
            hits = [
                k
                for k, t in enumerate(trials)
                if abs(t.get('v_low', -1) - row.v_min) < 1e-9
                and abs(t.get('v_high', -1) - row.v_max) < 1e-9
            ]
            done_at.append(hits[-1] + 1 if hits else n)
    covered = np.zeros(n)
    for k, row in zip(done_at, record.table or []):
        covered[number >= k] += row.v_max - row.v_min
    cost = np.array(
        [np.nan if t.get('estimated_cost') is None else float(t['estimated_cost']) for t in trials]
    )
    return {
        'trial': number,
        'covered': covered,
        'bins_covered': np.array([int(t.get('bins_covered', 0)) for t in trials]),
        'cost': cost,
        'caught': np.array([bool(t.get('caught')) for t in trials]),
        'recovered': np.array([bool(t.get('recovered')) for t in trials]),
        'speed': np.array([abs(float(t.get('boundary_speed', np.nan))) for t in trials]),
        'row': [
            _row_of(record.table, 0.5 * (t.get('v_low', 0) + t.get('v_high', 0))) for t in trials
        ],
        'done_at': done_at,
        'bins_finished': np.array([sum(1 for k in done_at if k <= m) for m in number], dtype=int),
    }
