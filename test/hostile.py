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
What every hostile-input test asserts: exit 2, one line naming the input, nothing left.

:func:`cli_refuses` runs ``pendulum_ros.cli.main`` in this process (the same code
the ``pendulum-ros`` executable runs, without a Python start-up per case) under a
wall-clock alarm: a hang fails the test instead of hanging the suite.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import signal

from pendulum_ros.cli import main

#: Seconds any one refusal may take; a refusal does no work, so this only catches hangs.
LIMIT_S = 20


class Hang(Exception):
    """The alarm went off: the code under test did not return in time."""


@contextmanager
def bounded(seconds: float = LIMIT_S):
    """Raise :class:`Hang` in the block if it runs longer than ``seconds`` (wall clock)."""

    def alarm(signum, frame):
        raise Hang(f'no answer within {seconds} s')

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def listing(folder: Path) -> list[str]:
    """Return every path under ``folder``, relative, sorted (what a case left behind)."""
    return sorted(str(p.relative_to(folder)) for p in folder.rglob('*'))


def assert_one_line(stderr: str, *words: str) -> str:
    """Assert that ``stderr`` is one line holding each of ``words``, without a traceback."""
    lines = stderr.splitlines()
    assert len(lines) == 1, stderr
    assert 'Traceback' not in stderr, stderr
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def cli_refuses(argv: list[str], capsys, folder: Path, *words: str, stdout: bool = False) -> str:
    """
    Assert that ``pendulum-ros ARGV`` is refused: exit 2, one line with ``words``, nothing new.

    Runs with ``folder`` as the working directory; nothing may appear in it (nor
    anything besides what it held). ``stdout``: the command may print its output
    before the refusal (a damaged recording that is still read). Returns the line.
    """
    before = listing(folder)
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        with bounded():
            status = main(argv)
    finally:
        os.chdir(cwd)
    out, err = capsys.readouterr()
    assert status == 2, (status, out, err)
    line = assert_one_line(err, *words)
    if not stdout:
        assert out == '', out
    assert listing(folder) == before, 'left behind: ' + ', '.join(
        sorted(set(listing(folder)) - set(before))
    )
    return line
