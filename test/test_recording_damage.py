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

"""Damaged and odd files: the exact one-line texts, index and summary damage, opcode 0."""

import struct

from pendulum_ros.cli import main
from pendulum_ros.recording.mcap import ChunkPolicy
from pendulum_ros.recording.reader import open_run
import pytest
from recording_samples import record_positions, write_run

CHUNK, MESSAGE_INDEX, STATISTICS, DATA_END = 0x06, 0x07, 0x0B, 0x0F


def first(data: bytes, opcode: int) -> tuple[int, int]:
    """Return (start, end) of the first top-level record with ``opcode``."""
    return next((at, end) for op, at, end in record_positions(data) if op == opcode)


def inspect_error(path, capsys) -> str:
    """Run ``inspect`` on a damaged file: exit 2 and one line on stderr, which is returned."""
    assert main(['inspect', str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'Traceback' not in err
    return err


def test_exact_texts_of_a_cut_and_of_a_finished_file_with_a_bad_length(tmp_path, capsys):
    path = write_run(tmp_path / 'run', samples=500, close=False).mcap_path
    data = path.read_bytes()
    chunk, chunk_end = first(data, CHUNK)
    path.write_bytes(data[: chunk + 50])
    message = f'file ends inside a record (opcode 0x06) at byte {chunk}'
    assert open_run(path).recovery.problem == message
    assert f'truncated ({message}): recovered 0 messages' in inspect_error(path, capsys)
    index, _ = first(data, MESSAGE_INDEX)
    path.write_bytes(data[: index + 4])
    assert open_run(path).recovery.problem == 'file ends inside a record header'

    path = write_run(tmp_path / 'closed', samples=500).mcap_path
    data = bytearray(path.read_bytes())
    chunk, _ = first(data, CHUNK)
    data[chunk + 1:chunk + 9] = struct.pack('<Q', 10_000_000)
    path.write_bytes(bytes(data))
    assert inspect_error(path, capsys) == (
        f'pendulum-ros: error: {path}: corrupt record at byte {chunk} '
        '(length 10000000 runs past the end)'
    )


def test_one_flipped_byte_in_an_uncompressed_chunk_is_a_crc_mismatch(tmp_path, capsys):
    policy = ChunkPolicy(max_bytes=16 * 1024, compression='')
    path = write_run(tmp_path / 'run', samples=500, policy=policy).mcap_path
    data = bytearray(path.read_bytes())
    chunk, end = first(data, CHUNK)
    data[(chunk + end) // 2] ^= 0x01  # inside a message's bytes: only the CRC can tell
    path.write_bytes(bytes(data))
    assert inspect_error(path, capsys) == (
        f'pendulum-ros: error: {path}: corrupt chunk at byte {chunk}: CRC or size mismatch'
    )


def test_damaged_message_indexes_do_not_change_channel_or_log_time(tmp_path):
    path = write_run(tmp_path / 'run').mcap_path
    original = open_run(path).messages
    data = bytearray(path.read_bytes())
    indexes = [(at, end) for op, at, end in record_positions(data) if op == MESSAGE_INDEX]
    at, _ = indexes[0]
    data[at + 9:at + 11] = struct.pack('<H', 7)  # a channel that does not exist
    at, _ = indexes[3]
    data[at + 15:at + 23] = struct.pack('<Q', 12345)  # the first entry's log time
    path.write_bytes(bytes(data))
    damaged = open_run(path)
    assert damaged.recovery.complete and damaged.messages == original


@pytest.mark.parametrize('close', [True, False])
def test_opcode_0_where_a_chunk_starts_is_damage(tmp_path, capsys, close):
    path = write_run(tmp_path / 'run', samples=500, close=close).mcap_path
    data = bytearray(path.read_bytes())
    chunk, _ = first(data, CHUNK)
    data[chunk] = 0x00
    path.write_bytes(bytes(data))
    assert inspect_error(path, capsys) == (
        f'pendulum-ros: error: {path}: corrupt data at byte {chunk} (opcode 0x00)'
    )


def test_a_chunk_under_an_unknown_opcode_is_damage(tmp_path, capsys):
    path = write_run(tmp_path / 'run', samples=500, close=False).mcap_path
    data = bytearray(path.read_bytes())
    chunk, _ = first(data, CHUNK)
    data[chunk] = 0x42  # skipped as a future record, per the spec; its indexes then dangle
    path.write_bytes(bytes(data))
    assert inspect_error(path, capsys).endswith(
        f'corrupt data at byte {chunk} (a message index with no chunk before it)'
    )
    path = write_run(tmp_path / 'closed', samples=3000).mcap_path
    data = bytearray(path.read_bytes())
    chunk, chunk_end = first(data, CHUNK)
    data[chunk] = 0x42
    for _, at, _ in [r for r in record_positions(data) if chunk_end <= r[1] and r[0] == 7][:2]:
        data[at] = 0x42  # its indexes too: only the summary's counts are left to tell
    path.write_bytes(bytes(data))
    err = inspect_error(path, capsys)
    assert 'corrupt data section: the summary counts 3030 messages in' in err


@pytest.mark.parametrize('where', ['schema', 'statistics'])
def test_a_damaged_summary_is_ignored(tmp_path, capsys, where):
    path = write_run(tmp_path / 'run').mcap_path
    data = bytearray(path.read_bytes())
    if where == 'schema':
        _, data_end = first(data, DATA_END)
        data[data_end + 5:data_end + 40] = b'\xff' * 35  # the summary's first schema record
    else:  # still a valid record, but other counts: the summary CRC tells
        statistics, _ = first(data, STATISTICS)
        data[statistics + 9:statistics + 17] = struct.pack('<Q', 17)
    path.write_bytes(bytes(data))
    run = open_run(path)
    assert run.recovery.complete and len(run.messages) == 3030
    assert main(['inspect', str(path)]) == 0
    assert 'complete: 3030 messages' in capsys.readouterr().out


def test_of_two_concatenated_files_only_the_first_is_read(tmp_path):
    first_run = write_run(tmp_path / 'a', samples=500).mcap_path
    second = write_run(tmp_path / 'b', samples=300).mcap_path.read_bytes()
    first_run.write_bytes(first_run.read_bytes() + second)
    run = open_run(first_run)
    assert run.recovery.complete and len(run.messages) == 505
    assert run.recovery.describe().endswith(
        f'; {len(second)} bytes after its closing magic ignored'
    )


def test_messages_on_a_channel_never_defined_are_kept_without_a_topic_filter(tmp_path):
    path = write_run(tmp_path / 'run', samples=500).mcap_path
    data = bytearray(path.read_bytes())
    channels = [at for op, at, _ in record_positions(data) if op == 0x04]
    data[channels[1]] = 0x42  # the second channel record (/chatter) becomes a future record
    path.write_bytes(bytes(data))
    run = open_run(path)
    assert len(run.messages) == 505 and len(run.channels) == 1
    assert len(open_run(path, topics={'/joint_states'}).messages) == 500
