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
DP on the 201 x 201 grid: wall time and peak memory.

Run: PYTHONPATH=. python bench/bench_dp.py
"""

import resource
import time
import tracemalloc

from pendulum_ros.core.dp import DPSettings, FIG1_STARTS, simulate_policy, solve
from pendulum_ros.core.params import PendulumParams


def main():
    params = PendulumParams()
    tracemalloc.start()
    start = time.perf_counter()
    result = solve(params, DPSettings(n_theta=201, n_omega=201))
    wall = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f'DP 201 x 201: {wall:.2f} s, {result.iterations} iterations, '
        f'residual {result.residual:.2g} J'
    )
    print(
        f'  peak numpy/python allocations {peak / 2**20:.1f} MiB (tracemalloc), '
        f'process max RSS {rss:.0f} MiB'
    )
    for name, s in FIG1_STARTS.items():
        run = simulate_policy(result, params, s, duration=25.0)
        print(f'  {name} {s}: feedback region at {run.entered_region_at} s, caught {run.caught}')


if __name__ == '__main__':
    main()
