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
``pendulum-ros replay RUN``: publish a recorded run again on ROS 2, or check it against the core.

Replay publishes each recorded message's CDR bytes unchanged (rclpy publishers
take serialized bytes) on its recorded topic, type and QoS (reliability and
durability from the recording), spaced by the recorded log times divided by
--rate. --topics selects topics, --start skips the first seconds, --loop
repeats. /clock is republished like any topic if it was recorded; use
--topics to leave it out. --check publishes nothing: it feeds the recorded
/joint_states to the core FeedbackController and FeedforwardTrigger and
reports every recorded command that differs (exit 1 if any).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import add_params_argument, add_subcommand, in_range, json_text
from .common import add_table_argument, params_from_arguments, truncation_status, UsageError

#: Declared ranges of the numeric options.
RATE = in_range(1e-3, 1e3, 'x real time')
START = in_range(0.0, 1e6, 's')
SUBSCRIBERS = in_range(0, 100, 'subscribers', integer=True)


def register(subparsers) -> None:
    parser = add_subcommand(
        subparsers, 'replay', 'republish a recorded run, or --check it against the core', __doc__
    )
    parser.add_argument('path', type=Path, metavar='RUN', help='run folder or .mcap file')
    parser.add_argument(
        '--rate', type=RATE, default=1.0, help='playback speed factor (default 1)'
    )
    parser.add_argument(
        '--loop', action='store_true', help='start again at the end (until Ctrl-C)'
    )
    parser.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    parser.add_argument(
        '--start',
        type=START,
        default=0.0,
        metavar='S',
        help='skip the first S seconds of log time',
    )
    parser.add_argument(
        '--wait-subscribers',
        type=SUBSCRIBERS,
        default=0,
        metavar='N',
        help='wait (up to 10 s) until every topic has N subscribers before starting',
    )
    parser.add_argument(
        '--check', action='store_true', help='check recorded commands against the core controllers'
    )
    add_params_argument(parser)
    add_table_argument(
        parser, "table for --check (default: the run's recorded table, else config/protocols.yaml)"
    )
    parser.add_argument('--json', action='store_true', help='JSON summary on stdout')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Republish the run, or with --check compare it with the core; return the exit status."""
    if args.check:
        return run_check(args)
    return run_replay(args)


def run_check(args: argparse.Namespace) -> int:
    """Check the run's recorded commands against the core controllers (exit 1 on a difference)."""
    from ..recording.command_check import check_commands
    from ..recording.run import load_run, run_table

    recorded = load_run(args.path)
    params = params_from_arguments(args)
    table, origin = run_table(recorded, args.table)
    report = check_commands(recorded, params, table)
    if args.json:
        print(
            json_text(
                {
                    'checked': report.checked,
                    'skipped': report.skipped,
                    'differences': report.differences,
                    'table': origin,
                }
            )
        )
    else:
        checked = ', '.join(f'{k} {v}' for k, v in report.checked.items()) or 'nothing'
        print(
            f'check: {recorded.mcap.path} against the core with {origin}: checked {checked}; '
            f'{len(report.differences)} difference(s)'
        )
        for line in report.differences[:50]:
            print(f'  {line}')
        if len(report.differences) > 50:
            print(f'  ... and {len(report.differences) - 50} more')
    return truncation_status(recorded.mcap, 'pendulum-ros replay') or (0 if report.ok else 1)


def run_replay(args: argparse.Namespace) -> int:
    """Publish the run's messages again at their recorded spacing (see the module docstring)."""
    from ..recording.reader import open_run

    mcap = open_run(args.path)
    topics = mcap.topics()
    selected = set(args.topics) if args.topics else set(topics)
    unknown = selected - set(topics)
    if unknown:
        raise UsageError(
            f'pendulum-ros replay: error: not in the run: {", ".join(sorted(unknown))}; '
            f'it has {", ".join(sorted(topics))}'
        )
    messages = [
        m for m in mcap.in_log_time_order() if mcap.channels[m.channel_id].topic in selected
    ]
    if messages:
        begin = messages[0].log_time + int(round(args.start * 1e9))
        messages = [m for m in messages if m.log_time >= begin]
    if not messages:
        raise UsageError(
            'pendulum-ros replay: error: no messages to replay (check --topics and --start)'
        )
    from ..nodes.replayer import Replayer

    replayer = Replayer(mcap, selected)
    try:
        replayer.wait_for_subscribers(args.wait_subscribers)
        while True:
            stats = replayer.play(messages, args.rate)
            line = (
                f'replay: published {stats["published"]} messages on {len(selected)} topics in '
                f'{stats["wall_s"]:.3f} s; lateness median {stats["late_median_us"]:.0f} us, '
                f'max {stats["late_max_us"]:.0f} us'
            )
            print(json_text(stats, indent=None) if args.json else line, flush=True)
            if not args.loop or replayer.stopped:
                break
    finally:
        replayer.close()
    return truncation_status(mcap, 'pendulum-ros replay')
