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
The nodes' pure pieces and small helpers, each on its own (no node processes).

Topic entries and QoS of the recorder and the replayer, the plant's and the
learner's start-up checks, the controllers' sample input (its drop path), and the
deadline timers on a ``use_sim_time`` node whose ``/clock`` this test publishes.
"""

import time

from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.topics import CLOCK_TOPIC, JOINT_STATES_TOPIC
from pendulum_ros.nodes.learner_parameters import (
    check_directory,
    check_strategy,
    check_writable_file,
)
from pendulum_ros.nodes.messages import ns_to_time, SampleInput
from pendulum_ros.nodes.plant_parameters import declare_plant_parameters
from pendulum_ros.nodes.qos import CLOCK_QOS, SENSOR_QOS
from pendulum_ros.nodes.recorded_topics import (
    first_field_is_header,
    parse_topic_entry,
    recording_qos,
    replay_qos,
)
from pendulum_ros.nodes.timers import DeadlineTimers, node_now_ns, TIMER_SLACK_NS
from pendulum_ros.recording.bag import OfferedQos, qos_yaml
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

# --- recorded topics -----------------------------------------------------------------


def test_a_topic_entry_is_split_into_name_type_and_flags():
    assert parse_topic_entry('/joint_states') == ('/joint_states', None, set())
    assert parse_topic_entry('/a:std_msgs/msg/String') == ('/a', 'std_msgs/msg/String', set())
    assert parse_topic_entry('/t:std_msgs/msg/String:transient_local,best_effort') == (
        '/t',
        'std_msgs/msg/String',
        {'transient_local', 'best_effort'},
    )
    assert parse_topic_entry('/t:std_msgs/msg/String:') == ('/t', 'std_msgs/msg/String', set())


def test_a_header_first_definition_is_told_from_one_without():
    assert first_field_is_header('# comment\n\nstd_msgs/Header header\nfloat64 x\n')
    assert first_field_is_header('std_msgs/msg/Header header  # stamped')
    assert not first_field_is_header('float64 data\nstd_msgs/Header header\n')
    assert not first_field_is_header('# only a comment\n')


def publisher_info(reliability, durability) -> TopicEndpointInfo:
    profile = QoSProfile(depth=10, reliability=reliability, durability=durability)
    return TopicEndpointInfo(qos_profile=profile)


RELIABLE, BEST_EFFORT = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
VOLATILE, LATCHED = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL


def test_the_recording_qos_is_reliable_and_latched_only_when_every_publisher_is():
    both = [publisher_info(RELIABLE, LATCHED), publisher_info(RELIABLE, LATCHED)]
    qos = recording_qos(both, set(), 77)
    assert (qos.reliability, qos.durability, qos.depth) == (RELIABLE, LATCHED, 77)
    mixed = [publisher_info(RELIABLE, LATCHED), publisher_info(BEST_EFFORT, VOLATILE)]
    qos = recording_qos(mixed, {'transient_local'}, 5)  # flags count only with no publisher
    assert (qos.reliability, qos.durability) == (BEST_EFFORT, VOLATILE)


def test_the_recording_qos_of_a_topic_with_no_publisher_yet_follows_its_flags():
    assert recording_qos([], set(), 1).reliability == RELIABLE
    assert recording_qos([], set(), 1).durability == VOLATILE
    flagged = recording_qos([], {'best_effort', 'transient_local'}, 1)
    assert (flagged.reliability, flagged.durability) == (BEST_EFFORT, LATCHED)


def test_the_replay_qos_is_what_the_recorded_publishers_offered():
    latched = {'offered_qos_profiles': qos_yaml([OfferedQos(durability='transient_local')])}
    qos = replay_qos(latched, 9)
    assert (qos.reliability, qos.durability, qos.depth) == (RELIABLE, LATCHED, 9)
    lossy = qos_yaml([OfferedQos(), OfferedQos(reliability='best_effort')])
    assert replay_qos({'offered_qos_profiles': lossy}, 9).reliability == BEST_EFFORT
    for metadata in ({}, {'offered_qos_profiles': '[: not yaml'}):  # default: reliable
        qos = replay_qos(metadata, 9)
        assert (qos.reliability, qos.durability) == (RELIABLE, VOLATILE)


# --- learner validators --------------------------------------------------------------


def test_the_strategy_check_accepts_known_and_importable_names_only():
    assert check_strategy('bisect') is None and check_strategy('paper') is None
    assert check_strategy('learning_strategies:OverBleedFirstStrategy') is None
    assert 'nope' in check_strategy('nope')
    assert check_strategy('no_such_module:Strategy')


def test_the_file_and_folder_checks_name_what_is_wrong(tmp_path):
    assert check_writable_file('') is None and check_directory('') is None
    assert check_writable_file(str(tmp_path / 'state.json')) is None
    reason = check_writable_file(str(tmp_path / 'missing' / 'state.json'))
    assert 'missing' in reason and 'does not exist' in reason
    (tmp_path / 'plain').write_text('x')
    assert check_directory(str(tmp_path)) is None
    assert check_directory(str(tmp_path / 'not_yet')) is None  # made at the end
    assert 'is not a folder' in check_directory(str(tmp_path / 'plain'))


# --- nodes in this process, each in a context of its own -----------------------------


@pytest.fixture
def context(ros_env):
    context = rclpy.Context()
    rclpy.init(context=context)
    yield context
    rclpy.shutdown(context=context)


def plant_parameters_node(context, **overrides):
    overrides = [Parameter(name, value=value) for name, value in overrides.items()]
    return rclpy.create_node('plant_test', context=context, parameter_overrides=overrides)


def test_plant_parameters_are_read_and_a_clash_is_refused_naming_them(context):
    node = plant_parameters_node(context, kick_times=[0.5, 1.0], kick_sizes=[3.0, 0.0])
    settings = declare_plant_parameters(node)
    assert settings.mode == 'lockstep' and [k.delta_omega for k in settings.kicks] == [3.0]
    node.destroy_node()
    node = plant_parameters_node(context, clock_mode='fast')
    with pytest.raises(ParameterError, match="'clock_mode' = 'fast'"):
        declare_plant_parameters(node)
    node.destroy_node()
    node = plant_parameters_node(context, kick_times=[0.5], kick_sizes=[1.0, 2.0])
    with pytest.raises(ParameterError, match="'kick_times' .1. and 'kick_sizes' .2."):
        declare_plant_parameters(node)
    node.destroy_node()


def test_sample_input_passes_good_samples_and_drops_and_counts_malformed_ones(context):
    node = rclpy.create_node('sample_input_test', context=context)
    received = []
    samples = SampleInput(node, received.append)
    assert samples.subscription.topic_name == JOINT_STATES_TOPIC
    good = JointState(position=[3.0], velocity=[0.25])
    good.header.stamp = ns_to_time(5_000_000)
    for message in (
        good,
        JointState(position=[3.0, 1.0], velocity=[0.0, 0.0]),  # two joints
        JointState(position=[float('nan')], velocity=[0.0]),
        JointState(position=[3.0], velocity=[float('inf')]),
        good,
    ):
        samples.on_message(message)
    assert [(m.t_ns, m.theta, m.omega) for m in received] == [(5_000_000, 3.0, 0.25)] * 2
    assert samples.dropped == 3
    # What reaches the subscription over DDS takes the same path.
    publisher = node.create_publisher(JointState, JOINT_STATES_TOPIC, SENSOR_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
    publisher.publish(JointState(position=[], velocity=[]))
    publisher.publish(good)
    while len(received) < 3 and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert len(received) == 3 and samples.dropped == 4
    executor.shutdown()
    node.destroy_node()


class SimClock:
    """A use_sim_time node whose /clock this test publishes, and its executor."""

    def __init__(self, context):
        self.node = rclpy.create_node(
            'deadline_timer_test',
            context=context,
            parameter_overrides=[Parameter('use_sim_time', value=True)],
        )
        self.publisher = self.node.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def advance_to(self, t_ns: int, timeout: float = 20.0) -> None:
        """Publish /clock at ``t_ns`` and spin until the node's clock reads it."""
        deadline = time.monotonic() + timeout
        self.publisher.publish(Clock(clock=ns_to_time(t_ns)))
        while node_now_ns(self.node) != t_ns:
            assert time.monotonic() < deadline, f'the clock never reached {t_ns} ns'
            self.executor.spin_once(timeout_sec=0.01)
            self.publisher.publish(Clock(clock=ns_to_time(t_ns)))  # best-effort reader

    def spin(self, seconds: float = 0.1) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def sim_clock(context):
    clock = SimClock(context)
    deadline = time.monotonic() + 20.0
    while clock.publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.01)
    clock.advance_to(1_000_000_000)
    yield clock
    clock.close()


def test_a_deadline_timer_fires_at_its_deadline_and_never_a_nanosecond_before(sim_clock):
    fired = []
    timers = DeadlineTimers(sim_clock.node)
    deadline_ns = 1_000_300_000
    timers.at(deadline_ns, fired.append)
    assert timers.pending
    for t_ns in (1_000_100_000, deadline_ns - 1):
        sim_clock.advance_to(t_ns)
        sim_clock.spin()
        assert fired == [], f'fired early at {t_ns} ns'
    sim_clock.advance_to(deadline_ns)
    sim_clock.spin()
    assert fired == [deadline_ns] and not timers.pending
    assert 0 < TIMER_SLACK_NS < 1  # below a nanosecond: it can never make a timer late


def test_a_deadline_timer_planned_from_a_clock_ahead_of_the_node_re_arms(sim_clock):
    """The node's clock is behind the reading planned from: the timer re-arms, not acts."""
    fired = []
    timers = DeadlineTimers(sim_clock.node)
    deadline_ns = 1_001_000_000
    timers.at(deadline_ns, fired.append, now_ns=deadline_ns - 100_000)  # due at +0.1 ms
    first = timers.in_force[0]
    sim_clock.advance_to(1_000_100_000)  # the short period has run out: fire() re-arms
    sim_clock.spin()
    assert fired == [] and timers.pending and timers.in_force[0] is not first
    sim_clock.advance_to(deadline_ns)
    sim_clock.spin()
    assert fired == [deadline_ns] and not timers.pending


def test_cancelled_deadline_timers_never_fire(sim_clock):
    fired = []
    timers = DeadlineTimers(sim_clock.node)
    timers.at(1_000_200_000, fired.append)
    timers.at(1_000_400_000, fired.append)
    timers.cancel_all()
    assert not timers.pending
    sim_clock.advance_to(1_000_500_000)
    sim_clock.spin()
    assert fired == []
