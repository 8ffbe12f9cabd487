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
Sweeps of every kind through a real Dask scheduler and two real worker processes.

The scheduler and the workers are ``dask scheduler`` and ``dask worker``
subprocesses on 127.0.0.1 (no nanny, so a killed worker stays dead); each sweep
is ``pendulum-ros sweep --scheduler`` (its ``main``, in this process: the
client). With two workers: a graph
sweep of two lockstep graphs (which must run at once, each on its own ROS
domain), a robustness and an optimize sweep, then a learning sweep during which
one worker is killed. With the one worker left, every spec again. Each cell
must be in the results exactly once, with the same figures on one worker as on
two, in the CSV (read with the csv module) and the Parquet file (pyarrow).
"""

import csv
import json
from pathlib import Path
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import pytest

SPECS = {
    'graph': {
        'kind': 'graph',
        'seed': 2,
        'timeout': 240,
        'settings': {'duration': 1.2, 'record': False},
        'axes': {'kick': [3.0, -3.2]},
    },
    'robustness': {
        'kind': 'robustness',
        'seed': 5,
        'settings': {'trials': 300},
        'axes': {'sensor_noise_angle': [0.0, 0.01], 'friction': [0.0, 0.03]},
    },
    'optimize': {'kind': 'optimize', 'settings': {'hops': 3}, 'axes': {'speed': [2.5, -4.0]}},
    'learning': {
        'kind': 'learning',
        'settings': {'v_min': 0.0, 'v_max': 1.0},
        'axes': {'strategy': ['bisect', 'paper'], 'seed': {'from': 1, 'to': 2}},
    },
}
# Columns that tell where and when a cell ran, not what it found.
WHERE_AND_WHEN = ('wall_s', 'worker', 'domain_id', 'started', 'finished')


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return probe.getsockname()[1]


def dask_executable() -> str:
    beside = Path(sys.executable).parent / 'dask'
    return str(beside) if beside.exists() else shutil.which('dask')


def sweep(*arguments) -> int:
    """Run ``pendulum-ros sweep ARGUMENTS`` here; return its exit status."""
    from pendulum_ros.cli import main

    return main(['sweep', *map(str, arguments)])


def read_csv(folder: Path) -> list[dict]:
    with open(folder / 'results.csv', newline='') as stream:
        return list(csv.DictReader(stream))


def read_parquet(folder: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(folder / 'results.parquet').to_pylist()


def findings(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in WHERE_AND_WHEN} for row in rows]


class Cluster:
    """A dask scheduler and two dask workers, subprocesses on 127.0.0.1."""

    def __init__(self, root: Path):
        from distributed import Client

        self.address = f'tcp://127.0.0.1:{free_port()}'
        port = self.address.rsplit(':', 1)[1]
        dask = dask_executable()
        log = open(root / 'dask.log', 'w')
        quiet = ['--no-dashboard']
        self.scheduler = subprocess.Popen(
            [dask, 'scheduler', '--host', '127.0.0.1', '--port', port, *quiet],
            stdout=log,
            stderr=subprocess.STDOUT,
        )
        self.workers = [
            subprocess.Popen(
                [
                    dask,
                    'worker',
                    self.address,
                    '--nthreads',
                    '1',
                    '--no-nanny',
                    '--host',
                    '127.0.0.1',
                    '--name',
                    f'w{i}',
                    *quiet,
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
            )
            for i in (1, 2)
        ]
        self.client = Client(self.address, timeout='60s')
        self.client.wait_for_workers(2, timeout=90)

    def worker_addresses(self) -> set:
        return set(self.client.scheduler_info()['workers'])

    def close(self):
        self.client.close()
        for process in [*self.workers, self.scheduler]:
            if process.poll() is None:
                process.terminate()
        for process in [*self.workers, self.scheduler]:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                process.kill()


def write_spec(folder: Path, name: str) -> Path:
    import yaml

    path = folder / f'{name}.yaml'
    path.write_text(yaml.safe_dump(SPECS[name], sort_keys=False))
    return path


@pytest.fixture(scope='module')
def sweeps(tmp_path_factory):
    """Run every spec on two workers (killing one during learning), then on the survivor."""
    root = tmp_path_factory.mktemp('sweeps')
    cluster = Cluster(root)
    try:
        specs = {name: write_spec(root, name) for name in SPECS}
        two, one, status = {}, {}, {}
        started = time.monotonic()
        for name in ('graph', 'robustness', 'optimize'):
            two[name] = root / f'two_{name}'
            status[name] = sweep(specs[name], '--out', two[name], '--scheduler', cluster.address)
            print(f'{name} on two workers: {time.monotonic() - started:.0f} s', file=sys.stderr)
        two['learning'] = out = root / 'two_learning'
        before_kill = cluster.worker_addresses()
        box = {}
        thread = threading.Thread(
            target=lambda: box.update(
                status=sweep(specs['learning'], '--out', out, '--scheduler', cluster.address)
            )
        )
        thread.start()
        deadline = time.monotonic() + 120
        while not list(out.glob('cells/*/done')) and time.monotonic() < deadline:
            time.sleep(0.02)
        killed_mid_sweep = thread.is_alive() and len(list(out.glob('cells/*/done'))) < 4
        cluster.workers[1].send_signal(signal.SIGKILL)
        cluster.workers[1].wait()
        thread.join(timeout=300)
        status['learning'] = box.get('status')
        survivors = cluster.worker_addresses()
        print(f'learning, a worker killed: {time.monotonic() - started:.0f} s', file=sys.stderr)
        for name in SPECS:
            one[name] = root / f'one_{name}'
            status[f'one_{name}'] = sweep(
                specs[name], '--out', one[name], '--scheduler', cluster.address
            )
            print(f'{name} on one worker: {time.monotonic() - started:.0f} s', file=sys.stderr)
        yield {
            'root': root,
            'two': two,
            'one': one,
            'status': status,
            'killed_mid_sweep': killed_mid_sweep,
            'before_kill': before_kill,
            'survivors': survivors,
            'cluster': cluster,
            'specs': specs,
        }
    finally:
        cluster.close()


@pytest.mark.parametrize('name', list(SPECS))
def test_every_cell_once_with_the_figures_of_a_one_worker_run(sweeps, name):
    assert sweeps['status'][name] == sweeps['status'][f'one_{name}'] == 0
    two_csv, one_csv = read_csv(sweeps['two'][name]), read_csv(sweeps['one'][name])
    expected = 1
    for values in SPECS[name]['axes'].values():
        expected *= len(values) if isinstance(values, list) else values['to'] - values['from'] + 1
    assert [row['cell'] for row in two_csv] == [str(i) for i in range(expected)]
    assert all(row['status'] == 'ok' for row in two_csv + one_csv), two_csv + one_csv
    assert findings(two_csv) == findings(one_csv)
    two_parquet, one_parquet = read_parquet(sweeps['two'][name]), read_parquet(sweeps['one'][name])
    assert [row['cell'] for row in two_parquet] == list(range(expected))
    assert findings(two_parquet) == findings(one_parquet)
    # Each cell's folder is finished (its done marker) and holds its result.
    for i in range(expected):
        folder = sweeps['two'][name] / 'cells' / f'{i:05d}'
        assert (folder / 'done').read_text() == 'ok\n'
        assert json.loads((folder / 'result.json').read_text())['cell'] == i
    assert len(set(sweeps['one'][name].glob('cells/*/done'))) == expected


def test_two_graphs_ran_at_once_each_on_its_own_domain(sweeps):
    rows = read_parquet(sweeps['two']['graph'])
    a, b = rows
    assert a['started'] < b['finished'] and b['started'] < a['finished']  # overlapping
    assert a['worker'] != b['worker']
    assert a['domain_id'] != b['domain_id']
    assert a['ticks'] == b['ticks'] == 1200
    assert a['matches_reference'] and b['matches_reference']  # start.sh's exit status 0
    # Each cell carries its graph's story and node logs, and its domain was its own.
    for i, row in enumerate(rows):
        folder = sweeps['two']['graph'] / 'cells' / f'{i:05d}'
        story = (folder / 'script.log').read_text()
        assert f'ROS_DOMAIN_ID={row["domain_id"]})' in story
        assert (folder / 'logs').is_dir()


def test_a_worker_killed_mid_sweep_loses_no_cell(sweeps):
    assert sweeps['killed_mid_sweep']
    assert len(sweeps['before_kill']) == 2 and len(sweeps['survivors']) == 1
    rows = read_parquet(sweeps['two']['learning'])
    assert sorted(row['cell'] for row in rows) == list(range(4))
    assert all(row['status'] == 'ok' for row in rows)
    one_rows = read_parquet(sweeps['one']['learning'])
    assert {row['worker'] for row in one_rows} == sweeps['survivors']


def test_resume_reruns_only_unfinished_and_half_written_cells(sweeps):
    source = sweeps['one']['robustness']
    folder = sweeps['root'] / 'resumed'
    shutil.copytree(source, folder)
    before = {row['cell']: row for row in read_parquet(folder)}
    (folder / 'cells' / '00001' / 'done').unlink()  # half-written: no done marker
    shutil.rmtree(folder / 'cells' / '00002')  # never written
    (folder / 'cells' / '.00003.leftover').mkdir()  # a temporary folder of a killed client
    failed = folder / 'cells' / '00003' / 'result.json'  # a finished, failed cell
    failed.write_text(json.dumps({**json.loads(failed.read_text()), 'status': 'failed'}))
    address = sweeps['cluster'].address
    assert sweep('--resume', folder, '--scheduler', address) == 1  # cell 3 is still failed
    after = {row['cell']: row for row in read_parquet(folder)}
    assert sorted(after) == sorted(before)
    rerun = {c for c in after if after[c]['started'] != before[c]['started']}
    assert rerun == {1, 2} and after[3]['status'] == 'failed'
    assert not list((folder / 'cells').glob('.*'))
    assert sweep('--resume', folder, '--retry-failed', '--scheduler', address) == 0
    again = {row['cell']: row for row in read_parquet(folder)}
    assert {c for c in again if again[c]['started'] != after[c]['started']} == {3}
    assert findings(list(again.values())) == findings(list(before.values()))


@pytest.mark.parametrize(
    'name, figure',
    [
        ('graph', 'caught_share curves'),
        ('robustness', 'catch_rate heat map'),
        ('optimize', 't1 and tau curves'),
        ('learning', 'trials-to-finish distribution'),
    ],
)
def test_plot_draws_the_headline_figure_of_a_sweep_folder(sweeps, name, figure, tmp_path, capsys):
    from pendulum_ros.cli import main

    out = tmp_path / f'{name}.png'
    assert main(['plot', str(sweeps['two'][name]), '--out', str(out), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['figure'] == figure and info['cells'] == len(read_csv(sweeps['two'][name]))
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
