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
Sweep speed-up from one to two Dask workers, against the serial loop in this process.

Run: source scripts/env.sh && python -P bench/bench_sweep.py [--cells 8] [--trials 6000]
     [--graph-cells 4] [--no-graph | --graph-only] [--repeats 1]

For an in-process kind (robustness: ``--cells`` cells of ``--trials`` Monte
Carlo trials each) and for the graph kind (``--graph-cells`` lockstep runs of
scripts/start.sh, no recording): the wall time of the same cells run

* one after the other in this process (``run_cell`` in a loop: the baseline),
* by ``run_sweep`` on a LocalCluster of 1 worker process,
* by ``run_sweep`` on a LocalCluster of 2 worker processes,

each cluster started and warmed up (a cell per worker) before the clock
starts. Prints the ratios, whether the three tables agree, and the load
average (this machine is shared). Asserts nothing.
"""

import argparse
import os
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from pendulum_ros.sweep import spec_from_mapping  # noqa: E402
from pendulum_ros.sweep.cell import KINDS, run_cell  # noqa: E402
from pendulum_ros.sweep.runner import dask_client, run_sweep, tasks_of  # noqa: E402

WHERE_AND_WHEN = ('wall_s', 'worker', 'domain_id', 'started', 'finished', 'error')


def load() -> str:
    return ', '.join(f'{v:.1f}' for v in os.getloadavg())


def spec_of(document: dict):
    return spec_from_mapping(document, 'bench', Path.cwd(), KINDS)


def findings(rows):
    return [{k: v for k, v in row.items() if k not in WHERE_AND_WHEN} for row in rows]


def serial(spec) -> tuple[float, list]:
    start = time.perf_counter()
    outcomes = [run_cell(task) for task in tasks_of(spec)]
    wall = time.perf_counter() - start
    rows = [
        {'cell': o['cell'], **o['figures'], 'status': o['status'], 'error': o['error']}
        for o in outcomes
    ]
    return wall, rows


def on_cluster(spec, warm_spec, workers: int) -> tuple[float, list]:
    with dask_client(workers=workers) as client:
        client.wait_for_workers(workers)
        warm = tasks_of(warm_spec)
        for task in warm:  # every warm-up cell on every worker: each loads its kernels
            client.gather(
                [
                    client.submit(run_cell, task, pure=False, workers=[address])
                    for address in client.scheduler_info()['workers']
                ]
            )
        with tempfile.TemporaryDirectory(prefix='bench_sweep_') as folder:
            start = time.perf_counter()
            rows = run_sweep(spec, Path(folder), client, stream=open(os.devnull, 'w'))
            wall = time.perf_counter() - start
    keep = ['cell', *KINDS[spec.kind].columns(spec.settings), 'status', 'error']
    return wall, [{k: row[k] for k in keep} for row in rows]


def report(label: str, spec, warm_spec, repeats: int = 1) -> None:
    cells = len(spec.cells())
    print(f'{label}: {cells} cells; load average before {load()} on {os.cpu_count()} cores')
    best = {}
    for repeat in range(repeats):  # alternating order, the best of each: the load drifts
        order = ('serial', 1, 2) if repeat % 2 == 0 else (2, 1, 'serial')
        for what in order:
            wall, rows = serial(spec) if what == 'serial' else on_cluster(spec, warm_spec, what)
            if what not in best or wall < best[what][0]:
                best[what] = (wall, rows)
    (serial_s, serial_rows), (one_s, one_rows), (two_s, two_rows) = (
        best['serial'],
        best[1],
        best[2],
    )
    print(f'  serial loop in this process  {serial_s:7.1f} s')
    print(
        f'  LocalCluster, 1 worker       {one_s:7.1f} s  ({serial_s / one_s:.2f}x the serial loop)'
    )
    print(
        f'  LocalCluster, 2 workers      {two_s:7.1f} s  ({serial_s / two_s:.2f}x the serial '
        f'loop, {one_s / two_s:.2f}x 1 worker)'
    )
    same = findings(serial_rows) == findings(one_rows) == findings(two_rows)
    print(f'  the three tables agree: {same}; load average after {load()}')
    for rows in [] if same else (serial_rows, one_rows, two_rows):
        print('   ', [(r['cell'], r['status'], r.get('error') or '') for r in rows])


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--cells', type=int, default=8)
    parser.add_argument('--trials', type=int, default=6000)
    parser.add_argument('--graph-cells', type=int, default=4)
    parser.add_argument('--no-graph', action='store_true')
    parser.add_argument('--graph-only', action='store_true')
    parser.add_argument('--repeats', type=int, default=1, help='best of N, in alternating order')
    args = parser.parse_args()
    noise = [round(0.002 * i, 6) for i in range(args.cells)]
    robustness = {
        'kind': 'robustness',
        'seed': 1,
        'settings': {'trials': args.trials},
        'axes': {'sensor_noise_angle': noise},
    }
    warm = {
        'kind': 'robustness',
        'settings': {'trials': 50},
        'axes': {'sensor_noise_angle': [0.0, 0.001]},
    }
    for task in tasks_of(spec_of(warm)):  # this process loads the kernels too
        run_cell(task)
    if not args.graph_only:
        report(
            f'robustness, {args.trials} trials per cell',
            spec_of(robustness),
            spec_of(warm),
            args.repeats,
        )
    if not args.no_graph:
        kicks = [round(2.5 + 0.25 * i, 6) for i in range(args.graph_cells)]
        graph = {
            'kind': 'graph',
            'timeout': 600,
            'settings': {'duration': 3.0, 'record': False},
            'axes': {'kick': kicks},
        }
        label = 'graph, lockstep start.sh runs of 3 s, no recording'
        report(label, spec_of(graph), spec_of(warm), args.repeats)


if __name__ == '__main__':
    main()
