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

"""Our MCAP writer: every compression read by the mcap library and rosbags, age, SIGKILL."""

from pathlib import Path
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from pendulum_ros.cli import main
from pendulum_ros.recording.bag import RunWriter
from pendulum_ros.recording.mcap import ChunkPolicy
from pendulum_ros.recording.reader import open_run
import pytest
from recording_samples import joint_state_bytes, record_positions, write_run
from rosbags.highlevel import AnyReader

HERE = Path(__file__).resolve().parent


@pytest.mark.parametrize('compression', ['zstd', 'lz4', ''])
def test_every_compression_is_read_by_the_mcap_library_and_rosbags(tmp_path, compression):
    run = write_run(
        tmp_path / 'run', policy=ChunkPolicy(max_bytes=16 * 1024, compression=compression)
    )
    with open(run.mcap_path, 'rb') as stream:  # every record, chunk CRCs checked
        records = list(StreamReader(stream, validate_crcs=True).records)
    assert sum(type(r).__name__ == 'Message' for r in records) == 3030
    with open(run.mcap_path, 'rb') as stream:  # summary, chunk indexes and message indexes
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert {c.compression for c in summary.chunk_indexes} == {compression}
        assert summary.statistics.message_count == 3030
        assert summary.statistics.chunk_count == len(summary.chunk_indexes) > 1
        times = [m.log_time for _, _, m in reader.iter_messages(topics=['/chatter'])]
        assert times == [1_000_000_000 + k * 1_000_000 for k in range(0, 3000, 100)]
    with AnyReader([run.folder]) as reader:
        positions = [
            reader.deserialize(raw, c.msgtype).position[0]
            for c, _, raw in reader.messages()
            if c.topic == '/joint_states'
        ]
    assert positions == [float(k) for k in range(3000)]
    ours = open_run(run.folder)
    assert ours.recovery.complete and len(ours.messages) == 3030


def test_a_writer_that_gets_messages_slowly_closes_chunks_by_age(tmp_path):
    run = RunWriter(tmp_path / 'run', ChunkPolicy(max_bytes=1 << 30, max_age=0.05))
    run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for k in range(3):
        run.write('/joint_states', joint_state_bytes(k), k, k)
        run.flush_if_old()  # younger than max_age: stays open
        assert open_run(run.folder).recovery.chunks == k
        time.sleep(0.06)
        run.flush_if_old()
        recovered = open_run(run.folder).recovery
        assert (recovered.chunks, recovered.messages) == (k + 1, k + 1)
    run.close()
    with open(run.mcap_path, 'rb') as stream:
        assert make_reader(stream).get_summary().statistics.chunk_count == 3


def start_killed_writer(folder: Path, finished: int) -> subprocess.Popen:
    process = subprocess.Popen(
        [sys.executable, str(HERE / 'killed_writer.py'), str(folder), str(finished)],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    assert process.stdout.readline().strip() == f'finished {finished}'
    process.send_signal(signal.SIGKILL)
    process.communicate(timeout=20)
    assert process.returncode == -signal.SIGKILL
    return process


def test_sigkill_keeps_every_finished_chunk(tmp_path):
    start_killed_writer(tmp_path / 'run', 1000)
    assert not (tmp_path / 'run' / 'metadata.yaml').exists()
    run = open_run(tmp_path / 'run')
    assert not run.recovery.complete and run.recovery.chunks > 1
    assert [m.sequence for m in run.messages] == list(range(1, 1001))  # the open chunk is lost


def test_sigkill_before_the_first_chunk_leaves_header_schemas_and_channels(tmp_path, capsys):
    start_killed_writer(tmp_path / 'run', 0)
    data = (tmp_path / 'run' / 'run_0.mcap').read_bytes()
    assert [opcode for opcode, _, _ in record_positions(data)] == [0x01, 0x03, 0x04, 0x03, 0x04]
    run = open_run(tmp_path / 'run')
    assert sorted(c.topic for c in run.channels.values()) == ['/chatter', '/joint_states']
    assert main(['inspect', str(tmp_path / 'run')]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert 'truncated (no footer: the writer did not finish): recovered 0 messages' in err


def test_inspect_checks_a_recording_against_what_the_plant_published(tmp_path, capsys):
    # 500 ground-truth messages and 200 samples recorded; the plant's summary says what
    # it published. Fewer recorded than published: one line naming both counts, exit 3.
    run = RunWriter(tmp_path / 'run', ChunkPolicy(max_bytes=16 * 1024))
    run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    run.add_topic('/pendulum/ground_truth', 'sensor_msgs/msg/JointState')
    for k in range(500):
        t = 1_000_000_000 + k * 1_000_000
        run.write('/pendulum/ground_truth', joint_state_bytes(k), t, t)
        if k < 200:
            run.write('/joint_states', joint_state_bytes(k), t, t)
    run.close()

    def inspect(summary: str) -> tuple[int, list[str]]:
        status = main(['inspect', str(tmp_path / 'run'), '--plant-summary', summary])
        return status, capsys.readouterr().err.strip().splitlines()

    assert inspect('{"ticks": 500, "samples": 200, "kicks": []}') == (0, [])
    status, err = inspect('{"ticks": 800, "samples": 200}')
    assert status == 3 and len(err) == 1
    assert "holds 500 of the plant's 800 ground-truth messages (the recorder" in err[0]
    status, err = inspect('{"ticks": 800, "samples": 250}')
    assert status == 3 and len(err) == 1
    assert "800 ground-truth messages and 200 of the plant's 250 samples" in err[0]
    for bad, named in (('{"ticks": -1, "samples": 2}', "'ticks'"), ('[1]', "'ticks'"),
                       ('{"ticks": 5}', "'samples'"), ('ticks', 'not JSON')):  # fmt: skip
        status, err = inspect(bad)
        assert status == 2 and len(err) == 1 and named in err[0], (bad, err)
