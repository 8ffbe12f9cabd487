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
Every source file opens with a copyright line and the Apache-2.0 notice.

This is the check ament_copyright makes (a ``Copyright YEAR HOLDER`` line, then the
license's standard notice). ament_copyright itself has no wheel on the package index,
so the check is written out here, for the one license package.xml declares.
"""

from pathlib import Path
import re
import xml.etree.ElementTree as ElementTree

import pytest

SOURCE_ROOT = Path(__file__).resolve().parent.parent
CHECKED_FOLDERS = ('pendulum_ros', 'test', 'bench', 'scripts')
CHECKED_FILES = ('setup.py', '.ci/run')
COPYRIGHT_LINE = re.compile(r'^# Copyright (\d{4})(-\d{4})? \S.*$')
APACHE_NOTICE = (
    '#',
    '# Licensed under the Apache License, Version 2.0 (the "License");',
    '# you may not use this file except in compliance with the License.',
    '# You may obtain a copy of the License at',
    '#',
    '#     http://www.apache.org/licenses/LICENSE-2.0',
    '#',
    '# Unless required by applicable law or agreed to in writing, software',
    '# distributed under the License is distributed on an "AS IS" BASIS,',
    '# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.',
    '# See the License for the specific language governing permissions and',
    '# limitations under the License.',
)


def source_files() -> list[Path]:
    files = [SOURCE_ROOT / name for name in CHECKED_FILES]
    for folder in CHECKED_FOLDERS:
        for path in sorted((SOURCE_ROOT / folder).rglob('*')):
            if path.suffix in ('.py', '.sh') and '__pycache__' not in path.parts:
                files.append(path)
    return files


def header_problem(text: str) -> str | None:
    """Say what is wrong with a file's opening comment, or None when it is right."""
    lines = text.splitlines()
    if lines and lines[0].startswith('#!'):
        lines = lines[1:]
    if not lines or not COPYRIGHT_LINE.match(lines[0]):
        return 'does not open with "# Copyright YEAR HOLDER"'
    notice = tuple(lines[1:1 + len(APACHE_NOTICE)])
    if notice != APACHE_NOTICE:
        return 'has no Apache-2.0 notice after its copyright line'
    return None


def test_the_declared_license_is_the_one_the_headers_carry():
    package = ElementTree.parse(SOURCE_ROOT / 'package.xml').getroot()
    assert package.findtext('license') == 'Apache-2.0'


def test_a_file_without_the_notice_is_caught():
    assert header_problem('"""A module."""\n') is not None
    assert header_problem('# Copyright 2026 someone\n"""A module."""\n') is not None
    good = '\n'.join(('#!/usr/bin/env bash', '# Copyright 2026 someone') + APACHE_NOTICE)
    assert header_problem(good) is None


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    files = source_files()
    assert len(files) > 50  # the walk found the tree, not an empty folder
    problems = [
        f'{path.relative_to(SOURCE_ROOT)} {problem}'
        for path in files
        if (problem := header_problem(path.read_text())) is not None
    ]
    assert not problems, '\n'.join(problems)
