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
Catch-rate trials per second, and the single-candidate exact evaluation.

Ratios against baselines run in the same process: the compiled batch of
closed-loop trials against the reference simulator (one trial at a time), and
the compiled single-protocol evaluation against the batch evaluator on a batch
of one and the paper-style per-step odeint loop (bench/baseline.py). Wall and
CPU (process) time are both printed: this machine is shared. Last, the
repetitions over worlds as a robustness sweep (``pendulum_ros.sweep``) on a
Dask LocalCluster of ``--workers`` processes: its wall time against the same
cells in a loop in this process, and whether their figures agree.

Run: PYTHONPATH=. python bench/bench_robustness.py [--trials N] [--workers 2] [--no-sweep]
"""

import argparse
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import odeint_trip  # noqa: E402, I100 (the module beside this file)
from pendulum_ros.core.evaluate import evaluate_protocols  # noqa: E402
from pendulum_ros.core.params import PendulumParams  # noqa: E402
from pendulum_ros.core.protocols import load_table  # noqa: E402
from pendulum_ros.core.robustness import (  # noqa: E402
    batch_trials,
    reference_trial,
    trial_kicks,
    TrialScenario,
)
from pendulum_ros.core.trip_kernel import (  # noqa: E402
    evaluate_protocol,
    evaluate_protocols_compiled,
)
from pendulum_ros.core.uncertainty import Uncertainty  # noqa: E402
from pendulum_ros.paths import default_table_file  # noqa: E402


def timed(function, repeats=1):
    """Return (result, best wall s, best CPU s) over ``repeats`` calls."""
    best_wall = best_cpu = float('inf')
    for _ in range(repeats):
        wall, cpu = time.perf_counter(), time.process_time()
        result = function()
        best_wall = min(best_wall, time.perf_counter() - wall)
        best_cpu = min(best_cpu, time.process_time() - cpu)
    return result, best_wall, best_cpu


def trials_section(params, table, scenario, trials, scalar_trials):
    worlds = [
        ('default scenario, no uncertainty', Uncertainty()),
        (
            'sensor noise 0.01 rad, 0.1 rad/s + latency 20 ms',
            Uncertainty(sensor_noise_angle=0.01, sensor_noise_rate=0.1, sensor_latency=0.02),
        ),
    ]
    kicks = trial_kicks(0, trials, scenario)
    batch_trials(params, table, Uncertainty(), scenario, kicks[:4])  # compile (or load cache)
    for label, world in worlds:
        _, scalar_wall, scalar_cpu = timed(
            lambda: [
                reference_trial(params, table, world, scenario, kicks[i], i)
                for i in range(scalar_trials)
            ]
        )
        outcomes, wall, cpu = timed(
            lambda: batch_trials(params, table, world, scenario, kicks), repeats=3
        )
        steps = outcomes.decided_tick.mean()
        print(f'{label}: {trials} trials, mean {steps:.0f} steps from kick to decision')
        scalar_steps = round(scenario.duration / params.control_period) + 1
        scalar_step_ns = scalar_cpu / scalar_trials / scalar_steps * 1e9
        print(
            f'  reference simulator: {scalar_trials / scalar_wall:10.1f} trials/s wall '
            f'({scalar_trials / scalar_cpu:.1f} CPU, {scalar_step_ns:.0f} ns/step; it runs '
            f'the whole {scenario.duration:g} s, then judges)'
        )
        print(
            f'  compiled batch:      {trials / wall:10.0f} trials/s wall '
            f'({trials / cpu:.0f} CPU, {cpu / outcomes.decided_tick.sum() * 1e9:.0f} ns/step); '
            f'ratio {scalar_wall / scalar_trials * trials / wall:.0f}x wall, '
            f'{scalar_cpu / scalar_trials * trials / cpu:.0f}x CPU'
        )


def floor_section(steps=2_000_000):
    """Time a bare compiled RK4 step plus the cost's cosine: the libm-bound floor."""
    from pendulum_ros.core.trial_kernel import njit, rk4

    @njit
    def bare(n):
        theta, omega, total = 3.0, 3.0, 0.0
        for _ in range(n):
            total += np.cos(theta)
            theta, omega = rk4(theta, omega, 0.0, -10.0, 1.0, 0.0, 0.001)
        return total

    bare(10)
    _, wall, cpu = timed(lambda: bare(steps), repeats=3)
    print(
        f'floor: a bare compiled RK4 step with the cost cosine takes {cpu / steps * 1e9:.0f} ns '
        f'CPU ({wall / steps * 1e9:.0f} wall) on this machine now'
    )


def single_section(params):
    speed, t1, tau = 3.5, 0.4, 0.2  # rad/s, s, s
    evaluate_protocol(speed, t1, tau, params, horizon=6.0)  # compile (or load cache)
    _, paper, paper_cpu = timed(lambda: odeint_trip(speed, t1, tau, params), repeats=3)
    _, numpy_one, numpy_cpu = timed(
        lambda: evaluate_protocols(speed, t1, tau, params, horizon=6.0), repeats=3
    )
    runs = 200
    _, compiled, compiled_cpu = timed(
        lambda: [evaluate_protocol(speed, t1, tau, params, horizon=6.0) for _ in range(runs)],
        repeats=3,
    )
    compiled, compiled_cpu = compiled / runs, compiled_cpu / runs
    rng = np.random.default_rng(0)
    t1s, taus = rng.uniform(0.0, 1.2, 24_000), rng.uniform(0.0, 1.0, 24_000)
    _, batch_numpy, _ = timed(lambda: evaluate_protocols(speed, t1s, taus, params, horizon=4.0))
    _, batch_compiled, _ = timed(
        lambda: evaluate_protocols_compiled(speed, t1s, taus, params, horizon=4.0)
    )
    print(
        f'24,000 candidates: numpy batch {batch_numpy / 24e3 * 1e6:.0f} us each, compiled '
        f'{batch_compiled / 24e3 * 1e6:.0f} us each ({batch_numpy / batch_compiled:.1f}x)'
    )
    print(f'one exact protocol evaluation (theta0 = {speed} rad/s, t1 = {t1} s, tau = {tau} s):')
    print(f'  paper-style per-step odeint loop: {paper * 1e3:8.3f} ms ({paper_cpu * 1e3:.3f} CPU)')
    print(
        f'  batch evaluator on a batch of one: {numpy_one * 1e3:7.3f} ms '
        f'({numpy_cpu * 1e3:.3f} CPU), {paper / numpy_one:.2f}x the paper'
    )
    print(
        f'  compiled single path (core/trip_kernel): {compiled * 1e3:7.3f} ms '
        f'({compiled_cpu * 1e3:.3f} CPU), {paper / compiled:.0f}x the paper, '
        f'{numpy_one / compiled:.0f}x the batch of one'
    )


def sweep_section(trials, workers):
    """Run the worlds' trials as sweep cells on a LocalCluster and in a loop here."""
    import tempfile

    from pendulum_ros.sweep import spec_from_mapping
    from pendulum_ros.sweep.cell import KINDS, run_cell
    from pendulum_ros.sweep.runner import dask_client, run_sweep, tasks_of

    document = {
        'kind': 'robustness',
        'settings': {'trials': trials, 'sensor_noise_rate': 0.1},
        'axes': {'sensor_noise_angle': [0.0, 0.01], 'sensor_latency': [0.0, 0.02]},
    }
    spec = spec_from_mapping(document, 'bench_robustness', Path.cwd(), KINDS)
    tasks = tasks_of(spec)
    start = time.perf_counter()
    loop = [run_cell(task) for task in tasks]
    loop_wall = time.perf_counter() - start
    with dask_client(workers=workers) as client, tempfile.TemporaryDirectory() as folder:
        for address in client.scheduler_info()['workers']:  # each loads the kernels, with noise
            client.gather(client.submit(run_cell, tasks[-1], pure=False, workers=[address]))
        start = time.perf_counter()
        with open(os.devnull, 'w') as quiet:
            rows = run_sweep(spec, Path(folder), client, stream=quiet)
        sweep_wall = time.perf_counter() - start
    same = all(
        row['catch_rate'] == outcome['figures']['catch_rate'] for row, outcome in zip(rows, loop)
    )
    print(
        f'sweep of {len(tasks)} worlds x {trials} trials (noise angle x latency, rate noise '
        f'0.1 rad/s): LocalCluster of {workers} workers {sweep_wall:.1f} s wall, the same cells '
        f'in a loop here {loop_wall:.1f} s ({loop_wall / sweep_wall:.2f}x); figures agree: {same}'
    )
    for row in rows:
        print(
            f'  noise {row["sensor_noise_angle"]:g} rad, latency {row["sensor_latency"]:g} s: '
            f'catch {100 * row["catch_rate"]:.1f} % of {row["trials"]}, '
            f'{row["trials"] / row["wall_s"]:.0f} trials/s in its cell'
        )


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=10_000)
    parser.add_argument('--scalar-trials', type=int, default=4)
    parser.add_argument('--workers', type=int, default=2, help='sweep section: local workers')
    parser.add_argument('--no-sweep', action='store_true', help='skip the sweep section')
    args = parser.parse_args()
    params = PendulumParams()
    table = load_table(default_table_file())
    print(
        f'load average {", ".join(f"{v:.1f}" for v in os.getloadavg())} on {os.cpu_count()} cores'
    )
    floor_section()
    trials_section(params, table, TrialScenario(), args.trials, args.scalar_trials)
    single_section(params)
    if not args.no_sweep:
        sweep_section(args.trials, args.workers)


if __name__ == '__main__':
    main()
