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
``pendulum-ros inspect RUN``: what a recorded run holds, from the file alone.

RUN is a bag folder (``runs/<name>/``) or its ``.mcap`` file. Prints topics,
types, message counts, the time span, and the run's protocol firings and
catches (recorded firing events if the run has them, else re-derived from
``/joint_states`` with the core trigger and --table), and the uncertainty
settings the plant announced on ``/pendulum/world`` ('off' when nothing was on
or the run has no world topic: the model's world). A truncated file is read
up to its last finished chunk and says how much was recovered; an empty or
corrupt one is one line on stderr and exit status 2.

``--plant-summary JSON`` (the plant's ``PLANT_SUMMARY`` object, as ``start.sh``
prints it) checks the recording against what the plant published: ``ticks``
ground-truth messages (if the run records that topic) and ``samples`` on
``/joint_states``. A recording that holds fewer (a recorder that fell behind or
lost the plant mid-run, yet finished its file) is one line on stderr and exit
status 3.
"""

from __future__ import annotations

import argparse
from collections import Counter
import json
from pathlib import Path
import sys

from .common import add_params_argument, add_subcommand, add_table_argument, json_text
from .common import params_from_arguments, shown, truncation_status, UsageError
from ..core.protocols import load_table
from ..core.topics import GROUND_TRUTH_TOPIC, JOINT_STATES_TOPIC

SHORT_STATUS = 3  # the recording holds less than the plant published


def register(subparsers) -> None:
    parser = add_subcommand(subparsers, 'inspect', 'summarise a recorded run (MCAP)', __doc__)
    parser.add_argument('path', type=Path, metavar='RUN', help='run folder or .mcap file')
    add_params_argument(parser)
    add_table_argument(
        parser,
        "table for re-derived firings (default: the run's recorded table, "
        'else config/protocols.yaml)',
    )
    parser.add_argument('--json', action='store_true', help='JSON on stdout instead of text')
    parser.add_argument(
        '--plant-summary',
        metavar='JSON',
        help="the plant's PLANT_SUMMARY object: exit 3 if the recording holds fewer "
        'ground-truth messages or samples than it published',
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Print what the run holds; return 2 if it was truncated, else 0."""
    params = params_from_arguments(args)
    if args.table:  # judged before the run is read, whether or not it is needed
        load_table(args.table)
    plant = plant_counts(args.plant_summary) if args.plant_summary is not None else None
    info = inspect_run(args.path, params, args.table)
    mcap = info.pop('_mcap')
    lacks = shortfall(info, plant) if plant is not None else []
    if plant is not None:
        info['plant_published'] = plant
    print(json_text(info) if args.json else format_text(info), flush=True)
    status = truncation_status(mcap, 'pendulum-ros inspect')
    if status == 0 and lacks:
        print(
            f'pendulum-ros inspect: error: {mcap.path} holds {" and ".join(lacks)} (the recorder '
            'fell behind or lost the plant during the run)',
            file=sys.stderr,
        )
        return SHORT_STATUS
    return status


def plant_counts(text: str) -> dict[str, int]:
    """Return the ``ticks`` and ``samples`` of a plant summary (JSON); UsageError if bad."""
    try:
        summary = json.loads(text)
    except json.JSONDecodeError as error:
        raise UsageError(f'--plant-summary is not JSON: {error}') from None
    counts = {}
    for key in ('ticks', 'samples'):
        value = summary.get(key) if isinstance(summary, dict) else None
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise UsageError(
                f"--plant-summary needs '{key}', a whole number >= 0, got {value!r}"
            )
        counts[key] = value
    return counts


def shortfall(info: dict, plant: dict[str, int]) -> list[str]:
    """Return what the recording lacks of what the plant published, one phrase each."""
    counts = {t['topic']: t['messages'] for t in info['topics']}
    lacks = []
    for topic, key, name in (
        (GROUND_TRUTH_TOPIC, 'ticks', 'ground-truth messages'),
        (JOINT_STATES_TOPIC, 'samples', 'samples'),
    ):
        if topic in counts and counts[topic] < plant[key]:
            lacks.append(f"{counts[topic]} of the plant's {plant[key]} {name}")
    return lacks


def inspect_run(path: Path, params, table_path: Path | None) -> dict:
    """Return what the run at ``path`` holds (see the module docstring); ``_mcap``: its file."""
    from ..core.simulator import firing_summary
    from ..recording.events import catches, derived_firings
    from ..recording.run import load_run, run_table

    recorded = load_run(path)
    mcap = recorded.mcap
    counts = Counter(m.channel_id for m in mcap.messages)
    first = min((m.log_time for m in mcap.messages), default=None)
    last = max((m.log_time for m in mcap.messages), default=None)
    topics = []
    for channel in sorted(mcap.channels.values(), key=lambda c: c.topic):
        topics.append(
            {
                'topic': channel.topic,
                'type': mcap.type_of(channel),
                'messages': counts.get(channel.id, 0),
            }
        )
    origin = recorded.origin_ns
    if recorded.recorded_firings():
        source = 'recorded events'
        firings = [
            {
                'protocol': e.get('protocol'),
                'boundary_speed': float(e.get('boundary_speed_rad_s', 'nan')),
                'direction': int(e.get('direction', '0') or 0),
                'crossing_time': (int(e['crossing_time_ns']) - origin) * 1e-9,
                't1': float(e.get('t1_s', 'nan')),
                'tau': float(e.get('tau_s', 'nan')),
                'burn_on': (int(e['burn_start_ns']) - origin) * 1e-9,
                'burn_off': (int(e['burn_end_ns']) - origin) * 1e-9,
            }
            for e in recorded.recorded_firings()
        ]
    else:
        table, _ = run_table(recorded, table_path)
        source = 'derived from /joint_states with the core trigger'
        firings = []
        for f in derived_firings(recorded, params, table):
            entry = firing_summary(f)
            for key in ('crossing_time', 'burn_on', 'burn_off'):
                entry[key] -= origin * 1e-9
            firings.append(entry)
    returns = catches(recorded, params)
    return {
        'run': str(mcap.path),
        'profile': mcap.profile,
        'recovery': mcap.recovery.describe(),
        'complete': mcap.recovery.complete,
        'messages': len(mcap.messages),
        'log_time_start_ns': first,
        'log_time_end_ns': last,
        'duration_s': ((last - first) * 1e-9) if first is not None else 0.0,
        'topics': topics,
        'samples': int(len(recorded.sample_ns)),
        'firings_source': source,
        'firings': firings,
        'returns': returns,
        'catches': [r for r in returns if r['caught']],
        'kicks': [{'t': (t - origin) * 1e-9, 'delta_omega': v} for t, v in recorded.kicks],
        'uncertainty': uncertainty_summary(recorded.uncertainty),
        '_mcap': mcap,
    }


def uncertainty_summary(uncertainty) -> dict:
    """
    Return the run's world: recorded or not, the fields that are on, the seed, one line.

    ``uncertainty`` is :attr:`RecordedRun.uncertainty` (None: no world topic).
    """
    if uncertainty is None:
        return {'recorded': False, 'on': {}, 'seed': None, 'text': 'off'}
    on = uncertainty.enabled()
    if on and uncertainty.disturbance_torque > 0.0:
        on['disturbance_correlation_time'] = uncertainty.disturbance_correlation_time
    return {
        'recorded': True,
        'on': on,
        'seed': uncertainty.seed,
        'text': uncertainty.describe() if on else 'off',
    }


def format_text(info: dict) -> str:
    """Return :func:`inspect_run`'s summary as the command's text."""
    lines = [f'run: {shown(info["run"])} (profile {shown(info["profile"])}; {info["recovery"]})']
    lines.append(f'time span: {info["duration_s"]:.3f} s of log time, {info["messages"]} messages')
    lines.append(f'uncertainty: {info["uncertainty"]["text"]}')
    topics = [(shown(t['topic']), shown(t['type']), t['messages']) for t in info['topics']]
    width = max([len(topic) for topic, _, _ in topics] + [5])
    type_width = max([len(type_name) for _, type_name, _ in topics] + [4])
    for topic, type_name, count in topics:
        lines.append(f'  {topic:<{width}}  {type_name:<{type_width}}  {count:>9} msgs')
    for kick in info['kicks']:
        lines.append(f'  t = {kick["t"]:8.3f} s  kick {kick["delta_omega"]:+.3f} rad/s')
    lines.append(f'firings ({info["firings_source"]}): {len(info["firings"])}')
    for f in info['firings']:
        lines.append(
            f"  t = {f['crossing_time']:8.3f} s  "
            f"left view at |theta'0| = {f['boundary_speed']:.3f} rad/s "
            f'({"+" if f["direction"] > 0 else "-"}); '
            f'{shown(f["protocol"])}: t1 = {f["t1"]:.3f} s, tau = {f["tau"]:.3f} s, '
            f'burn {f["burn_on"]:.3f}-{f["burn_off"]:.3f} s'
        )
    lines.append(f'returns into view: {len(info["returns"])}, caught: {len(info["catches"])}')
    for r in info['returns']:
        verdict = (
            f'caught, settled at t = {r["settled_at"]:.3f} s'
            if r['caught']
            else 'in the feedback region, not settled'
            if r['in_feedback_region']
            else 'outside the feedback region'
        )
        lines.append(
            f"  t = {r['t']:8.3f} s  back in view at theta = {r['theta']:.4f} rad, "
            f"theta' = {r['omega']:+.3f} rad/s: {verdict}"
        )
    return '\n'.join(lines)
