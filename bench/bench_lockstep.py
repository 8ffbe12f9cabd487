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
Lockstep speed: simulated seconds per wall second over 20 revolutions-and-catches.

Scenario: rest upright; every 2.5 s a kick of +-3 rad/s (alternating) throws the
pendulum out, the protocol fires, feedback catches it: 20 kicks, 50 s of sim time.
Real node processes over DDS (plant, feedback, feedforward), the test table.
Prints the plant's figures and, as the baseline measured in the same process, the
in-process reference simulator (``pendulum-ros simulate``'s loop: same controllers,
same table, same scenario) and the graph's cost relative to it; no asserts.
Run: source scripts/env.sh; python bench/bench_lockstep.py
"""

import math
import os
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from graph_harness import CATCHING_TABLE, run_graph  # noqa: E402
from pendulum_ros.core.params import load_params  # noqa: E402
from pendulum_ros.core.protocols import load_table  # noqa: E402
from pendulum_ros.core.simulator import Kick, simulate  # noqa: E402
from pendulum_ros.paths import default_params_file  # noqa: E402


def main():
    env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    kicks = [(0.5 + 2.5 * i, 3.0 if i % 2 == 0 else -3.0) for i in range(20)]
    with tempfile.TemporaryDirectory() as directory:
        run = run_graph(env, Path(directory), kicks=kicks, duration=50.0, timeout=600)
    s = run.summary
    fired = len(run.record.fired)
    print(
        f'lockstep: {s["simulated_s"]:.1f} s simulated in {s["wall_s"]:.1f} s wall = '
        f'{s["speed_ratio"]:.2f}x real time ({s["ticks"]} ticks, {s["samples"]} in-view '
        f'samples answered, {fired} firings, stale {s["stale"]})'
    )
    in_view_share = s['samples'] / s['ticks']
    print(
        f'  {100 * in_view_share:.0f}% of ticks in view (each a round trip to the sources '
        f'due on it); firings seen: {fired}'
    )
    print(
        f'  sample answers awaited per source: {s.get("awaited_sample_answers")}, '
        f'not awaited: {s.get("skipped_sample_answers")}'
    )
    print(f'  load average during the run: {os.getloadavg()}')
    start = time.perf_counter()
    reference = simulate(
        load_params(default_params_file()),
        load_table(CATCHING_TABLE),
        (math.pi, 0.0),
        50.0,
        [Kick(t, size) for t, size in kicks],
    )
    in_process = time.perf_counter() - start
    print(
        'baseline, same process: the in-process reference simulator, same scenario, '
        f'{in_process:.2f} s ({50.0 / in_process:.0f}x real time, '
        f'{len(reference.firings)} firings); '
        f'the graph takes {s["wall_s"] / in_process:.1f}x as long'
    )


if __name__ == '__main__':
    main()
