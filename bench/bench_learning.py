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
Online learning: paper grid vs bisection over many seeds, table cost, graph wall time.

Run: source scripts/env.sh && python bench/bench_learning.py [--seeds 10] [--no-graph]

* in process (``run_learning_session``, what the lockstep graph equals trial for
  trial), every session a cell of a learning sweep (``pendulum_ros.sweep``) on a
  Dask LocalCluster of ``--workers`` processes: per strategy and seed over 0..5
  rad/s -- designed trials and total
  trips to a complete table, stuck sessions (incomplete or out of time),
  failed trials, recoveries, simulated time;
* the learned tables' true cost per configured bin against the bin optimum,
  the per-speed optima and the shipped offline table (``core.learning.report``;
  ground truth, for judging only);
* the wall time of one full default session (bisect, seed 1) in the lockstep
  node graph (plant + feedback + feedforward + learner processes), and whether
  its trials equal the in-process run's.
Prints; asserts nothing.
"""

import argparse
from dataclasses import asdict
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pendulum_ros.core.learning import LearnerConfig  # noqa: E402
from pendulum_ros.core.learning.report import cost_against_optimum  # noqa: E402
from pendulum_ros.core.learning.session import run_learning_session  # noqa: E402
from pendulum_ros.core.params import PendulumParams  # noqa: E402
from pendulum_ros.sweep import spec_from_mapping  # noqa: E402
from pendulum_ros.sweep.cell import cell_folder, KINDS  # noqa: E402
from pendulum_ros.sweep.runner import dask_client, run_sweep  # noqa: E402

MAX_SIM_TIME = 7200.0  # s: a session still going after 2 simulated hours counts as stuck


def sessions(seeds: list[int], workers: int) -> dict:
    """Run every (strategy, seed) session as a cell of one learning sweep; {job: summary}."""
    from pendulum_ros.core.protocols import load_table

    spec = spec_from_mapping(
        {
            'kind': 'learning',
            'name': 'bench_learning',
            'settings': {'v_min': 0.0, 'v_max': 5.0, 'max_sim_time': MAX_SIM_TIME},
            'axes': {'strategy': ['bisect', 'paper'], 'seed': seeds},
        },
        'bench_learning',
        ROOT,
        KINDS,
    )
    folder = Path(tempfile.mkdtemp(prefix='bench_learning_sweep_'))
    with dask_client(workers=workers) as client, open(os.devnull, 'w') as quiet:
        rows = run_sweep(spec, folder, client, stream=quiet)
    results = {}
    for row in rows:
        if row['status'] != 'ok':
            raise SystemExit(f'bench_learning: cell {row["cell"]} failed: {row["error"]}')
        table = load_table(cell_folder(folder, row['cell']) / 'learned_table.yaml')
        results[(row['strategy'], row['seed'])] = {**row, 'table': table.to_dict()}
    return results


def graph_session(seed: int) -> dict:
    """Run one full default session in the lockstep graph, as scripts/learn.sh (no recorder)."""
    exe = Path(os.environ['PENDULUM_ROS_PREFIX']) / 'lib' / 'pendulum_ros'
    work = Path(tempfile.mkdtemp(prefix='bench_learning_'))
    from pendulum_ros.sweep.graph import lease_domain

    lease = lease_domain()  # a domain no other graph on this host holds
    env = {**os.environ, 'ROS_DOMAIN_ID': str(lease.domain_id), 'PYTHONUNBUFFERED': '1'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    sim = ['--ros-args', '-p', 'use_sim_time:=true']
    state = work / 'learner_state.json'
    logs = {
        name: open(work / f'{name}.log', 'w')
        for name in ('feedback', 'feedforward', 'learner', 'plant')
    }
    commands = {
        'feedback': [str(exe / 'feedback'), *sim],
        'feedforward': [str(exe / 'feedforward'), *sim],
        'learner': [
            str(exe / 'learner'),
            *sim,
            '-p',
            f'seed:={seed}',
            '-p',
            f'state_file:={state}',
        ],
        'plant': [
            str(exe / 'plant'),
            '--ros-args',
            '-p',
            'clock_mode:=lockstep',
            '-p',
            'command_sources:=[feedback,feedforward,learner]',
            '-p',
            'stale_timeout:=30.0',
        ],
    }
    start = time.monotonic()
    processes = {
        name: subprocess.Popen(
            command, env=env, stdout=logs[name], stderr=subprocess.STDOUT, pass_fds=(lease.fd,)
        )
        for name, command in commands.items()
    }
    lease.release()  # the nodes hold it now, until the last of them exits
    try:
        processes['learner'].wait(timeout=3600)
    finally:
        wall = time.monotonic() - start
        for p in processes.values():
            if p.poll() is None:
                p.terminate()
        for p in processes.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    learner_log = (work / 'learner.log').read_text()
    line = next((x for x in learner_log.splitlines() if x.startswith('LEARNER_SUMMARY ')), None)
    plant_log = (work / 'plant.log').read_text()
    plant_line = next((x for x in plant_log.splitlines() if x.startswith('PLANT_SUMMARY ')), None)
    return {
        'wall_s': wall,
        'summary': json.loads(line.split(' ', 1)[1]) if line else None,
        'plant': json.loads(plant_line.split(' ', 1)[1]) if plant_line else None,
        'trials': json.loads(state.read_text())['trials'] if state.exists() else [],
        'work': str(work),
    }


def missed_speeds(table, speeds, params) -> list[float]:
    """Signed boundary speeds (rad/s) the table fires a protocol for that does not catch them."""
    from pendulum_ros.core.evaluate import evaluate_protocols

    rows = [table.lookup(v) for v in speeds]
    missed = [float(v) for v, r in zip(speeds, rows) if r is None]
    known = [(float(v), table[r]) for v, r in zip(speeds, rows) if r is not None]
    outcome = evaluate_protocols(
        np.array([v for v, _ in known]),
        np.array([p.t1 for _, p in known]),
        np.array([p.tau for _, p in known]),
        params,
        horizon=6.0,
    )
    return missed + [v for (v, _), caught in zip(known, outcome.caught) if not caught]


def describe(values) -> str:
    a = np.asarray(values, dtype=float)
    return f'median {np.median(a):7.1f}  min {a.min():6.0f}  max {a.max():6.0f}'


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--no-graph', action='store_true', help='skip the lockstep graph session')
    parser.add_argument(
        '--graph-only',
        action='store_true',
        help='only the lockstep graph session (and its in-process twin)',
    )
    args = parser.parse_args()
    params = PendulumParams()
    if args.graph_only:
        report_graph(params)
        return
    seeds = list(range(1, args.seeds + 1))
    jobs = [(s, seed) for s in ('bisect', 'paper') for seed in seeds]
    start = time.perf_counter()
    results = sessions(seeds, args.workers)
    print(
        f'in-process sessions over 0..5 rad/s: {len(jobs)} in '
        f'{time.perf_counter() - start:.0f} s wall ({args.workers} workers)'
    )
    for strategy in ('bisect', 'paper'):
        rows = [results[(strategy, seed)] for seed in seeds]
        print(f'\n{strategy}: {len(rows)} seeds')
        print(f'  designed trials to a complete table  {describe([r["trials"] for r in rows])}')
        print(f'  trips out of view (incl. free ones)  {describe([r["trips"] for r in rows])}')
        print(f'  failed trials (not caught)           {describe([r["failed"] for r in rows])}')
        recovered = sum(r['recovered'] for r in rows)
        stuck = sum(r['stuck'] for r in rows)
        print(
            f'  stuck trips, all recovered           {describe([r["stuck"] for r in rows])} '
            f'(recovered {recovered} of {stuck})'
        )
        print(f'  simulated time, s                    {describe([r["sim_time"] for r in rows])}')
        print(f'  wall time in process, s              {describe([r["wall_s"] for r in rows])}')
        stuck_sessions = [r['seed'] for r in rows if not r['complete']]
        print(f'  stuck (incomplete) sessions: {len(stuck_sessions)} {stuck_sessions or ""}')
        for r in rows:
            print(
                f'    seed {r["seed"]:2d}: {r["trials"]:4d} trials, {r["trips"]:4d} trips, '
                f'{r["failed"]:3d} failed, {r["stuck"]} stuck/{r["recovered"]} recovered, '
                f'{r["bins_covered"]}/{r["bins"]} bins, {r["sim_time"]:7.1f} s sim'
            )
    bisect_median = np.median([results[('bisect', s)]['trials'] for s in seeds])
    paper_median = np.median([results[('paper', s)]['trials'] for s in seeds])
    print(f'\ntrials ratio paper / bisect (medians): {paper_median / bisect_median:.1f}x')

    from pendulum_ros.core.protocols import load_table, table_from_dict
    from pendulum_ros.paths import default_table_file

    cache: dict = {}
    start = time.perf_counter()
    bins = LearnerConfig().bins()
    shipped = load_table(default_table_file())
    print(
        '\ncost of the learned tables per bin (mean true J over 5 speeds of the bin): '
        'learned / bin optimum - 1, median and worst over seeds; in brackets '
        'learned / mean per-speed optimum - 1 and learned / shipped offline table - 1'
    )
    for strategy in ('bisect', 'paper'):
        per_bin: dict = {}
        misses: dict = {}
        for seed in seeds:
            table = table_from_dict(results[(strategy, seed)]['table'])
            for c in cost_against_optimum(
                table, params, bins=bins, reference=shipped, cache=cache
            ):
                key = (c.v_low, c.v_high)
                per_bin.setdefault(key, []).append(
                    (c.excess, c.per_speed_excess, c.reference_excess)
                )
                misses[key] = misses.get(key, 0) + (not c.caught)
        print(f'  {strategy}:')
        for (low, high), values in sorted(per_bin.items()):
            excess = [e for e, _, _ in values if e is not None]
            per_speed = [s for _, s, _ in values if s is not None]
            offline = [o for _, _, o in values if o is not None]
            if not excess:
                print(
                    f'    {low:4.2f}-{high:4.2f}  ({len(values)} tables)  bin optimum infeasible'
                )
                continue
            print(
                f'    {low:4.2f}-{high:4.2f}  ({len(values):2d} tables)  '
                f'median {100 * np.median(excess):+7.2f} %  worst {100 * max(excess):+7.2f} %'
                f'   [per-speed {100 * np.median(per_speed):+7.2f} %, '
                f'offline table {100 * np.median(offline):+7.2f} %]'
                f'   tables missing a sampled speed: {misses[(low, high)]}'
            )
    print(f'  (cost evaluation {time.perf_counter() - start:.0f} s)')

    print(
        '\nspeeds missed by the learned tables on a 0.025 rad/s grid over 0..5 rad/s, '
        'both directions (exact evaluator):'
    )
    grid = np.round(0.025 * np.arange(1, 201), 6)  # rad/s, 0.025 ... 5.0
    speeds = np.concatenate([grid, -grid])
    for strategy in ('bisect', 'paper'):
        missed = [
            missed_speeds(table_from_dict(results[(strategy, seed)]['table']), speeds, params)
            for seed in seeds
        ]
        print(
            f'  {strategy}: tables missing none: {sum(not m for m in missed)} of {len(missed)}; '
            f'missed per table: median {np.median([len(m) for m in missed]):.0f} of {speeds.size}'
        )

    if not args.no_graph:
        report_graph(params)


def report_graph(params) -> None:
    graph = graph_session(1)
    start = time.perf_counter()
    reference = run_learning_session(params, LearnerConfig(seed=1), max_sim_time=MAX_SIM_TIME)
    in_process = time.perf_counter() - start
    ref_trials = [asdict(t) for t in reference.learner.trials]
    simulated = graph['plant']['simulated_s'] if graph['plant'] else float('nan')
    print(
        '\nlockstep graph, full default session (bisect, seed 1, 0..5 rad/s): '
        f'{graph["wall_s"]:.0f} s wall for {simulated:.0f} s simulated '
        f'({simulated / graph["wall_s"]:.2f}x real time); in process {in_process:.1f} s'
    )
    print(f'  graph summary: {graph["summary"]}')
    print(
        f'  trials equal to the in-process session: {graph["trials"] == ref_trials} '
        f'({len(graph["trials"])} vs {len(ref_trials)})'
    )
    print(f'  logs: {graph["work"]}')


if __name__ == '__main__':
    main()
