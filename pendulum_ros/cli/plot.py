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
a fresh DP), fig3 (trips from the boundary, t1 and tau against the boundary
speed, the minimal set; from --sweep FILE.csv or a fresh optimisation, and
--table), or a recorded run (bag folder or .mcap): Fig. 4 of a run, Fig. 5 of
a learning session, or a catch-rate sweep (the JSON of ``pendulum-ros
robustness --json``, recognised by its format field): catch rate and failure
reasons against each swept axis.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    add_params_argument,
    add_subcommand,
    input_file,
    json_text,
    params_from_arguments,
    truncation_status,
    UsageError,
    writable_path,
)
from ..core.protocols import load_table
from ..paths import default_table_file

# The figure modules (scipy, matplotlib) are imported where they are used: every
# pendulum-ros command builds this parser, and `inspect RUN` should not pay for them.

FIGURES = {
    'fig1': 'DP policy map, homoclinic orbit and the two Fig. 1 runs',
    'fig3': 'trips from the boundary, t1/tau against the boundary speed, the minimal set',
}
TARGETS = {
    **FIGURES,
    'RUN': 'a recorded run (bag folder or .mcap): Fig. 4 + phase portrait; '
    'a learning session: Fig. 5',
    'SWEEP.json': 'a catch-rate sweep from `pendulum-ros robustness --json`: catch rate '
    'with Wilson bands and failure reasons against each swept axis',
    'SWEEP_DIR': 'a `pendulum-ros sweep` folder: catch-rate curves or heat map, t1/tau curves, '
    'or trials-to-finish distributions (docs/sweeps.md)',
}


def figure_path(text: str) -> Path:
    """Parse a writable figure file name ending in .png, .svg or .pdf."""
    path = writable_path(text)
    if path.suffix.lower() not in ('.png', '.svg', '.pdf'):
        raise argparse.ArgumentTypeError(
            f'{text!r}: the figure file must end in .png, .svg or .pdf'
        )
    return path


def register(subparsers) -> None:
    parser = add_subcommand(subparsers, 'plot', "draw the paper's figures", __doc__)
    parser.add_argument(
        'figure', metavar='FIGURE', help='; '.join(f'{k}: {v}' for k, v in TARGETS.items())
    )
    parser.add_argument(
        '--out', type=figure_path, required=True, metavar='FILE', help='output .png, .svg or .pdf'
    )
    parser.add_argument(
        '--dp',
        type=input_file,
        metavar='FILE.npz',
        help='fig1: DP result from `pendulum-ros dp --out` (default: solve a 101 x 101 DP)',
    )
    parser.add_argument(
        '--sweep',
        type=input_file,
        metavar='FILE.csv',
        help="fig3: optimize result (default: optimise the paper's 31 speeds)",
    )
    parser.add_argument(
        '--table',
        type=input_file,
        metavar='FILE.yaml',
        help='fig3: protocol table (default: config/protocols.yaml); RUN: the table for Fig. 4, '
        'the offline table drawn beside the learned one for Fig. 5',
    )
    parser.add_argument(
        '--optimum',
        action='store_true',
        help="Fig. 5: also draw optimize_speeds at each learned row's centre (a few s per row)",
    )
    add_params_argument(parser)
    parser.add_argument('--json', action='store_true', help='JSON summary on stdout')
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Draw the figure ``args.figure`` names into ``args.out``; return the exit status."""
    if (Path(args.figure) / 'sweep.json').is_file():  # a `pendulum-ros sweep` folder
        from .sweep import plot_sweep_folder

        return plot_sweep_folder(Path(args.figure), args.out, args.json)
    if args.figure.endswith('.mcap') or Path(args.figure).is_dir():
        return plot_recording(Path(args.figure), args)
    if args.figure.lower().endswith('.json'):
        try:  # a FIFO would block the read; a sweep is a regular file
            sweep_path = input_file(args.figure)
        except argparse.ArgumentTypeError as error:
            raise UsageError(f'pendulum-ros plot: error: {error}') from None
        return plot_sweep(sweep_path, args)
    if args.figure not in FIGURES:
        raise UsageError(
            f'pendulum-ros plot: error: unknown figure {args.figure!r}; '
            f'choose from {", ".join(FIGURES)}'
        )
    from ..plotting.save import save_figure

    params = params_from_arguments(args)
    info: dict = {'figure': args.figure, 'out': str(args.out)}
    if args.figure == 'fig1':
        figure = policy_figure(args, params, info)
    else:
        figure = protocols_figure(args, params, info)
    save_figure(figure, args.out)
    if args.json:
        print(json_text(info))
    else:
        print(f'wrote {args.out}')
    return 0


def policy_figure(args: argparse.Namespace, params, info: dict):
    """Fig. 1 from --dp or a fresh 101 x 101 DP; the runs' summaries go into ``info``."""
    from .common import stderr_progress
    from ..core.dp import DPSettings, FIG1_STARTS, load_npz, simulate_policy, solve
    from ..plotting.paper import figure_policy

    result = (
        load_npz(args.dp)
        if args.dp
        else solve(params, DPSettings(n_theta=101, n_omega=101), progress=stderr_progress)
    )
    runs = {name: simulate_policy(result, params, start) for name, start in FIG1_STARTS.items()}
    info['runs'] = {name: r.summary() for name, r in runs.items()}
    return figure_policy(result, runs, params)


def protocols_figure(args: argparse.Namespace, params, info: dict):
    """Fig. 3 from --sweep or a fresh optimisation of the paper's speeds, and --table."""
    import numpy as np

    from .common import stderr_progress
    from ..core.optimize import optimize_speeds, PAPER_SPEEDS
    from ..core.optimum_file import load_result
    from ..core.simulator import simulate_from_boundary
    from ..plotting.paper import figure_protocols

    table = load_table(args.table or default_table_file())
    if args.sweep:
        rows = load_result(args.sweep)
        speeds, t1, tau, _, caught = (np.array(c) for c in zip(*rows))
    else:
        sweep = optimize_speeds(PAPER_SPEEDS, params, progress=stderr_progress)
        speeds, t1, tau, caught = (sweep.column(c) for c in ('speed', 't1', 'tau', 'caught'))
    shown = np.unique(np.round(np.linspace(0.5, table.coverage[1], 8), 2))
    trips = [simulate_from_boundary(params, table, float(v), duration=3.0) for v in shown]
    info['protocols'] = len(table)
    return figure_protocols(speeds, t1, tau, caught.astype(bool), table, trips, params)


def plot_sweep(path: Path, args: argparse.Namespace) -> int:
    """Draw a catch-rate sweep's JSON (refused in one line if it is not one); return 0."""
    from ..core.catch_rate import load_sweep
    from ..plotting.catch_rate import figure_catch_rate
    from ..plotting.save import save_figure

    document = load_sweep(path)
    save_figure(figure_catch_rate(document), args.out)
    info = {
        'figure': 'catch_rate',
        'sweep': str(path),
        'out': str(args.out),
        'axes': list(document['axes']),
        'tables': document['tables'],
        'points': len(document['points']),
    }
    print(json_text(info) if args.json else f'wrote {args.out}')
    return 0


def plot_recording(path: Path, args: argparse.Namespace) -> int:
    """
    Draw a recorded run: Fig. 5 for a learning session, else Fig. 4; return the exit status.

    The exit status is 2 for a truncated run (the figure is still written).
    """
    from ..plotting.run import figure_run, RUN_FIGURE_DPI
    from ..plotting.save import save_figure
    from ..recording.learning import is_learning_run
    from ..recording.run import load_run, run_table

    run = load_run(path)
    params = params_from_arguments(args)
    recovery = run.mcap.recovery.describe()
    info = {'run': str(run.mcap.path), 'out': str(args.out)}
    if is_learning_run(run):
        data = plot_learning(run, args.out, params, args.table, args.optimum)
        info.update(
            figure='fig5',
            recovery=recovery,
            learned_rows=len(data['bars']),
            trials=len(data['trials']),
            reference=data['reference'],
        )
    else:
        table, _ = run_table(run, args.table)
        save_figure(figure_run(run, params, table), args.out, dpi=RUN_FIGURE_DPI, tight=False)
        info['recovery'] = recovery
    print(json_text(info) if args.json else f'wrote {args.out} ({recovery})')
    return truncation_status(run.mcap, 'pendulum-ros plot')


def plot_learning(
    run, out: Path, params, reference_path: Path | None, optimum: bool = False
) -> dict:
    """
    Write Fig. 5 of ``run`` to ``out``; return the figure's data.

    The offline reference is ``reference_path`` or the shipped table; with
    ``optimum``, ``optimize_speeds`` at each learned row's centre (a few s per row).
    """
    from ..plotting.learning import learning_figure
    from ..plotting.save import save_figure
    from ..recording.learning import learner_record

    path = reference_path or default_table_file()
    reference = load_table(path)
    shipped = 'shipped ' if reference_path is None else ''
    name = f'{shipped}table {Path(path).name} (rows clipped to the range)'
    learned = learner_record(run).table
    best = (
        optimum_at_row_centres(learned, params)
        if optimum and learned is not None and len(learned)
        else None
    )
    result = learning_figure(run, params, reference, name, best)
    save_figure(result.figure, out)
    return result.data


def optimum_at_row_centres(table, params):
    """Return ``optimize_speeds`` at each row's centre speed: (speeds, t1, tau, caught)."""
    import numpy as np

    from ..core.optimize import optimize_speeds

    speeds = np.array([0.5 * (row.v_min + row.v_max) for row in table])
    sweep = optimize_speeds(speeds, params)
    return speeds, sweep.column('t1'), sweep.column('tau'), sweep.column('caught').astype(bool)
