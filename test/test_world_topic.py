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

"""The world topic's text: uncertainty_to_yaml and uncertainty_from_yaml."""

from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.uncertainty import (
    Uncertainty,
    uncertainty_from_yaml,
    uncertainty_to_yaml,
)
import pytest


def test_round_trip_is_exact_and_lists_only_what_is_on():
    world = Uncertainty(
        seed=3,
        sensor_noise_angle=0.01,
        sensor_noise_rate=0.1,
        sensor_latency=0.02,
        friction=0.02,
        mass_ratio=1.1,
        disturbance_correlation_time=0.3,
    )
    text = uncertainty_to_yaml(world)
    assert uncertainty_from_yaml(text) == world
    keys = [line.split(':')[0] for line in text.splitlines()]
    assert keys == [
        'seed',
        'sensor_noise_angle',
        'sensor_noise_rate',
        'sensor_latency',
        'disturbance_correlation_time',
        'mass_ratio',
        'friction',
    ]


def test_nothing_on_is_the_seed_alone():
    assert uncertainty_to_yaml(Uncertainty()) == 'seed: 0\n'
    assert uncertainty_from_yaml('seed: 0\n') == Uncertainty()
    assert uncertainty_from_yaml('') == Uncertainty()


@pytest.mark.parametrize(
    'text, words',
    [
        ('[1, 2]', 'must be a mapping'),
        ('{wind: 1}', "unknown uncertainty field(s) 'wind'"),
        ('{friction: -1}', "'friction' = -1 is outside the allowed range [0, 10]"),
        ('{: :', 'not YAML'),
    ],
)
def test_bad_text_is_refused_in_one_line(text, words):
    with pytest.raises(ParameterError) as caught:
        uncertainty_from_yaml(text)
    assert words in str(caught.value)
    assert '\n' not in str(caught.value)
