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
Compare the column fast path (recording/columns.py) with the reference decoder (recording/cdr.py).

Not a test module: the recording tests import it.
"""

from __future__ import annotations

import math

from pendulum_ros.recording.cdr import decoder_for
from pendulum_ros.recording.columns import column_decoder_for


def is_message(value) -> bool:
    """Whether ``value`` is a decoded message (``mcap_ros2`` objects declare their fields)."""
    return hasattr(type(value), '__slots__') and not isinstance(value, (str, int, float))


def flatten(value, prefix: str = '', out: dict | None = None) -> dict:
    """
    Return {path: leaf} of a decoded message.

    Nested messages as 'a.b', sequences of messages as 'a[i].b', every array or
    sequence also as ('#', 'a') -> length; arrays of numbers as tuples.
    """
    out = {} if out is None else out
    for name in type(value).__slots__:
        item = getattr(value, name)
        path = prefix + name
        if is_message(item):
            flatten(item, path + '.', out)
        elif isinstance(item, list):
            out[('#', path)] = len(item)
            if item and is_message(item[0]):
                for index, element in enumerate(item):
                    flatten(element, f'{path}[{index}].', out)
            elif item and isinstance(item[0], str):
                out[path] = item
            elif item:
                out[path] = tuple(item)
        else:
            out[path] = item
    return out


def same(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def disagreements(type_name: str, definition: str, messages: list[bytes]) -> tuple[int, list[str]]:
    """Return (number of fields compared, list of differences) over every message."""
    reference = decoder_for(type_name, definition)
    columns = column_decoder_for(type_name, definition).decode(messages, strings=True)
    compared, problems = 0, []
    for row, data in enumerate(messages):
        for path, expected in flatten(reference(data)).items():
            compared += 1
            if isinstance(path, tuple):
                got = int(columns.count(path[1])[row])
            elif isinstance(expected, str) or (
                isinstance(expected, list) and all(isinstance(x, str) for x in expected)
            ):
                got = columns.strings(path)[row]
            elif isinstance(expected, tuple):
                n = int(columns.count(path)[row])
                got = tuple(columns[path][row, :n].tolist()) if n else ()
            else:
                got = columns[path][row].item()
            if isinstance(expected, tuple):
                ok = len(got) == len(expected) and all(same(x, y) for x, y in zip(got, expected))
            elif isinstance(expected, list) and isinstance(got, list):
                ok = got == expected
            else:
                ok = same(got, expected)
            if not ok:
                problems.append(
                    f'{type_name} message {row} {path}: reference {expected!r}, fast path {got!r}'
                )
    return compared, problems
