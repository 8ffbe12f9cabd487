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

"""Feedback: the law, the paper's region, and a measured basin that contains it."""

import math

import numpy as np
from pendulum_ros.core.feedback import FeedbackController, FeedbackRegion, measure_basin
from pendulum_ros.core.params import eigenvector_aligned_rate_gain, PendulumParams
import pytest

PARAMS = PendulumParams()


def test_the_feedback_region_has_the_papers_vertices():
    region = FeedbackRegion.for_params(PARAMS)
    vertices = [
        (math.pi - 0.3, 0.0),
        (math.pi + 0.3, -1.88),
        (math.pi + 0.3, 0.0),
        (math.pi - 0.3, 1.88),
    ]
    assert np.allclose(region.vertices(), vertices)
    for theta, omega in vertices:  # a hair toward the centre, clear of rounding at the corner
        assert region.contains(theta + 1e-9 * (math.pi - theta), omega * (1 - 1e-9))
    for theta, omega in [
        (math.pi - 0.3, -0.01),
        (math.pi - 0.3, 1.89),
        (math.pi + 0.3, 0.01),
        (math.pi + 0.31, -1.0),
    ]:
        assert not region.contains(theta, omega)


def test_feedback_commands_zero_outside_its_region_and_saturated_minus_kx_inside():
    controller = FeedbackController(PARAMS)
    assert controller.command(math.pi + 0.2, 2.0) == 0.0  # visible, far outside the region
    assert controller.command(math.pi + 0.001, -0.002) == pytest.approx(
        -1000 * 0.001 + 309.9 * 0.002
    )
    assert controller.command(math.pi - 0.2, 0.5) == 3.0  # -Kx = 200 - 155 N m, saturated


@pytest.mark.parametrize(
    'gain_rate', [309.9, eigenvector_aligned_rate_gain(PARAMS)], ids=['printed', 'eigenvector']
)
def test_the_measured_basin_of_the_saturated_feedback_contains_the_documented_region(gain_rate):
    params = PARAMS.replace(feedback_gain_rate=gain_rate)
    basin = measure_basin(
        params, offsets=np.linspace(-0.3, 0.3, 31), rates=np.linspace(-2.5, 2.5, 51), horizon=4.0
    )
    offsets, rates = np.meshgrid(basin.offsets, basin.rates, indexing='ij')
    documented = FeedbackRegion.for_params(params).contains(math.pi + offsets, rates)
    assert documented.sum() > 400  # the grid really samples the region
    assert not np.any(documented & ~basin.captured)


def test_the_basin_measurement_can_tell_an_uncatchable_state():
    # Too fast to stop inside the window with 3 N m: the measurement must say so.
    basin = measure_basin(
        PARAMS, offsets=np.array([-0.3]), rates=np.array([4.0, 0.5]), horizon=3.0
    )
    assert basin.captured.tolist() == [[False, True]]
