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
The plant node's parameters: what a run starts from, how long it runs, whom it waits for.

Declared with descriptors (unit, range, read-only where a running graph must not
change); :func:`declare_plant_parameters` refuses, with one line naming the
parameter, what a range cannot catch.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from rcl_interfaces.msg import ParameterType
from rclpy.node import Node

from .parameters import (
    declare_physical_parameters,
    float_descriptor,
    int_descriptor,
    plain_descriptor,
    refuse_undeclared_parameters,
    string_descriptor,
)
from .plant_world import declare_uncertainty
from ..core.errors import ParameterError
from ..core.params import PendulumParams
from ..core.plant import Kick
from ..core.uncertainty import Uncertainty

KICK_LIMIT = 50.0  # rad/s: the largest kick, scenario or run-time (start.sh and live.sh agree)
SPEED_LIMIT = 100.0  # rad/s: a run-time kick that would spin the pendulum faster is refused
CLOCK_MODES = ('lockstep', 'realtime')


@dataclass(frozen=True)
class PlantSettings:
    """The plant node's start-up parameters, checked."""

    params: PendulumParams
    mode: str  # one of CLOCK_MODES
    initial_state: tuple[float, float]  # (rad, rad/s)
    kicks: list[Kick]
    duration: float  # s of sim time; 0: until stopped
    command_sources: list[str]
    uncertainty: Uncertainty  # how the world differs from params (all off by default)

    def describe(self) -> str:
        """Return the plant's start-up line."""
        theta, omega = self.initial_state
        duration = f'{self.duration:g} s' if self.duration > 0 else 'unbounded'
        return (
            f'{self.mode} plant, dt = {self.params.control_period * 1e3:g} ms, '
            f'start (theta, omega) = ({theta:.4f} rad, {omega:+.4f} rad/s), '
            f'{len(self.kicks)} kick(s), duration {duration}, '
            f'sources: {", ".join(self.command_sources)}; '
            f'uncertainty: {self.uncertainty.describe()}'
        )


def declare_plant_parameters(node: Node) -> PlantSettings:
    """Declare the plant's parameters on ``node`` and return them checked."""
    params = declare_physical_parameters(node)
    declare = node.declare_parameter
    declare(
        'clock_mode',
        'lockstep',
        string_descriptor(
            'lockstep (sim time, /clock) or realtime (1 kHz wall timer)', read_only=True
        ),
    )
    declare(
        'initial_theta',
        math.pi,
        float_descriptor('initial angle, pi = upright', 'rad', -100.0, 100.0, read_only=True),
    )
    declare(
        'initial_omega',
        0.0,
        float_descriptor('initial angular velocity', 'rad/s', -50.0, 50.0, read_only=True),
    )
    declare(
        'kick_times',
        [0.0],
        plain_descriptor(
            ParameterType.PARAMETER_DOUBLE_ARRAY,
            'times of scenario kicks [s], rounded up to a tick',
            read_only=True,
        ),
    )
    declare(
        'kick_sizes',
        [0.0],
        plain_descriptor(
            ParameterType.PARAMETER_DOUBLE_ARRAY,
            'angular velocity added by each kick [rad/s]',
            read_only=True,
        ),
    )
    declare(
        'duration',
        0.0,
        float_descriptor(
            'simulated time to run, then exit; 0 = until stopped', 's', 0.0, 1e6, read_only=True
        ),
    )
    declare(
        'command_sources',
        ['feedback', 'feedforward'],
        plain_descriptor(
            ParameterType.PARAMETER_STRING_ARRAY,
            'controllers whose /pendulum/command/<name> is summed (and waited for in lockstep)',
            read_only=True,
        ),
    )
    declare(
        'stale_timeout',
        2.0,
        float_descriptor(
            'wall time a due source may take to answer before it is declared stale',
            's',
            0.05,
            3600.0,
        ),
    )
    declare(
        'realtime_priority',
        0,
        int_descriptor(
            'realtime mode: run the tick loop under SCHED_FIFO at this priority '
            '(1-99; 0 = normal scheduling); refused without the privilege, with a log line',
            0,
            99,
        ),
    )
    declare(
        'wait_for_recorders',
        0,
        int_descriptor(
            'start only once this many recorders (subscribers of ground truth and '
            '/joint_states beyond the sources) are matched',
            0,
            100,
        ),
    )
    uncertainty = declare_uncertainty(node)
    refuse_undeclared_parameters(node)
    return read_plant_parameters(node, params, uncertainty)


def read_plant_parameters(
    node: Node, params: PendulumParams, uncertainty: Uncertainty
) -> PlantSettings:
    """Return the declared start-up parameters of ``node``; ParameterError if they clash."""

    def value(name: str):
        return node.get_parameter(name).value

    mode = value('clock_mode')
    if mode not in CLOCK_MODES:
        raise ParameterError(f"parameter 'clock_mode' = {mode!r} must be 'lockstep' or 'realtime'")
    times, sizes = list(value('kick_times')), list(value('kick_sizes'))
    if len(times) != len(sizes):
        raise ParameterError(
            f"parameters 'kick_times' ({len(times)}) and 'kick_sizes' ({len(sizes)}) "
            'must have equal lengths'
        )
    for index, (t, dv) in enumerate(zip(times, sizes)):
        if not (math.isfinite(t) and t >= 0.0):
            raise ParameterError(f"parameter 'kick_times'[{index}] = {t!r} s must be >= 0")
        if not abs(dv) <= KICK_LIMIT:
            raise ParameterError(
                f"parameter 'kick_sizes'[{index}] = {dv!r} rad/s is outside "
                f'[-{KICK_LIMIT:g}, {KICK_LIMIT:g}]'
            )
    return PlantSettings(
        params=params,
        mode=mode,
        initial_state=(value('initial_theta'), value('initial_omega')),
        kicks=[Kick(t, dv) for t, dv in zip(times, sizes) if dv != 0.0],
        duration=value('duration'),
        command_sources=list(value('command_sources')),
        uncertainty=uncertainty,
    )
