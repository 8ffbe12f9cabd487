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
Hostile input to every ``pendulum-ros`` subcommand: one line, exit 2, nothing written.

Each case is refused before any work starts (a range, a path, a file kind), so
each takes milliseconds; the alarm of :func:`hostile.bounded` fails a hang. The
output cases: a full disk (the file size limit, ``RLIMIT_FSIZE``) leaves
nothing, and the atomic writer follows the umask.
"""

from contextlib import contextmanager
import json
import os
import resource
import stat

from hostile import bounded, cli_refuses, listing
from pendulum_ros.cli import main
from pendulum_ros.cli.common import json_text
import pytest

OUT_OF_RANGE = 'is out of range: allowed'

# (argv, words the one line must hold). {d} is the case's folder, holding a FIFO
# 'fifo', a symlink 'link' to a missing file, a folder 'adir', binary 'junk.bin', a FIFO
# 'fifo.json', 100000-deep JSON 'deep.json' and an optimize CSV with a NaN 'nan.csv'.
CASES = [
    # simulate
    (['simulate', '--duration', '1e9'], ['--duration', "'1e9'", OUT_OF_RANGE, '3600] s']),
    (['simulate', '--duration', '1e999'], ['--duration', 'not a finite number']),
    (['simulate', '--duration', '1.2.3'], ['--duration', "'1.2.3' is not a number"]),
    (['simulate', '--duration=-1'], ['--duration', OUT_OF_RANGE]),
    (['simulate', '--duration', '0'], ['--duration', OUT_OF_RANGE, '(0, 3600]']),
    (['simulate', '--kick', 'abc'], ['--kick', "'abc' is not a number"]),
    (['simulate', '--kick', 'nan'], ['--kick', 'not a finite number']),
    (['simulate', '--kick', 'inf'], ['--kick', 'not a finite number']),
    (['simulate', '--kick', '1e9'], ['--kick', OUT_OF_RANGE, '[-50, 50] rad/s']),
    (['simulate', '--kick-time', 'abc'], ['--kick-time', 'not a number']),
    (['simulate', '--kick-time=-1'], ['--kick-time', OUT_OF_RANGE]),
    (['simulate', '--theta', '1e308'], ['--theta', OUT_OF_RANGE, 'rad']),
    (['simulate', '--omega=-inf'], ['--omega', 'not a finite number']),
    (['simulate', '--boundary-speed', '0'], ['--boundary-speed must be non-zero']),
    (['simulate', '--boundary-speed', '1e5'], ['--boundary-speed', OUT_OF_RANGE]),
    (['simulate', '--seed=-1'], ['--seed', OUT_OF_RANGE, '2147483647']),
    (['simulate', '--seed', '1.5'], ['--seed', 'not a whole number']),
    (['simulate', '--seed', str(2**64)], ['--seed', OUT_OF_RANGE]),
    (['simulate', '--latency', '5'], ['sensor_latency', '5']),
    (['simulate', '--dropout', 'nan'], ['--dropout', 'not a finite number']),
    (['simulate', '--sensor-noise', '1,2,3'], ['--sensor-noise', 'SIGMA_ANGLE']),
    (['simulate', '--table', '/nope.yaml'], ['--table', "cannot read '/nope.yaml'"]),
    (['simulate', '--table', '{d}/adir'], ['--table', 'is a directory']),
    (['simulate', '--table', '{d}/fifo'], ['--table', 'not a regular file']),
    (['simulate', '--table', '/dev/zero'], ['--table', 'not a regular file']),
    (['simulate', '--table', '{d}/junk.bin'], ['junk.bin', 'not UTF-8']),
    (['simulate', '--table', ''], ['--table', 'empty file name']),
    (['simulate', '--params', '/nope.yaml'], ['--params', "cannot read '/nope.yaml'"]),
    (['simulate', '--params', '{d}/junk.bin'], ['junk.bin', 'not UTF-8']),
    (['simulate', '--out', '/proc/x.csv'], ['--out', "'/proc'", 'cannot create a file']),
    (['simulate', '--out', '/nonexistent/x.csv'], ['--out', "'/nonexistent' does not exist"]),
    (['simulate', '--out', '/dev/full'], ['--out', "'/dev/full'", 'not a regular file']),
    (['simulate', '--out', '/dev/null'], ['--out', "'/dev/null'", 'not a regular file']),
    (['simulate', '--out', '{d}/fifo'], ['--out', 'fifo', 'not a regular file']),
    (['simulate', '--out', '{d}/link'], ['--out', 'link', 'is a symlink']),
    (['simulate', '--out', '{d}/adir'], ['--out', 'adir', 'is a directory']),
    (['simulate', '--out', ''], ['--out', 'empty file name']),
    (['simulate', '--gain-design', 'lqr'], ['--gain-design', 'invalid choice']),
    (['simulate', '--bogus'], ['unrecognized arguments: --bogus']),
    (['simulate', '--duration'], ['--duration', 'expected one argument']),
    (['nosuch'], ["invalid choice: 'nosuch'"]),
    # optimize
    (['optimize', '--count', '100000000'], ['--count', OUT_OF_RANGE, '[1, 10000]']),
    (['optimize', '--count', '0'], ['--count', OUT_OF_RANGE]),
    (['optimize', '--count', '1e3'], ['--count', 'not a whole number']),
    (['optimize', '--seed=-1'], ['--seed', OUT_OF_RANGE]),
    (['optimize', '--hops', '0'], ['--hops', OUT_OF_RANGE]),
    (['optimize', '--hops', '1e9'], ['--hops', 'not a whole number']),
    (['optimize', '--v-min', '0'], ['--v-min', OUT_OF_RANGE, '(0, 50] rad/s']),
    (['optimize', '--v-max', '1e9'], ['--v-max', OUT_OF_RANGE]),
    (['optimize', '--v-min', '3', '--v-max', '2'], ['--v-min 3 is greater than --v-max 2']),
    (['optimize', '--t1-max', '0'], ['--t1-max', OUT_OF_RANGE]),
    (['optimize', '--tau-max', '1e6'], ['--tau-max', OUT_OF_RANGE]),
    (['optimize', '--energy-margin=-1'], ['--energy-margin', OUT_OF_RANGE, 'J']),
    (['optimize', '--out', '/proc/x.csv'], ['--out', "'/proc'"]),
    (['optimize', '--params', '{d}/fifo'], ['--params', 'not a regular file']),
    # minimal-set
    (['minimal-set', '--grid-step', '1e-9', '--out', 't.yaml'], ['--grid-step', OUT_OF_RANGE]),
    (['minimal-set', '--out', '/proc/t.yaml'], ['--out', "'/proc'"]),
    (['minimal-set', '--out', '{d}/fifo'], ['--out', 'not a regular file']),
    (['minimal-set', '--input', '{d}/fifo', '--out', 't.yaml'], ['--input', 'not a regular']),
    (['minimal-set', '--pool-step', '0', '--out', 't.yaml'], ['--pool-step', OUT_OF_RANGE]),
    (['minimal-set', '--speed-margin=-1', '--out', 't.yaml'], ['--speed-margin', OUT_OF_RANGE]),
    (['minimal-set', '--v-max', '1e9', '--out', 't.yaml'], ['--v-max', OUT_OF_RANGE]),
    (['minimal-set', '--seed=-1', '--out', 't.yaml'], ['--seed', OUT_OF_RANGE]),
    # dp
    (['dp', '--n-theta', '100000', '--n-omega', '100000'], ['--n-theta', OUT_OF_RANGE, '1001']),
    (['dp', '--n-omega', '100000'], ['--n-omega', OUT_OF_RANGE]),
    (['dp', '--n-theta', '7'], ['--n-theta', OUT_OF_RANGE, '[8, 1001]']),
    (['dp', '--duration', '1e12'], ['--duration', OUT_OF_RANGE]),
    (['dp', '--dt', '0'], ['--dt', OUT_OF_RANGE]),
    (['dp', '--omega-max', 'inf'], ['--omega-max', 'not a finite number']),
    (['dp', '--out', '/proc/x.npz'], ['--out', "'/proc'"]),
    # plot
    (['plot', 'fig3', '--out', 'x.txt'], ['x.txt', 'must end in .png, .svg or .pdf']),
    (['plot', 'fig3', '--out', '/proc/x.svg'], ['--out', "'/proc'"]),
    (['plot', 'fig3', '--out', '{d}/link'], ['--out', 'is a symlink']),
    (['plot', 'fig9', '--out', 'x.png'], ["unknown figure 'fig9'"]),
    (['plot', 'fig1', '--dp', '/nope.npz', '--out', 'x.png'], ['--dp', "cannot read '/nope"]),
    (['plot', 'fig3', '--sweep', '{d}/adir', '--out', 'x.png'], ['--sweep', 'is a directory']),
    (['plot', 'fig3', '--table', '{d}/fifo', '--out', 'x.png'], ['--table', 'not a regular']),
    (['plot', 'fig1', '--dp', '{d}/junk.bin', '--out', 'x.png'], ['junk.bin', 'not a readable']),
    (['plot', '{d}/fifo.json', '--out', 'x.png'], ['fifo.json', 'not a regular file']),
    (['plot', '{d}/deep.json', '--out', 'x.png'], ['deep.json', 'nested too deep']),
    (['plot', '{d}/junk.bin.json', '--out', 'x.png'], ['junk.bin.json', 'cannot read']),
    (['plot', 'fig3', '--sweep', '{d}/junk.bin', '--out', 'x.png'], ['junk.bin', 'cannot read']),
    (['plot', 'fig3', '--sweep', '{d}/nan.csv', '--out', 'x.png'], ['nan.csv', 'non-finite']),
    # inspect and replay (the recordings themselves: test_hostile_recordings.py)
    (['inspect', '/nope.mcap'], ['/nope.mcap', 'no such file']),
    (['inspect', '--table', '/nope', '{d}/junk.bin'], ['--table', "cannot read '/nope'"]),
    (['replay', '--rate', '1e-300', 'x.mcap'], ['--rate', OUT_OF_RANGE]),
    (['replay', '--rate', '0', 'x.mcap'], ['--rate', OUT_OF_RANGE]),
    (['replay', '--rate', 'inf', 'x.mcap'], ['--rate', 'not a finite number']),
    (['replay', '--start=-1', 'x.mcap'], ['--start', OUT_OF_RANGE]),
    (['replay', '--wait-subscribers=-1', 'x.mcap'], ['--wait-subscribers', OUT_OF_RANGE]),
    (['replay', '--wait-subscribers', '1e3', 'x.mcap'], ['--wait-subscribers', 'whole number']),
    (['replay', '--check', '--table', '{d}/adir', 'x.mcap'], ['--table', 'is a directory']),
    # robustness
    (['robustness', '--trials', '0'], ['--trials', OUT_OF_RANGE]),
    (['robustness', '--trials', '10000000'], ['--trials', OUT_OF_RANGE, '1000000']),
    (['robustness', '--kick-range', '0,100'], ['--kick-range', 'need 0 < LOW <= HIGH < 50']),
    (['robustness', '--json', '/proc/x.json'], ['--json', "'/proc'"]),
    (['robustness', '--csv', '{d}/fifo'], ['--csv', 'not a regular file']),
    (['robustness', '--table', '/nope.yaml'], ['--table', "cannot read '/nope.yaml'"]),
    (['robustness', '--seed=-5'], ['--seed', OUT_OF_RANGE]),
]


@pytest.fixture
def folder(tmp_path):
    """Return a case's folder with a FIFO, a dangling symlink, a folder and binary junk."""
    os.mkfifo(tmp_path / 'fifo')
    (tmp_path / 'link').symlink_to(tmp_path / 'missing.csv')
    (tmp_path / 'adir').mkdir()
    (tmp_path / 'junk.bin').write_bytes(bytes(range(256)) * 8)
    os.mkfifo(tmp_path / 'fifo.json')
    (tmp_path / 'deep.json').write_text('[' * 100_000)
    (tmp_path / 'nan.csv').write_text('theta_dot0,t1,tau,cost,caught\n1,nan,0,0,1\n')
    return tmp_path


@pytest.mark.parametrize('argv, words', CASES, ids=[' '.join(a) for a, _ in CASES])
def test_a_bad_option_is_one_line_exit_2_and_nothing_written(argv, words, folder, capsys):
    argv = [a.replace('{d}', str(folder)) for a in argv]
    cli_refuses(argv, capsys, folder, *[w.replace('{d}', str(folder)) for w in words])
    assert stat.S_ISFIFO(os.lstat(folder / 'fifo').st_mode)  # never replaced
    assert (folder / 'link').is_symlink()


def test_a_device_given_as_output_is_left_a_device(folder, capsys):
    cli_refuses(['simulate', '--duration', '1', '--out', '/dev/null'], capsys, folder, '/dev/null')
    assert stat.S_ISCHR(os.stat('/dev/null').st_mode)


@contextmanager
def file_size_limit(limit: int):
    """Let no file of this process grow past ``limit`` bytes: writes fail as on a full disk."""
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


@pytest.mark.parametrize(
    'argv',
    [
        ['simulate', '--duration', '5', '--out', 'run.csv'],
        ['plot', '{run}', '--out', 'run.svg'],
        ['plot', '{run}', '--out', 'run.pdf'],
        ['dp', '--n-theta', '41', '--n-omega', '21', '--duration', '1', '--out', 'v.npz'],
    ],
    ids=['simulate csv', 'plot svg', 'plot pdf', 'dp npz'],
)
def test_a_full_disk_leaves_no_file_and_is_one_line(argv, tmp_path, capsys):
    from recording_samples import write_run

    run = write_run(tmp_path / 'rec', samples=300).mcap_path.parent
    work = tmp_path / 'out'
    work.mkdir()
    argv = [a.replace('{run}', str(run)) for a in argv]
    cwd = os.getcwd()
    os.chdir(work)
    try:
        with bounded(120), file_size_limit(4096):
            status = main(argv)
    finally:
        os.chdir(cwd)
    out, err = capsys.readouterr()
    lines = err.splitlines()
    refusal = [line for line in lines if 'cannot write' in line]
    assert status == 2 and len(refusal) == 1, err
    assert argv[-1] in refusal[0] and 'File too large' in refusal[0], err
    assert 'Traceback' not in err
    assert listing(work) == []  # neither the file nor a temporary


@pytest.mark.parametrize('mask', [0o077, 0o022, 0o002])
def test_written_files_follow_the_umask(mask, tmp_path, capsys):
    previous = os.umask(mask)
    try:
        assert main(['simulate', '--duration', '1', '--out', str(tmp_path / 'run.csv')]) == 0
        assert (
            main(
                [
                    'dp',
                    '--n-theta',
                    '17',
                    '--n-omega',
                    '9',
                    '--duration',
                    '1',
                    '--out',
                    str(tmp_path / 'v.npz'),
                ]
            )
            == 0
        )
    finally:
        os.umask(previous)
    capsys.readouterr()
    for name in ('run.csv', 'v.npz'):
        assert stat.S_IMODE(os.stat(tmp_path / name).st_mode) == 0o666 & ~mask, name


def test_replacing_a_file_keeps_nothing_but_the_new_one(tmp_path, capsys):
    out = tmp_path / 'run.csv'
    out.write_text('old\n')
    assert main(['simulate', '--duration', '1', '--out', str(out)]) == 0
    capsys.readouterr()
    assert out.read_text().startswith('t_s,') and listing(tmp_path) == ['run.csv']


def strict_json(text: str):
    """Parse ``text`` as JSON proper: Infinity, -Infinity and NaN are refused."""

    def refuse(name):
        raise ValueError(f'{name} is not JSON')

    return json.loads(text, parse_constant=refuse)


def test_json_output_has_no_infinity_or_nan():
    document = {'a': float('inf'), 'b': [float('nan'), 1.5], 'c': {'d': -float('inf')}}
    assert strict_json(json_text(document)) == {'a': None, 'b': [None, 1.5], 'c': {'d': None}}


def test_simulate_json_is_strict_json(capsys):
    assert main(['simulate', '--duration', '1', '--kick', '0', '--json']) == 0
    summary = strict_json(capsys.readouterr().out)
    assert summary['kicks'] == []  # no kick: the summary's times of events are null, not NaN


def test_robustness_json_file_is_strict_json(tmp_path, capsys):
    # No trial is caught on a pendulum 40 % short: the mean cost of the caught ones is null.
    out = tmp_path / 'sweep.json'
    assert main(['robustness', '--trials', '4', '--grid', 'length_ratio=0.6',
                 '--json', str(out)]) == 0
    capsys.readouterr()
    document = strict_json(out.read_text())
    assert document['points'][0]['mean_cost_caught'] is None
