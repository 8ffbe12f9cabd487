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
The plant's uncertain world on the graph: its parameters and its announcement.

The ``uncertainty.<field>`` parameters (read-only; unit, range and meaning from
:data:`pendulum_ros.core.uncertainty.UNCERTAINTY_SPECS`; values from the shared
parameter file's ``uncertainty:`` group, every field off by default) build the
:class:`~pendulum_ros.core.uncertainty.Uncertainty` the plant applies in both clock
modes. The plant announces it once on ``/pendulum/world`` (std_msgs/String,
transient local, so a late reader and every recording get it): the text of
:func:`~pendulum_ros.core.uncertainty.uncertainty_to_yaml`, a YAML mapping of the
seed and every field not at its default (``seed: 0`` alone: nothing on), read back
with :func:`~pendulum_ros.core.uncertainty.uncertainty_from_yaml`.
"""

from __future__ import annotations

from dataclasses import fields

from rcl_interfaces.msg import IntegerRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from std_msgs.msg import String

from .parameters import float_descriptor
from .qos import WORLD_QOS
from ..core.topics import WORLD_TOPIC
from ..core.uncertainty import (
    load_uncertainty,
    Uncertainty,
    uncertainty_from_mapping,
    UNCERTAINTY_SPECS,
    uncertainty_to_yaml,
)
from ..paths import default_params_file

PREFIX = 'uncertainty.'


def declare_uncertainty(node: Node) -> Uncertainty:
    """Declare ``uncertainty.<field>`` on ``node`` and return the checked Uncertainty."""
    defaults = load_uncertainty(default_params_file())
    for field in fields(Uncertainty):
        spec = UNCERTAINTY_SPECS[field.name]
        if field.name == 'seed':
            descriptor = ParameterDescriptor(
                type=ParameterType.PARAMETER_INTEGER,
                description=spec.description,
                integer_range=[
                    IntegerRange(from_value=int(spec.minimum), to_value=int(spec.maximum), step=1)
                ],
                read_only=True,
            )
        else:
            descriptor = float_descriptor(
                spec.description, spec.unit or '1', spec.minimum, spec.maximum, read_only=True
            )
        node.declare_parameter(PREFIX + field.name, getattr(defaults, field.name), descriptor)
    values = {
        field.name: node.get_parameter(PREFIX + field.name).value for field in fields(Uncertainty)
    }
    return uncertainty_from_mapping(values)


def announce_world(node: Node, uncertainty: Uncertainty):
    """Publish the world's settings once on ``/pendulum/world``; return the publisher."""
    publisher = node.create_publisher(String, WORLD_TOPIC, WORLD_QOS)
    publisher.publish(String(data=uncertainty_to_yaml(uncertainty)))
    return publisher
