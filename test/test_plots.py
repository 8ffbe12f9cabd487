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

"""Figures are written headless, in every supported format, atomically."""

import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.core.dp import DPSettings, save_npz, solve
from pendulum_ros.core.optimize import optimize_speeds, OptimizeSettings
from pendulum_ros.core.optimum_file import save_result
from pendulum_ros.core.params import PendulumParams
import pytest


@pytest.fixture(scope='module')
def inputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp('plot_inputs')
    params = PendulumParams()
    save_npz(solve(params, DPSettings(n_theta=41, n_omega=41)), folder / 'dp.npz')
    save_result(
        optimize_speeds(np.linspace(1.0, 5.0, 5), params, OptimizeSettings(hops=1)),
        folder / 'sweep.csv',
    )
    return folder


@pytest.mark.parametrize('suffix', ['.png', '.svg', '.pdf'])
def test_fig1_is_written_in_each_format(inputs, tmp_path, suffix):
    out = tmp_path / f'fig1{suffix}'
    assert main(['plot', 'fig1', '--dp', str(inputs / 'dp.npz'), '--out', str(out)]) == 0
    assert out.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir()] == [out.name]


def test_fig3_png_starts_with_the_png_signature(inputs, tmp_path):
    out = tmp_path / 'fig3.png'
    assert main(['plot', 'fig3', '--sweep', str(inputs / 'sweep.csv'), '--out', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


@pytest.mark.parametrize(
    'argv',
    [
        ['plot', 'fig2', '--out', 'x.png'],
        ['plot', 'fig1', '--out', 'figure.jpg'],
        ['plot', 'run.mcap', '--out', 'x.png'],
        ['plot', 'fig1', '--dp', '/nonexistent.npz', '--out', 'x.png'],
    ],
)
def test_bad_plot_input_is_one_line_and_exit_2(argv, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert capsys.readouterr().err.count('\n') == 1
    assert list(tmp_path.iterdir()) == []
