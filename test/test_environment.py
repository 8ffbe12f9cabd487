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
The test environment is what it claims: its pins, and the nodes on its own Python.

``scripts/test.sh`` runs the suite on ``requirements.txt``'s pins, ``scripts/test.sh
--compat`` (``PENDULUM_ROS_COMPAT=1``) on a ROS 2 Jazzy install's stack: the pins of
``requirements-compat.txt`` in place of those lines (docs/compat.md). Without these
checks a compat run that quietly ran the default stack would pass as well.
"""

import importlib.metadata
import os
from pathlib import Path
import re
import sys

from ament_index_python.packages import get_package_prefix
import pytest

SOURCE_ROOT = Path(__file__).resolve().parent.parent
COMPAT = bool(os.environ.get('PENDULUM_ROS_COMPAT'))
CHECKED = ('numpy', 'scipy', 'matplotlib', 'PyYAML', 'pyarrow', 'numba', 'gymnasium', 'mcap')


def canonical(name: str) -> str:
    return re.sub(r'[-_.]+', '-', name).lower()


def pins(path: Path) -> dict[str, str]:
    found = {}
    for line in path.read_text().splitlines():
        match = re.match(r'\s*([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)', line)
        if match:
            found[canonical(match.group(1))] = match.group(2)
    return found


def expected_pins() -> dict[str, str]:
    expected = pins(SOURCE_ROOT / 'requirements.txt')
    if COMPAT:
        expected.update(pins(SOURCE_ROOT / 'requirements-compat.txt'))
    return expected


@pytest.mark.parametrize('package', CHECKED)
def test_the_python_stack_is_the_environments_pins(package):
    assert importlib.metadata.version(package) == expected_pins()[canonical(package)]


def test_the_compat_pins_are_a_jazzy_installs():
    # Ubuntu 24.04's python3-numpy, -scipy, -matplotlib and -yaml.
    compat = pins(SOURCE_ROOT / 'requirements-compat.txt')
    assert [compat[name] for name in ('numpy', 'scipy', 'matplotlib', 'pyyaml')] == [
        '1.26.4', '1.11.4', '3.6.3', '6.0.1'
    ]


def test_the_node_executables_run_on_this_environments_python():
    executables = Path(get_package_prefix('pendulum_ros')) / 'lib' / 'pendulum_ros'
    venv = SOURCE_ROOT / ('.venv-compat' if COMPAT else '.venv')
    assert Path(sys.prefix) == venv
    for name in ('plant', 'feedback', 'feedforward', 'pendulum-ros'):
        shebang = (executables / name).read_text().splitlines()[0]
        assert shebang == f'#!{venv}/bin/python', name
