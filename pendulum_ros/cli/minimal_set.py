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
``pendulum-ros minimal-set``: the paper's minimal protocol set (Fig. 3c-d).

Greedy grouping of optimised protocols into the fewest rows that bring every
boundary speed of the range into the feedback region, in both directions,
with a speed margin on each row; then checked with the reference simulator.
Candidates come from --input (an optimize CSV) or from an own optimisation
on a fine speed grid (default), with and without a catch-band margin.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys

import numpy as np

from .common import (
    add_output_arguments,
    add_params_argument,
    add_subcommand,
    finite_float,
    in_range,
    params_from_arguments,
    positive_float,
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
from ..core.protocols import save_table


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
        type=Path,
        metavar='FILE.csv',
        help='candidate protocols: an optimize result table',
    )
    parser.add_argument(
        '--v-max',
        type=positive_float,
        default=None,
        metavar='RAD_S',
        help='cover 0..RAD_S (default: as far as physics allows)',
    )
    parser.add_argument(
        '--pool-step',
        type=positive_float,
        default=0.05,
        metavar='RAD_S',
        help='speed step of the own candidate optimisation (default 0.05)',
    )
    parser.add_argument(
        '--pool-max',
        type=positive_float,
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
        type=finite_float,
        default=0.05,
        metavar='RAD_S',
        help="margin inside each protocol's catch interval (default 0.05)",
    )
    parser.add_argument(
        '--verify-step',
        type=positive_float,
        default=0.02,
        metavar='RAD_S',
        help='speed step of the reference-simulator check (default 0.02)',
    )
    parser.add_argument(
        '--no-verify', action='store_true', help='skip the reference-simulator check'
    )
    parser.add_argument(
        '--seed', type=int, default=0, help='seed of the candidate optimisation (default 0)'
    )
    add_params_argument(parser)
    add_output_arguments(
        parser, 'FILE.yaml', 'protocol table to write (e.g. config/protocols.yaml)', required=True
    )
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Build, check and write the minimal protocol set; return the exit status."""
    prog = 'pendulum-ros minimal-set'
    if args.speed_margin < 0:
        raise UsageError(f'{prog}: error: --speed-margin must be >= 0 rad/s')
    params = params_from_arguments(args)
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
    summary = result.summary()
    if not args.no_verify:
        check = verify_table(
            result.table,
            params,
            verification_speeds(result.table, args.verify_step),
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
                print(json.dumps(summary, indent=2))
            return 1
    save_table(result.table, args.out)
    summary['out'] = str(args.out)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        for p in result.table:
            print(
                f"{p.name:>4}: {p.v_min:5.2f} <= |theta'0| < {p.v_max:5.2f} rad/s  "
                f't1 = {p.t1:.3f} s  tau = {p.tau:.3f} s'
            )
        print(
            f'{len(result.table)} protocols cover 0..{result.covered[1]:.2f} rad/s; '
            f'written to {args.out}'
        )
    return 0
