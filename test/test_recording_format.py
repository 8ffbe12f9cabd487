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

"""The recording format, without DDS: schemas, the writer read by independent readers, damage."""

from pendulum_ros.cli import main
from pendulum_ros.recording.bag import RunWriter
from pendulum_ros.recording.cdr import decoder_for
from pendulum_ros.recording.reader import open_run
from pendulum_ros.recording.schema import DELIMITER, message_definition
import pytest
from recording_samples import joint_state_bytes, record_positions, TYPESTORE, write_run
from rosbags.highlevel import AnyReader


def test_schema_text_is_what_rosbag2_writes_for_joint_state():
    definition = message_definition('sensor_msgs/msg/JointState')
    assert definition.name == 'sensor_msgs/msg/JointState' and definition.encoding == 'ros2msg'
    assert definition.type_hash.startswith('RIHS01_')
    sections = definition.text.split(f'\n{DELIMITER}\n')
    assert [s.splitlines()[0] for s in sections[1:]] == [
        'MSG: std_msgs/Header',
        'MSG: builtin_interfaces/Time',
    ]
    assert 'std_msgs/Header header' in sections[0]


def test_dependency_without_package_gets_the_enclosing_package():
    text = message_definition('trajectory_msgs/msg/JointTrajectory').text
    assert f'{DELIMITER}\nMSG: trajectory_msgs/JointTrajectoryPoint\n' in text
    assert text.count('MSG: builtin_interfaces/Time') == 1  # each dependency once


def test_a_closed_run_is_read_by_rosbags_and_by_the_mcap_library(tmp_path):
    from mcap.reader import make_reader

    write_run(tmp_path / 'run')
    with AnyReader(
        [tmp_path / 'run']
    ) as reader:  # metadata.yaml + embedded schemas, rosbags' own parser
        decoded = [
            (c.topic, reader.deserialize(raw, c.msgtype)) for c, _, raw in reader.messages()
        ]
    assert len(decoded) == 3030
    positions = [m.position[0] for topic, m in decoded if topic == '/joint_states']
    assert positions == [float(k) for k in range(3000)]
    with open(tmp_path / 'run' / 'run_0.mcap', 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        assert reader.get_header().profile == 'ros2'
        assert summary.statistics.message_count == 3030
        assert sorted(summary.statistics.channel_message_counts.values()) == [30, 3000]
        assert len(summary.chunk_indexes) == summary.statistics.chunk_count > 1
        assert {c.compression for c in summary.chunk_indexes} == {'zstd'}
        assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
        assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
        assert sum(1 for _ in reader.iter_messages()) == 3030


def test_reference_decoder_agrees_with_rosbags(tmp_path):
    write_run(tmp_path / 'run', samples=50)
    run = open_run(tmp_path / 'run')
    schema = run.schemas[run.topics()['/joint_states'].schema_id]
    decode = decoder_for(schema.name, schema.data.decode())
    for message in run.messages_on('/joint_states'):
        ours = decode(message.data)
        theirs = TYPESTORE.deserialize_cdr(message.data, 'sensor_msgs/msg/JointState')
        assert (
            ours.position[0] == theirs.position[0]
            and ours.header.stamp.sec == theirs.header.stamp.sec
        )


def test_unfinished_file_recovers_every_finished_chunk(tmp_path):
    run = write_run(tmp_path / 'run', close=False)  # as a SIGKILL leaves it: no summary, no footer
    path = run.mcap_path
    recovered = open_run(path)
    assert not recovered.recovery.complete
    assert (
        recovered.recovery.messages == 3030
        and 'recovered 3030 messages' in recovered.recovery.describe()
    )
    cut = path.read_bytes()[: path.stat().st_size - 5000]  # and cut inside the last chunk
    path.write_bytes(cut)
    partial = open_run(path)
    assert 0 < partial.recovery.messages < 3030
    assert partial.recovery.read_bytes < len(cut)


def test_reader_gives_every_message_the_mcap_library_gives_in_file_order(tmp_path):
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    run = write_run(tmp_path / 'run')
    with open(run.mcap_path, 'rb') as stream:
        theirs = [
            (r.channel_id, r.sequence, r.log_time, r.publish_time, r.data)
            for r in StreamReader(stream, validate_crcs=True).records
            if isinstance(r, Message)
        ]
    ours = [tuple(m) for m in open_run(run.mcap_path).messages]
    assert len(ours) == 3030 and ours == theirs


def test_a_cut_between_a_chunk_and_its_message_indexes_keeps_the_chunk(tmp_path):
    import io

    from mcap.exceptions import EndOfFile
    from mcap.records import Chunk
    from mcap.stream_reader import StreamReader

    run = write_run(tmp_path / 'run', close=False)
    data = run.mcap_path.read_bytes()
    stream = io.BytesIO(data)
    chunk_ends = []
    try:
        for record in StreamReader(stream, emit_chunks=True).records:
            if isinstance(record, Chunk):
                chunk_ends.append(stream.tell())
    except EndOfFile:  # the file is unfinished: no footer
        pass
    run.mcap_path.write_bytes(data[: chunk_ends[-1]])  # the last chunk's indexes are gone
    recovered = open_run(run.mcap_path)
    assert recovered.recovery.chunks == len(chunk_ends) and recovered.recovery.messages == 3030
    assert 'no footer' in recovered.recovery.describe()


@pytest.mark.parametrize(
    'damage, expected',
    [
        ('empty', 'empty file'),
        ('magic', 'not an MCAP file'),
        ('inside magic', 'truncated inside the MCAP magic'),
        ('chunk bytes', 'corrupt'),
    ],
)
def test_damaged_files_give_one_line_and_exit_2(tmp_path, capsys, damage, expected):
    write_run(tmp_path / 'run', samples=500)
    path = tmp_path / 'run' / 'run_0.mcap'
    data = bytearray(path.read_bytes())
    if damage == 'empty':
        data = bytearray()
    elif damage == 'magic':
        data[0:4] = b'PK\x03\x04'
    elif damage == 'inside magic':
        data = data[:5]
    else:
        first_chunk = next(at for opcode, at, _ in record_positions(data) if opcode == 0x06)
        data[first_chunk + 100:first_chunk + 140] = b'\xff' * 40  # inside the zstd frame
    path.write_bytes(bytes(data))
    assert main(['inspect', str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0] and 'Traceback' not in err[0]


def test_truncated_file_inspects_what_was_recovered_and_exits_2(tmp_path, capsys):
    run = write_run(tmp_path / 'run', close=False)
    assert main(['inspect', str(run.mcap_path)]) == 2
    out, err = capsys.readouterr()
    assert '/joint_states' in out and '3000 msgs' in out
    assert 'recovered 3030 messages' in err and len(err.strip().splitlines()) == 1


def test_metadata_yaml_counts_match(tmp_path):
    import yaml

    write_run(tmp_path / 'run')
    info = yaml.safe_load((tmp_path / 'run' / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information'
    ]
    assert (
        info['version'] == 9
        and info['storage_identifier'] == 'mcap'
        and info['message_count'] == 3030
    )
    assert {
        t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']
    } == {'/joint_states': 3000, '/chatter': 30}
    assert info['relative_file_paths'] == ['run_0.mcap']


def test_fast_path_agrees_with_the_reference_decoder_on_mixed_layouts_and_byte_orders():
    from column_check import disagreements
    import numpy as np
    from pendulum_ros.recording.columns import column_decoder_for

    T = TYPESTORE.types

    def joint(k, frame, names, position, velocity, effort, little=True):
        message = T['sensor_msgs/msg/JointState'](
            T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](k, 7 * k), frame),
            names,
            np.array(position, dtype=float),
            np.array(velocity, dtype=float),
            np.array(effort, dtype=float),
        )
        return bytes(
            TYPESTORE.serialize_cdr(message, 'sensor_msgs/msg/JointState', little_endian=little)
        )

    def trajectory(k, points):
        built = [
            T['trajectory_msgs/msg/JointTrajectoryPoint'](
                np.array([]),
                np.array([]),
                np.array([]),
                np.array(effort, dtype=float),
                T['builtin_interfaces/msg/Duration'](sec, nanosec),
            )
            for effort, sec, nanosec in points
        ]
        message = T['trajectory_msgs/msg/JointTrajectory'](
            T['std_msgs/msg/Header'](T['builtin_interfaces/msg/Time'](k, k), ''),
            ['pendulum_joint'],
            built,
        )
        return bytes(TYPESTORE.serialize_cdr(message, 'trajectory_msgs/msg/JointTrajectory'))

    joints = [
        joint(1, '', ['j'], [1.0], [2.0], []),
        joint(2, 'frame', ['j'], [1.5], [-2.0], [3.0]),
        joint(3, '', ['j', 'k2'], [1.0, 2.0], [], [4.0]),
        joint(4, '', ['j'], [5.0], [6.0], []),
        joint(5, '', [], [], [], []),
        joint(6, 'be', ['j'], [7.0], [8.0], [9.0], little=False),
        joint(7, '', ['j'], [float('nan')], [0.0], []),
    ] + [joint(k, '', ['j'], [k * 0.5], [k], []) for k in range(50)]
    trajectories = [
        trajectory(1, [([0.0], 0, 0)]),
        trajectory(2, [([3.0], 0, 0), ([0.0], 1, 5)]),
        trajectory(3, []),
        trajectory(4, [([], 0, 0)]),
    ]
    for type_name, messages in (
        ('sensor_msgs/msg/JointState', joints),
        ('trajectory_msgs/msg/JointTrajectory', trajectories),
    ):
        definition = message_definition(type_name).text
        compared, problems = disagreements(type_name, definition, messages)
        assert compared > 5 * len(messages) and problems == []
    columns = column_decoder_for(
        'sensor_msgs/msg/JointState', message_definition('sensor_msgs/msg/JointState').text
    ).decode(joints)
    assert columns.first('effort')[:3].tolist()[1:] == [3.0, 4.0] and np.isnan(
        columns.first('effort')[0]
    )
    assert (
        columns['header.stamp.sec'][5] == 6 and columns.first('velocity')[5] == 8.0
    )  # the big-endian one


def test_fast_path_refuses_a_cut_message_with_one_line():
    from pendulum_ros.recording.cdr import CdrError
    from pendulum_ros.recording.columns import column_decoder_for

    decoder = column_decoder_for(
        'sensor_msgs/msg/JointState', message_definition('sensor_msgs/msg/JointState').text
    )
    good = joint_state_bytes(5)
    with pytest.raises(CdrError, match='does not decode'):
        decoder.decode([good, good[:-9]])


def test_fast_and_reference_load_give_the_same_run(tmp_path):
    import numpy as np
    from pendulum_ros.recording.run import load_run

    write_run(tmp_path / 'run')
    fast, reference = load_run(tmp_path / 'run'), load_run(tmp_path / 'run', fast=False)
    assert len(fast.sample_ns) == 3000
    for name in ('sample_ns', 'theta', 'omega', 'truth_ns'):
        assert np.array_equal(getattr(fast, name), getattr(reference, name)), name


@pytest.mark.parametrize('command', ['inspect', 'plot'])
def test_a_message_that_does_not_fit_its_schema_is_one_line_and_exit_2(tmp_path, capsys, command):
    run = RunWriter(tmp_path / 'run')
    run.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
    for k in range(10):
        data = joint_state_bytes(k)
        run.write('/joint_states', data if k != 7 else data[:30], k * 1_000_000, k * 1_000_000)
    run.close()
    extra = ['--out', str(tmp_path / 'fig.png')] if command == 'plot' else []
    assert main([command, str(tmp_path / 'run'), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and 'does not decode' in err and 'Traceback' not in err
