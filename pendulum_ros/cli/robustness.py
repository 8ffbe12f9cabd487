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
``pendulum-ros robustness``: catch rate of the closed loop under uncertainty.

Monte Carlo trials (kick from upright at a random speed and direction, leave
view, protocol, burn, return, feedback, settled or not), seeded, for every point
of a grid over uncertainty fields and every protocol table given, e.g.
``--grid sensor_noise_angle=0,0.01,0.02 --grid friction=0,0.02``. Prints per
point the catch rate with its 95 % Wilson interval, the mean cost of the caught
trials and why the others failed; ``--json`` and ``--csv`` write it all.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time

from .common import finite_float, in_range, input_file, UsageError, writable_path
from .estimator_options import add_estimator_arguments, estimator_from_arguments
from .simulate import add_uncertainty_arguments, uncertainty_from_arguments
from ..core.params import load_params
from ..core.protocols import load_table
from ..paths import default_params_file, default_table_file


def kick_range(text: str) -> tuple[float, float]:
    """Argparse type: 'LOW,HIGH' kick speeds in rad/s."""
    parts = text.split(',')
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f'{text!r}: expected LOW,HIGH in rad/s')
    low, high = (finite_float(part) for part in parts)
    if not 0 < low <= high < 50:
        raise argparse.ArgumentTypeError(f'{text!r}: need 0 < LOW <= HIGH < 50 rad/s')
    return low, high


#: Trials per grid point (a million take about 2 minutes on one core).
TRIALS = in_range(1, 1_000_000, 'trials', integer=True)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        'robustness',
        help='catch rate under uncertainty: Monte Carlo trials over a grid of uncertainty fields',
        description=__doc__.split('\n\n')[1],
    )
    parser.add_argument(
        '--params',
        type=input_file,
        default=None,
        metavar='FILE',
        help='parameter file (physics and the uncertainty group); default: the shipped one',
    )
    parser.add_argument(
        '--table',
        type=input_file,
        action='append',
        default=None,
        metavar='FILE',
        help='protocol table (repeat for several); default: the shipped config/protocols.yaml',
    )
    parser.add_argument(
        '--grid',
        action='append',
        default=[],
        metavar='FIELD=V1,V2,...',
        help='an axis of the grid over uncertainty fields (repeat: Cartesian product)',
    )
    parser.add_argument('--trials', type=TRIALS, default=1000, help='trials per point')
    parser.add_argument(
        '--kick-range',
        type=kick_range,
        default=(1.0, 5.9),
        metavar='LOW,HIGH',
        help='kick speeds from upright, rad/s (default 1.0,5.9; the direction is random)',
    )
    parser.add_argument(
        '--engine',
        choices=('kernel', 'reference'),
        default='kernel',
        help='compiled batch (default) or every trial through the reference simulator',
    )
    add_uncertainty_arguments(parser)
    add_estimator_arguments(parser)
    parser.add_argument('--json', type=writable_path, metavar='FILE.json', help='write JSON')
    parser.add_argument('--csv', type=writable_path, metavar='FILE.csv', help='write CSV')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    # Imported here: the compiled kernel brings numba (~0.25 s), which the other
    # subcommands should not pay for.
    from ..core.catch_rate import parse_axis, sweep, sweep_document, write_sweep
    from ..core.robustness import TrialScenario

    params = load_params(args.params or default_params_file())
    base = uncertainty_from_arguments(args)
    axes = [parse_axis(text) for text in args.grid]
    table_paths = [str(path) for path in args.table or [default_table_file()]]
    tables = [(path, load_table(path)) for path in table_paths]
    try:
        scenario = TrialScenario(*args.kick_range)
    except ValueError as error:
        raise UsageError(f'pendulum-ros robustness: error: {error}') from None
    started = time.perf_counter()
    estimator = estimator_from_arguments(args, base)
    points = sweep(params, tables, base, axes, args.trials, scenario, args.engine, estimator)
    elapsed = time.perf_counter() - started
    command = 'pendulum-ros ' + ' '.join(shlex.quote(a) for a in sys.argv[1:])
    document = sweep_document(
        params, tables, base, axes, args.trials, scenario, points, command, estimator
    )
    write_sweep(document, args.json, args.csv)
    print(
        f'robustness: {args.trials} trials per point, kicks {scenario.kick_min:g}-'
        f'{scenario.kick_max:g} rad/s, seed {base.seed}; base uncertainty: {base.describe()}; '
        f'estimator {estimator.estimator}'
        + ('; feedback carried to now' if estimator.feedback_predict else '')
    )
    for point in points:
        print(point_line(point))
    total = args.trials * len(points)
    print(f'{total} trials in {elapsed:.1f} s ({total / max(elapsed, 1e-9):.0f} trials/s)')
    return 0


def point_line(point: dict) -> str:
    """One line per table and grid point: catch rate [95 % interval], cost, failures."""
    from ..core.trial_kernel import OUTCOMES

    where = ' '.join(f'{name}={value:g}' for name, value in point['values'].items())
    cost = point['mean_cost_caught']
    failures = ', '.join(
        f'{name} {point["outcomes"][name]}' for name in OUTCOMES[1:] if point['outcomes'][name]
    )
    return (
        f'  {point["table"]}{" " + where if where else ""}: '
        f'catch {100 * point["catch_rate"]:.1f} % '
        f'[{100 * point["catch_rate_low"]:.1f}, {100 * point["catch_rate_high"]:.1f}] '
        f'of {point["trials"]}; mean J (caught) '
        f'{"-" if cost is None else f"{cost:.1f}"}; failed: {failures or "none"}'
    )
