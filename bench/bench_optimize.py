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
The whole 31-speed optimisation vs the paper-style odeint baseline.

Run: PYTHONPATH=. python bench/bench_optimize.py [--baseline-speeds 3]
The baseline (basin hopping + Nelder-Mead on the per-step odeint cost) runs
on a subset of the speeds (it takes tens of seconds per speed); its protocols
are re-evaluated with the exact evaluator so both costs are on one scale.
"""

import argparse
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import baseline_optimize  # noqa: E402, I100 (the module beside this file)
from pendulum_ros.core.evaluate import evaluate_protocols  # noqa: E402
from pendulum_ros.core.optimize import optimize_speeds, PAPER_SPEEDS  # noqa: E402
from pendulum_ros.core.params import PendulumParams  # noqa: E402


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--baseline-speeds', type=int, default=3)
    args = parser.parse_args()
    params = PendulumParams()
    start = time.perf_counter()
    ours = optimize_speeds(PAPER_SPEEDS, params, seed=0)
    wall = time.perf_counter() - start
    print(f'ours: 31 speeds in {wall:.2f} s, {int(ours.column("caught").sum())}/31 caught')

    picks = np.linspace(10, 30, args.baseline_speeds).round().astype(int)
    worse = 0
    base_time = 0.0
    for i in picks:
        speed = float(PAPER_SPEEDS[i])
        start = time.perf_counter()
        t1, tau, _, calls = baseline_optimize(speed, params, seed=0)
        elapsed = time.perf_counter() - start
        base_time += elapsed
        exact = evaluate_protocols(speed, t1, tau, params, horizon=6.0)
        base_cost = float(exact.cost) + (0.0 if exact.caught else 1e4)
        row = ours.rows[i]
        worse += row.cost > base_cost + 1e-9
        base_outcome = 'caught' if exact.caught else 'missed'
        our_outcome = 'caught' if row.caught else 'missed'
        print(
            f"  theta'0 = {speed:.2f}: baseline {elapsed:6.1f} s ({calls} odeint evaluations) "
            f'J = {base_cost:11.5f} (t1 {t1:.4f}, tau {tau:.4f}) {base_outcome} | '
            f'ours J = {row.cost:11.5f} (t1 {row.t1:.4f}, tau {row.tau:.4f}) {our_outcome}'
        )
    per_speed = base_time / len(picks)
    print(
        f'baseline: {per_speed:.1f} s per speed -> about {31 * per_speed:.0f} s for 31 speeds '
        f'(ratio {31 * per_speed / wall:.0f}x); '
        f'ours costlier than the baseline at {worse}/{len(picks)} speeds'
    )


if __name__ == '__main__':
    main()
