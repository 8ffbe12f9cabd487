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

"""Every docstring follows PEP 257 as ament_pep257 checks it (its 'ament' convention)."""

from pathlib import Path

from ament_pep257.main import main
import pytest

SOURCE_ROOT = Path(__file__).resolve().parent.parent
CHECKED = ('pendulum_ros', 'test', 'bench', 'setup.py')


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(SOURCE_ROOT / path) for path in CHECKED])
    assert rc == 0, 'found code style errors / warnings (printed above)'
