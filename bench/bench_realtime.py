"""Realtime timing: burn onset/end error as the plant saw it, and the step-period jitter.

Runs the realtime graph (1 kHz wall-clock plant) with kicks of +-3 rad/s every 2.5 s
for 20 s and prints, per switch kind, the error between the burn switch time the
feedforward node announced and (a) when its command reached the plant, (b) the tick
at which the plant applied it, against the tick the reference applies it at.
No asserts. Run: source scripts/env.sh; python bench/bench_realtime.py
"""
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from graph_harness import run_graph  # noqa: E402


def stats(values):
    v = np.asarray(values, dtype=float)
    return f"median {np.median(v):8.1f}  p99 {np.percentile(v, 99):8.1f}  max {v.max():8.1f}  (n = {len(v)})"


def main():
    env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    kicks = [(0.5 + 2.5 * i, 3.0 if i % 2 == 0 else -3.0) for i in range(8)]
    with tempfile.TemporaryDirectory() as directory:
        run = run_graph(env, Path(directory), mode='realtime', kicks=kicks, duration=20.0, timeout=120)
    s = run.summary
    for kind in ('onset', 'end'):
        switches = [x for x in s.get('switches', []) if x['kind'] == kind]
        if switches:
            print(f"burn {kind:5s} arrival error (us):   {stats([x['arrival_error_us'] for x in switches])}")
            print(f"burn {kind:5s} applied late (ticks): {stats([x['applied_tick_delay'] for x in switches])}")
    print(f"step period (us): {s.get('step_period_us')}")
    print(f"tick lateness behind its wall-clock due time (us): {s.get('tick_lateness_us')}")


if __name__ == '__main__':
    main()
