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

r"""
Complete ``ros2msg`` message definitions, exactly as rosbag2 Jazzy writes them.

rosbag2's ``LocalMessageDefinitionSource`` (rosbag2_cpp) stores, for a topic of
type ``pkg/msg/Type``, an MCAP schema named ``pkg/msg/Type`` whose text is

* the type's own ``.msg`` file, verbatim (comments kept), then
* for every dependency, depth first, each once, in sorted order per message:
  ``"\n" + 80 * "=" + "\n" + "MSG: " + name + "\n"`` and that type's ``.msg`` text,

where ``name`` is spelled as the field spells it (``std_msgs/Header``, no
``/msg/``) and a field type without a package gets the enclosing package
(``JointTrajectoryPoint`` inside trajectory_msgs -> ``trajectory_msgs/JointTrajectoryPoint``).
Some readers (rosbags among them) look dependencies up by exactly that spelling.

The ``.msg`` files come from the ament index (``share/<pkg>/msg/<Type>.msg``),
which the PyPI wheels of Jazzy install too.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import json
from pathlib import Path
import re

from ..core.errors import PendulumError

DELIMITER = '=' * 80
PRIMITIVE_TYPES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)
_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')


class SchemaError(PendulumError):
    """A message type whose definition cannot be found or understood."""


@dataclass(frozen=True)
class MessageDefinition:
    """What an MCAP schema and a rosbag2 topic need for one message type."""

    name: str  # pkg/msg/Type, the schema and topic type name rosbag2 uses
    encoding: str  # "ros2msg"
    text: str  # complete definition with dependencies
    type_hash: str  # RIHS01_..., from the interface's .json, "" if not installed


def split_type_name(type_name: str) -> tuple[str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` -> (pkg, Type)."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise SchemaError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2)


def field_type_parts(field_type: str) -> tuple[str, int | None, bool]:
    """Return (element type, fixed length or None, is_array) of e.g. float64[], uint8[3]."""
    if field_type.endswith(']'):
        element, size = field_type[:-1].split('[', 1)
        element = element.split('<=')[0]
        if size == '' or size.startswith('<='):
            return element, None, True
        return element, int(size), True
    return field_type.split('<=')[0], None, False


def base_type(field_type: str) -> str:
    """Return the element type of a field type: drops ``[]``, ``[N]``, ``[<=N]``, ``<=N``."""
    return field_type_parts(field_type)[0]


def field_lines(text: str):
    """(type, name, rest) of each field or constant line of a .msg text."""
    for raw in text.splitlines():
        line = raw.split('#', 1)[0].strip() if not _is_string_constant(raw) else raw.strip()
        if not line:
            continue
        parts = line.split(None, 2)
        if len(parts) < 2:
            raise SchemaError(f'cannot read the .msg line {raw!r}')
        field_type, name = parts[0], parts[1]
        rest = parts[2] if len(parts) > 2 else ''
        if '=' in name:  # a constant written without spaces: TYPE NAME=VALUE
            name, value = name.split('=', 1)
            rest = '=' + value + (' ' + rest if rest else '')
        yield field_type, name, rest


def _is_string_constant(line: str) -> bool:
    # "string NAME=value # not a comment" keeps everything after '=' (the .msg rule).
    stripped = line.strip()
    return stripped.startswith('string') and '=' in stripped.split('#', 1)[0]


def dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text, spelled as rosbag2 names them, sorted."""
    found = set()
    for field_type, _name, _rest in field_lines(text):
        element = base_type(field_type)
        if element in PRIMITIVE_TYPES:
            continue
        found.add(element if '/' in element else f'{package}/{element}')
    return sorted(found)


def share_directory(package: str) -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory, PackageNotFoundError
    except ImportError as error:  # only without any ROS on the path
        raise SchemaError(
            'ament_index_python is not importable: no installed message definitions'
        ) from error
    try:
        return Path(get_package_share_directory(package))
    except PackageNotFoundError:
        raise SchemaError(
            f'message package {package!r} is not in the ament index (AMENT_PREFIX_PATH)'
        ) from None


@lru_cache(maxsize=None)
def msg_file_text(type_name: str) -> str:
    package, name = split_type_name(type_name)
    path = share_directory(package) / 'msg' / f'{name}.msg'
    try:
        return path.read_text()
    except OSError:
        raise SchemaError(f'no definition {path} for {type_name}') from None


def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash rosidl generated for ``type_name`` ('' if unknown)."""
    package, name = split_type_name(type_name)
    try:
        data = json.loads((share_directory(package) / 'msg' / f'{name}.json').read_text())
    except (OSError, ValueError, SchemaError):
        return ''
    full = f'{package}/msg/{name}'
    for entry in data.get('type_hashes', []):
        if entry.get('type_name') == full:
            return str(entry.get('hash_string', ''))
    return ''


@lru_cache(maxsize=None)
def message_definition(type_name: str) -> MessageDefinition:
    """Return the complete ros2msg definition of ``type_name`` (``pkg/msg/Type``)."""
    package, name = split_type_name(type_name)
    seen: set[str] = set()

    def append(dep_type: str, dep_package: str, depth: int) -> str:
        if depth > 50:
            raise SchemaError(f'definition of {type_name} nests deeper than 50 levels')
        text = msg_file_text(dep_type)
        result = text
        for dependency in dependencies(text, dep_package):
            if dependency in seen:
                continue
            seen.add(dependency)
            result += f'\n{DELIMITER}\nMSG: {dependency}\n'
            result += append(dependency, split_type_name(dependency)[0], depth + 1)
        return result

    text = append(f'{package}/msg/{name}', package, 0)
    return MessageDefinition(f'{package}/msg/{name}', 'ros2msg', text, type_hash(type_name))


def split_definition(text: str, root_type: str) -> dict[str, str]:
    """
    Return the sections of a complete definition: {``pkg/Type``: .msg text}; root first.

    The inverse of :func:`message_definition`, used by the column decoder to read
    a file's own embedded schema.
    """
    package, name = split_type_name(root_type)
    sections = {f'{package}/{name}': []}
    current = sections[f'{package}/{name}']
    lines = text.splitlines()
    index = 0
    while index < len(lines):
        line = lines[index]
        if (
            line.strip() == DELIMITER
            and index + 1 < len(lines)
            and lines[index + 1].startswith('MSG: ')
        ):
            dep_package, dep_name = split_type_name(lines[index + 1][5:].strip())
            current = sections.setdefault(f'{dep_package}/{dep_name}', [])
            index += 2
            continue
        current.append(line)
        index += 1
    return {key: '\n'.join(value) for key, value in sections.items()}
