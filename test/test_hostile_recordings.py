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
Hostile recordings given to ``inspect``, ``replay --check`` and ``plot``: one line, exit 2.

A run that cannot be read at all is refused with one line naming the file and
nothing printed on stdout; one that can be read in part (cut off, or another
file appended after its closing magic) gives its output and one line saying
what was lost or ignored, exit 2. Nothing may hang (a FIFO named ``.mcap``).
Names read from a file are printed with control characters escaped. Then a
seeded fuzz pass: damaged copies of a run are read, and each is read or
refused with :class:`RecordingError`, never another exception.
"""

import os
from pathlib import Path
import random

from hostile import bounded, cli_refuses
from pendulum_ros.cli import main
from pendulum_ros.recording.mcap_run import RecordingError
from pendulum_ros.recording.reader import open_run
from pendulum_ros.recording.run import load_run
import pytest
from recording_samples import record_positions, string_bytes, write_run

COMMANDS = {
    'inspect': ['inspect', '{run}'],
    'replay --check': ['replay', '--check', '{run}'],
    'plot': ['plot', '{run}', '--out', 'fig.png'],
}


@pytest.fixture(scope='module')
def original(tmp_path_factory) -> bytes:
    """Return the bytes of a small finished run (300 joint states, 3 strings)."""
    folder = tmp_path_factory.mktemp('original')
    return write_run(folder / 'run', samples=300).mcap_path.read_bytes()


def unreadable(folder: Path, case: str, data: bytes) -> tuple[Path, str]:
    """Make the damaged run of ``case`` in ``folder``; return its path and a word of the line."""
    path = folder / 'run.mcap'
    if case == 'a FIFO':
        os.mkfifo(path)
        return path, 'not a regular file'
    if case == 'a FIFO in a bag folder':
        (folder / 'bag').mkdir()
        os.mkfifo(folder / 'bag' / 'bag_0.mcap')
        return folder / 'bag', 'not a regular file'
    if case == 'a symlink to a FIFO':
        os.mkfifo(folder / 'fifo')
        path.symlink_to(folder / 'fifo')
        return path, 'not a regular file'
    if case == 'a device':
        path.symlink_to('/dev/zero')
        return path, 'not a regular file'
    if case == 'a folder without a run':
        (folder / 'bag').mkdir()
        return folder / 'bag', 'holds no .mcap file'
    if case == 'a folder with two runs':
        (folder / 'bag').mkdir()
        (folder / 'bag' / 'a.mcap').write_bytes(data)
        (folder / 'bag' / 'b.mcap').write_bytes(data)
        return folder / 'bag', 'holds 2 .mcap files'
    if case == 'no such file':
        return folder / 'missing.mcap', 'no such file'
    contents = {
        'empty': (b'', 'empty file'),
        'not MCAP': (b'hello, world\n' * 100, 'not an MCAP file'),
        'binary junk': (bytes(random.Random(1).randrange(256) for _ in range(4096)), 'not an'),
        'half a magic': (data[:4], 'truncated inside the MCAP magic'),
        'magic then junk': (data[:8] + b'\xff' * 64, 'corrupt'),
        'magic then zeros': (data[:8] + bytes(64), 'opcode 0x00'),
        'a chunk bit flipped': (flip_in_chunk(data), 'corrupt chunk'),
        'cut before any channel': (data[:40], 'no channel or message was recorded'),
    }
    content, word = contents[case]
    path.write_bytes(content)
    return path, word


def flip_in_chunk(data: bytes) -> bytes:
    """Return ``data`` with one byte inside its first chunk's records changed."""
    at = next(start for op, start, _ in record_positions(data) if op == 0x06)  # a chunk
    damaged = bytearray(data)
    damaged[at + 9 + 40 + 20] ^= 0xFF  # past its header fields, inside the compressed records
    return bytes(damaged)


UNREADABLE = [
    'a FIFO',
    'a FIFO in a bag folder',
    'a symlink to a FIFO',
    'a device',
    'a folder without a run',
    'a folder with two runs',
    'no such file',
    'empty',
    'not MCAP',
    'binary junk',
    'half a magic',
    'magic then junk',
    'magic then zeros',
    'a chunk bit flipped',
    'cut before any channel',
]


@pytest.mark.parametrize('command', list(COMMANDS))
@pytest.mark.parametrize('case', UNREADABLE)
def test_an_unreadable_run_is_one_line_naming_it(case, command, original, tmp_path, capsys):
    path, word = unreadable(tmp_path, case, original)
    argv = [a.replace('{run}', str(path)) for a in COMMANDS[command]]
    cli_refuses(argv, capsys, tmp_path, str(path), word)


@pytest.mark.parametrize('command', ['inspect', 'replay --check'])
@pytest.mark.parametrize(
    'case, words',
    [
        ('cut off', ['truncated', 'recovered']),
        ('another run appended', ['bytes after its closing magic were ignored', 'first']),
        ('junk appended', ['bytes after its closing magic were ignored']),
    ],
)
def test_a_run_read_in_part_says_what_was_lost_or_ignored(
    case, words, command, original, tmp_path, capsys
):
    path = tmp_path / 'run.mcap'
    path.write_bytes(
        {
            'cut off': original[: len(original) * 2 // 3],
            'another run appended': original + original,
            'junk appended': original + b'\x00junk' * 10,
        }[case]
    )
    argv = [a.replace('{run}', str(path)) for a in COMMANDS[command]]
    line = cli_refuses(argv, capsys, tmp_path, str(path), *words, stdout=True)
    assert line.startswith(f'pendulum-ros {command.split()[0]}: error: '), line


def test_names_from_a_run_are_printed_escaped(tmp_path, capsys):
    from pendulum_ros.recording.bag import RunWriter
    from pendulum_ros.recording.mcap import ChunkPolicy

    plain, hostile = '/evil_topic_name_x', '/e\x1b[2J\nfake: xyyyy'
    assert len(plain) == len(hostile)
    run = RunWriter(tmp_path / 'bag', ChunkPolicy(max_bytes=16 * 1024))
    run.add_topic(plain, 'std_msgs/msg/String')
    run.write(plain, string_bytes('hi'), 1, 1)
    run.close()
    data = run.mcap_path.read_bytes()  # the writer refuses such a name: put it in afterwards
    run.mcap_path.write_bytes(data.replace(plain.encode(), hostile.encode()))
    with bounded():
        assert main(['inspect', str(tmp_path / 'bag')]) == 0
    out = capsys.readouterr().out
    assert '\x1b' not in out and '/e\\x1b[2J\\nfake: xyyyy' in out, out
    assert not any(line.startswith('fake:') for line in out.splitlines())


def damage(data: bytes, generator: random.Random) -> bytes:
    """Return ``data`` with one to four random byte-level injuries."""
    data = bytearray(data)
    for _ in range(generator.randint(1, 4)):
        kind = generator.choice(('flip', 'zero', 'cut', 'splice', 'insert', 'delete', 'length'))
        at = generator.randrange(8, len(data)) if len(data) > 8 else 0
        if kind == 'flip' and data:
            data[min(at, len(data) - 1)] ^= 1 << generator.randrange(8)
        elif kind == 'zero':
            data[at:at + generator.randint(1, 64)] = bytes(generator.randint(1, 64))
        elif kind == 'cut':
            data = data[:at]
        elif kind == 'splice':
            start = generator.randrange(len(data) or 1)
            data[at:at] = data[start:start + generator.randint(1, 200)]
        elif kind == 'insert':
            data[at:at] = bytes(generator.randrange(256) for _ in range(generator.randint(1, 16)))
        elif kind == 'delete':
            del data[at:at + generator.randint(1, 64)]
        elif len(data) > at + 9:  # a record length field: huge, zero or off by a few
            value = generator.choice((0, 1, 2**63, 2**64 - 1, generator.randrange(1 << 20)))
            data[at + 1:at + 9] = value.to_bytes(8, 'little')
    return bytes(data)


def test_fuzzed_runs_are_read_or_refused_with_recording_error(original, tmp_path, capsys):
    generator = random.Random(15)  # seeded: a failure is reproducible
    path = tmp_path / 'fuzzed.mcap'
    outcomes = {'read': 0, 'refused': 0}
    with bounded(90):
        for attempt in range(250):
            path.write_bytes(damage(original, generator))
            try:
                run = open_run(path)
                load_run(path)  # decoding what was read must not fail in another way
                assert run.recovery is not None
                outcomes['read'] += 1
            except RecordingError as error:
                assert '\n' not in str(error) and str(path) in str(error), str(error)
                outcomes['refused'] += 1
            if attempt % 5 == 0:  # and the command: its output, or one line and exit 2
                status = main(['inspect', str(path)])
                err = capsys.readouterr().err
                assert status in (0, 2) and 'Traceback' not in err, err
                assert status == 0 or len(err.splitlines()) == 1, err
    assert outcomes['read'] > 20 and outcomes['refused'] > 20, outcomes  # both paths taken


def run_carrying(folder: Path, topic: str, text: str) -> Path:
    """Write a run whose ``topic`` (std_msgs/String) carries ``text``, beside ten samples."""
    from pendulum_ros.recording.bag import RunWriter
    from pendulum_ros.recording.mcap import ChunkPolicy
    from recording_samples import joint_state_bytes

    run = RunWriter(folder, ChunkPolicy(max_bytes=16 * 1024))
    run.add_topic(topic, 'std_msgs/msg/String')
    run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    run.write(topic, string_bytes(text), 1, 1)
    for k in range(10):
        run.write('/joint_states', joint_state_bytes(k), 2 + k, 2 + k)
    run.close()
    return folder


POISON = {
    '100000 [': '[' * 100_000,
    'a YAML bomb': 'a: &a [1, 1]\nb: [*a, *a]\nprotocols: [*b, *b]\n',
    'a repeated key': 'protocols: []\nprotocols: []\n',
    'escape codes': '\x1b[2J\x00',
}


@pytest.mark.parametrize('command', ['inspect', 'replay --check'])
@pytest.mark.parametrize('poison', list(POISON))
def test_a_poison_table_in_a_run_is_not_used_and_the_run_is_read(
    poison, command, tmp_path, capsys
):
    from pendulum_ros.core.topics import TABLE_TOPIC

    folder = run_carrying(tmp_path / 'bag', TABLE_TOPIC, POISON[poison])
    argv = [a.replace('{run}', str(folder)) for a in COMMANDS[command]]
    with bounded():
        assert main(argv) == 0
    out, err = capsys.readouterr()
    used = {'inspect': 'firings (derived from /joint_states', 'replay --check': 'protocols.yaml'}
    assert err == '' and used[command] in out, out  # read with the shipped table


@pytest.mark.parametrize('command', ['inspect', 'replay --check'])
@pytest.mark.parametrize(
    'poison, words',
    [
        ('100000 [', 'nested deeper than 32 levels'),
        ('a YAML bomb', 'anchors and aliases'),
        ('escape codes', 'not valid YAML'),
        ('out of range', "'sensor_latency' = 5.0 is outside"),
    ],
)
def test_a_poison_world_in_a_run_is_one_line_naming_it(poison, words, command, tmp_path, capsys):
    from pendulum_ros.core.topics import WORLD_TOPIC

    text = POISON.get(poison, 'sensor_latency: 5.0\n')
    folder = run_carrying(tmp_path / 'bag', WORLD_TOPIC, text)
    argv = [a.replace('{run}', str(folder)) for a in COMMANDS[command]]
    cli_refuses(argv, capsys, tmp_path, str(folder), WORLD_TOPIC, words)
