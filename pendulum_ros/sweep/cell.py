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
One cell as a task, and its folder in the sweep.

:func:`run_cell` is what a Dask worker runs: the kind's ``run`` in a fresh
temporary folder, any exception or timeout turned into a failed outcome with
its message, and the folder's files carried back in the outcome (so workers on
other hosts need no shared file system). :func:`write_cell` is the client's
side: the files and ``result.json`` go into a temporary folder that is renamed
to ``cells/NNNNN``, and the ``done`` marker is written last. A folder without
``done`` is never taken for a finished cell, and a second outcome of a cell
(a rerun of a task whose worker died after it finished) is dropped.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
import socket
import tempfile
import threading
import time
import uuid

from .graph import GRAPH
from .kinds import KINDS_IN_PROCESS
from ..core.files import atomic_write_text

KINDS = {**KINDS_IN_PROCESS, GRAPH.name: GRAPH}
DONE = 'done'
RESULT = 'result.json'


def one_line(text: str) -> str:
    """Return ``text`` on one line (an error message for the results table)."""
    return ' '.join(str(text).split())


def worker_name() -> str:
    """Return the Dask worker's address, or this host's name outside a worker."""
    try:
        from distributed import get_worker

        return get_worker().address
    except (ImportError, ValueError):
        return socket.gethostname()


def call_with_timeout(function, args: tuple, timeout: float):
    """
    Return ``function(*args)``, raising TimeoutError after ``timeout`` s.

    The call runs in a thread of its own; a thread cannot be stopped, so a call
    past its time finishes in the background and its result is dropped.
    """
    box: dict = {}

    def target():
        try:
            box['value'] = function(*args)
        except BaseException as error:  # handed to the caller's thread
            box['error'] = error

    thread = threading.Thread(target=target, daemon=True, name='sweep-cell')
    thread.start()
    thread.join(timeout)
    if thread.is_alive():
        raise TimeoutError(f'the cell did not finish within {timeout:g} s')
    if 'error' in box:
        raise box['error']
    return box['value']


def collect_files(folder: Path) -> dict:
    """Return every regular file under ``folder`` as {relative path: bytes}."""
    files = {}
    for path in sorted(folder.rglob('*')):
        if path.is_file() and not path.is_symlink():
            files[str(path.relative_to(folder))] = path.read_bytes()
    return files


def run_cell(task: dict) -> dict:
    """
    Run one cell; return its outcome (never raises for a failure of the cell itself).

    ``task`` holds ``kind``, ``cell`` (index), ``coords``, ``seed``, ``values``
    (every field), ``columns`` (the figures to report) and ``timeout`` (s).
    The outcome: the task's coordinates, ``status`` (``ok`` or ``failed``),
    ``error``, the figures, ``wall_s``, ``worker``, ``domain_id`` (graph
    cells), ``started`` and ``finished`` (Unix time, s) and ``files``.
    """
    kind = KINDS[task['kind']]
    folder = Path(tempfile.mkdtemp(prefix='pendulum_ros_cell_'))
    outcome = {key: task[key] for key in ('cell', 'coords', 'seed')}
    outcome.update(worker=worker_name(), started=time.time(), error='', domain_id=None)
    start = time.perf_counter()
    figures: dict = {}
    try:
        if kind.own_timeout:
            figures = kind.run(task['values'], folder, task['timeout'])
        else:
            figures = call_with_timeout(kind.run, (task['values'], folder), task['timeout'])
        outcome['status'] = 'ok'
    except Exception as error:  # the cell failed: recorded, the sweep goes on
        outcome['status'] = 'failed'
        outcome['error'] = one_line(f'{type(error).__name__}: {error}')
    outcome['wall_s'] = time.perf_counter() - start
    outcome['finished'] = time.time()
    outcome['domain_id'] = figures.get('domain_id')
    outcome['figures'] = {name: figures.get(name) for name in task['columns']}
    try:
        outcome['files'] = collect_files(folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return outcome


def failed_outcome(task: dict, message: str) -> dict:
    """Return the outcome of a task that never produced one (e.g. its workers kept dying)."""
    now = time.time()
    return {
        **{key: task[key] for key in ('cell', 'coords', 'seed')},
        'status': 'failed',
        'error': one_line(message),
        'worker': '',
        'started': now,
        'finished': now,
        'wall_s': 0.0,
        'domain_id': None,
        'figures': dict.fromkeys(task['columns']),
        'files': {},
    }


def cell_folder(sweep_dir: Path, index: int) -> Path:
    """Return the folder of cell ``index``."""
    return Path(sweep_dir) / 'cells' / f'{index:05d}'


def write_cell(sweep_dir: Path, outcome: dict) -> bool:
    """
    Store a cell's outcome; return False if the cell was finished already (dropped).

    Temporary folder, then rename, then the ``done`` marker, so a reader (and
    ``--resume``) takes a cell as finished only when all of it is there.
    """
    final = cell_folder(sweep_dir, outcome['cell'])
    if (final / DONE).exists():
        return False
    temporary = final.parent / f'.{final.name}.{uuid.uuid4().hex}'
    temporary.mkdir(parents=True)
    for name, data in outcome['files'].items():
        path = temporary / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    result = {key: value for key, value in outcome.items() if key != 'files'}
    result['files'] = sorted(outcome['files'])
    (temporary / RESULT).write_text(json.dumps(result, indent=1) + '\n')
    if final.exists():  # an unfinished folder (no done marker) of an interrupted client
        shutil.rmtree(final)
    os.rename(temporary, final)
    atomic_write_text(final / DONE, f'{outcome["status"]}\n')
    return True


def finished_cells(sweep_dir: Path) -> dict:
    """Return {cell index: result} of every cell whose ``done`` marker is there."""
    results = {}
    for done in sorted((Path(sweep_dir) / 'cells').glob(f'[0-9]*/{DONE}')):
        result = json.loads((done.parent / RESULT).read_text())
        results[int(result['cell'])] = result
    return results


def forget_cell(sweep_dir: Path, index: int) -> None:
    """Remove a cell's folder (finished or not), so it is run again."""
    shutil.rmtree(cell_folder(sweep_dir, index), ignore_errors=True)
