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
The learner's tables: handed to the feedforward node, and written at the end of a session.

The feedforward node loads the table the learner plans with through that node's
standard parameter service (``<feedforward_node>/set_parameters``, ``table_file``
= a YAML file just written); the caller goes on only once the service has
replied, so the trigger decides the next crossing with the table the reference
would use (docs/learning.md, "Determinism"). At the end the learned and the
minimal table and the session's summary are written into the output folder
(:func:`write_session_files`).
"""

from __future__ import annotations

import json
from pathlib import Path
import tempfile
from typing import Callable

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..core.files import atomic_write_text
from ..core.protocols import ProtocolTable, save_table

TABLE_RESEND_PERIOD = 2.0  # s of wall time before a request without reply is sent again
SERVICE_POLL_PERIOD = 0.05  # s, wall clock, while waiting for the feedforward's service


class TableHandshake:
    """Set the feedforward node's ``table_file`` and call back once it replied."""

    def __init__(self, node: Node, feedforward_node: str):
        self.node = node
        self.client = node.create_client(
            SetParameters, f'{feedforward_node.rstrip("/")}/set_parameters'
        )
        self.wall_clock = Clock(clock_type=ClockType.STEADY_TIME)  # sim time may stand still
        work_dir = Path(tempfile.mkdtemp(prefix='pendulum_learner_'))
        self.table_file = work_dir / 'working_table.yaml'  # what the feedforward loads
        self.pushed_version: int | None = None
        self.in_flight = 0  # requests not yet answered

    def push_once_served(self, table: ProtocolTable, version: int, then: Callable[[], None]):
        """Push ``table`` (see :meth:`push`) once the feedforward node's service is there."""

        def poll() -> None:
            if self.client.service_is_ready():
                self.node.destroy_timer(timer)
                self.push(table, version, then)

        timer = self.node.create_timer(SERVICE_POLL_PERIOD, poll, clock=self.wall_clock)

    def push(self, table: ProtocolTable, version: int, then: Callable[[], None]) -> None:
        """Make the feedforward node load ``table``; call ``then()`` once it has replied."""
        save_table(table, self.table_file)
        value = ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=str(self.table_file)
        )
        request = SetParameters.Request(parameters=[Parameter(name='table_file', value=value)])
        replied = []

        def on_reply(done) -> None:
            if replied:
                return  # a resent request's second reply
            replied.append(True)
            self.in_flight -= 1
            resend_timer.cancel()
            result = done.result()
            if result is None or not result.results or not result.results[0].successful:
                reason = result.results[0].reason if result and result.results else 'no reply'
                self.node.get_logger().error(
                    f'the feedforward node refused table version {version}: {reason}'
                )
            self.pushed_version = version
            then()

        def send() -> None:
            if not replied:
                self.client.call_async(request).add_done_callback(on_reply)

        # A reply can be lost when a call follows discovery closely (the client's reply
        # reader not matched yet): resend, on wall time, until one arrives. Setting the
        # same file twice is harmless.
        self.in_flight += 1
        resend_timer = self.node.create_timer(TABLE_RESEND_PERIOD, send, clock=self.wall_clock)
        send()


def write_session_files(
    folder: Path, learned: ProtocolTable, minimal: ProtocolTable, summary: dict
) -> None:
    """Write learned_table.yaml, minimal_table.yaml and learner_summary.json into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    save_table(learned, folder / 'learned_table.yaml')
    save_table(minimal, folder / 'minimal_table.yaml')
    atomic_write_text(folder / 'learner_summary.json', json.dumps(summary, indent=1) + '\n')
