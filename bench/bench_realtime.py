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
Realtime timing: burn onset/end error as the plant saw it, and the step-period jitter.

Runs the realtime graph (1 kHz wall-clock plant) with kicks of +-3 rad/s every 2.5 s
for 20 s and prints, per switch kind:

* applied error (the figure): when the tick that applied the switch really ran (steady
  wall clock, on the ROS time axis) minus the time of the tick the reference applies
  it at (the first tick at or after the intended switch time), in us; includes that
  tick's own lateness;
* applied late (ticks): the applying tick minus the reference's tick;
* arrival error: when the feedforward node's own answer at the switch (its rclpy timer
  on ROS time, then DDS) reached the plant, minus the intended switch time (the plant
  applies an announced switch at its tick without waiting for that answer);
* how each was applied (announced in advance / on the answer).
No asserts. Run: source scripts/env.sh; python bench/bench_realtime.py [--priority N]
(--priority: the plant's realtime_priority, SCHED_FIFO for its tick loop; default 0 = normal)
"""

import os
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from graph_harness import run_graph  # noqa: E402
from pendulum_ros.core.timing import spread  # noqa: E402


def stats(values) -> str:
    figures = spread(values)
    return (
        f'median {figures["median"]:8.1f}  p99 {figures["p99"]:8.1f}  '
        f'max {figures["max"]:8.1f}  (n = {len(values)})'
    )


def main():
    env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    priority = int(sys.argv[sys.argv.index('--priority') + 1]) if '--priority' in sys.argv else 0
    kicks = [(0.5 + 2.5 * i, 3.0 if i % 2 == 0 else -3.0) for i in range(8)]
    with tempfile.TemporaryDirectory() as directory:
        run = run_graph(
            env,
            Path(directory),
            mode='realtime',
            kicks=kicks,
            duration=20.0,
            timeout=120,
            plant_extra={'realtime_priority': priority},
        )
    print(f'realtime, plant realtime_priority {priority}, load average {os.getloadavg()}')
    s = run.summary
    for kind in ('onset', 'end'):
        switches = [x for x in s.get('switches', []) if x['kind'] == kind]
        if switches:
            errors = [x['applied_error_us'] for x in switches]
            delays = [x['applied_tick_delay'] for x in switches]
            print(f'burn {kind:5s} applied error (us):   {stats(errors)}')
            print(f'burn {kind:5s} applied late (ticks): {stats(delays)}')
            arrivals = [
                x['arrival_error_us'] for x in switches if x.get('arrival_error_us') is not None
            ]
            if arrivals:
                print(f'burn {kind:5s} arrival error (us):   {stats(arrivals)}')
            print(
                f'burn {kind:5s} applied via: '
                + ', '.join(
                    f'{via} {sum(1 for x in switches if x.get("via") == via)}'
                    for via in ('announced', 'answer')
                )
            )
    print(f'step period (us): {s.get("step_period_us")}')
    print(f'tick lateness behind its wall-clock due time (us): {s.get("tick_lateness_us")}')


if __name__ == '__main__':
    main()
