"""Lockstep speed: simulated seconds per wall second over 20 revolutions-and-catches.

Scenario: rest upright; every 2.5 s a kick of +-3 rad/s (alternating) throws the
pendulum out, the protocol fires, feedback catches it: 20 kicks, 50 s of sim time.
Real node processes over DDS (plant, feedback, feedforward), the test table.
Prints the plant's figures; no asserts. Run: source scripts/env.sh; python bench/bench_lockstep.py
"""
import os
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from graph_harness import run_graph  # noqa: E402


def main():
    env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    env.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 101 + 1))
    kicks = [(0.5 + 2.5 * i, 3.0 if i % 2 == 0 else -3.0) for i in range(20)]
    with tempfile.TemporaryDirectory() as directory:
        run = run_graph(env, Path(directory), kicks=kicks, duration=50.0, timeout=600)
    s = run.summary
    caught = sum(1 for e in run.record.fired)
    print(f"lockstep: {s['simulated_s']:.1f} s simulated in {s['wall_s']:.1f} s wall = {s['speed_ratio']:.2f}x real time "
          f"({s['ticks']} ticks, {s['samples']} in-view samples answered, {len(run.record.fired)} firings, stale {s['stale']})")
    in_view_share = s['samples'] / s['ticks']
    print(f"  {100 * in_view_share:.0f}% of ticks in view (each a round trip to the sources due on it); firings seen: {caught}")
    print(f"  sample answers awaited per source: {s.get('awaited_sample_answers')}, not awaited: {s.get('skipped_sample_answers')}")
    print(f"  load average during the run: {os.getloadavg()}")


if __name__ == '__main__':
    main()
