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

"""A catch-rate sweep is drawn from its JSON: curves and bands are the sweep's numbers."""

import json

from matplotlib.collections import PolyCollection
import matplotlib.image
import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.catch_rate import load_sweep, sweep, sweep_document, write_sweep
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.robustness import TrialScenario
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_table_file
from pendulum_ros.plotting.catch_rate import figure_catch_rate
import pytest

AXES = [('friction', [0.0, 0.02, 0.04]), ('actuator_gain', [0.95, 1.0])]


@pytest.fixture(scope='module')
def sweep_file(tmp_path_factory):
    """Write a real small 3 x 2 sweep of the shipped table (40 trials per point)."""
    params, scenario, base = PendulumParams(), TrialScenario(), Uncertainty()
    tables = [('shipped', load_table(default_table_file()))]
    points = sweep(params, tables, base, AXES, 40, scenario)
    path = tmp_path_factory.mktemp('sweep') / 'sweep.json'
    write_sweep(sweep_document(params, tables, base, AXES, 40, scenario, points), path, None)
    return path


def drawn(figure, column: int):
    """Return {curve: (x, y)} of the lines and {curve: polygon vertices} of the bands."""
    ax = figure.axes[column]
    lines = {
        line.get_gid()[len('catch:'):]: (line.get_xdata(), line.get_ydata())
        for line in ax.get_lines()
        if (line.get_gid() or '').startswith('catch:')
    }
    bands = {
        band.get_gid()[len('band:'):]: band.get_paths()[0].vertices
        for band in ax.collections
        if isinstance(band, PolyCollection) and (band.get_gid() or '').startswith('band:')
    }
    return lines, bands


def test_each_curve_is_the_sweeps_catch_rate_and_each_band_its_wilson_interval(sweep_file):
    document = load_sweep(sweep_file)
    figure = figure_catch_rate(document)
    points = {tuple(p['values'].values()): p for p in document['points']}
    rates = [p['catch_rate'] for p in points.values()]
    assert min(rates) < 0.9 < max(rates) == 1.0  # the sweep has something to show
    for column, (axis, values) in enumerate(AXES):
        other, other_values = AXES[1 - column]
        lines, bands = drawn(figure, column)
        assert sorted(lines) == sorted(f'{other} = {v:g}' for v in other_values)
        assert sorted(bands) == sorted(lines)
        for fixed in other_values:
            label = f'{other} = {fixed:g}'
            mine = [points[(x, fixed) if column == 0 else (fixed, x)] for x in values]
            x, y = lines[label]
            np.testing.assert_array_equal(x, values)
            np.testing.assert_array_equal(y, [p['catch_rate'] for p in mine])
            vertices = bands[label]
            for value, point in zip(values, mine):
                at = vertices[vertices[:, 0] == value, 1]
                assert at.min() == point['catch_rate_low']
                assert at.max() == point['catch_rate_high']
    assert figure.axes[0].get_xlabel() == 'friction (N m s/rad)'
    assert figure.axes[1].get_xlabel() == 'actuator_gain'


def test_the_command_writes_a_png_that_decodes(sweep_file, tmp_path, capsys):
    out = tmp_path / 'catch.png'
    assert main(['plot', str(sweep_file), '--out', str(out), '--json']) == 0
    info = json.loads(capsys.readouterr().out)
    assert info['figure'] == 'catch_rate' and info['points'] == 6
    image = matplotlib.image.imread(out)
    assert image.ndim == 3 and image.shape[0] > 500 and image.shape[1] > 1000
    assert np.ptp(image[..., :3]) > 0.5  # not a blank page
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_a_one_axis_sweep_from_the_robustness_command_is_drawn(tmp_path):
    sweep_path, out = tmp_path / 'f.json', tmp_path / 'f.png'
    argv = ['robustness', '--trials', '50', '--grid', 'friction=0,0.02']
    assert main([*argv, '--json', str(sweep_path)]) == 0
    document = load_sweep(sweep_path)
    lines, bands = drawn(figure_catch_rate(document), 0)
    (name,) = lines
    np.testing.assert_array_equal(lines[name][1], [p['catch_rate'] for p in document['points']])
    assert main(['plot', str(sweep_path), '--out', str(out)]) == 0
    assert matplotlib.image.imread(out).size > 0


@pytest.mark.parametrize(
    'text, message',
    [
        ('not json', 'not JSON'),
        ('{"format": "something/else"}', 'not a catch-rate sweep'),
        ('[1, 2]', 'not a catch-rate sweep'),
        ('{"format": "pendulum_ros/catch_rate_sweep/1"}', 'sweep lacks'),
    ],
)
def test_a_bad_or_foreign_json_file_is_one_line_and_exit_2(
    text, message, tmp_path, monkeypatch, capsys
):
    monkeypatch.chdir(tmp_path)
    (tmp_path / 'in.json').write_text(text)
    assert main(['plot', 'in.json', '--out', 'x.png']) == 2
    error = capsys.readouterr().err
    assert error.count('\n') == 1 and message in error
    assert sorted(p.name for p in tmp_path.iterdir()) == ['in.json']
