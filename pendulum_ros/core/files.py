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
File helpers shared by every writer of the project: nothing is ever half-written.

:func:`atomic_output` gives a writer a temporary file in the target's folder and
renames it over the target only when the writer finished; a writer that fails
(a full disk, a signal) leaves the old file or none. The new file gets the
permissions any file created by the process gets (``0o666`` less the umask), not
``mkstemp``'s ``0o600``. An output path that exists and is not a regular file (a
device, FIFO, socket, directory or symlink) is refused, never replaced, and a
failure to write is an :class:`OutputError` naming the path, in one line.
"""

from __future__ import annotations

from contextlib import contextmanager
import json
import math
import os
from pathlib import Path
import stat
import tempfile
from typing import Iterator

from .errors import PendulumError


class OutputError(PendulumError):
    """An output file that cannot be written; the one-line message names it."""


def creation_mode() -> int:
    """Return the mode a new file of this process gets: ``0o666`` less the umask."""
    try:
        with open('/proc/self/status') as status:
            for line in status:
                if line.startswith('Umask:'):
                    return 0o666 & ~int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)  # no /proc: read it by setting it (and at once back)
    os.umask(mask)
    return 0o666 & ~mask


def check_output_path(path: str | Path) -> Path:
    """Return ``path``; OutputError if it exists and is not a regular file."""
    path = Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return path
    except OSError as error:
        raise OutputError(f'{path}: cannot write: {error.strerror}') from None
    if not stat.S_ISREG(mode):
        kind = 'a symlink' if stat.S_ISLNK(mode) else 'not a regular file'
        raise OutputError(f'{path}: exists and is {kind}; refusing to replace it')
    return path


@contextmanager
def atomic_output(path: str | Path, suffix: str = '') -> Iterator[Path]:
    """
    Yield a temporary path to write ``path``'s new content to; rename it over ``path`` after.

    On leaving normally the temporary file is flushed to disk, given the
    process's creation mode and renamed over ``path`` (atomic on POSIX). On an
    exception it is removed; an ``OSError`` (or an error raised while handling
    one) becomes :class:`OutputError`.
    ``suffix`` ends the temporary name (writers that choose a format by it).
    """
    path = check_output_path(path)
    folder = path.parent if str(path.parent) else Path('.')
    try:
        handle, name = tempfile.mkstemp(prefix=f'.{path.name}.', suffix=suffix, dir=folder)
    except OSError as error:
        raise OutputError(f'{path}: cannot write: {error.strerror}') from None
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        with open(temporary, 'rb+') as stream:
            os.fsync(stream.fileno())
            os.fchmod(stream.fileno(), creation_mode())
        os.replace(temporary, path)
    except BaseException as error:
        temporary.unlink(missing_ok=True)
        cause = _os_error_in(error)
        if cause is not None:
            raise OutputError(f'{path}: cannot write: {cause.strerror or cause}') from None
        raise


def _os_error_in(error: BaseException | None) -> OSError | None:
    """
    Return the OSError that ``error`` is or arose from, if any.

    A writer may hide it: matplotlib's PDF backend fails in its clean-up after a
    failed write (an AttributeError whose context is the OSError).
    """
    seen = 0
    while error is not None and seen < 16:
        if isinstance(error, OSError):
            return error
        error, seen = error.__cause__ or error.__context__, seen + 1
    return None


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` so that readers see the old or the new file, never half."""
    with atomic_output(path) as temporary:
        temporary.write_text(text, encoding='utf-8')


def json_text(document, indent: int | None = 2) -> str:
    """
    Return ``document`` as JSON text; a non-finite float (inf, nan) becomes ``null``.

    ``json.dumps`` would write ``Infinity`` and ``NaN``, which are not JSON.
    """

    def finite(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {key: finite(item) for key, item in value.items()}
        if isinstance(value, (list, tuple)):
            return [finite(item) for item in value]
        return value

    return json.dumps(finite(document), indent=indent, allow_nan=False)
