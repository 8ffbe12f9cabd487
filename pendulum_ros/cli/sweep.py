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
``pendulum-ros sweep SPEC.yaml``: a grid of experiments, every cell a task on Dask.

The spec names the kind (robustness, learning, optimize or graph), its fixed
settings and the grid's axes (docs/sweeps.md). The cells run on a LocalCluster
of one worker process per core, or with --scheduler tcp://HOST:8786 on an
existing Dask cluster. Writes into the sweep folder: spec.yaml (the spec as
given), sweep.json (as checked), cells/NNNNN/ (each cell's result and files)
and the results table results.csv and results.parquet. --resume SWEEP_DIR runs
the cells without a finished result (--retry-failed: and the failed ones).
Exit status 1 if a cell failed.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import json
from pathlib import Path
import re

from .common import add_subcommand, UsageError
from ..core.files import atomic_write_text

SCHEDULER_PATTERN = re.compile(r'(tcp|tls|ucx|inproc)://[^\s/]+')


def scheduler_address(text: str) -> str:
    """Argparse type: a Dask scheduler address such as tcp://HOST:8786."""
    if not SCHEDULER_PATTERN.fullmatch(text):
        raise argparse.ArgumentTypeError(f'{text!r}: expected a scheduler address tcp://HOST:PORT')
    return text


def worker_count(text: str) -> int:
    """Argparse type: a number of local worker processes, 1..1024."""
    if not text.isdigit() or not 1 <= int(text) <= 1024:
        raise argparse.ArgumentTypeError(f'{text!r}: expected a whole number of workers, 1..1024')
    return int(text)


def register(subparsers) -> None:
    parser = add_subcommand(subparsers, 'sweep', 'a grid of experiments on Dask', __doc__)
    parser.add_argument('spec', nargs='?', metavar='SPEC.yaml', help='the sweep spec')
    parser.add_argument(
        '--out',
        type=Path,
        metavar='DIR',
        help='the sweep folder, must not exist (default runs/sweep_<name>_<date-time>)',
    )
    parser.add_argument(
        '--resume', type=Path, metavar='SWEEP_DIR', help='run the cells without a finished result'
    )
    parser.add_argument(
        '--retry-failed', action='store_true', help='with --resume: run the failed cells again too'
    )
    parser.add_argument(
        '--scheduler',
        type=scheduler_address,
        metavar='tcp://HOST:PORT',
        help='an existing Dask scheduler (default: a LocalCluster on this machine)',
    )
    parser.add_argument(
        '--workers',
        type=worker_count,
        metavar='N',
        help='LocalCluster worker processes (default: one per core)',
    )
    parser.set_defaults(run=run)


def sweep_folder(args: argparse.Namespace, spec) -> Path:
    """Return the new sweep folder (not created yet), or refuse it in one line."""
    out = args.out or Path('runs') / f'sweep_{spec.name}_{datetime.now():%Y%m%d-%H%M%S}'
    if out.exists():
        raise UsageError(f'pendulum-ros sweep: error: {out} exists already; choose another --out')
    if not out.parent.is_dir() and args.out is not None:
        raise UsageError(f'pendulum-ros sweep: error: folder {str(out.parent)!r} does not exist')
    return out


def run(args: argparse.Namespace) -> int:
    """Check the spec, run its cells, write the table; return 0, or 1 if a cell failed."""
    from ..sweep import load_sweep_spec, spec_of_folder
    from ..sweep.runner import dask_client, run_sweep

    if (args.spec is None) == (args.resume is None):
        raise UsageError('pendulum-ros sweep: error: give either SPEC.yaml or --resume SWEEP_DIR')
    if args.retry_failed and args.resume is None:
        raise UsageError('pendulum-ros sweep: error: --retry-failed goes with --resume')
    if args.scheduler and args.workers:
        raise UsageError('pendulum-ros sweep: error: --workers is for the LocalCluster only')
    if args.resume is not None:
        if args.out is not None:
            raise UsageError('pendulum-ros sweep: error: --resume writes into SWEEP_DIR, no --out')
        spec = spec_of_folder(args.resume)
        folder = args.resume
    else:
        spec = load_sweep_spec(args.spec)
        folder = sweep_folder(args, spec)
    with dask_client(args.scheduler, args.workers) as client:  # before anything is written
        if args.resume is None:
            try:
                folder.mkdir(parents=args.out is None)
            except OSError as error:
                raise UsageError(
                    f'pendulum-ros sweep: error: {folder}: {error.strerror}'
                ) from None
            atomic_write_text(folder / 'spec.yaml', Path(args.spec).read_text())
        cells = len(spec.cells())
        where = args.scheduler or f'a LocalCluster of {args.workers or "one worker per core"}'
        print(f'sweep: {spec.kind}, {cells} cells, into {folder}, on {where}', flush=True)
        rows = run_sweep(spec, folder, client, retry_failed=args.retry_failed)
    failed = [row for row in rows if row['status'] != 'ok']
    print(
        f'sweep: {len(rows) - len(failed)} of {len(rows)} cells ok, {len(failed)} failed; '
        f'table {folder / "results.csv"} and results.parquet'
    )
    for row in failed[:10]:
        print(f'  cell {row["cell"]}: {row["status"]}: {row["error"]}')
    return 1 if failed else 0


def plot_sweep_folder(path: Path, out: Path, as_json: bool) -> int:
    """Draw a sweep folder's headline figure into ``out``; return 0."""
    from ..plotting.save import save_figure
    from ..plotting.sweep import figure_sweep
    from ..sweep import spec_of_folder
    from ..sweep.results import load_results

    spec = spec_of_folder(path)
    rows = load_results(path)
    figure, what = figure_sweep(spec.to_dict(), rows)
    save_figure(figure, out)
    info = {'figure': what, 'sweep': str(path), 'out': str(out), 'cells': len(rows)}
    print(json.dumps(info, indent=2) if as_json else f'wrote {out} ({what})')
    return 0
