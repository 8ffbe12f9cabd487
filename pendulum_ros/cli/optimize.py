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
``pendulum-ros optimize``: optimal (t1, tau) per boundary speed (the paper's Fig. 3b).

For each speed theta'_0 on the decision boundary, basin hopping with
Nelder-Mead (scipy, seeded) minimises the trip's cost plus a penalty for
missing the feedback region; the winners are re-evaluated exactly. Writes a
CSV table theta_dot0, t1, tau, cost, caught.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from .common import finite_float, positive_float, UsageError, writable_path
from ..core.optimize import (
    no_burn_limit,
    optimize_speeds,
    OptimizeSettings,
    PAPER_SPEEDS,
    save_result,
    stderr_progress,
)
from ..core.params import load_params
from ..paths import default_params_file


def add_speed_arguments(
    parser: argparse.ArgumentParser, v_min: float, v_max: float, count: int
) -> None:
    group = parser.add_argument_group('speeds')
    group.add_argument(
        '--v-min',
        type=finite_float,
        default=v_min,
        metavar='RAD_S',
        help=f'lowest boundary speed (default {v_min:g})',
    )
    group.add_argument(
        '--v-max',
        type=finite_float,
        default=v_max,
        metavar='RAD_S',
        help=f'highest boundary speed (default {v_max:g})',
    )
    group.add_argument(
        '--count',
        type=int,
        default=count,
        metavar='N',
        help=f'number of speeds, evenly spaced (default {count})',
    )


def speeds_from_arguments(args: argparse.Namespace, prog: str) -> np.ndarray:
    if args.v_min <= 0:
        raise UsageError(
            f'{prog}: error: --v-min must be > 0 rad/s (the pendulum must leave the window)'
        )
    if args.v_min > args.v_max:
        raise UsageError(
            f'{prog}: error: --v-min {args.v_min:g} is greater than --v-max {args.v_max:g}'
        )
    if args.count < 1:
        raise UsageError(f'{prog}: error: --count must be >= 1, got {args.count}')
    if args.count == 1 or args.v_min == args.v_max:
        return np.array([args.v_min] * 1)
    return np.linspace(args.v_min, args.v_max, args.count)


def add_search_arguments(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group('search')
    group.add_argument('--seed', type=int, default=0, help='seed of the basin hopping (default 0)')
    group.add_argument(
        '--hops',
        type=int,
        default=OptimizeSettings.hops,
        help='basin-hopping iterations per speed (default %(default)s)',
    )
    group.add_argument(
        '--t1-max',
        type=positive_float,
        default=OptimizeSettings.t1_max,
        metavar='S',
        help='latest burn start (default %(default)s s)',
    )
    group.add_argument(
        '--tau-max',
        type=positive_float,
        default=OptimizeSettings.tau_max,
        metavar='S',
        help='longest burn (default %(default)s s)',
    )
    group.add_argument(
        '--params',
        type=__import__('pathlib').Path,
        default=None,
        metavar='FILE',
        help='parameter file (default: config/pendulum.yaml)',
    )


def settings_from_arguments(args: argparse.Namespace, prog: str, **extra) -> OptimizeSettings:
    if args.hops < 0:
        raise UsageError(f'{prog}: error: --hops must be >= 0')
    return OptimizeSettings(hops=args.hops, t1_max=args.t1_max, tau_max=args.tau_max, **extra)


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        'optimize',
        help='optimise (t1, tau) per boundary speed',
        description=__doc__.split('\n\n')[1],
    )
    add_speed_arguments(parser, float(PAPER_SPEEDS[0]), float(PAPER_SPEEDS[-1]), PAPER_SPEEDS.size)
    add_search_arguments(parser)
    parser.add_argument(
        '--energy-margin',
        type=finite_float,
        default=0.0,
        metavar='J',
        help='shrink the band of catching return energies by this much on each side (default 0)',
    )
    parser.add_argument(
        '--out', type=writable_path, metavar='FILE.csv', help='write the result table (CSV)'
    )
    parser.add_argument('--json', action='store_true', help='JSON summary on stdout')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    prog = 'pendulum-ros optimize'
    speeds = speeds_from_arguments(args, prog)
    if args.energy_margin < 0:
        raise UsageError(f'{prog}: error: --energy-margin must be >= 0 J')
    params = load_params(args.params or default_params_file())
    settings = settings_from_arguments(args, prog, energy_margin=args.energy_margin)
    result = optimize_speeds(speeds, params, settings, seed=args.seed, progress=stderr_progress)
    result.source = (
        f'pendulum-ros optimize --v-min {args.v_min:g} --v-max {args.v_max:g} --count {args.count} '
        f'--seed {args.seed} --hops {args.hops} --t1-max {args.t1_max:g} --tau-max {args.tau_max:g} '
        f'--energy-margin {args.energy_margin:g}'
    )
    if args.out:
        save_result(result, args.out)
    if args.json:
        summary = result.summary()
        summary['out'] = str(args.out) if args.out else None
        print(json.dumps(summary, indent=2))
    else:
        for r in result.rows:
            print(
                f"theta'0 = {r.speed:6.3f} rad/s  t1 = {r.t1:6.3f} s  tau = {r.tau:6.3f} s  J = {r.cost:9.2f}  {'caught' if r.caught else 'MISSED'}"
            )
        limit = no_burn_limit(result)
        print(f'no burn needed up to {limit:.3f} rad/s' if limit else 'every speed needs a burn')
    return 0
