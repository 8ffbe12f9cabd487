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
Hostile arguments to ``start.sh``, ``learn.sh`` and ``live.sh``: one line, exit 2, nothing started.

The scripts run as subprocesses, as a user runs them. Every refusal comes from
the checks before anything starts (scripts/lib/checks.sh), so no node runs, no
log folder and no run folder appears. The ``setup:`` lines are scripts/setup.sh
saying the install is up to date; besides them stderr is exactly one line. The
refusals run four at a time (each is a second of Python start-up), each under a
subprocess timeout: a hang fails. Then the other half of the rule: a node that
ends at start-up (killed here) ends start.sh at once with its one-line reason,
and the run that never started leaves no folder.
"""

from concurrent.futures import ThreadPoolExecutor
import os
from pathlib import Path
import signal
import subprocess
import time
import uuid

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / 'scripts'
TIMEOUT_S = 90
STAMP = uuid.uuid4().hex[:8]  # learn.sh's session names of this run

START = [
    (['--table', '/nope.yaml'], ['--table: /nope.yaml: cannot read protocol table']),
    (['--table', '{d}'], ['--table', 'not a regular file']),
    (['--table', '{d}/junk.bin'], ['--table', 'junk.bin', 'not UTF-8']),
    (['--table', '{d}/fifo'], ['--table', 'fifo', 'not a regular file']),
    (['--table', '{d}/dup.yaml'], ["dup.yaml:2:1: duplicate key 'protocols'"]),
    (['--record-dir', '{ro}'], ['--record-dir', '{ro}', 'cannot create a file there']),
    (['--record-dir', '/sys/pendulum_ros'], ["'/sys/pendulum_ros'", 'cannot create']),
    (['--record-dir', '{d}/junk.bin'], ['--record-dir', 'junk.bin', 'cannot create a file there']),
    (['--record-dir', '/proc/x'], ["--record-dir '/proc/x'", 'cannot create a file there']),
    (['--kick', 'abc'], ["--kick 'abc': not a number"]),
    (['--kick', 'nan'], ["--kick 'nan': not a finite number"]),
    (['--kick', 'inf'], ["--kick 'inf': not a finite number"]),
    (['--kick', '1e3'], ["--kick '1e3': out of range, allowed [-50, 50]"]),
    (['--kick-time', 'abc'], ["--kick-time 'abc': not a number"]),
    (['--kick-time', '3000'], ['--kick-time 3000 s is not before the end of the run']),
    (['--kick-time', '-1'], ["--kick-time '-1': out of range"]),
    (['--duration', '1e999'], ["--duration '1e999': not a finite number"]),
    (['--duration', '1.2.3'], ["--duration '1.2.3': not a number"]),
    (['--duration', '-1'], ["--duration '-1': out of range, allowed (0, 3600]"]),
    (['--duration', '0'], ["--duration '0': out of range"]),
    (['--name', '../escaped'], ["--name '../escaped': a name, not a path"]),
    (['--name', 'a/b'], ["--name 'a/b': a name, not a path"]),
    (['--name', '.hidden'], ["--name '.hidden': a name, not a path"]),
    (['--name', '-x'], ["--name '-x': a name, not a path"]),
    (['--name', 'x' * 101], ['a name, not a path']),
    (['--seed', '-1'], ["--seed '-1': expected a whole number"]),
    (['--latency', '5'], ["'sensor_latency' = 5.0 is outside the allowed range"]),
    (['--kick'], ['--kick needs a value']),
    (['--bogus'], ['unknown option --bogus']),
    (['ROS_DOMAIN_ID=999'], ["ROS_DOMAIN_ID '999': expected a whole number in [0, 232]"]),
    (['ROS_DOMAIN_ID=abc'], ["ROS_DOMAIN_ID 'abc'"]),
    (['ROS_LOG_DIR=/proc/x'], ["ROS_LOG_DIR '/proc/x': cannot create a file there"]),
]
LEARN = [
    (['--range', 'abc-2'], ["--range 'abc-2': speed 'abc': not a number"]),
    (['--range', '3-2'], ["--range '3-2'", 'v_min < v_max']),
    (['--range', '0-99'], ["--range '0-99'", 'out of range']),
    (['--range', '5'], ["--range '5': expected A-B"]),
    (['--range', 'nan-inf'], ["--range 'nan-inf'", 'not a finite number']),
    (['--strategy', 'nosuch:Foo'], ["--strategy 'nosuch:Foo'", "cannot import module 'nosuch'"]),
    (['--strategy', 'bogus'], ["--strategy 'bogus'"]),
    (['--seed', '-3'], ["--seed '-3': expected a whole number"]),
    (['--seed', 'abc'], ["--seed 'abc'"]),
    (['--name', '../escaped'], ["--name '../escaped': a name, not a path"]),
    (['--name', 'a/b'], ["--name 'a/b': a name, not a path"]),
    (['--range'], ['--range needs a value']),
    (['--bogus'], ['unknown option --bogus']),
    (['--estimator', 'kalman'], ["--estimator 'kalman': must be one of last_sample, passage"]),
    (['--estimator-margin', '20'], ["--estimator-margin '20': out of range, allowed [0, 10]"]),
]
LIVE = [
    (
        ['../../../../bin/echo', 'hello'],
        ["node '../../../../bin/echo': not a node of this package"],
    ),
    (['/bin/echo', 'hello'], ["node '/bin/echo': not a node"]),
    (['nosuch'], ["node 'nosuch': not a node of this package"]),
    (['kick', 'abc'], ["kick size 'abc' is not a number of rad/s"]),
    (['kick', 'nan'], ["kick size 'nan'"]),
    (['kick', '1e9'], ["kick size '1e9'", '[-50, 50]']),
    (['kick'], ["kick size ''"]),
    ([], ['usage: scripts/live.sh']),
]
CASES = (
    [('start.sh', a, w) for a, w in START]
    + [('learn.sh', a, w) for a, w in LEARN]
    + [('live.sh', a, w) for a, w in LIVE]
)
PREFIX = {'start.sh': 'start: ', 'learn.sh': 'learn: ', 'live.sh': 'live.sh: '}


def case_id(case) -> str:
    script, arguments, _ = case
    return f'{script} {" ".join(a[:30] for a in arguments)}'


@pytest.fixture(scope='module')
def inputs(tmp_path_factory):
    """Return a folder: a FIFO, binary junk, a table with a repeated key, a read-only folder."""
    folder = tmp_path_factory.mktemp('inputs')
    os.mkfifo(folder / 'fifo')
    (folder / 'junk.bin').write_bytes(bytes(range(256)) * 8)
    (folder / 'dup.yaml').write_text('protocols: []\nprotocols: []\n')
    readonly = folder / 'readonly'
    readonly.mkdir()
    readonly.chmod(0o555)
    if os.geteuid() == 0:  # root writes through permissions: make it immutable instead
        subprocess.run(['chattr', '+i', str(readonly)], check=False, capture_output=True)
    try:  # a file system without chattr (tmpfs): sysfs refuses new files even to root
        (readonly / 'probe').touch()
        (readonly / 'probe').unlink()
        READ_ONLY['path'] = '/sys/kernel/pendulum_ros'
    except OSError:
        READ_ONLY['path'] = str(readonly)
    yield folder
    if os.geteuid() == 0:
        subprocess.run(['chattr', '-i', str(readonly)], check=False, capture_output=True)
    readonly.chmod(0o755)


READ_ONLY = {'path': ''}  # the read-only folder of the --record-dir case (set by inputs)


def run_case(case, folder: Path, ros_env: dict) -> dict:
    """Run one script case in a log folder of its own; return what happened."""
    script, arguments, _ = case
    logs = folder / f'logs-{uuid.uuid4().hex[:8]}'
    logs.mkdir()
    env = {**ros_env, 'ROS_LOG_DIR': str(logs)}
    if arguments and arguments[0].startswith('ROS_'):  # an environment variable's case
        variable, value = arguments[0].split('=', 1)
        env[variable] = value
        arguments = ['--no-record']
    elif script == 'start.sh' and '--record-dir' not in arguments:
        arguments = ['--no-record', *arguments]
    if script == 'learn.sh' and '--name' not in arguments and arguments[-1:] != ['--range']:
        arguments = [*arguments, '--name', f'hostile_{STAMP}']
    arguments = [
        a.replace('{d}', str(folder)).replace('{ro}', READ_ONLY['path']) for a in arguments
    ]
    started = time.monotonic()
    done = subprocess.run(
        [str(SCRIPTS / script), *arguments],
        env=env,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        stdin=subprocess.DEVNULL,
    )
    return {
        'status': done.returncode,
        'stdout': done.stdout,
        'stderr': done.stderr,
        'logs': sorted(p.name for p in logs.iterdir()),
        'seconds': time.monotonic() - started,
    }


@pytest.fixture(scope='module')
def results(inputs, isolated_ros_world):
    """Run every case, four at a time; return their outcomes by case id."""
    env = dict(os.environ)  # the session's own ROS world (conftest.isolated_ros_world)
    runs = ROOT / 'runs'
    before = sorted(p.name for p in runs.iterdir()) if runs.is_dir() else []
    with ThreadPoolExecutor(4) as pool:
        outcomes = dict(
            zip(map(case_id, CASES), pool.map(lambda case: run_case(case, inputs, env), CASES))
        )
    after = sorted(p.name for p in runs.iterdir()) if runs.is_dir() else []
    outcomes['runs created'] = sorted(set(after) - set(before))
    return outcomes


@pytest.mark.parametrize('case', CASES, ids=list(map(case_id, CASES)))
def test_a_hostile_argument_is_refused_before_anything_starts(case, results, inputs):
    script, _, words = case
    outcome = results[case_id(case)]
    stderr = outcome['stderr']
    assert outcome['status'] == 2, outcome
    lines = [line for line in stderr.splitlines() if not line.startswith('setup: ')]
    assert len(lines) == 1 and lines[0].startswith(PREFIX[script]), stderr
    for word in words:
        word = word.replace('{d}', str(inputs)).replace('{ro}', READ_ONLY['path'])
        assert word in lines[0], (word, lines[0])
    assert 'Traceback' not in stderr
    assert 'graph' not in outcome['stdout'] and 'learn: bisect' not in outcome['stdout']
    assert outcome['logs'] == []  # no node wrote a log: nothing was started
    assert stat_unchanged(inputs)


def stat_unchanged(folder: Path) -> bool:
    """Return whether the inputs are as made: the FIFO kept, nothing in the read-only folder."""
    import stat

    return (
        stat.S_ISFIFO(os.lstat(folder / 'fifo').st_mode)
        and not any((folder / 'readonly').iterdir())
        and not (folder.parent / 'escaped').exists()
    )


def test_a_refused_learn_or_start_leaves_no_run_folder(results):
    assert results['runs created'] == []
    assert not (ROOT / 'escaped').exists() and not (ROOT / 'runs' / f'hostile_{STAMP}').exists()


def children(pid: int) -> list[int]:
    """Return every descendant of ``pid`` (from /proc)."""
    found, queue = [], [pid]
    while queue:
        parent = queue.pop()
        for task in Path(f'/proc/{parent}/task').glob('*'):
            try:
                kids = (task / 'children').read_text().split()
            except OSError:
                continue
            found += map(int, kids)
            queue += map(int, kids)
    return found


def command_line(pid: int) -> str:
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


def test_a_node_that_dies_at_start_up_ends_start_sh_at_once(ros_env, tmp_path):
    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path / 'logs')}
    script = subprocess.Popen(
        [
            str(SCRIPTS / 'start.sh'),
            '--record-dir',
            str(tmp_path / 'runs'),
            '--name',
            'dies',
            '--duration',
            '30',
        ],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        victim = None
        while victim is None and time.monotonic() < deadline and script.poll() is None:
            victim = next(
                (p for p in children(script.pid) if '/feedforward ' in command_line(p)), None
            )
            time.sleep(0.02)
        assert victim is not None, 'the feedforward node never started'
        os.kill(victim, signal.SIGKILL)  # dies before the run is over
        out, err = script.communicate(timeout=TIMEOUT_S)
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
            script.wait()
    assert script.returncode == 2, (out, err)
    lines = [line for line in err.splitlines() if not line.startswith('setup: ')]
    assert len(lines) == 1, err
    assert lines[0].startswith(
        'start: the feedforward node ended (exit 137) before the run did'
    ), lines[0]
    assert 'plant: {' not in out  # ended at once: the plant never finished its 30 s
    assert not (tmp_path / 'runs' / 'dies').exists()  # the run never started: no folder
    left = [p for p in Path('/proc').glob('[0-9]*') if str(tmp_path) in command_line(int(p.name))]
    assert not left, [command_line(int(p.name)) for p in left]  # every node was stopped


def test_a_node_that_dies_at_start_up_ends_learn_sh_and_leaves_no_session(ros_env, tmp_path):
    name = f'hostile_dies_{STAMP}'
    env = {**ros_env, 'ROS_LOG_DIR': str(tmp_path / 'logs')}
    script = subprocess.Popen(
        [str(SCRIPTS / 'learn.sh'), '--name', name, '--no-cost'],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        deadline = time.monotonic() + TIMEOUT_S
        victim = None
        while victim is None and time.monotonic() < deadline and script.poll() is None:
            victim = next(
                (p for p in children(script.pid) if '/feedforward ' in command_line(p)), None
            )
            time.sleep(0.02)
        assert victim is not None, 'the feedforward node never started'
        os.kill(victim, signal.SIGKILL)
        out, err = script.communicate(timeout=TIMEOUT_S)
    finally:
        if script.poll() is None:
            os.killpg(script.pid, signal.SIGKILL)
            script.wait()
    assert script.returncode == 2, (out, err)
    lines = [line for line in err.splitlines() if not line.startswith('setup: ')]
    assert len(lines) == 1, err
    assert lines[0].startswith('learn: the feedforward node ended (exit 137) before the run did')
    assert not (ROOT / 'runs' / name).exists()  # nothing learned: no session folder left
    session = str(ROOT / 'runs' / name)
    left = [p for p in Path('/proc').glob('[0-9]*') if session in command_line(int(p.name))]
    assert not left, [command_line(int(p.name)) for p in left]  # every node was stopped
