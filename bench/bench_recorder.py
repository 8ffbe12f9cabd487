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
Recorder figures: messages lost, file size, recorder CPU; inspect and plot time on a long run.

Messages lost at 1 kHz over a realtime run, file size per minute, recorder CPU
share; inspect and plot time on a 10-minute run. Prints figures, asserts nothing.

    source scripts/env.sh && python bench/bench_recorder.py [--seconds 60] [--long-minutes 10]
        [--stand-in] [--reference] [--keep DIR]

Part 1 runs the real graph in realtime -- plant (1 kHz wall-clock timer, a +-3 rad/s kick
every 6 s), feedback, feedforward -- with the recorder node beside it, as scripts/start.sh
does, over real DDS, and counts what the plant published (its PLANT_SUMMARY: ticks =
ground-truth messages, samples = /joint_states, kicks = /pendulum/disturbance) against
what the file holds; the recorder's CPU time is read from /proc over the plant's run.
--stand-in also runs the older figure with test/recording_publisher.py (JointState 1 kHz
+ String 10 Hz) instead of the graph. Part 2 writes a 10-minute run with the graph's topics at
their real rates (samples, ground truth, two command topics at 1 kHz) through the
recorder's writer, then times `pendulum-ros inspect` and `pendulum-ros plot` on it,
against a baseline of reading the file alone (--reference: also the two library paths the
fast paths stand in for -- the mcap stream reader's per-message records, and the analysis
load with the reference per-message decoder, mcap_ros2; --keep DIR: write the 10-minute run
there once and reuse it).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
TICKS_PER_SECOND = 1000  # the plant rate, Hz


def cpu_seconds(pid: int) -> float:
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


GRAPH_TOPICS = (
    "['/joint_states:sensor_msgs/msg/JointState',"
    "'/pendulum/ground_truth:sensor_msgs/msg/JointState',"
    "'/pendulum/command/feedback:trajectory_msgs/msg/JointTrajectory',"
    "'/pendulum/command/feedforward:trajectory_msgs/msg/JointTrajectory',"
    "'/pendulum/feedforward/events:diagnostic_msgs/msg/DiagnosticArray:transient_local',"
    "'/pendulum/protocol_table:std_msgs/msg/String:transient_local',"
    "'/pendulum/disturbance:sensor_msgs/msg/JointState']"
)


def graph_realtime_bench(seconds: float, folder: Path) -> None:
    import json

    from ament_index_python.packages import get_package_prefix
    from pendulum_ros.recording.run import load_run

    bin_dir = Path(get_package_prefix('pendulum_ros')) / 'lib' / 'pendulum_ros'
    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    log = folder.parent / 'graph-logs'
    log.mkdir(parents=True, exist_ok=True)

    def node(name, *params, stdout=None):
        command = [str(bin_dir / name), '--ros-args'] + [x for p in params for x in ('-p', p)]
        return subprocess.Popen(
            command,
            env=env,
            stdout=stdout or open(log / f'{name}.log', 'w'),
            stderr=subprocess.STDOUT,
            text=True,
        )

    kick_times = [float(t) for t in range(1, int(seconds), 6)]
    kick_sizes = [3.0 if k % 2 == 0 else -3.0 for k in range(len(kick_times))]
    recorder = node(
        'recorder', f'output:={folder}', f'topics:={GRAPH_TOPICS}', stdout=subprocess.PIPE
    )
    processes = [recorder]
    try:
        recorder.stdout.readline()
        controllers = [node('feedback'), node('feedforward')]
        processes += controllers
        plant = node(
            'plant',
            'clock_mode:=realtime',
            f'duration:={float(seconds)}',
            'wait_for_recorders:=1',
            f'kick_times:={kick_times}',
            f'kick_sizes:={kick_sizes}',
            stdout=subprocess.PIPE,
        )
        processes.append(plant)
        lines = []
        for line in plant.stdout:  # start-up log lines until the handshake is done
            lines.append(line)
            if 'starting' in line:
                break
            if (
                len(lines) > 8
            ):  # "waiting for ..." every 5 s: something else on this ROS_DOMAIN_ID?
                raise RuntimeError(
                    f'the plant did not start (ROS_DOMAIN_ID={os.environ.get("ROS_DOMAIN_ID")}): '
                    + ''.join(lines[-2:])
                )
        cpu0, wall0 = cpu_seconds(recorder.pid), time.monotonic()
        plant_cpu0 = cpu_seconds(plant.pid)
        rest = plant.stdout.read()
        cpu1, wall1 = cpu_seconds(recorder.pid), time.monotonic()
        plant_cpu1 = cpu_seconds(
            plant.pid
        )  # a zombie's /proc/stat still holds its times until it is reaped
        plant.wait()
        summary = json.loads(
            next(x for x in rest.splitlines() if x.startswith('PLANT_SUMMARY'))[14:]
        )
        time.sleep(0.5)
        for process in controllers:
            process.send_signal(signal.SIGINT)
            process.wait(timeout=20)
        recorder.send_signal(signal.SIGTERM)
        out = recorder.communicate(timeout=30)[0]
    finally:
        for process in processes:  # nothing left behind, whatever happened
            if process.poll() is None:
                process.kill()
                process.wait()
    run = load_run(folder)
    written = {topic: len(run.mcap.messages_on(topic)) for topic in run.mcap.topics()}
    published = {
        '/pendulum/ground_truth': summary['ticks'],
        '/joint_states': summary['samples'],
        '/pendulum/disturbance': len(summary['kicks']),
    }
    print(
        f'realtime graph {seconds:.0f} s (plant 1 kHz timer, feedback, feedforward, recorder; '
        f'{len(kick_times)} kicks of 3 rad/s), plant step period median '
        f'{summary.get("step_period_us", {}).get("median", float("nan")):.0f} us, '
        f'p99 {summary.get("step_period_us", {}).get("p99", float("nan")):.0f} us'
    )
    for topic, count in published.items():
        print(
            f'  {topic}: published {count}, written {written.get(topic, 0)}, '
            f'lost {count - written.get(topic, 0)}'
        )
    for topic in sorted(set(written) - set(published)):
        print(f'  {topic}: written {written[topic]} (published count not reported by its node)')
    stamps_ok = len(run.truth_ns) and bool(
        (abs(run.truth_ns[1:] - run.truth_ns[:-1] - 1_000_000) == 0).all()
    )
    print(
        f'  ground truth stamps contiguous tick by tick: {stamps_ok}; '
        f'firings recorded: {len(run.recorded_firings())}'
    )
    size = run.mcap.path.stat().st_size
    duration = summary['simulated_s']
    print(
        f'file size: {size / 1e6:.2f} MB for {duration:.1f} s = '
        f'{size / 1e6 * 60 / duration:.2f} MB per minute (all graph topics, zstd chunks)'
    )
    print(
        f'recorder CPU: {cpu1 - cpu0:.2f} s over {wall1 - wall0:.1f} s wall = '
        f'{100 * (cpu1 - cpu0) / (wall1 - wall0):.1f} % of one core '
        f'({sum(written.values()) / (wall1 - wall0):.0f} messages/s); plant for comparison: '
        f'{100 * (plant_cpu1 - plant_cpu0) / (wall1 - wall0):.1f} %'
    )
    print(f'  {out.strip().splitlines()[-1]}')


def realtime_bench(seconds: float, folder: Path) -> None:
    from pendulum_ros.recording.reader import open_run

    env = {**os.environ, 'PYTHONUNBUFFERED': '1'}
    recorder = subprocess.Popen(
        [
            sys.executable,
            '-m',
            'pendulum_ros.nodes.recorder',
            '--ros-args',
            '-p',
            f'output:={folder}',
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    recorder.stdout.readline()
    publisher = subprocess.Popen(
        [sys.executable, str(ROOT / 'test' / 'recording_publisher.py'), '1000', str(seconds)],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert publisher.stdout.readline().strip() == 'publisher: start'
    cpu0, wall0 = cpu_seconds(recorder.pid), time.monotonic()
    last = publisher.stdout.readline().split()
    cpu1, wall1 = cpu_seconds(recorder.pid), time.monotonic()
    publisher.wait()
    published = {last[1]: int(last[2]), last[3]: int(last[4])}
    time.sleep(0.3)
    recorder.send_signal(signal.SIGINT)
    recorder.communicate(timeout=30)
    run = open_run(folder)
    written = {topic: len(run.messages_on(topic)) for topic in run.topics()}
    size = run.path.stat().st_size
    duration = (run.messages[-1].log_time - run.messages[0].log_time) * 1e-9
    for topic, count in published.items():
        print(
            f'realtime {seconds:.0f} s at 1 kHz: {topic}: published {count}, '
            f'written {written.get(topic, 0)}, '
            f'lost {count - written.get(topic, 0)}'
        )
    print(
        f'file size: {size / 1e6:.2f} MB for {duration:.1f} s = '
        f'{size / 1e6 * 60 / duration:.2f} MB per minute (JointState 1 kHz + String 10 Hz, zstd)'
    )
    print(
        f'recorder CPU: {cpu1 - cpu0:.2f} s over {wall1 - wall0:.1f} s wall = '
        f'{100 * (cpu1 - cpu0) / (wall1 - wall0):.1f} % of one core'
    )


def long_run_bench(minutes: float, folder: Path, reference: bool = False) -> None:
    from pendulum_ros.recording.reader import open_run

    if (folder / 'metadata.yaml').exists():
        print(f'reusing {folder}')
    else:
        write_long_run(minutes, folder)
    t0 = time.monotonic()
    run = open_run(folder)
    read_s = time.monotonic() - t0
    print(f'reading the file alone (recording.reader.open_run): {read_s:.1f} s')
    rewrite_bench(run, folder.parent / 'rewritten')
    if reference:
        from mcap.stream_reader import StreamReader
        from pendulum_ros.recording.reader import resolve_run_path
        from pendulum_ros.recording.run import load_run

        t0 = time.monotonic()
        with open(resolve_run_path(folder), 'rb') as stream:
            records = sum(1 for _ in StreamReader(stream, validate_crcs=True).records)
        print(
            f'mcap StreamReader, a record object per message ({records} records): '
            f'{time.monotonic() - t0:.1f} s'
        )

        for fast in (False, True):
            t0 = time.monotonic()
            load_run(folder, fast=fast)
            print(
                f'load_run, '
                f'{"column fast path" if fast else "reference decoder (mcap_ros2, per message)"}: '
                f'{time.monotonic() - t0:.1f} s'
            )
    for name, command_line in (
        ('inspect', ['inspect', str(folder)]),
        ('plot', ['plot', str(folder), '--out', str(folder.parent / 'fig4.png')]),
    ):
        t0 = time.monotonic()
        done = subprocess.run(
            [sys.executable, '-m', 'pendulum_ros.cli', *command_line],
            capture_output=True,
            text=True,
        )
        elapsed = time.monotonic() - t0
        print(
            f'{name}: {elapsed:.1f} s (exit {done.returncode}); '
            f'baseline: reading the file alone {read_s:.1f} s '
            f'-> ratio {elapsed / read_s:.1f}'
        )


def rewrite_bench(run, folder: Path) -> None:
    """Time the writer alone: the run's messages, already serialized, through a RunWriter."""
    import shutil

    from pendulum_ros.recording.bag import RunWriter

    shutil.rmtree(folder, ignore_errors=True)
    writer = RunWriter(folder)
    topics = {}
    for channel in run.channels.values():
        writer.add_topic(channel.topic, run.type_of(channel))
        topics[channel.id] = channel.topic
    t0 = time.perf_counter()
    for message in run.messages:
        writer.write(topics[message.channel_id], message.data, message.log_time, message.log_time)
    writer.close()
    elapsed = time.perf_counter() - t0
    print(
        f'writer alone (recording.bag.RunWriter, {len(run.messages)} serialized messages): '
        f'{elapsed:.2f} s = {elapsed / len(run.messages) * 1e6:.2f} us per message'
    )
    shutil.rmtree(folder)


def write_long_run(minutes: float, folder: Path) -> None:
    import numpy as np
    from pendulum_ros.core.params import load_params
    from pendulum_ros.core.protocols import load_table
    from pendulum_ros.core.simulator import Kick, simulate
    from pendulum_ros.paths import default_params_file, default_table_file
    from pendulum_ros.recording.bag import RunWriter
    from rosbags.typesys import get_typestore, Stores

    store = get_typestore(Stores.ROS2_JAZZY)
    T = store.types
    params = load_params(default_params_file())
    seconds = minutes * 60
    kicks = [
        Kick(t, 3.0 if (i % 2 == 0) else -3.0) for i, t in enumerate(np.arange(0.5, seconds, 6.0))
    ]
    t0 = time.monotonic()
    result = simulate(params, load_table(default_table_file()), (np.pi, 0.0), seconds, kicks)
    simulate_s = time.monotonic() - t0
    traj = result.trajectory
    writer = RunWriter(folder)
    for topic, type_name in (
        ('/joint_states', 'sensor_msgs/msg/JointState'),
        ('/pendulum/ground_truth', 'sensor_msgs/msg/JointState'),
        ('/pendulum/command/feedback', 'trajectory_msgs/msg/JointTrajectory'),
        ('/pendulum/command/feedforward', 'trajectory_msgs/msg/JointTrajectory'),
    ):
        writer.add_topic(topic, type_name)

    def joint(t_ns, theta, omega, effort):
        stamp = T['builtin_interfaces/msg/Time'](t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        m = T['sensor_msgs/msg/JointState'](
            T['std_msgs/msg/Header'](stamp, ''),
            ['pendulum_joint'],
            np.array([theta]),
            np.array([omega]),
            np.array(effort),
        )
        return bytes(store.serialize_cdr(m, 'sensor_msgs/msg/JointState'))

    def command(t_ns, u):
        stamp = T['builtin_interfaces/msg/Time'](t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        point = T['trajectory_msgs/msg/JointTrajectoryPoint'](
            np.array([]),
            np.array([]),
            np.array([]),
            np.array([u]),
            T['builtin_interfaces/msg/Duration'](0, 0),
        )
        m = T['trajectory_msgs/msg/JointTrajectory'](
            T['std_msgs/msg/Header'](stamp, ''), ['pendulum_joint'], [point]
        )
        return bytes(store.serialize_cdr(m, 'trajectory_msgs/msg/JointTrajectory'))

    t0 = time.monotonic()
    for k in range(len(traj)):
        t_ns = k * 1_000_000
        theta, omega, u = float(traj.theta[k]), float(traj.omega[k]), float(traj.torque[k])
        if traj.visible[k]:
            writer.write('/joint_states', joint(t_ns, theta % (2 * np.pi), omega, []), t_ns, t_ns)
            writer.write('/pendulum/command/feedback', command(t_ns, 0.0), t_ns, t_ns)
            writer.write('/pendulum/command/feedforward', command(t_ns, 0.0), t_ns, t_ns)
        writer.write('/pendulum/ground_truth', joint(t_ns, theta, omega, [u]), t_ns, t_ns)
    writer.close()
    write_s = time.monotonic() - t0
    size = writer.mcap_path.stat().st_size
    print(
        f'{minutes:g}-minute run: {writer.message_count} messages, {size / 1e6:.1f} MB '
        f'({size / 1e6 / minutes:.2f} MB per minute with ground truth and commands); '
        f'written in {write_s:.1f} s '
        f'(simulated in {simulate_s:.1f} s)'
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--long-minutes', type=float, default=10.0)
    parser.add_argument('--skip-realtime', action='store_true')
    parser.add_argument(
        '--stand-in', action='store_true', help='also the stand-in publisher figure'
    )
    parser.add_argument(
        '--reference', action='store_true', help="also time the reference decoder's load"
    )
    parser.add_argument('--keep', type=Path, metavar='DIR', help='write/reuse the long run in DIR')
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if not args.skip_realtime:
            graph_realtime_bench(args.seconds, Path(tmp) / 'graph')
            if args.stand_in:
                realtime_bench(args.seconds, Path(tmp) / 'realtime')
        if args.long_minutes > 0:
            long_run_bench(args.long_minutes, (args.keep or Path(tmp)) / 'long', args.reference)


if __name__ == '__main__':
    main()
