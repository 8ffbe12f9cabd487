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
Decode CDR (XCDR1, as Fast DDS sends ROS 2 messages) using a ros2msg schema alone.

The decoder is built from the complete definition text a file embeds (see
:mod:`.schema`), so reading a run needs neither ROS nor generated message code.
Values come back as plain dicts (nested messages as dicts, arrays of numbers
as tuples). Alignment follows CDR: each primitive is aligned to its size
(8 for 64-bit values), relative to the end of the 4-byte encapsulation header.
"""

from __future__ import annotations

from functools import lru_cache
import struct
from typing import Callable

from .schema import field_lines, PRIMITIVE_TYPES, SchemaError, split_definition, split_type_name

_PRIMITIVES = {  # type: (struct code, size)
    'bool': ('?', 1),
    'byte': ('B', 1),
    'char': ('B', 1),
    'int8': ('b', 1),
    'uint8': ('B', 1),
    'int16': ('h', 2),
    'uint16': ('H', 2),
    'int32': ('i', 4),
    'uint32': ('I', 4),
    'int64': ('q', 8),
    'uint64': ('Q', 8),
    'float32': ('f', 4),
    'float64': ('d', 8),
}

Decoder = Callable[[bytes], dict]


class CdrError(SchemaError):
    """A message that does not decode with its schema."""


def _parse_field_type(field_type: str) -> tuple[str, int | None, bool]:
    """(element type, fixed length or None, is_array) for e.g. float64[], uint8[3], string<=5."""
    if field_type.endswith(']'):
        element, size = field_type[:-1].split('[', 1)
        element = element.split('<=')[0]
        if size == '' or size.startswith('<='):
            return element, None, True
        return element, int(size), True
    return field_type.split('<=')[0], None, False


FieldPlan = list  # [(name, primitive type or None, nested FieldPlan or None, fixed length or None, is_array)]


def field_plans(sections: dict[str, str]) -> dict[str, FieldPlan]:
    """
    {pkg/Type: its wire fields in order} for every section of a split definition.

    Constants are left out (not on the wire); a nested message's entry holds that
    message's own plan (the same list object wherever the type recurs). An empty
    message gets rosidl's one placeholder byte. Both decoders, this module's and
    :mod:`.columns`, walk these plans.
    """
    plans: dict[str, FieldPlan] = {}

    def plan(key: str, stack: tuple = ()) -> FieldPlan:
        if key in plans:
            return plans[key]
        if key in stack:
            raise SchemaError(f'recursive message type {key}')
        if key not in sections:
            raise SchemaError(f'schema has no section for {key}')
        package = key.split('/')[0]
        fields = []
        for field_type, name, rest in field_lines(sections[key]):
            if '=' in name or rest.startswith('='):
                continue  # a constant, not on the wire
            element, length, is_array = _parse_field_type(field_type)
            if element == 'wstring':
                raise SchemaError(f'{key}.{name}: wstring is not supported')
            if element in PRIMITIVE_TYPES:
                fields.append((name, element, None, length, is_array))
            else:
                dep = element if '/' in element else f'{package}/{element}'
                dep_package, dep_name = split_type_name(dep)
                fields.append(
                    (
                        name,
                        None,
                        plan(f'{dep_package}/{dep_name}', stack + (key,)),
                        length,
                        is_array,
                    )
                )
        if not fields:  # an empty message still carries one placeholder byte (rosidl)
            fields.append(('structure_needs_at_least_one_member', 'uint8', None, None, False))
        plans[key] = fields
        return fields

    for key in sections:
        plan(key)
    return plans


def build_decoders(sections: dict[str, str]) -> dict[str, Callable]:
    """{pkg/Type: fn(buffer, position, little) -> (dict, position)} for every section."""
    compiled: dict[int, Callable] = {}  # id(plan): its decoder

    def compile_plan(plan: FieldPlan) -> Callable:
        if id(plan) in compiled:
            return compiled[id(plan)]
        fields = [
            (name, primitive, None if nested is None else compile_plan(nested), length, is_array)
            for name, primitive, nested, length, is_array in plan
        ]

        def decode(buffer, position: int, little: bool):
            order = '<' if little else '>'
            value = {}
            for name, primitive, nested, length, is_array in fields:
                count = 1
                if is_array:
                    if length is None:
                        position += -position % 4
                        (count,) = struct.unpack_from(order + 'I', buffer, position + 4)
                        position += 4
                    else:
                        count = length
                if primitive == 'string':
                    items = []
                    for _ in range(count):
                        position += -position % 4
                        (size,) = struct.unpack_from(order + 'I', buffer, position + 4)
                        start = position + 8
                        items.append(bytes(buffer[start:start + max(size - 1, 0)]).decode())
                        position += 4 + size
                    value[name] = items if is_array else items[0]
                elif primitive is not None:
                    code, size = _PRIMITIVES[primitive]
                    if count:
                        position += -position % size
                    items = struct.unpack_from(f'{order}{count}{code}', buffer, position + 4)
                    position += size * count
                    value[name] = items if is_array else items[0]
                else:
                    items = []
                    for _ in range(count):
                        item, position = nested(buffer, position, little)
                        items.append(item)
                    value[name] = items if is_array else items[0]
            return value, position

        compiled[id(plan)] = decode
        return decode

    return {key: compile_plan(plan) for key, plan in field_plans(sections).items()}


@lru_cache(maxsize=64)
def decoder_for(type_name: str, definition: str) -> Decoder:
    """A function bytes -> dict for messages of ``type_name`` described by ``definition``."""
    package, name = split_type_name(type_name)
    sections = split_definition(definition, type_name)
    root = build_decoders(sections)[f'{package}/{name}']

    def decode(data: bytes) -> dict:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(
                f'{type_name}: not a CDR message (encapsulation {bytes(data[:4]).hex()})'
            )
        try:
            # Positions below count from the end of the encapsulation header; reads add 4.
            value, _ = root(data, 0, data[1] == 1)
        except (struct.error, UnicodeDecodeError, IndexError) as error:
            raise CdrError(
                f'{type_name}: message does not decode with its schema: {error}'
            ) from None
        return value

    return decode
