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
Cost evaluations per second: batch evaluator and cost map vs the per-step odeint baseline.

Run: PYTHONPATH=. python bench/bench_cost_eval.py
"""

from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from baseline import odeint_trip  # noqa: E402, I100 (the module beside this file)
from pendulum_ros.core.cost_map import cost_maps  # noqa: E402
from pendulum_ros.core.evaluate import evaluate_protocols  # noqa: E402
from pendulum_ros.core.optimize import OptimizeSettings  # noqa: E402
from pendulum_ros.core.params import PendulumParams  # noqa: E402
from pendulum_ros.core.trip_kernel import evaluate_protocol  # noqa: E402


def main():
    params = PendulumParams()
    rng = np.random.default_rng(0)
    speed = 3.5  # rad/s

    n_base = 6
    t1s, taus = rng.uniform(0.3, 0.5, n_base), rng.uniform(0.1, 0.3, n_base)
    start = time.perf_counter()
    base = [odeint_trip(speed, a, b, params) for a, b in zip(t1s, taus)]
    base_rate = n_base / (time.perf_counter() - start)
    ours = evaluate_protocols(speed, t1s, taus, params, horizon=6.0)
    agree = max(abs(c - o) for (c, _), o in zip(base, ours.cost))

    n = 24_000
    t1s, taus = rng.uniform(0.0, 1.2, n), rng.uniform(0.0, 1.0, n)
    start = time.perf_counter()
    evaluate_protocols(speed, t1s, taus, params, horizon=4.0)
    batch_rate = n / (time.perf_counter() - start)

    settings = OptimizeSettings()
    start = time.perf_counter()
    (cost_map,) = cost_maps([speed], params, settings)
    build = time.perf_counter() - start
    cells = cost_map.values.size
    xs = np.column_stack([rng.uniform(0, 1.2, 20_000), rng.uniform(0, 1.0, 20_000)])
    start = time.perf_counter()
    for x in xs:
        cost_map(x)
    lookup_rate = len(xs) / (time.perf_counter() - start)

    print(
        f'odeint per-step baseline: {base_rate:10.1f} evaluations/s '
        f'({1 / base_rate * 1e3:.1f} ms each)'
    )
    print(f'  batch evaluator agrees with it to {agree:.2e} J (odeint vs RK4, same 1 ms steps)')
    print(
        f'batch evaluate_protocols: {batch_rate:10.0f} evaluations/s  '
        f'ratio {batch_rate / base_rate:8.0f}x'
    )
    print(
        f'cost map (all 1 ms cells): {cells} cells in {build:.3f} s = '
        f'{cells / build:10.0f} cells/s  '
        f'ratio {cells / build / base_rate:8.0f}x'
    )
    print(
        f'cost-map lookup (the basin-hopping objective): {lookup_rate:10.0f} calls/s  '
        f'ratio {lookup_rate / base_rate:8.0f}x'
    )

    single(params)


def best_of(call, repeats: int) -> float:
    """Return the shortest wall time (s) of ``repeats`` calls of ``call``."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def single(params):
    """One protocol exactly: the paper's odeint loop, numpy on a batch of one, compiled."""
    speed, t1, tau = 3.5, 0.4, 0.2  # rad/s, s, s
    start = time.perf_counter()
    compiled_result = evaluate_protocol(speed, t1, tau, params, horizon=6.0)
    first_call = time.perf_counter() - start  # compile, or load numba's on-disk cache
    numpy_result = evaluate_protocols(speed, t1, tau, params, horizon=6.0)
    same = compiled_result.cost == numpy_result.cost and bool(
        compiled_result.caught == numpy_result.caught
    )
    paper = best_of(lambda: odeint_trip(speed, t1, tau, params), 3)
    numpy_one = best_of(lambda: evaluate_protocols(speed, t1, tau, params, horizon=6.0), 3)
    runs = 200
    compiled = best_of(
        lambda: [evaluate_protocol(speed, t1, tau, params, horizon=6.0) for _ in range(runs)], 3
    )
    compiled /= runs
    print(
        f'one protocol: paper odeint loop {paper * 1e3:.2f} ms, numpy evaluate_protocols '
        f'(batch of one) {numpy_one * 1e3:.2f} ms ({paper / numpy_one:.2f}x the paper), '
        f'compiled evaluate_protocol {compiled * 1e3:.3f} ms ({paper / compiled:.0f}x the '
        f'paper, {numpy_one / compiled:.0f}x numpy); bit for bit numpy: {same}; '
        f'first compiled call {first_call:.2f} s'
    )


if __name__ == '__main__':
    main()
