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
``pendulum-ros dp``: the full-information optimal bang-bang policy (the paper's Fig. 1).

Value iteration (semi-Lagrangian, bilinear interpolation) over (theta, theta')
with u in {-u_max, 0, u_max} and the paper's running cost; saves value and
policy as NPZ and simulates the two Fig. 1 starts under the policy.
"""

from __future__ import annotations

import argparse

from .common import (
    add_output_arguments,
    add_params_argument,
    add_subcommand,
    DURATION,
    in_range,
    json_text,
    params_from_arguments,
    stderr_progress,
)
from ..core.dp import DPSettings, FIG1_STARTS, save_npz, simulate_policy, solve

#: Declared ranges (1001 x 1001 nodes take about 0.3 GB; refused before any work).
N_THETA = in_range(8, 1001, 'grid points', integer=True)
N_OMEGA = in_range(5, 1001, 'grid points', integer=True)
OMEGA_MAX = in_range(0.0, 100.0, 'rad/s', above=True)
DP_STEP = in_range(1e-3, 0.5, 's')


def register(subparsers) -> None:
    """Add the ``dp`` subcommand."""
    parser = add_subcommand(subparsers, 'dp', 'dynamic-programming benchmark policy', __doc__)
    parser.add_argument(
        '--n-theta',
        type=N_THETA,
        default=DPSettings.n_theta,
        help='grid points in theta (default %(default)s)',
    )
    parser.add_argument(
        '--n-omega',
        type=N_OMEGA,
        default=DPSettings.n_omega,
        help="grid points in theta' (default %(default)s)",
    )
    parser.add_argument(
        '--omega-max',
        type=OMEGA_MAX,
        default=DPSettings.omega_max,
        metavar='RAD_S',
        help="grid covers |theta'| <= this (default %(default)s)",
    )
    parser.add_argument(
        '--dt',
        type=DP_STEP,
        default=DPSettings.dt,
        metavar='S',
        help='DP time step (default %(default)s s)',
    )
    parser.add_argument(
        '--duration',
        type=DURATION,
        default=20.0,
        metavar='S',
        help='length of the Fig. 1 runs (default 20 s)',
    )
    add_params_argument(parser)
    add_output_arguments(parser, 'FILE.npz', 'write value function and policy (NPZ)')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Solve, save and simulate the DP policy; return the exit status."""
    params = params_from_arguments(args)
    settings = DPSettings(
        n_theta=args.n_theta, n_omega=args.n_omega, omega_max=args.omega_max, dt=args.dt
    )
    result = solve(params, settings, progress=stderr_progress)
    if args.out:
        save_npz(result, args.out)
    runs = {
        name: simulate_policy(result, params, start, args.duration).summary()
        for name, start in FIG1_STARTS.items()
    }
    summary = {**result.summary(), 'runs': runs, 'out': str(args.out) if args.out else None}
    if args.json:
        print(json_text(summary))
    else:
        s = result.summary()
        print(
            f'DP on {s["grid"][0]} x {s["grid"][1]}: {s["iterations"]} iterations, '
            f'residual {s["residual"]:.2g} J, '
            f'control on at {100 * s["fraction_on"]:.1f} % of nodes'
        )
        for name, r in runs.items():
            where = (
                f'enters the feedback region at t = {r["entered_feedback_region_at"]:.2f} s'
                if r['entered_feedback_region_at'] is not None
                else 'never enters the feedback region'
            )
            caught = 'caught' if r['caught'] else 'not caught'
            print(
                f'  {name} start {r["start"]}: {where}, {caught}, '
                f'cost {r["cost_until_region"]:.1f}'
            )
    return 0
