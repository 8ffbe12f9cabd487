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
The estimator's parameters of the feedback and feedforward nodes.

Both nodes declare the same read-only parameters (start-up values; give both
nodes the same ones, as a ``/**`` parameters file does), so that they run the
same :class:`~pendulum_ros.core.estimator.PassageEstimator` on the same samples:

| parameter                  | unit      | default       | allowed                  |
|----------------------------|-----------|---------------|--------------------------|
| ``estimator``              |           | last_sample   | last_sample, passage     |
| ``estimator_noise_angle``  | rad       | 0             | [0, 1]                   |
| ``estimator_noise_rate``   | rad/s     | 0             | [0, 10]                  |
| ``estimator_noise_growth`` | 1/rad     | 0             | [0, 100]                 |
| ``estimator_process_noise``| rad^2/s^3 | 0             | [0, 1000]                |
| ``estimator_margin``       | sigma     | 3             | [0, 10]                  |
| ``estimator_certainty``    | rad/s     | 0 (off)       | [0, 10]                  |
| ``estimator_reset_gap``    | s         | 10            | [0.001, 10]              |
| ``estimator_gate``         |           | 50            | [1, 1e6]                 |
| ``estimator_bias_gate``    | sigma     | 0 (off)       | [0, 100]                 |
| ``feedback_filter``        |           | false         | true, false              |
| ``feedback_predict``       |           | false         | true, false              |

``feedback_predict`` (latency compensation, either estimator): the feedback acts on
the state carried from the sample's stamp to the node's time, with the model and
the commands it held since.
"""

from __future__ import annotations

from rcl_interfaces.msg import ParameterType
from rclpy.node import Node

from .parameters import float_descriptor, plain_descriptor, refuse_invalid_values
from ..core.estimator import ESTIMATORS, EstimatorSettings, SETTING_RANGES

DESCRIPTIONS = {  # name: (description, unit); ranges: core.estimator.SETTING_RANGES
    'noise_angle': ('believed sigma of the sensor noise on theta', 'rad'),
    'noise_rate': ("believed sigma of the sensor noise on theta'", 'rad/s'),
    'noise_growth': ('believed growth of the noise sigmas with |theta - pi|', '1/rad'),
    'process_noise': ("rate random walk of the estimator's model", 'rad^2/s^3'),
    'margin': ('fire a sample whose predicted next angle is this near the edge', 'sigma'),
    'certainty': ('fire once the boundary-speed sigma is at most this (0: off)', 'rad/s'),
    'reset_gap': ('a passage restarts after a gap between samples longer than', 's'),
    'gate': ('a passage restarts on a normalised innovation squared above', '1'),
    'bias_gate': (
        'a passage restarts when 50 innovation scores in a row sum beyond this (0: off)',
        'sigma',
    ),
}


def check_estimator(value) -> str | None:
    """Return why ``value`` is not an estimator name, or None."""
    if value in ESTIMATORS:
        return None
    return f"must be one of {', '.join(ESTIMATORS)}"


def declare_estimator_parameters(node: Node) -> EstimatorSettings:
    """Declare the estimator's parameters (read-only) and return the settings they give."""
    default = EstimatorSettings()
    node.declare_parameter(
        'estimator',
        default.estimator,
        plain_descriptor(
            ParameterType.PARAMETER_STRING,
            f"state the controllers decide on: {' | '.join(ESTIMATORS)} (the paper: last_sample)",
            read_only=True,
        ),
    )
    for name, (description, unit) in DESCRIPTIONS.items():
        low, high = SETTING_RANGES[name]
        node.declare_parameter(
            f'estimator_{name}',
            float(getattr(default, name)),
            float_descriptor(description, unit, low, high, read_only=True),
        )
    node.declare_parameter(
        'feedback_filter',
        default.feedback_filter,
        plain_descriptor(
            ParameterType.PARAMETER_BOOL,
            'with estimator passage: the feedback acts on the estimate, not the raw sample',
            read_only=True,
        ),
    )
    node.declare_parameter(
        'feedback_predict',
        default.feedback_predict,
        plain_descriptor(
            ParameterType.PARAMETER_BOOL,
            'latency compensation: the feedback acts on the sample carried from its stamp to '
            'now (the model, the commands held since)',
            read_only=True,
        ),
    )
    refuse_invalid_values(node, {'estimator': check_estimator})
    values = {name: node.get_parameter(f'estimator_{name}').value for name in DESCRIPTIONS}
    return EstimatorSettings(
        estimator=node.get_parameter('estimator').value,
        feedback_filter=bool(node.get_parameter('feedback_filter').value),
        feedback_predict=bool(node.get_parameter('feedback_predict').value),
        **values,
    )


def describe_estimator(settings: EstimatorSettings) -> str:
    """Return one line on the estimator in use."""
    carried = '; feedback carried to now' if settings.feedback_predict else ''
    if not settings.passage:
        return "estimator last_sample (the paper's rule)" + carried
    line = (
        f'estimator passage: believed noise {settings.noise_angle:g} rad, '
        f'{settings.noise_rate:g} rad/s, growth {settings.noise_growth:g} 1/rad; '
        f'margin {settings.margin:g} sigma'
    )
    if settings.certainty > 0.0:
        line += f'; fires on certainty {settings.certainty:g} rad/s'
    if settings.bias_gate > 0.0:
        line += f'; restarts on a bias of {settings.bias_gate:g} sigma'
    if settings.feedback_filter:
        line += '; feedback filtered'
    return line + carried
