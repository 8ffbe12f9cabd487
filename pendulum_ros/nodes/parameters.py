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
catches what a range cannot say. Every refusal names the parameter.
"""

from __future__ import annotations

from typing import Callable

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.node import Node

from ..core.params import load_params, PARAMETER_SPECS, PendulumParams
from ..paths import default_params_file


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
