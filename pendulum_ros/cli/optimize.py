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

import numpy as np

from .common import (
    add_output_arguments,
    add_params_argument,
    add_subcommand,
    in_range,
    json_text,
    params_from_arguments,
    SEED,
    stderr_progress,
    UsageError,
)
from ..core.optimize import optimize_speeds, OptimizeSettings, PAPER_SPEEDS
from ..core.optimum_file import fastest_no_burn_optimum, save_result

#: Declared ranges of the numeric options (refused before any work starts).
BOUNDARY_SPEED = in_range(0.0, 50.0, 'rad/s', above=True)
COUNT = in_range(1, 10_000, integer=True)
HOPS = in_range(1, 10_000, integer=True)
BURN_LIMIT = in_range(0.0, 60.0, 's', above=True)
ENERGY_MARGIN = in_range(0.0, 100.0, 'J')


def add_speed_arguments(
    parser: argparse.ArgumentParser, v_min: float, v_max: float, count: int
) -> None:
    """Add --v-min, --v-max and --count: evenly spaced boundary speeds (rad/s)."""
    group = parser.add_argument_group('speeds')
    group.add_argument(
        '--v-min',
        type=BOUNDARY_SPEED,
        default=v_min,
        metavar='RAD_S',
        help=f'lowest boundary speed (default {v_min:g})',
    )
    group.add_argument(
        '--v-max',
        type=BOUNDARY_SPEED,
        default=v_max,
        metavar='RAD_S',
        help=f'highest boundary speed (default {v_max:g})',
    )
    group.add_argument(
        '--count',
        type=COUNT,
        default=count,
        metavar='N',
        help=f'number of speeds, evenly spaced (default {count})',
    )


def speeds_from_arguments(args: argparse.Namespace, prog: str) -> np.ndarray:
    """Return the speeds (rad/s) of :func:`add_speed_arguments`; UsageError if they are bad."""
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
    """Add --seed, --hops, --t1-max, --tau-max and --params: what the search needs."""
    group = parser.add_argument_group('search')
    group.add_argument(
        '--seed', type=SEED, default=0, help='seed of the basin hopping (default 0)'
    )
    group.add_argument(
        '--hops',
        type=HOPS,
        default=OptimizeSettings.hops,
        help='basin-hopping iterations per speed (default %(default)s)',
    )
    group.add_argument(
        '--t1-max',
        type=BURN_LIMIT,
        default=OptimizeSettings.t1_max,
        metavar='S',
        help='latest burn start (default %(default)s s)',
    )
    group.add_argument(
        '--tau-max',
        type=BURN_LIMIT,
        default=OptimizeSettings.tau_max,
        metavar='S',
        help='longest burn (default %(default)s s)',
    )
    add_params_argument(group)


def settings_from_arguments(args: argparse.Namespace, prog: str, **extra) -> OptimizeSettings:
    """Return the settings of :func:`add_search_arguments` (and ``extra``)."""
    return OptimizeSettings(hops=args.hops, t1_max=args.t1_max, tau_max=args.tau_max, **extra)


def register(subparsers) -> None:
    """Add the ``optimize`` subcommand."""
    parser = add_subcommand(
        subparsers, 'optimize', 'optimise (t1, tau) per boundary speed', __doc__
    )
    add_speed_arguments(parser, float(PAPER_SPEEDS[0]), float(PAPER_SPEEDS[-1]), PAPER_SPEEDS.size)
    add_search_arguments(parser)
    parser.add_argument(
        '--energy-margin',
        type=ENERGY_MARGIN,
        default=0.0,
        metavar='J',
        help='shrink the band of catching return energies by this much on each side (default 0)',
    )
    add_output_arguments(parser, 'FILE.csv', 'write the result table (CSV)')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Optimise the speeds of the arguments, print and save the result; return the status."""
    prog = 'pendulum-ros optimize'
    speeds = speeds_from_arguments(args, prog)
    params = params_from_arguments(args)
    settings = settings_from_arguments(args, prog, energy_margin=args.energy_margin)
    result = optimize_speeds(speeds, params, settings, seed=args.seed, progress=stderr_progress)
    result.source = (
        f'pendulum-ros optimize --v-min {args.v_min:g} --v-max {args.v_max:g} '
        f'--count {args.count} --seed {args.seed} --hops {args.hops} '
        f'--t1-max {args.t1_max:g} --tau-max {args.tau_max:g} '
        f'--energy-margin {args.energy_margin:g}'
    )
    if args.out:
        save_result(result, args.out)
    if args.json:
        summary = result.summary()
        summary['out'] = str(args.out) if args.out else None
        print(json_text(summary))
    else:
        for r in result.rows:
            outcome = 'caught' if r.caught else 'MISSED'
            print(
                f"theta'0 = {r.speed:6.3f} rad/s  t1 = {r.t1:6.3f} s  tau = {r.tau:6.3f} s  "
                f'J = {r.cost:9.2f}  {outcome}'
            )
        limit = fastest_no_burn_optimum(result)
        print(f'no burn needed up to {limit:.3f} rad/s' if limit else 'every speed needs a burn')
    return 0
