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

"""Parameters: paper defaults, validation that names the field, the shared file."""

import math
import re

import numpy as np
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.params import (
    eigenvector_aligned_rate_gain,
    load_params,
    PARAMETER_SPECS,
    params_from_mapping,
    PendulumParams,
)
from pendulum_ros.paths import default_params_file
import pytest


def test_defaults_are_the_papers_values():
    p = PendulumParams()
    assert (p.mass, p.length, p.gravity, p.max_torque) == (1.0, 1.0, -10.0, 3.0)
    assert (p.visible_half_width, p.energy_weight, p.effort_weight, p.control_period) == (
        0.3,
        1.0,
        100.0,
        0.001,
    )
    assert p.feedback_gain == (1000.0, 309.9)
    assert p.control_period_ns == 1_000_000


def test_the_shipped_parameter_file_holds_the_paper_defaults():
    assert load_params(default_params_file()) == PendulumParams()


@pytest.mark.parametrize(
    'field, value',
    [
        ('mass', 0.0),
        ('length', -1.0),
        ('gravity', 10.0),
        ('max_torque', 0.0),
        ('visible_half_width', 3.5),
        ('effort_weight', -1.0),
        ('control_period', 1.0),
        ('mass', math.nan),
        ('gravity', math.inf),
    ],
)
def test_an_out_of_range_parameter_is_refused_naming_the_field_and_range(field, value):
    with pytest.raises(ParameterError) as error:
        PendulumParams(**{field: value})
    message = str(error.value)
    assert f"'{field}'" in message
    spec = PARAMETER_SPECS[field]
    low, high = re.search(r'\[(\S+), (\S+)\]', message).groups()  # the range as written
    assert (float(low), float(high)) == (spec.minimum, spec.maximum)


def test_a_non_number_parameter_is_refused():
    with pytest.raises(ParameterError, match="'mass' must be a number"):
        PendulumParams(mass='heavy')
    with pytest.raises(ParameterError, match="'length' must be a number"):
        PendulumParams(length=True)


def test_a_gain_too_weak_to_hold_upright_is_refused():
    with pytest.raises(ParameterError, match='feedback_gain_angle'):
        PendulumParams(feedback_gain_angle=5.0)


def test_a_control_period_that_is_not_whole_nanoseconds_is_refused():
    with pytest.raises(ParameterError, match='control_period'):
        PendulumParams(control_period=1e-3 + 1e-13)


def test_unknown_keys_in_a_parameter_file_are_refused(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    mass: 1.0\n    masss: 2.0\n')
    with pytest.raises(ParameterError, match="unknown parameter.*'masss'"):
        load_params(path)


def test_flat_and_ros_layouts_of_a_parameter_file_both_load(tmp_path):
    flat = tmp_path / 'flat.yaml'
    flat.write_text('max_torque: 2.5\n')
    node = tmp_path / 'node.yaml'
    node.write_text('plant:\n  ros__parameters:\n    max_torque: 2.5\n')
    assert load_params(flat).max_torque == load_params(node).max_torque == 2.5


def test_an_unreadable_or_malformed_parameter_file_gives_a_clear_error(tmp_path):
    with pytest.raises(ParameterError, match='cannot read'):
        load_params(tmp_path / 'missing.yaml')
    bad = tmp_path / 'bad.yaml'
    bad.write_text('mass: [1.0\n')
    with pytest.raises(ParameterError, match=r'bad.yaml:\d+:\d+: not valid YAML') as caught:
        load_params(bad)
    assert '\n' not in str(caught.value)


def test_replace_validates_like_construction():
    with pytest.raises(ParameterError, match='max_torque'):
        PendulumParams().replace(max_torque=-3.0)
    assert PendulumParams().replace(max_torque=2.0).max_torque == 2.0
    with pytest.raises(ParameterError, match='unknown'):
        params_from_mapping({'torque': 1.0})


def _closed_loop(k1, k2):
    a = 10.0  # -g/l
    return np.array([[0.0, 1.0], [a - k1, -k2]])  # m l^2 = 1


def test_the_eigenvector_design_puts_a_closed_loop_eigenvector_on_the_homoclinic_slope():
    p = PendulumParams()
    k2 = eigenvector_aligned_rate_gain(p)
    assert k2 == pytest.approx(316.2278, abs=1e-4)
    values, vectors = np.linalg.eig(_closed_loop(1000.0, k2))
    slopes = vectors[1] / vectors[0]
    assert np.min(np.abs(slopes - (-math.sqrt(10.0)))) < 1e-9
    assert np.all(values.real < 0)


def test_the_printed_gain_is_the_eigenvalue_gap_of_the_aligned_design_not_the_aligned_gain():
    # docs/feedback.md: 309.9 = sqrt(k2^2 - 4 (k1 - a)) for k2 = k1/sqrt(a),
    # i.e. (k1 - 2a)/sqrt(a).
    k2_aligned = eigenvector_aligned_rate_gain(PendulumParams())
    values = np.linalg.eigvals(_closed_loop(1000.0, k2_aligned))
    assert abs(values[0] - values[1]) == pytest.approx(309.9, abs=0.01)
    # With the printed gain the slow eigenvector misses the homoclinic slope by about 2 %.
    values, vectors = np.linalg.eig(_closed_loop(1000.0, 309.9))
    slow = np.argmax(values.real)
    slope = vectors[1, slow] / vectors[0, slow]
    assert slope == pytest.approx(-3.23, abs=0.01)
    # The formula printed in the paper, k1 sqrt(a) + 2 m l^2 sqrt(a), is a third number.
    assert 1000 * math.sqrt(10) + 2 * math.sqrt(10) == pytest.approx(3168.6, abs=0.1)


def test_the_physics_loader_skips_the_uncertainty_group_but_still_refuses_unknown_keys(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text(
        '/**:\n  ros__parameters:\n    max_torque: 2.0\n    uncertainty:\n      friction: 0.3\n'
    )
    assert load_params(path) == PendulumParams(max_torque=2.0)
    path.write_text('/**:\n  ros__parameters:\n    uncertainty: {}\n    torque: 2.0\n')
    with pytest.raises(ParameterError, match="unknown parameter.*'torque'"):
        load_params(path)
