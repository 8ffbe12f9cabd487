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
Hostile protocol tables and parameter files: one line naming the file, exit 2.

Every case goes through ``pendulum-ros simulate --table FILE`` or ``--params
FILE`` (in process, under an alarm), which loads them with the same loaders the
nodes use (core/protocols.py, core/params.py, core/uncertainty.py over
core/yaml_files.py). Then a seeded fuzz pass: mutated copies of the shipped
files are loaded directly, and each must load or be refused with the loader's
own error, never another exception, within the alarm.
"""

import random

from hostile import bounded, cli_refuses
from pendulum_ros.core.errors import PendulumError
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.uncertainty import load_uncertainty
from pendulum_ros.paths import default_params_file, default_table_file
import pytest

ROW = '{name: U0, v_min: 0.0, v_max: 1.8, t1: 0.0, tau: 0.0}'
TABLES = {
    'empty': ('', 'expected a mapping'),
    'null': ('~\n', 'expected a mapping'),
    'a list': ('- 1\n- 2\n', 'expected a mapping'),
    'syntax error': ('protocols: [\n  {name: U0\n', ':3:1: not valid YAML'),
    'a tab': ('protocols:\n\t- x\n', ':2:1: not valid YAML'),
    'a NUL byte': ('protocols: []\x00\n', ':1:14: not valid YAML'),
    'repeated protocols': ('protocols: []\nprotocols: []\n', "duplicate key 'protocols'"),
    'repeated row key': (
        'protocols:\n  - {name: U0, name: U1, v_min: 0.0, v_max: 1.0, t1: 0.0, tau: 0.0}\n',
        "duplicate key 'name'",
    ),
    'an alias': ('a: &a [1, 2]\nprotocols: *a\n', 'anchors and aliases'),
    'a YAML bomb': (
        'a: &a ["x", "x"]\nb: &b [*a, *a]\nc: &c [*b, *b]\nprotocols: [*c, *c]\n',
        'anchors and aliases',
    ),
    '100000-deep nesting': ('[' * 100_000, 'nested deeper than 32 levels'),
    '100000-deep mappings': ('{a: ' * 100_000, 'nested deeper than 32 levels'),
    'over 1 MiB': ('protocols: []\n' + '#' * (2 << 20) + '\n', 'over the limit of 1048576 bytes'),
    'a python tag': ('protocols: !!python/object:os.system []\n', 'not valid YAML'),
    'a set tag': ('protocols: !!set {a: null}\n', "'protocols' must be a list"),
    'an unknown key': ('protocols: []\nbogus: 1\n', "unknown key(s) 'bogus'"),
    'a number key': ('{1: 2}\n', 'unknown key(s) 1'),
    'a list key': ('? [a, b]\n: 1\n', 'not valid YAML'),
    'a wrong format': ('format: other/9\nprotocols: []\n', "'format' is 'other/9'"),
    'a row not a mapping': ('protocols: [5]\n', 'protocol row 0 must be a mapping'),
    'a missing field': (
        'protocols:\n  - {name: U0, v_min: 0.0, v_max: 1.0, t1: 0.0}\n',
        "missing key(s) 'tau'",
    ),
    'an extra field': (f'protocols:\n  - {ROW[:-1]}, gain: 2}}\n', 'gain'),
    'nan': (ROW.replace('v_max: 1.8', 'v_max: .nan'), "'v_max' must be a finite number"),
    'inf': (ROW.replace('v_max: 1.8', 'v_max: .inf'), "'v_max' must be a finite number"),
    '1e999': (ROW.replace('v_max: 1.8', 'v_max: 1e999'), "'v_max' must be a finite number"),
    'a bool': (ROW.replace('v_max: 1.8', 'v_max: true'), "'v_max' must be a finite number"),
    'a string': (ROW.replace('v_max: 1.8', 'v_max: "1.8"'), "'v_max' must be a finite number"),
    'a 5000-digit number': (ROW.replace('1.8', '9' * 5000), 'not valid YAML'),
    'a negative burn': (ROW.replace('tau: 0.0', 'tau: -0.5'), "'tau' = -0.5 s must be >= 0"),
    'an escape code in a name': (
        ROW.replace('U0', '"U\\e[31m"'),
        "('U\\x1b[31m'): 'name' must be at most 64 printable",
    ),
    'a newline in a name': (ROW.replace('U0', '"U\\nX"'), "('U\\nX'): 'name' must be"),
    'a 100-character name': (ROW.replace('U0', 'U' * 100), "'name' must be at most 64"),
    'an empty name': (ROW.replace('U0', '""'), "'name' must be a non-empty string"),
    'repeated names': (
        f'protocols:\n  - {ROW}\n  - {ROW.replace("0.0, v_max: 1.8", "1.8, v_max: 2.0")}\n',
        'protocol names must be unique',
    ),
}
for name in (
    'nan',
    'inf',
    '1e999',
    'a bool',
    'a string',
    'a 5000-digit number',
    'a negative burn',
    'an escape code in a name',
    'a newline in a name',
    'a 100-character name',
    'an empty name',
):
    text, words = TABLES[name]
    TABLES[name] = (f'protocols:\n  - {text}\n', words)

HEAD = '/**:\n  ros__parameters:\n'
PARAMETERS = {
    'empty': ('', 'expected a YAML mapping of parameters'),
    'binary junk': (bytes(range(256)) * 4, 'not UTF-8'),
    'an unknown parameter': (HEAD + '    bogus: 1.0\n', "unknown parameter(s) 'bogus'"),
    'a negative mass': (HEAD + '    mass: -1.0\n', "parameter 'mass' = -1.0 is outside"),
    'nan': (HEAD + '    mass: .nan\n', "parameter 'mass' = nan is outside"),
    'a string': (HEAD + '    mass: "1"\n', "parameter 'mass' must be a number"),
    'a bool': (HEAD + '    mass: true\n', "parameter 'mass' must be a number"),
    'null': (HEAD + '    mass: ~\n', "parameter 'mass' must be a number"),
    'a list': (HEAD + '    mass: [1.0]\n', "parameter 'mass' must be a number"),
    'a repeated key': (HEAD + '    mass: 1.0\n    mass: 2.0\n', ":4:5: duplicate key 'mass'"),
    'an upward gravity': (HEAD + '    gravity: 10.0\n', "parameter 'gravity' = 10.0"),
    'a zero period': (HEAD + '    control_period: 0.0\n', "'control_period' = 0.0"),
    'an unknown world field': (
        HEAD + '    uncertainty:\n      bogus: 1\n',
        "unknown uncertainty field(s) 'bogus'",
    ),
    'a world not a mapping': (HEAD + '    uncertainty: 5\n', "'uncertainty' must be a mapping"),
    'a negative seed': (HEAD + '    uncertainty:\n      seed: -1\n', "'seed' = -1 is outside"),
    'a world out of range': (
        HEAD + '    uncertainty:\n      sensor_latency: 5.0\n',
        "'sensor_latency' = 5.0",
    ),
    'an alias': (HEAD + '    mass: &m 1.0\n    length: *m\n', 'anchors and aliases'),
    'a syntax error': (HEAD + '    mass: [1.0\n', 'not valid YAML'),
    'deep nesting': (HEAD + '    mass: ' + '[' * 100_000 + '\n', 'nested deeper than 32'),
    'over 1 MiB': (HEAD + '    mass: 1.0\n' + '#' * (2 << 20), 'over the limit'),
    'two node sections': (HEAD + '    mass: 1.0\nplant:\n  ros__parameters: {}\n', "'plant'"),
}


def write(folder, name: str, content) -> str:
    path = folder / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return str(path)


@pytest.mark.parametrize('case', list(TABLES))
def test_a_hostile_table_is_one_line_naming_the_file(case, tmp_path, capsys):
    text, words = TABLES[case]
    path = write(tmp_path, 'table.yaml', text)
    argv = ['simulate', '--duration', '0.1', '--table', path]
    cli_refuses(argv, capsys, tmp_path, path, words)


@pytest.mark.parametrize('case', list(PARAMETERS))
def test_a_hostile_parameter_file_is_one_line_naming_the_file(case, tmp_path, capsys):
    text, words = PARAMETERS[case]
    path = write(tmp_path, 'params.yaml', text)
    argv = ['simulate', '--duration', '0.1', '--params', path]
    cli_refuses(argv, capsys, tmp_path, path, words)


def test_a_yaml_syntax_error_says_file_line_and_column_first(tmp_path, capsys):
    path = write(tmp_path, 'table.yaml', 'format: pendulum_ros/protocol_table/1\nprotocols: [\n')
    line = cli_refuses(['simulate', '--table', path], capsys, tmp_path)
    assert line.startswith(f'pendulum-ros: error: {path}:3:1: not valid YAML'), line


MUTATIONS = ('flip', 'insert', 'delete', 'truncate', 'repeat line', 'nest', 'special')
SPECIAL = [
    '&a ',
    '*a',
    '!!',
    '\t',
    '\x00',
    ': ',
    '- ',
    '{',
    '[',
    '"',
    "'",
    '#',
    '\\',
    '\ufeff',
    '1e999',
    '.nan',
    '~',
    '? ',
    '|',
    '>',
    '%YAML 1.1\n',
    '---\n',
    '...\n',
]


def mutate(text: str, generator: random.Random) -> str:
    """Return ``text`` damaged by one to three random mutations of :data:`MUTATIONS`."""
    for _ in range(generator.randint(1, 3)):
        kind = generator.choice(MUTATIONS)
        at = generator.randrange(len(text) + 1)
        if kind == 'flip' and text:
            at = min(at, len(text) - 1)
            text = text[:at] + chr(generator.randrange(1, 0x250)) + text[at + 1:]
        elif kind == 'insert':
            text = text[:at] + chr(generator.randrange(32, 127)) + text[at:]
        elif kind == 'delete':
            text = text[:at] + text[at + generator.randint(1, 20):]
        elif kind == 'truncate':
            text = text[:at]
        elif kind == 'repeat line':
            lines = text.splitlines(keepends=True) or ['\n']
            line = generator.randrange(len(lines))
            lines.insert(line, lines[line])
            text = ''.join(lines)
        elif kind == 'nest':
            text = text[:at] + '[' * generator.choice((10, 40, 1000)) + text[at:]
        else:
            text = text[:at] + generator.choice(SPECIAL) + text[at:]
    return text


@pytest.mark.parametrize(
    'loader, source',
    [
        (load_table, default_table_file),
        (load_params, default_params_file),
        (load_uncertainty, default_params_file),
    ],
    ids=['table', 'parameters', 'uncertainty'],
)
def test_fuzzed_files_load_or_are_refused_with_the_loaders_error(loader, source, tmp_path):
    generator = random.Random(15)  # seeded: a failure is reproducible
    original = source().read_text()
    path = tmp_path / 'fuzzed.yaml'
    outcomes = {'loaded': 0, 'refused': 0}
    with bounded(60):
        for _ in range(150):
            text = mutate(original, generator)
            path.write_text(text, encoding='utf-8', errors='surrogatepass')
            try:
                loader(path)
                outcomes['loaded'] += 1
            except PendulumError as error:
                message = str(error)
                assert '\n' not in message and str(path) in message, message
                outcomes['refused'] += 1
    assert outcomes['refused'] > 30 and outcomes['loaded'] > 5, outcomes  # both paths taken
