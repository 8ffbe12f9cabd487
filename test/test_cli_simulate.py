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

"""The pendulum-ros simulate command as a user runs it: real processes, real exit codes."""

import csv
import json
import subprocess
import sys

import pytest


def run_cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, '-m', 'pendulum_ros.cli', *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
    )


def test_the_default_fig4_scenario_reports_a_catch_after_one_burn_as_json():
    result = run_cli('simulate', '--json', '--duration', '6')
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert {'caught', 'catch_time', 'revolutions', 'cost', 'final_state'} <= set(summary)
    assert summary['caught'] is True and summary['revolutions'] == 1
    (firing,) = summary['firings']
    assert firing['tau'] > 0 and firing['burn_off'] < summary['catch_time']


def test_the_human_summary_names_the_crossing_the_protocol_and_the_catch():
    result = run_cli('simulate', '--duration', '6')
    assert result.returncode == 0, result.stderr
    assert "left view at |theta'0| = 3.144 rad/s" in result.stdout
    assert 't1 = ' in result.stdout and 'tau = ' in result.stdout
    assert 'caught at t = ' in result.stdout.splitlines()[-1]


def test_a_boundary_start_in_the_other_direction_is_caught_too():
    summary = json.loads(
        run_cli('simulate', '--json', '--boundary-speed', '-4.0', '--duration', '5').stdout
    )
    assert summary['caught'] and summary['firings'][0]['direction'] == -1


def test_the_trajectory_csv_has_one_row_per_control_step(tmp_path):
    out = tmp_path / 'run.csv'
    result = run_cli('simulate', '--duration', '2', '--out', str(out))
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(out.open()))
    assert len(rows) == 2000
    assert set(rows[0]) == {'t_s', 'theta_rad', 'omega_rad_s', 'torque_Nm', 'mode', 'visible'}
    assert rows[0]['mode'] == 'FEEDBACK' and float(rows[-1]['t_s']) == pytest.approx(1.999)


@pytest.mark.parametrize(
    'args, says',
    [
        (['--kick', 'nan'], "--kick: 'nan' is not a finite number"),
        (['--duration', '-1'], "--duration: '-1' is out of range: allowed (0, 3600] s"),
        (['--boundary-speed', '0'], '--boundary-speed must be non-zero'),
        (['--table', '/nonexistent/table.yaml'], "cannot read '/nonexistent/table.yaml'"),
        (['--out', '/nonexistent/dir/run.csv'], 'does not exist'),
        (['--gain-design', 'lqr'], 'invalid choice'),
        (['--theta'], 'expected one argument'),
    ],
)
def test_bad_arguments_give_one_clear_line_and_exit_status_2(args, says):
    result = run_cli('simulate', *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and says in lines[0], result.stderr
    assert 'Traceback' not in result.stderr and result.stdout == ''


def test_a_bad_table_file_is_refused_naming_its_row_and_field(tmp_path):
    table = tmp_path / 't.yaml'
    table.write_text('protocols:\n  - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: -0.5}\n')
    result = run_cli('simulate', '--table', str(table))
    assert result.returncode == 2
    assert "row 0 ('U0'): 'tau' = -0.5 s must be >= 0" in result.stderr


def test_the_eigenvector_gain_design_also_catches_the_fig4_kick():
    summary = json.loads(
        run_cli('simulate', '--json', '--gain-design', 'eigenvector', '--duration', '6').stdout
    )
    assert summary['caught']


def test_uncertainty_options_are_applied_and_named_in_the_story_and_the_json():
    args = ('simulate', '--sensor-noise', '0.01,0.1', '--latency', '0.02', '--friction', '0.02')
    result = run_cli(*args, '--seed', '3', '--duration', '4')
    assert result.returncode == 0, result.stderr
    expected = (
        '  uncertainty: sensor_noise_angle = 0.01 rad, sensor_noise_rate = 0.1 rad/s, '
        'sensor_latency = 0.02 s, friction = 0.02 N m s/rad (seed 3)'
    )
    assert result.stdout.splitlines()[1] == expected
    summary = json.loads(run_cli(*args, '--seed', '3', '--duration', '4', '--json').stdout)
    assert summary['uncertainty']['sensor_latency'] == 0.02
    assert summary['uncertainty']['seed'] == 3
    plain = json.loads(run_cli('simulate', '--duration', '4', '--json').stdout)
    assert summary['cost'] != plain['cost']  # the world really was different


def test_without_uncertainty_options_the_story_has_no_uncertainty_line():
    result = run_cli('simulate', '--duration', '4')
    assert 'uncertainty' not in result.stdout


@pytest.mark.parametrize(
    'option, value, field',
    [('--latency', '2', 'sensor_latency'), ('--dropout', '-0.1', 'sensor_dropout')],
)
def test_a_bad_uncertainty_option_is_refused_in_one_line_naming_the_field_and_range(
    option, value, field
):
    result = run_cli('simulate', option, value)
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert f"'{field}'" in line and 'allowed range' in line


def test_the_parameter_files_uncertainty_group_is_used_and_an_option_overrides_it(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text(
        '/**:\n  ros__parameters:\n    uncertainty:\n      seed: 4\n      friction: 0.01\n'
    )
    result = run_cli('simulate', '--params', str(params), '--duration', '3', '--json')
    assert result.returncode == 0, result.stderr
    world = json.loads(result.stdout)['uncertainty']
    assert (world['seed'], world['friction']) == (4, 0.01)
    result = run_cli('simulate', '--params', str(params), '--friction', '0', '--duration', '3')
    assert result.returncode == 0 and 'uncertainty' not in result.stdout  # seed alone is no effect
