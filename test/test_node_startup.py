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
A node refused at start says why in one line and exits 2 (README: "Bad input ...").

Each node is started as a real process with a bad parameter; stderr must be exactly
one line ``<executable>: error: ...`` naming the parameter, with no traceback, and
nothing may be left behind. The parsing of ``-p`` rules is checked without DDS.
"""

from pathlib import Path
import subprocess
import sys

from graph_harness import EXECUTABLES
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.nodes.parameters import command_line_parameters, refuse_undeclared_parameters
import pytest
import rclpy

START_TIMEOUT = 60.0  # s: a refused start is quick, but the machine may be loaded


def refused_start(command: list[str], env: dict) -> str:
    """Run a node that must refuse to start; return its one stderr line."""
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=START_TIMEOUT)
    lines = done.stderr.splitlines()
    assert done.returncode == 2, done.stdout + done.stderr
    assert 'Traceback' not in done.stderr
    assert len(lines) == 1, lines
    return lines[0]


@pytest.mark.parametrize(
    ('node', 'parameters', 'named'),
    [
        ('plant', ['clock_mode:=fast'], "'clock_mode'"),
        ('plant', ['kick_times:=[1.0]', 'kick_sizes:=[1.0,2.0]'], "'kick_sizes'"),
        ('plant', ['stale_timout:=1.0'], "'stale_timout'"),
        ('feedback', ['durtion:=3.0'], "'durtion'"),
        ('feedforward', ['tabel_file:=x.yaml'], "'tabel_file'"),
        ('monitor', ['table:=x.yaml'], "'table'"),
        ('learner', ['strategy:=nope'], 'strategy'),
        ('recorder', ['topic:=[/a]'], "'topic'"),
        ('recorder', ["exclude:=['(']", 'output:=/nonexistent/never'], "'exclude'"),
        # rcl types 1 as an integer: the line says how to write the float.
        ('plant', ['mass:=1'], "'mass'"),
        ('feedback', ['max_torque:=3'], 'decimal point'),
        ('feedback', ['feedback_predict:=maybe'], "'feedback_predict'"),
    ],
)
def test_a_bad_parameter_is_one_line_naming_it_and_exit_2(node, parameters, named, ros_env):
    command = [str(EXECUTABLES / node), '--ros-args']
    for rule in parameters:
        command += ['-p', rule]
    line = refused_start(command, ros_env)
    assert line.startswith(f'{node}: error: ') and named in line, line


def test_a_misspelt_parameter_gets_the_close_one_suggested(ros_env):
    line = refused_start(
        [str(EXECUTABLES / 'plant'), '--ros-args', '-p', 'stale_timout:=1.0'], ros_env
    )
    assert "did you mean 'stale_timeout'?" in line, line


def test_force_overbleed_is_refused_and_its_replacement_named(ros_env):
    line = refused_start(
        [str(EXECUTABLES / 'learner'), '--ros-args', '-p', 'force_overbleed:=true'], ros_env
    )
    assert "'force_overbleed' was removed" in line, line
    assert 'strategy:=learning_strategies:OverBleedFirstStrategy' in line, line


def test_a_recorder_output_that_cannot_be_created_is_refused_and_nothing_written(
    ros_env, tmp_path
):
    blocker = tmp_path / 'a_file'
    blocker.write_text('not a folder\n')
    output = blocker / 'run'  # under a regular file: cannot be created, even as root
    line = refused_start(
        [str(EXECUTABLES / 'recorder'), '--ros-args', '-p', f'output:={output}'], ros_env
    )
    assert line.startswith("recorder: error: parameter 'output'") and str(output) in line, line
    assert sorted(path.name for path in tmp_path.iterdir()) == ['a_file']


def test_a_recorder_output_that_holds_another_run_is_refused(ros_env, tmp_path):
    (tmp_path / 'run').mkdir()
    (tmp_path / 'run' / 'kept.txt').write_text('another run\n')
    line = refused_start(
        [str(EXECUTABLES / 'recorder'), '--ros-args', '-p', f'output:={tmp_path / "run"}'],
        ros_env,
    )
    assert "parameter 'output'" in line and 'exists' in line, line
    assert [p.name for p in (tmp_path / 'run').iterdir()] == ['kept.txt']


def test_the_error_names_the_executable_also_under_python_m(ros_env, tmp_path):
    command = [sys.executable, '-m', 'pendulum_ros.nodes.plant', '--ros-args']
    line = refused_start(command + ['-p', 'clock_mode:=fast'], ros_env)
    assert line.startswith("plant: error: parameter 'clock_mode'"), line


PARAMETER_FILES = {  # name -> (content, what the one line must say)
    'syntax': (b'a: [\n', 'not valid YAML'),
    'binary': (bytes(range(128, 256)) * 4, 'not UTF-8'),
    'bomb': (b'feedback:\n  ros__parameters:\n    a: &a [1, 2]\n    b: [*a, *a]\n', 'aliases'),
    'deep': (b'feedback:\n  ros__parameters:\n    x: ' + b'[' * 100_000 + b'\n', 'deeper'),
    'duplicate': (b'feedback:\n  ros__parameters:\n    a: 1\n    a: 2\n', 'a'),
}


@pytest.mark.parametrize('kind', sorted(PARAMETER_FILES))
def test_a_parameters_file_we_refuse_is_one_line_and_exit_2_before_rcl_reads_it(
    kind, ros_env, tmp_path
):
    content, said = PARAMETER_FILES[kind]
    bad = tmp_path / f'{kind}.yaml'
    bad.write_bytes(content)
    command = [str(EXECUTABLES / 'feedback'), '--ros-args', '--params-file', str(bad)]
    line = refused_start(command, ros_env)  # exactly one line: rcl's own is held back
    assert line.startswith(f'feedback: error: {bad}') and said in line, line


@pytest.mark.parametrize(
    ('arguments', 'said'),
    [
        (['--params-file', '/nonexistent/params.yaml'], 'No such file'),
        (['--params-file', '/'], 'not a regular file'),
        (['-p', 'duration:='], "'-p duration:='"),
        (['-p', ':=1.0'], "'-p :=1.0'"),
        (['--remap'], 'error'),
    ],
)
def test_arguments_rcl_cannot_parse_are_one_line_of_ours_and_exit_2(arguments, said, ros_env):
    line = refused_start([str(EXECUTABLES / 'plant'), '--ros-args', *arguments], ros_env)
    assert line.startswith('plant: error: ') and said in line, line
    assert ', at /' not in line and 'error not set' not in line


# --- which -p rules reach a node (no DDS) --------------------------------------------


def test_command_line_parameters_are_the_p_rules_for_this_node_only():
    args = [
        'plant',
        '--ros-args',
        '-p',
        'duration:=2.0',
        '--param',
        'plant:stale_timeout:=1.0',
        '-p',
        '/plant:mass:=2.0',
        '-p',
        'feedback:other:=1',
        '-p',
        '*:anywhere:=1',
        '-r',
        'a:=b',
        '--params-file',
        'x.yaml',
        '--',
        '-p',
        'not_ros:=1',
    ]
    assert command_line_parameters(args, 'plant') == [
        'duration',
        'stale_timeout',
        'mass',
        'anywhere',
    ]
    assert command_line_parameters(['plant', '-p', 'x:=1'], 'plant') == []  # no --ros-args


@pytest.fixture
def node(isolated_ros_world):
    context = rclpy.Context()
    rclpy.init(context=context)
    node = rclpy.create_node('startup_test', context=context)
    node.declare_parameter('stale_timeout', 2.0)
    yield node
    node.destroy_node()
    rclpy.shutdown(context=context)


def test_a_declared_or_builtin_parameter_passes_and_an_unknown_one_is_refused(node):
    ros_args = ['x', '--ros-args', '-p', 'stale_timeout:=1.0', '-p', 'use_sim_time:=true']
    refuse_undeclared_parameters(node, ros_args)
    refuse_undeclared_parameters(node, ['x', '--ros-args', '-p', 'other_node:nope:=1'])
    with pytest.raises(ParameterError, match="'stale_timout' is not a parameter of node"):
        refuse_undeclared_parameters(node, ['x', '--ros-args', '-p', 'stale_timout:=1'])
    with pytest.raises(ParameterError, match='OverBleedFirstStrategy'):
        refuse_undeclared_parameters(node, ['x', '--ros-args', '-p', 'force_overbleed:=true'])


def test_this_file_is_where_its_executables_are():
    assert Path(EXECUTABLES / 'plant').is_file()
