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
``pendulum-ros plot FIGURE``: the paper's figures as PNG, SVG or PDF (headless).

FIGURE is fig1 (DP policy map with the two Fig. 1 runs; from --dp FILE.npz or
a fresh DP) or fig3 (trips from the boundary, t1 and tau against the
boundary speed, the minimal set; from --sweep FILE.csv or a fresh
optimisation, and --table). The first positional names what to plot so that
recordings (RUN.mcap) can be added as another kind of target.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import UsageError, writable_path

# The figure modules (scipy, matplotlib) are imported where they are used: every
# pendulum-ros command builds this parser, and `inspect RUN` should not pay for them.


def figure_path(text: str) -> Path:
    path = writable_path(text)
    if path.suffix.lower() not in ('.png', '.svg', '.pdf'):
        raise argparse.ArgumentTypeError(
            f'{text!r}: the figure file must end in .png, .svg or .pdf'
        )
    return path


def register(subparsers) -> None:
    FIGURES = {  # names as in pendulum_ros.plotting.FIGURES (not imported here: matplotlib)
        'fig1': 'DP policy map, homoclinic orbit and the two Fig. 1 runs',
        'fig3': 'trips from the boundary, t1/tau against the boundary speed, the minimal set',
        'RUN': 'a recorded run (bag folder or .mcap): Fig. 4 + phase portrait; a learning session: Fig. 5',
    }

    parser = subparsers.add_parser(
        'plot', help="draw the paper's figures", description=__doc__.split('\n\n')[1]
    )
    parser.add_argument(
        'figure', metavar='FIGURE', help='; '.join(f'{k}: {v}' for k, v in FIGURES.items())
    )
    parser.add_argument(
        '--out', type=figure_path, required=True, metavar='FILE', help='output .png, .svg or .pdf'
    )
    parser.add_argument(
        '--dp',
        type=Path,
        metavar='FILE.npz',
        help='fig1: DP result from `pendulum-ros dp --out` (default: solve a 101 x 101 DP)',
    )
    parser.add_argument(
        '--sweep',
        type=Path,
        metavar='FILE.csv',
        help="fig3: optimize result (default: optimise the paper's 31 speeds)",
    )
    parser.add_argument(
        '--table',
        type=Path,
        metavar='FILE.yaml',
        help='fig3: protocol table (default: config/protocols.yaml); RUN: the table for Fig. 4, the offline table drawn beside the learned one for Fig. 5',
    )
    parser.add_argument(
        '--optimum',
        action='store_true',
        help="Fig. 5: also draw optimize_speeds at each learned row's centre (a few s per row)",
    )
    parser.add_argument(
        '--params',
        type=Path,
        default=None,
        metavar='FILE',
        help='parameter file (default: config/pendulum.yaml)',
    )
    parser.add_argument('--json', action='store_true', help='JSON summary on stdout')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    prog = 'pendulum-ros plot'
    if (
        args.figure.endswith('.mcap') or Path(args.figure).is_dir()
    ):  # a recorded run: Fig. 4 + phase portrait
        from ..recording.figures import plot_run_command

        return plot_run_command(
            Path(args.figure), args.out, args.params, args.table, args.json, args.optimum
        )
    import numpy as np

    from ..core.dp import DPSettings, FIG1_STARTS, load_npz, simulate_policy, solve
    from ..core.optimize import load_result, optimize_speeds, PAPER_SPEEDS, stderr_progress
    from ..core.params import load_params
    from ..core.protocols import load_table
    from ..core.simulator import simulate_from_boundary
    from ..paths import default_params_file, default_table_file
    from ..plotting import figure_policy, figure_protocols, FIGURES, save_figure

    if args.figure not in FIGURES:
        raise UsageError(
            f'{prog}: error: unknown figure {args.figure!r}; choose from {", ".join(FIGURES)}'
        )
    params = load_params(args.params or default_params_file())
    info: dict = {'figure': args.figure, 'out': str(args.out)}
    if args.figure == 'fig1':
        result = (
            load_npz(args.dp)
            if args.dp
            else solve(params, DPSettings(n_theta=101, n_omega=101), progress=stderr_progress)
        )
        runs = {
            name: simulate_policy(result, params, start) for name, start in FIG1_STARTS.items()
        }
        figure = figure_policy(result, runs, params)
        info['runs'] = {name: r.summary() for name, r in runs.items()}
    else:
        table = load_table(args.table or default_table_file())
        if args.sweep:
            rows = load_result(args.sweep)
            speeds, t1, tau, _, caught = (np.array(c) for c in zip(*rows))
        else:
            sweep = optimize_speeds(PAPER_SPEEDS, params, progress=stderr_progress)
            speeds, t1, tau, caught = (sweep.column(c) for c in ('speed', 't1', 'tau', 'caught'))
        shown = np.unique(np.round(np.linspace(0.5, table.coverage[1], 8), 2))
        trips = [simulate_from_boundary(params, table, float(v), duration=3.0) for v in shown]
        figure = figure_protocols(speeds, t1, tau, caught.astype(bool), table, trips, params)
        info['protocols'] = len(table)
    save_figure(figure, args.out)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(f'wrote {args.out}')
    return 0
