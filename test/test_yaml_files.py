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

"""Hostile YAML (issue 15) is refused in one line naming the place; our own files still load."""

from pathlib import Path
import subprocess
import sys

from pendulum_ros.core.errors import ParameterError, TableError
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.yaml_files import (
    load_yaml_file,
    load_yaml_text,
    MAX_YAML_BYTES,
    MAX_YAML_DEPTH,
    YamlError,
)
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted([*ROOT.glob('config/*.yaml'), *ROOT.glob('test/data/*.yaml')])
ROW = '  - {name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}\n'
BOMB = 'a: &a [x, x, x, x, x, x, x, x, x]\n' + ''.join(
    f'{chr(98 + i)}: &{chr(98 + i)} [{", ".join([f"*{chr(97 + i)}"] * 9)}]\n' for i in range(8)
)


@pytest.mark.parametrize(
    'text, says',
    [
        (
            f'protocols:\n{ROW}protocols:\n{ROW}',
            "T:3:1: duplicate key 'protocols' (first at line 1)",
        ),
        ('a:\n  b: 1\n  c: {d: 1, d: 2}\n', "T:3:13: duplicate key 'd' (first at line 3)"),
        (BOMB, 'T:1:4: anchors and aliases (&name, *name) are not accepted'),
        ('[' * 100_000, f'T:1:{MAX_YAML_DEPTH + 1}: nested deeper than {MAX_YAML_DEPTH} levels'),
        (b'\x89PNG\r\n\x1a\n\xff\xfe\x00', 'T: not UTF-8 text (byte 0x89 at offset 0)'),
        ('a: 1\n\x00\x01', 'T:2:1: not valid YAML (unacceptable character #x0000)'),
        ('x' * (MAX_YAML_BYTES + 1), f'over the limit of {MAX_YAML_BYTES} bytes'),
        ('protocols: [\n', 'T:2:1: not valid YAML ('),
        ('mass: 1: 2\n', 'T:1:8: not valid YAML (mapping values are not allowed here)'),
        ('a: 1\n---\nb: 2\n', 'T:2:1: not valid YAML (expected a single document'),
        ('!!python/object/apply:os.system [ls]', 'T:1:1: not valid YAML (could not determine'),
        ('a: ' + '9' * 5000, 'T: not valid YAML (Exceeds the limit'),
    ],
)
def test_hostile_text_is_refused_in_one_line_naming_the_problem(text, says):
    with pytest.raises(YamlError) as caught:
        load_yaml_text(text, 'T')
    assert says in str(caught.value)
    assert '\n' not in str(caught.value)


def test_the_callers_error_class_is_raised():
    with pytest.raises(TableError, match='duplicate key'):
        load_yaml_text('a: 1\na: 2\n', 'T', TableError)


def test_files_are_refused_before_reading_when_too_large_or_not_regular(tmp_path):
    big = tmp_path / 'big.yaml'
    big.write_text('# padding\n' * (MAX_YAML_BYTES // 10 + 1))
    with pytest.raises(TableError, match=f'big.yaml: .* over the limit of {MAX_YAML_BYTES}'):
        load_yaml_file(big, TableError)
    with pytest.raises(TableError, match='cannot read protocol table \\(not a regular file\\)'):
        load_yaml_file(tmp_path, TableError, what='protocol table')


def test_a_table_file_with_a_repeated_protocols_key_is_refused(tmp_path):
    table = tmp_path / 't.yaml'
    table.write_text(f'protocols:\n{ROW}protocols:\n{ROW}')
    with pytest.raises(TableError, match=f"{table}:3:1: duplicate key 'protocols'"):
        load_table(table)


def test_a_parameter_file_bomb_is_refused(tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text(BOMB)
    with pytest.raises(ParameterError, match='anchors and aliases'):
        load_params(params)


@pytest.mark.parametrize('path', SHIPPED, ids=lambda path: path.name)
def test_the_shipped_yaml_files_load_to_the_same_values_as_safe_load(path):
    assert load_yaml_file(path) == yaml.safe_load(path.read_text())


@pytest.mark.parametrize(
    'text, value',
    [('1e-9', 1e-9), ('2E3', 2000.0), ('-3e+2', -300.0), ('.5e1', 5.0), ('1.5e3', 1500.0),
     ('"1e3"', '1e3'), ('e3', 'e3'), ('12', 12)],
)
def test_exponent_notation_is_a_float_as_in_yaml_1_2_and_rcl(text, value):
    # PyYAML (YAML 1.1) reads a plain 1e-9 as the string '1e-9'; quoted text stays text.
    loaded = load_yaml_text(f'x: {text}\n', 'doc')['x']
    assert loaded == value and type(loaded) is type(value)


def test_a_parameter_in_exponent_notation_is_read_as_a_number(tmp_path):
    path = tmp_path / 'params.yaml'
    path.write_text('mass: 2e-1\nlength: 5E-1\n')
    params = load_params(path)
    assert (params.mass, params.length) == (0.2, 0.5)


def test_simulate_refuses_a_table_with_a_duplicate_key_in_one_line_and_exit_2(tmp_path):
    table = tmp_path / 'BAD.yaml'
    table.write_text(f'protocols:\n{ROW}protocols:\n{ROW}')
    result = subprocess.run(
        [sys.executable, '-m', 'pendulum_ros.cli', 'simulate', '--table', str(table)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and f"{table}:3:1: duplicate key 'protocols'" in lines[0], lines
