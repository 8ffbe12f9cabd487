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
Parameters as ros2_controllers has them: a description, a range, and validation.

Ranges in the descriptors are checked by rclpy itself; :func:`add_validator`
(while running) and :func:`refuse_invalid_values` (at start) catch what a range
cannot say; :func:`refuse_undeclared_parameters` refuses a ``-p`` that names no
parameter of the node (rclpy would ignore it silently). Every refusal names the
parameter.
"""

from __future__ import annotations

import difflib
import sys
from typing import Callable, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node

from ..core.errors import ParameterError
from ..core.params import load_params, PARAMETER_SPECS, PendulumParams
from ..paths import default_params_file

ROS_ARGS_FLAG = '--ros-args'
ROS_ARGS_END = '--'
PARAMETER_FLAGS = ('-p', '--param')
# Parameters that are gone, and the -p that replaces each.
REMOVED_PARAMETERS = {
    'force_overbleed': (
        'strategy:=learning_strategies:OverBleedFirstStrategy '
        "(a strategy class on the learner's PYTHONPATH, as in test/learning_strategies.py)"
    ),
}


def float_descriptor(
    description: str, unit: str, low: float, high: float, read_only: bool = False
) -> ParameterDescriptor:
    """Return the descriptor of a float parameter in ``unit``, allowed in [low, high]."""
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_DOUBLE,
        description=f'{description} [{unit}]',
        floating_point_range=[
            FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)
        ],
        read_only=read_only,
    )


def int_descriptor(description: str, low: int, high: int) -> ParameterDescriptor:
    """Return the descriptor of an integer parameter allowed in [low, high]."""
    return ParameterDescriptor(
        type=ParameterType.PARAMETER_INTEGER,
        description=description,
        integer_range=[IntegerRange(from_value=low, to_value=high, step=1)],
    )


def plain_descriptor(kind: int, description: str, read_only: bool = False) -> ParameterDescriptor:
    """Return the descriptor of a parameter of type ``kind`` (a ParameterType) with no range."""
    return ParameterDescriptor(type=kind, description=description, read_only=read_only)


def string_descriptor(description: str, read_only: bool = False) -> ParameterDescriptor:
    """Return the descriptor of a string parameter."""
    return plain_descriptor(ParameterType.PARAMETER_STRING, description, read_only)


def read_only_descriptor(description: str) -> ParameterDescriptor:
    """Return the descriptor of a read-only parameter (its type is its default's)."""
    return ParameterDescriptor(description=description, read_only=True)


def declare_physical_parameters(node: Node) -> PendulumParams:
    """
    Declare the shared physical parameters (config/pendulum.yaml) and build them.

    Defaults are the file's values, so a node started without --params-file uses
    the shipped file; values given on the command line or in another file win.
    Read-only: the physics of a running graph does not change under it.
    """
    defaults = load_params(default_params_file())
    for name, spec in PARAMETER_SPECS.items():
        node.declare_parameter(
            name,
            getattr(defaults, name),
            float_descriptor(
                spec.description, spec.unit, spec.minimum, spec.maximum, read_only=True
            ),
        )
    values = {name: node.get_parameter(name).value for name in PARAMETER_SPECS}
    return PendulumParams(**values)


def add_validator(node: Node, validators: dict[str, Callable[[object], str | None]]) -> None:
    """
    Refuse, in an on-set callback, a value whose validator returns a reason (None: accepted).

    This catches what a range cannot say (a file that does not parse, a list that
    does not match another). A refusal names the parameter; the node keeps running.
    """

    def on_set(parameters) -> SetParametersResult:
        for parameter in parameters:
            check = validators.get(parameter.name)
            reason = check(parameter.value) if check else None
            if reason:
                node.get_logger().warning(
                    f"refused parameter '{parameter.name}' = {parameter.value!r}: {reason}"
                )
                return SetParametersResult(successful=False, reason=f'{parameter.name}: {reason}')
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)


def refuse_invalid_values(node: Node, validators: dict[str, Callable[[object], str | None]]):
    """
    Raise ParameterError for the first declared value whose validator returns a reason.

    For start-up values (read-only parameters are never set again); the error
    names the parameter, its value and the reason.
    """
    for name, check in validators.items():
        value = node.get_parameter(name).value
        reason = check(value)
        if reason:
            raise ParameterError(f"parameter '{name}' = {value!r}: {reason}")


def command_line_parameters(args: Sequence[str], node_name: str) -> list[str]:
    """
    Return the names that the ``-p``/``--param`` rules in ``args`` set on node ``node_name``.

    A rule is ``name:=value`` (every node of the process) or ``node:name:=value``
    (that node only: the node's name or its fully qualified ``/name``; a rule whose
    node part has a wildcard counts too). Only the part of ``args`` after
    ``--ros-args`` and before ``--`` holds ROS rules.
    """
    names = []
    in_ros_args = False
    arguments = iter(args)
    for argument in arguments:
        if argument == ROS_ARGS_FLAG:
            in_ros_args = True
        elif argument == ROS_ARGS_END:
            in_ros_args = False
        elif in_ros_args and argument in PARAMETER_FLAGS:
            target = next(arguments, '').partition(':=')[0]
            node, has_node, name = target.rpartition(':')
            wanted = node.lstrip('/') == node_name.lstrip('/') or '*' in node
            if name and (not has_node or wanted):
                names.append(name)
    return names


def refuse_undeclared_parameters(node: Node, args: Sequence[str] | None = None) -> None:
    """
    Raise ParameterError for a ``-p`` in ``args`` (sys.argv) that ``node`` does not declare.

    Every node calls it once all its parameters are declared, before it logs or
    writes anything, so that a refused start is its one line. Only command-line rules are checked:
    a parameters file may set keys for other nodes (a ``/**`` file shared by every
    node, as config/pendulum.yaml with its ``uncertainty`` group is), which rclpy
    leaves undeclared by design.
    """
    for name in command_line_parameters(sys.argv if args is None else args, node.get_name()):
        if node.has_parameter(name):
            continue
        if name in REMOVED_PARAMETERS:
            raise ParameterError(
                f"parameter '{name}' was removed: use -p {REMOVED_PARAMETERS[name]}"
            )
        declared = node.list_parameters([], 0).names  # 0: every depth
        close = difflib.get_close_matches(name, declared, n=1)
        hint = f"; did you mean '{close[0]}'?" if close else ''
        raise ParameterError(
            f"parameter '{name}' is not a parameter of node '{node.get_name()}'{hint} "
            f'(its parameters: ros2 param list /{node.get_name()})'
        )
