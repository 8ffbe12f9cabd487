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

"""File helpers shared by every writer of the project: nothing is ever half-written."""

from __future__ import annotations

import os
from pathlib import Path
import tempfile


def atomic_write_text(path: str | Path, text: str) -> None:
    """
    Write ``text`` to ``path`` so that readers see the old or the new file, never half.

    Writes a temporary file in the same directory, flushes it to disk and
    renames it over the target (atomic on POSIX).
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path('.')
    handle, temporary = tempfile.mkstemp(prefix=f'.{path.name}.', dir=directory)
    try:
        os.fchmod(handle, 0o644)  # mkstemp's 0600 would make tables unreadable to others
        with os.fdopen(handle, 'w') as stream:
            stream.write(text)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
