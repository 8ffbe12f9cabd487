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
Learner node: online exploration that fills the protocol table (core ``OnlineLearner``).

A lockstep participant like feedback (feedforward answers only the samples it
owes, see core.lockstep): it answers every sample and each of its own wake-ups
(overdue deadline, recovery switch points) on ``/pendulum/command/learner`` with its command and its next wake-up. The plant
must list it in ``command_sources`` (``[feedback, feedforward, learner]``, that
order: the reference sums the commands in it).

The table the learner plans with reaches the feedforward node through that
node's standard parameter service (``/feedforward/set_parameters``,
``table_file`` = a YAML file the learner has just written), and the learner
answers the sample that produced the table only once the service has replied.
The plant cannot publish the next sample before that answer, so the trigger
always decides the next crossing with the table the reference would use
(docs/learning.md, "Determinism").

Learns only from ``/joint_states`` (and its own mirror of the other
controllers); never subscribes to the ground truth. It saves its state file
(JSON, atomic) whenever that changes -- the pendulum left the window, a trial
ended, a recovery was planned -- before it answers the tick, so a learner
restarted even out of view goes on with the same trip; per trial it publishes
a DiagnosticArray on ``/pendulum/learner/events``; when every bin is done and
the pendulum is back in the feedback region it hands the learned table to the feedforward node,
writes ``learned_table.yaml``, ``minimal_table.yaml`` and
``learner_summary.json`` into ``output_dir``, prints ``LEARNER_SUMMARY {json}``
and (``exit_when_done``) exits.
"""

from __future__ import annotations

from dataclasses import asdict
import json
from pathlib import Path
import tempfile

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rcl_interfaces.msg import Parameter as ParameterMessage
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from .common import (
    add_validator,
    COMMAND_QOS,
    command_topic,
    declare_physical_parameters,
    EVENTS_QOS,
    float_descriptor,
    int_descriptor,
    JOINT_STATES_TOPIC,
    make_command,
    plain_descriptor,
    read_sample,
    run_node,
    SENSOR_QOS,
    status_array,
    TABLE_QOS,
    TABLE_TOPIC,
)
from .participant import (
    declare_recorder_wait,
    finish_participant,
    ReadyAnnouncer,
    spin_with_sample_fast_path,
)
from ..core.files import atomic_write_text
from ..core.learning import (
    LearnerConfig,
    OnlineLearner,
    OverBleedFirstStrategy,
    STRATEGIES,
    Trial,
)
from ..core.topics import LEARNER_EVENTS_TOPIC
from ..core.protocols import MAX_BOUNDARY_SPEED, ProtocolTable, save_table, table_to_yaml

SOURCE = 'learner'
TABLE_RESEND_PERIOD = 2.0  # s of wall time before a table request without reply is sent again
TIMER_SLACK_NS = 0.5  # as in the feedforward node: rclpy truncates the period to int ns
MAX_TRIPS_AFTER_DONE = 3  # free trips after the last trial before the session ends uncaught (in-process it would run on)
SERVICE_POLL_PERIOD = 0.05  # s, wall clock, while waiting for the feedforward's parameter service


def trial_event(trial: Trial, learner: OnlineLearner) -> DiagnosticArray:
    """One stored trial as diagnostic_msgs (key/values: the Trial fields, plus coverage)."""
    summary = learner.summary()
    values = {key: json.dumps(value) for key, value in asdict(trial).items()}
    values.update(
        event='trial', bins_covered=str(summary['bins_covered']), bins=str(summary['bins'])
    )
    outcome = (
        'caught' if trial.caught else ('lost, recovered' if trial.recovered else 'not caught')
    )
    line = (
        f"trial {trial.index} ({trial.purpose}) at theta'0 = {trial.boundary_speed:+.3f} rad/s, "
        f't1 = {trial.t1:.4f} s, tau = {trial.tau:.4f} s: {outcome}'
    )
    level = (
        DiagnosticStatus.OK if trial.caught or trial.purpose == 'free' else DiagnosticStatus.WARN
    )
    return status_array(
        int(round(trial.return_time * 1e9)) if trial.return_time else 0,
        'learner',
        level,
        line,
        values,
    )


def read_trial_event(array: DiagnosticArray) -> dict | None:
    """The Trial fields of a 'trial' event (None for other events)."""
    if not array.status:
        return None
    values = {kv.key: kv.value for kv in array.status[0].values}
    if values.get('event') != 'trial':
        return None
    return {key: json.loads(values[key]) for key in Trial.__dataclass_fields__}


class LearnerNode(Node):
    def __init__(self):
        super().__init__('learner')
        self.wall_clock = Clock(
            clock_type=ClockType.STEADY_TIME
        )  # for resends: sim time may stand still
        self.params = declare_physical_parameters(self)
        add_validator(
            self,
            {
                'strategy': self.check_strategy,
                'state_file': self.check_writable_file,
                'output_dir': self.check_directory,
            },
        )
        p = self.declare_parameter
        p(
            'v_min',
            0.0,
            float_descriptor(
                'lowest boundary speed to learn', 'rad/s', 0.0, MAX_BOUNDARY_SPEED, read_only=True
            ),
        )
        p(
            'v_max',
            5.0,
            float_descriptor(
                'highest boundary speed to learn', 'rad/s', 0.0, MAX_BOUNDARY_SPEED, read_only=True
            ),
        )
        p(
            'bin_width',
            0.4,
            float_descriptor(
                "velocity bin of one protocol (the paper's 0.4)",
                'rad/s',
                0.05,
                2.0,
                read_only=True,
            ),
        )
        p(
            'strategy',
            'bisect',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                f'exploration strategy: {" | ".join(STRATEGIES)}',
                read_only=True,
            ),
        )
        p(
            'seed',
            0,
            int_descriptor(
                'seed of the trial speeds (one numpy Generator per trial index)', 0, 2**31 - 1
            ),
        )
        p(
            'state_file',
            '',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                'learner state (JSON), saved whenever it changes (exit, trial, recovery) and resumed from if it exists; empty: not kept',
                read_only=True,
            ),
        )
        p(
            'output_dir',
            '',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                'folder for learned_table.yaml, minimal_table.yaml, learner_summary.json; empty: beside state_file (or none)',
                read_only=True,
            ),
        )
        p(
            'feedforward_node',
            '/feedforward',
            plain_descriptor(
                ParameterType.PARAMETER_STRING,
                'node whose table_file parameter the learner sets',
                read_only=True,
            ),
        )
        p(
            'exit_when_done',
            True,
            plain_descriptor(
                ParameterType.PARAMETER_BOOL,
                'exit once every bin is learned and the pendulum is caught',
            ),
        )
        p(
            'force_overbleed',
            False,
            plain_descriptor(
                ParameterType.PARAMETER_BOOL,
                'TEST ONLY: the first trial of every bin burns far too long (exercises recovery)',
                read_only=True,
            ),
        )
        value = lambda name: self.get_parameter(name).value  # noqa: E731
        self.config = LearnerConfig(
            v_min=value('v_min'),
            v_max=value('v_max'),
            bin_width=value('bin_width'),
            strategy=value('strategy'),
            seed=value('seed'),
        )
        self.learner = self.make_learner(value('state_file'), value('force_overbleed'))
        self.state_file = Path(value('state_file')) if value('state_file') else None
        output = value('output_dir') or (str(self.state_file.parent) if self.state_file else '')
        self.output_dir = Path(output) if output else None
        self.work_dir = Path(tempfile.mkdtemp(prefix='pendulum_learner_'))
        self.table_file = (
            self.work_dir / 'working_table.yaml'
        )  # what the feedforward node is told to load
        self.pushed_version: int | None = None
        self.trials_saved = len(self.learner.trials)
        self.saved_version = self.learner.state_version
        self.done = False
        self.exit_requested = False
        self.finished_at_trial: int | None = None  # trips stored when every bin was done
        self.dropped = 0
        self.wake_timer = None
        self.tables_in_flight = 0  # set_parameters calls not yet answered

        self.command_publisher = self.create_publisher(
            type(make_command(0, 0.0)), command_topic(SOURCE), COMMAND_QOS
        )
        self.event_publisher = self.create_publisher(
            DiagnosticArray, LEARNER_EVENTS_TOPIC, EVENTS_QOS
        )
        self.table_publisher = self.create_publisher(String, TABLE_TOPIC, TABLE_QOS)
        declare_recorder_wait(
            self
        )  # read by the ready announcer, once the first table is in place
        self.set_parameters_client = self.create_client(
            SetParameters, f'{value("feedforward_node").rstrip("/")}/set_parameters'
        )
        self.samples = self.create_subscription(
            JointState, JOINT_STATES_TOPIC, self.on_sample, SENSOR_QOS
        )
        # Ready only once the feedforward node uses our table: the first sample must meet it.
        self.ready = None
        self.service_timer = self.create_timer(
            SERVICE_POLL_PERIOD,
            self.push_first_table,
            clock=Clock(clock_type=ClockType.STEADY_TIME),
        )
        summary = self.learner.summary()
        resumed = ''
        if self.learner.trials or self.learner.trip is not None:
            trip = ' and the trip out of view in progress' if self.learner.trip is not None else ''
            resumed = f', resumed {len(self.learner.trials)} trials{trip} from {self.state_file}'
        self.get_logger().info(
            f'learning {self.config.v_min:.2f}-{self.config.v_max:.2f} rad/s in {summary["bins"]} bins of {self.config.bin_width:g} rad/s, '
            f'strategy {self.config.strategy}, seed {self.config.seed}' + resumed
        )

    # --- parameters ---------------------------------------------------------------------

    @staticmethod
    def check_strategy(value) -> str | None:
        return None if value in STRATEGIES else f'must be one of {", ".join(STRATEGIES)}'

    @staticmethod
    def check_writable_file(value) -> str | None:
        if value and not Path(value).parent.is_dir():
            return f'folder {str(Path(value).parent)!r} does not exist'
        return None

    @staticmethod
    def check_directory(value) -> str | None:
        if value and Path(value).exists() and not Path(value).is_dir():
            return f'{value!r} exists and is not a folder'
        return None

    def make_learner(self, state_file: str, force_overbleed: bool) -> OnlineLearner:
        strategy = None
        if force_overbleed:
            if self.config.strategy != 'bisect':
                raise rclpy.exceptions.InvalidParameterValueException(
                    'force_overbleed', True, 'only with strategy bisect'
                )
            probe = OnlineLearner(self.params, self.config)
            strategy = OverBleedFirstStrategy(self.params, self.config, probe.window)
        if state_file and Path(state_file).exists():
            return OnlineLearner.resume(
                state_file, self.params, self.config, strategy=strategy
            )  # refuses bad files
        return OnlineLearner(self.params, self.config, strategy=strategy)

    # --- the table handshake ---------------------------------------------------------------

    def push_first_table(self) -> None:
        if not self.set_parameters_client.service_is_ready():
            return
        self.destroy_timer(self.service_timer)
        self.push_table(self.learner.table, self.learner.table_version, self.become_ready)

    def become_ready(self) -> None:
        self.ready = ReadyAnnouncer(
            self, self.command_publisher, [self.event_publisher], self.answer_ready
        )

    def answer_ready(self, now_ns: int) -> None:
        """
        The first answer. A learner resumed in the middle of a trip out of view has a
        wake-up to announce (the overdue deadline, or its recovery's next switch), or is
        already overdue; in lockstep the plant is still waiting for the killed learner's
        answer at exactly that tick, so the trip goes on as if nothing had happened.
        """
        self.learner.on_time(now_ns)
        self.store_state()
        self.answer(now_ns)

    def push_table(self, table: ProtocolTable, version: int, then) -> None:
        """Make the feedforward node load ``table``; call ``then()`` once it has replied."""
        save_table(table, self.table_file)
        value = ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=str(self.table_file)
        )
        request = SetParameters.Request(
            parameters=[ParameterMessage(name='table_file', value=value)]
        )
        replied = []

        def on_reply(done):
            if replied:
                return  # a resent request's second reply
            replied.append(True)
            self.tables_in_flight -= 1
            resend_timer.cancel()
            result = done.result()
            if result is None or not result.results or not result.results[0].successful:
                reason = result.results[0].reason if result and result.results else 'no reply'
                self.get_logger().error(
                    f'the feedforward node refused table version {version}: {reason}'
                )
            self.pushed_version = version
            then()

        def send():
            if not replied:
                self.set_parameters_client.call_async(request).add_done_callback(on_reply)

        # A reply can be lost when a call follows discovery closely (the client's reply
        # reader not matched yet): resend, on wall time, until one arrives. Setting the
        # same file twice is harmless.
        self.tables_in_flight += 1
        resend_timer = self.create_timer(TABLE_RESEND_PERIOD, send, clock=self.wall_clock)
        send()

    # --- samples and wake-ups ------------------------------------------------------------------

    def now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_sample(self, message: JointState) -> None:
        m = read_sample(message)
        if m is None:
            self.dropped += 1
            return
        t_ns = m.t_ns
        if self.done:
            self.answer(t_ns)
            return
        self.learner.on_sample(m)
        self.store_state()
        if self.learner.finished and self.finished_at_trial is None:
            self.finished_at_trial = len(self.learner.trials)
        caught = self.learner.feedback.in_region(m.theta, m.omega)
        given_up = (
            self.finished_at_trial is not None
            and len(self.learner.trials) - self.finished_at_trial >= MAX_TRIPS_AFTER_DONE
        )
        if self.learner.finished and (caught or given_up):
            if not caught:
                self.get_logger().warning(
                    f'every bin is done, but the learned table has not caught the pendulum in {MAX_TRIPS_AFTER_DONE} trips; ending anyway'
                )
            self.finish(t_ns)
        elif self.learner.table_version != self.pushed_version:
            self.push_table(
                self.learner.table, self.learner.table_version, lambda: self.answer(t_ns)
            )
        else:
            self.answer(t_ns)

    def on_wakeup(self, deadline_ns: int) -> None:
        now = self.now_ns()
        if now < deadline_ns:  # never seen; a clock oddity must not act early
            self.arm_wakeup(deadline_ns, now)
            return
        self.learner.on_time(now)
        self.store_state()  # a recovery planned now is kept before it is announced
        self.answer(now)

    def arm_wakeup(self, deadline_ns: int | None, now_ns: int) -> None:
        if self.wake_timer is not None:
            self.destroy_timer(self.wake_timer)
            self.wake_timer = None
        if deadline_ns is None:
            return
        period = max((deadline_ns - now_ns + TIMER_SLACK_NS) * 1e-9, 0.0)  # s
        self.wake_timer = self.create_timer(period, lambda: self.on_wakeup(deadline_ns))

    def answer(self, t_ns: int) -> None:
        """Publish the command in force at ``t_ns`` and the next wake-up (the lookahead)."""
        next_ns = None if self.done else self.learner.next_wakeup_ns(t_ns)
        command = 0.0 if self.done else self.learner.command
        next_effort = self.learner.command_at(next_ns) if next_ns is not None else 0.0
        self.command_publisher.publish(make_command(t_ns, command, next_ns, next_effort))
        self.arm_wakeup(next_ns, self.now_ns())

    # --- trials and the end ------------------------------------------------------------------

    def store_state(self) -> None:
        """
        Save the state file if the learner's state changed (a trip left or ended, a trial,
        a recovery planned) and announce new trials. Called before the answer: a kill after
        it loses nothing the answer depended on.
        """
        if self.learner.state_version == self.saved_version:
            return
        self.saved_version = self.learner.state_version
        if self.state_file is not None:
            self.learner.save(self.state_file)
        trials = self.learner.trials
        for trial in trials[self.trials_saved:]:
            event = trial_event(trial, self.learner)
            self.event_publisher.publish(event)
            self.get_logger().info(event.status[0].message)
        self.trials_saved = len(trials)

    def finish(self, t_ns: int) -> None:
        self.done = True
        table = self.learner.learned_table()
        summary = self.learner.summary()
        if self.output_dir is not None:
            self.output_dir.mkdir(parents=True, exist_ok=True)
            save_table(table, self.output_dir / 'learned_table.yaml')
            save_table(self.learner.minimal_table(), self.output_dir / 'minimal_table.yaml')
            atomic_write_text(
                self.output_dir / 'learner_summary.json', json.dumps(summary, indent=1) + '\n'
            )
        text = table_to_yaml(table)
        self.table_publisher.publish(
            String(data=text)
        )  # latched: late joiners and recorders get it
        self.event_publisher.publish(
            status_array(
                t_ns,
                'learner',
                DiagnosticStatus.OK,
                'learning finished',
                {'event': 'finished', 'summary': json.dumps(summary), 'table_yaml': text},
            )
        )
        self.get_logger().info(
            f'learned {self.config.v_min:.2f}-{self.config.v_max:.2f} rad/s in {summary["trials"]} trials '
            f'({summary["failed"]} failed, {summary["recovered"]} recovered); handing the table to the feedforward node'
        )

        def after():
            self.answer(t_ns)
            print(f'LEARNER_SUMMARY {json.dumps(summary)}', flush=True)
            self.exit_requested = bool(self.get_parameter('exit_when_done').value)

        self.push_table(table, -1, after)


def spin_learner(node: LearnerNode) -> None:
    # The executor serves the start-up, the wake-up timers of a trip out of view and
    # the table handshake's replies; samples in view take the fast path.
    def needs_executor() -> bool:
        return (
            node.ready is None
            or not node.ready.done
            or node.wake_timer is not None
            or node.tables_in_flight > 0
        )

    spin_with_sample_fast_path(
        node, node.samples, needs_executor, stop=lambda: node.exit_requested
    )


def main() -> int:
    return run_node(LearnerNode, spin_learner, finish=finish_participant)


if __name__ == '__main__':
    raise SystemExit(main())
