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
``pendulum-ros minimal-set``: the paper's minimal protocol set (Fig. 3c-d), or a robust one.

--objective cost (default, the paper's method): greedy grouping of optimised
protocols into rows that bring every boundary speed of the range into the feedback
region, in both directions, with a speed margin on each row. Candidates come from
--input (an optimize CSV) or from an own optimisation on a fine speed grid, with
and without a catch-band margin.

--objective count: the fewest rows, each caught with --speed-margin and
--timing-margin, chosen among all 1 ms burn cells; --objective margin: the widest
speed margin that --count rows allow. --min-t1 keeps every burn at least that long
after the crossing (a latency bound). Every table is checked with the reference
simulator; --measure FILE reports a table's margins and cost instead.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from .common import (
    add_output_arguments,
    add_params_argument,
    add_subcommand,
    in_range,
    input_file,
    json_text,
    params_from_arguments,
    SEED,
    stderr_progress,
    UsageError,
)
from ..core.errors import PendulumError
from ..core.minimal_set import (
    build_minimal_set,
    Candidate,
    candidate_pool,
    verification_speeds,
    verify_table,
)
from ..core.optimize import OptimizeSettings
from ..core.optimum_file import load_result
from ..core.protocols import load_table, save_table
from ..core.robust_set import robust_table, table_report


def register(subparsers) -> None:
    """Add the ``minimal-set`` subcommand."""
    parser = add_subcommand(
        subparsers,
        'minimal-set',
        'group protocols into the minimal set and write a protocol table',
        __doc__,
    )
    parser.add_argument(
        '--input',
        type=input_file,
        metavar='FILE.csv',
        help='candidate protocols: an optimize result table',
    )
    parser.add_argument(
        '--v-max',
        type=in_range(0.0, 50.0, 'rad/s', above=True),
        default=None,
        metavar='RAD_S',
        help='cover 0..RAD_S (default: as far as physics allows)',
    )
    parser.add_argument(
        '--pool-step',
        type=in_range(1e-3, 1.0, 'rad/s'),
        default=0.05,
        metavar='RAD_S',
        help='speed step of the own candidate optimisation (default 0.05)',
    )
    parser.add_argument(
        '--pool-max',
        type=in_range(0.5, 50.0, 'rad/s'),
        default=6.15,
        metavar='RAD_S',
        help='highest speed of the own candidate optimisation (default 6.15)',
    )
    parser.add_argument(
        '--grid-step',
        type=in_range(1e-4, 1.0, 'rad/s'),
        default=0.01,
        metavar='RAD_S',
        help='speed grid of the catch check (default 0.01)',
    )
    parser.add_argument(
        '--speed-margin',
        type=in_range(0.0, 1.0, 'rad/s'),
        default=0.05,
        metavar='RAD_S',
        help="margin inside each protocol's catch interval (default 0.05)",
    )
    parser.add_argument(
        '--verify-step',
        type=in_range(1e-3, 1.0, 'rad/s'),
        default=0.02,
        metavar='RAD_S',
        help='speed step of the reference-simulator check (default 0.02)',
    )
    parser.add_argument(
        '--no-verify', action='store_true', help='skip the reference-simulator check'
    )
    parser.add_argument(
        '--seed', type=SEED, default=0, help='seed of the candidate optimisation (default 0)'
    )
    parser.add_argument(
        '--objective',
        choices=('cost', 'count', 'margin'),
        default='cost',
        help="cost: the paper's grouping of cost-optimal protocols (default); count: the "
        'fewest robust protocols; margin: the widest speed margin with --count protocols',
    )
    parser.add_argument(
        '--count',
        type=in_range(1, 100, integer=True),
        default=None,
        metavar='N',
        help='number of protocols of --objective margin (rows, U0 included)',
    )
    parser.add_argument(
        '--timing-margin',
        type=in_range(0.0, 0.05, 's'),
        default=0.002,
        metavar='S',
        help='crossing-time error every row must survive, +-S (count, margin, --measure; '
        'default 0.002)',
    )
    parser.add_argument(
        '--min-t1',
        type=in_range(0.0, 0.7, 's'),
        default=0.0,
        metavar='S',
        help='latency bound: no burning protocol with t1 below S (default 0)',
    )
    parser.add_argument(
        '--measure',
        type=input_file,
        default=None,
        metavar='FILE.yaml',
        help="report this table's speed margins (exact evaluator, +-timing margin) and "
        'mean cost; nothing is written',
    )
    add_params_argument(parser)
    add_output_arguments(
        parser, 'FILE.yaml', 'protocol table to write (e.g. config/protocols.yaml); required'
    )
    parser.set_defaults(run=run)


def _check_options(args: argparse.Namespace, prog: str) -> None:
    """Refuse option combinations that do not fit (UsageError, one line)."""
    if args.speed_margin < 0:
        raise UsageError(f'{prog}: error: --speed-margin must be >= 0 rad/s')
    if args.measure is None and args.out is None:
        raise UsageError(f'{prog}: error: --out FILE.yaml is required (unless --measure)')
    if args.objective == 'margin' and (args.count is None or args.v_max is None):
        raise UsageError(f'{prog}: error: --objective margin needs --count N and --v-max RAD_S')
    if args.count is not None and args.objective != 'margin':
        raise UsageError(f'{prog}: error: --count is used only with --objective margin')
    if args.objective != 'cost' and args.input:
        raise UsageError(f'{prog}: error: --input is used only with --objective cost')
    if args.objective != 'cost' and args.v_max is not None and args.v_max > 6.5:
        raise UsageError(
            f'{prog}: error: --v-max {args.v_max:g} is out of range: allowed (0, 6.5] rad/s'
        )


def _measure(args: argparse.Namespace, params) -> int:
    """Print a table's margins and mean cost (JSON with --json); return 0."""
    table = load_table(args.measure)
    report = table_report(table, params, args.timing_margin, args.grid_step)
    report['table'] = str(args.measure)
    if args.json:
        print(json_text(report))
    else:
        for p, (below, above) in zip(table, report['margins']):
            print(
                f'{p.name:>4}: {p.v_min:5.2f} .. {p.v_max:5.2f} rad/s  margin below '
                f'{below if below is not None else "-"}  above {above} rad/s'
            )
        print(
            f"{len(table)} protocols; worst margin {report['worst_margin']} rad/s at "
            f"+-{args.timing_margin:g} s; mean cost {report['mean_cost']:.3f} J"
        )
    return 0


def run(args: argparse.Namespace) -> int:
    """Build, check and write the minimal protocol set; return the exit status."""
    prog = 'pendulum-ros minimal-set'
    _check_options(args, prog)
    params = params_from_arguments(args)
    if args.measure is not None:
        return _measure(args, params)
    if args.objective != 'cost':
        return _write(args, params, *_robust(args, params), prog)
    if args.input:
        rows = load_result(args.input)
        candidates = [Candidate(0.0, 0.0, 0.0)] + [
            Candidate(abs(v), t1, tau) for v, t1, tau, _, caught in rows if caught and tau > 0
        ]
        origin = f'--input {args.input}'
    else:
        speeds = np.arange(0.5, args.pool_max + 1e-9, args.pool_step)
        if speeds.size == 0:
            raise UsageError(f'{prog}: error: --pool-max must be >= 0.5 rad/s')
        candidates = candidate_pool(
            params,
            speeds,
            seed=args.seed,
            settings=OptimizeSettings(tau_max=2.0),
            progress=stderr_progress,
        )
        origin = f'--pool-step {args.pool_step:g} --pool-max {args.pool_max:g} --seed {args.seed}'
    if args.min_t1 > 0:  # the latency bound: no burn sooner than min_t1 after the crossing
        candidates = [c for c in candidates if c.tau == 0 or c.t1 >= args.min_t1]
        origin += f' --min-t1 {args.min_t1:g}'
    target = f' --v-max {args.v_max:g}' if args.v_max else ''
    source = (
        f'pendulum-ros minimal-set {origin}{target} --grid-step {args.grid_step:g} '
        f'--speed-margin {args.speed_margin:g} (greedy grouping, both directions)'
    )
    result = build_minimal_set(
        candidates,
        params,
        v_max=args.v_max,
        grid_step=args.grid_step,
        speed_margin=args.speed_margin,
        source=source,
        progress=stderr_progress,
    )
    if len(result.table) == 0:
        raise PendulumError('no candidate catches the lowest speeds: no table written')
    return _write(args, params, result.table, result.summary(), prog)


def _robust(args: argparse.Namespace, params):
    """Return the table and summary of --objective count or margin."""
    source = (
        f'pendulum-ros minimal-set --objective {args.objective}'
        + (f' --count {args.count}' if args.count else '')
        + (f' --v-max {args.v_max:g}' if args.v_max else '')
        + (f' --speed-margin {args.speed_margin:g}' if args.objective == 'count' else '')
        + f' --timing-margin {args.timing_margin:g}'
        + (f' --min-t1 {args.min_t1:g}' if args.min_t1 else '')
        + f' --grid-step {args.grid_step:g} (1 ms burn cells, both directions)'
    )
    return robust_table(
        params,
        args.objective,
        speed_margin=args.speed_margin,
        timing_margin=args.timing_margin,
        v_max=args.v_max,
        count=args.count,
        min_t1=args.min_t1,
        grid_step=args.grid_step,
        source=source,
        progress=stderr_progress,
    )


def _write(args: argparse.Namespace, params, table, summary: dict, prog: str) -> int:
    """Check ``table`` with the reference simulator (unless --no-verify), write it; status."""
    if summary.get('exact_margin_ok') is False:
        print(
            f"{prog}: error: the exact evaluator measures a margin of {summary['worst_margin']} "
            f"rad/s, below the {summary['speed_margin']} rad/s built for; table not written",
            flush=True,
            file=sys.stderr,
        )
        return 1
    if not args.no_verify:
        check = verify_table(
            table,
            params,
            verification_speeds(table, args.verify_step),
            progress=stderr_progress,
        )
        summary['verification'] = check.summary()
        if not check.all_caught:
            print(
                f'{prog}: error: reference simulator misses {check.failures()} rad/s; '
                'table not written',
                flush=True,
                file=sys.stderr,
            )
            if args.json:
                print(json_text(summary))
            return 1
    save_table(table, args.out)
    summary['out'] = str(args.out)
    if args.json:
        print(json_text(summary))
    else:
        for p in table:
            print(
                f"{p.name:>4}: {p.v_min:5.2f} <= |theta'0| < {p.v_max:5.2f} rad/s  "
                f't1 = {p.t1:.3f} s  tau = {p.tau:.3f} s'
            )
        print(
            f'{len(table)} protocols cover 0..{table.coverage[1]:.2f} rad/s; '
            f'written to {args.out}'
        )
    return 0
