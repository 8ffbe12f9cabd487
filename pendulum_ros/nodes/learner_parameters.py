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
The learner node's parameters: what to learn, how, and where its files go.

``strategy`` is ``'bisect'``, ``'paper'`` or ``'package.module:ClassName'``
(resolved by :func:`pendulum_ros.core.learning.strategy_class`; a class from the
node's ``PYTHONPATH``). The estimator's parameters are the feedback and feedforward
nodes' (:mod:`.estimator_parameters`, same names: one ``/**`` parameters file sets
all three); the learner's mirror of the trigger runs with them. A bad value is
refused at start with one line naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from rcl_interfaces.msg import ParameterType
from rclpy.node import Node

from .estimator_parameters import declare_estimator_parameters, describe_estimator
from .parameters import (
    float_descriptor,
    int_descriptor,
    plain_descriptor,
    refuse_invalid_values,
    string_descriptor,
)
from ..core.errors import PendulumError
from ..core.estimator import EstimatorSettings
from ..core.learning import LearnerConfig, OnlineLearner, STRATEGIES, strategy_class
from ..core.learning.state_file import read_state_file
from ..core.params import PendulumParams
from ..core.protocols import MAX_BOUNDARY_SPEED


@dataclass(frozen=True)
class LearnerSettings:
    """The learner node's start-up parameters, checked."""

    config: LearnerConfig
    state_file: Path | None  # JSON, resumed from if it exists; None: not kept
    output_dir: Path | None  # for the learned tables and summary; None: not written
    feedforward_node: str  # whose table_file parameter the learner sets
    estimator: EstimatorSettings  # its mirror trigger's: the feedforward node's settings

    def start_learner(self, params: PendulumParams) -> OnlineLearner:
        """Return the learner resumed from the state file if there is one (refused if bad)."""
        path, config, settings = self.state_file, self.config, self.estimator
        if path is not None and path.exists():
            document = read_state_file(path)
            return OnlineLearner.from_document(document, params, config, str(path), settings)
        return OnlineLearner(params, config, settings=settings)

    def describe(self, learner: OnlineLearner) -> str:
        """Return the start-up line: what is learned, how, and what was resumed."""
        config = self.config
        line = (
            f'learning {config.v_min:.2f}-{config.v_max:.2f} rad/s in '
            f'{learner.summary()["bins"]} bins of {config.bin_width:g} rad/s, '
            f'strategy {config.strategy}, seed {config.seed}; {describe_estimator(self.estimator)}'
        )
        if learner.trials or learner.trip is not None:
            trip = ' and the trip out of view in progress' if learner.trip is not None else ''
            line += f', resumed {len(learner.trials)} trials{trip} from {self.state_file}'
        return line


def check_strategy(value) -> str | None:
    """Return why ``value`` names no strategy, or None."""
    try:
        strategy_class(value)
    except PendulumError as error:
        return str(error)
    return None


def check_writable_file(value) -> str | None:
    """Return why a file could not be written at ``value``, or None (empty: no file)."""
    if value and not Path(value).parent.is_dir():
        return f'folder {str(Path(value).parent)!r} does not exist'
    return None


def check_directory(value) -> str | None:
    """Return why ``value`` cannot be an output folder, or None (empty: none)."""
    if value and Path(value).exists() and not Path(value).is_dir():
        return f'{value!r} exists and is not a folder'
    return None


def declare_learner_parameters(node: Node) -> LearnerSettings:
    """Declare the learner's parameters on ``node`` and return them checked."""
    estimator = declare_estimator_parameters(node)  # refuses a bad value first
    declare = node.declare_parameter
    for name, default, text in (
        ('v_min', 0.0, 'lowest boundary speed to learn'),
        ('v_max', 5.0, 'highest boundary speed to learn'),
    ):
        declare(name, default, float_descriptor(text, 'rad/s', 0.0, MAX_BOUNDARY_SPEED, True))
    declare(
        'bin_width',
        0.4,
        float_descriptor(
            "velocity bin of one protocol (the paper's 0.4)", 'rad/s', 0.05, 2.0, True
        ),
    )
    declare(
        'strategy',
        'bisect',
        string_descriptor(
            f'exploration strategy: {" | ".join(STRATEGIES)} | package.module:ClassName',
            read_only=True,
        ),
    )
    declare(
        'seed',
        0,
        int_descriptor(
            'seed of the trial speeds (one numpy Generator per trial index)', 0, 2**31 - 1
        ),
    )
    declare(
        'state_file',
        '',
        string_descriptor(
            'learner state (JSON), saved whenever it changes (exit, trial, recovery) and '
            'resumed from if it exists; empty: not kept',
            read_only=True,
        ),
    )
    declare(
        'output_dir',
        '',
        string_descriptor(
            'folder for learned_table.yaml, minimal_table.yaml, learner_summary.json; '
            'empty: beside state_file (or none)',
            read_only=True,
        ),
    )
    declare(
        'feedforward_node',
        '/feedforward',
        string_descriptor('node whose table_file parameter the learner sets', read_only=True),
    )
    declare(
        'true_plant',
        False,
        plain_descriptor(
            ParameterType.PARAMETER_BOOL,
            'learn for a plant that is not the model (LearnerConfig.for_true_plant: catches '
            'judged by settling, no catch below an unburnt trial too slow, blind recovery)',
            read_only=True,
        ),
    )
    declare(
        'noisy_sensor',
        False,
        plain_descriptor(
            ParameterType.PARAMETER_BOOL,
            'learn for the true plant through a noisy sensor (LearnerConfig.for_noisy_sensor: '
            'true_plant with wider margins, no floor search)',
            read_only=True,
        ),
    )
    declare(
        'exit_when_done',
        True,
        plain_descriptor(
            ParameterType.PARAMETER_BOOL,
            'exit once every bin is learned and the pendulum is caught',
        ),
    )
    # Read-only: checked once, here; a value refused is this start's one line.
    refuse_invalid_values(
        node,
        {
            'strategy': check_strategy,
            'state_file': check_writable_file,
            'output_dir': check_directory,
        },
    )
    return read_learner_parameters(node, estimator)


def read_learner_parameters(node: Node, estimator: EstimatorSettings) -> LearnerSettings:
    """Return the declared start-up parameters of ``node`` (PendulumError if they clash)."""

    def value(name: str):
        return node.get_parameter(name).value

    make = LearnerConfig
    if value('noisy_sensor'):
        make = LearnerConfig.for_noisy_sensor
    elif value('true_plant'):
        make = LearnerConfig.for_true_plant
    config = make(
        v_min=value('v_min'),
        v_max=value('v_max'),
        bin_width=value('bin_width'),
        strategy=value('strategy'),
        seed=value('seed'),
    )
    state_file = Path(value('state_file')) if value('state_file') else None
    output = value('output_dir') or (str(state_file.parent) if state_file else '')
    return LearnerSettings(
        config=config,
        state_file=state_file,
        output_dir=Path(output) if output else None,
        feedforward_node=value('feedforward_node'),
        estimator=estimator,
    )
