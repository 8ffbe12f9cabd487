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
Run a sweep's cells as tasks on Dask distributed, and keep every outcome.

Without ``scheduler`` a :class:`distributed.LocalCluster` runs them, one worker
process per core (one thread each); with ``scheduler`` (``tcp://HOST:8786``)
an existing cluster does. Every finished cell is stored at once
(:func:`~pendulum_ros.sweep.cell.write_cell`); a worker that dies has its tasks
rerun elsewhere by the scheduler, and a task that keeps killing workers is
recorded as failed. The table is written at the end from the cell folders, so
it holds each cell exactly once.
"""

from __future__ import annotations

from contextlib import contextmanager
import logging
import os
from pathlib import Path
import shutil
import sys
import time
import uuid

from .cell import failed_outcome, finished_cells, forget_cell, KINDS, write_cell
from .results import table_rows, write_results, write_sweep_file
from .spec import SweepSpec
from ..core.errors import ParameterError


class Progress:
    """A tqdm bar on a terminal (cells done / total, failures, time left), else plain lines."""

    def __init__(self, total: int, already: int, stream=None):
        self.stream = stream or sys.stderr
        self.total, self.done, self.failed = total, already, 0
        self.already = already
        self.start = time.monotonic()
        self.bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=already, unit='cell', file=self.stream)

    def update(self, outcome: dict) -> None:
        """Count one stored outcome and show it."""
        self.done += 1
        self.failed += outcome['status'] != 'ok'
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, refresh=False)
            self.bar.update(1)
            return
        elapsed = time.monotonic() - self.start
        left = elapsed / (self.done - self.already) * (self.total - self.done)
        print(
            f'sweep: {self.done}/{self.total} cells done, {self.failed} failed, '
            f'about {left:.0f} s left (cell {outcome["cell"]}: {outcome["status"]} '
            f'in {outcome["wall_s"]:.1f} s on {outcome["worker"]})',
            file=self.stream,
            flush=True,
        )

    def close(self) -> None:
        """End the bar."""
        if self.bar is not None:
            self.bar.close()


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None):
    """Yield a Dask client: of ``scheduler``, or of a LocalCluster of ``workers`` processes."""
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout='20s')
        except (OSError, TimeoutError) as error:
            message = ' '.join(str(error).split())
            raise ParameterError(f'cannot reach the Dask scheduler: {message}') from None
        with client:
            yield client
        return
    with (
        LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={'dashboard_address': ':0'},  # its HTTP server on a free port
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


def tasks_of(spec: SweepSpec) -> list[dict]:
    """Return every cell of ``spec`` as a task for :func:`~pendulum_ros.sweep.cell.run_cell`."""
    columns = KINDS[spec.kind].columns(spec.settings)
    return [
        {
            'kind': spec.kind,
            'cell': cell.index,
            'coords': cell.coords,
            'seed': cell.seed,
            'values': spec.cell_values(cell),
            'columns': list(columns),
            'timeout': spec.timeout,
        }
        for cell in spec.cells()
    ]


def run_sweep(
    spec: SweepSpec,
    sweep_dir: Path,
    client,
    stream=None,
    retry_failed: bool = False,
) -> list[dict]:
    """
    Run every cell of ``spec`` without a finished result in ``sweep_dir``.

    The finished cells of an earlier run are kept (with ``retry_failed``
    only the ``ok`` ones: failed cells run again too). Writes ``sweep.json``,
    each cell's folder and the results table; returns the table's rows.
    """
    from distributed import as_completed

    sweep_dir = Path(sweep_dir)
    (sweep_dir / 'cells').mkdir(parents=True, exist_ok=True)
    write_sweep_file(sweep_dir, spec)
    kept = {
        i: r
        for i, r in finished_cells(sweep_dir).items()
        if r['status'] == 'ok' or not retry_failed
    }
    for leftover in (sweep_dir / 'cells').glob('.*'):
        shutil.rmtree(leftover, ignore_errors=True)
    tasks = [task for task in tasks_of(spec) if task['cell'] not in kept]
    for task in tasks:
        forget_cell(sweep_dir, task['cell'])
    progress = Progress(len(tasks) + len(kept), len(kept), stream)
    token = uuid.uuid4().hex[:8]
    from .cell import run_cell

    futures = {
        client.submit(
            run_cell, task, key=f'{spec.name}-cell-{task["cell"]:05d}-{token}', pure=False
        ): task
        for task in tasks
    }
    try:
        for future in as_completed(futures):
            task = futures[future]
            try:
                outcome = future.result()
            except Exception as error:  # e.g. KilledWorker: the task took workers down
                outcome = failed_outcome(task, f'{type(error).__name__}: {error}')
            if write_cell(sweep_dir, outcome):
                progress.update(outcome)
    finally:
        progress.close()
        rows = table_rows(spec, finished_cells(sweep_dir))
        write_results(sweep_dir, spec, rows)
    return rows
