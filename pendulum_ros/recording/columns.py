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
Fast path: decode many CDR messages of one type at once, straight into numpy columns.

The reference decoder (:mod:`.cdr`, ``mcap_ros2``) builds an object per message;
on a 10-minute run (2 M messages) that would dominate ``inspect`` and ``plot``
(``load_run`` 47 s that way, 9 s with this module; ``bench/bench_recorder.py
--reference``). The messages of this
graph have a fixed layout per topic (a JointState with one joint, a
JointTrajectory with one to three points), so their fields sit at the same byte
offsets in every message. This module

1. walks *one* message with the schema's field plan (:func:`field_plans`),
   applying the CDR rules (each primitive aligned to its size relative to the end of
   the 4-byte encapsulation header, a sequence/string length is a 4-aligned
   uint32), and notes where every field is and which bytes decide the layout
   (the encapsulation kind and every sequence and string length);
2. takes every message of the same byte length whose layout bytes are equal
   (one vectorised comparison) as having exactly that layout, and reads each
   field of all of them with one ``np.frombuffer`` view;
3. repeats with the first message that did not match, until none are left.

So any mix of layouts decodes correctly; a uniform topic costs a few numpy
operations whatever its length. The reference decoder stays the reference: a
test checks that both agree on every message of a recorded graph run.

Field paths: ``header.stamp.sec``, ``position``, ``points[1].time_from_start.nanosec``.
:class:`Columns` holds, per numeric path, an array of shape (N,) for a scalar
or (N, k) for an array field (k = its longest length; shorter rows padded with
NaN or 0, their lengths in :meth:`Columns.count`), and ``count`` for each
sequence of messages (``points``). Strings are only decoded when asked for.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
import struct

import numpy as np

from .cdr import CdrError
from .schema import field_lines, field_type_parts, PRIMITIVE_TYPES, SchemaError
from .schema import split_definition, split_type_name

_DTYPES = {  # type: (numpy code without byte order, size)
    'bool': ('?', 1),
    'byte': ('u1', 1),
    'char': ('u1', 1),
    'int8': ('i1', 1),
    'uint8': ('u1', 1),
    'int16': ('i2', 2),
    'uint16': ('u2', 2),
    'int32': ('i4', 4),
    'uint32': ('u4', 4),
    'int64': ('i8', 8),
    'uint64': ('u8', 8),
    'float32': ('f4', 4),
    'float64': ('f8', 8),
}
MAX_TEMPLATES = 256  # layouts tried per byte length before the rest is walked message by message


# [(name, primitive type or None, nested FieldPlan or None, fixed length or None, is_array)]
FieldPlan = list


def field_plans(sections: dict[str, str]) -> dict[str, FieldPlan]:
    """
    Return {pkg/Type: its wire fields in order} for every section of a split definition.

    Constants are left out (not on the wire); a nested message's entry holds that
    message's own plan (the same list object wherever the type recurs). An empty
    message gets rosidl's one placeholder byte.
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
            element, length, is_array = field_type_parts(field_type)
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


@dataclass
class Layout:
    """Where the fields of one message are (absolute byte offsets, including the 4-byte header)."""

    little: bool
    numbers: dict[str, tuple[str, int, int, bool]] = field(
        default_factory=dict
    )  # path: (type, offset, count, is_array)
    strings: dict[str, list[tuple[int, int]]] = field(
        default_factory=dict
    )  # path: [(offset, size)], one per item
    string_arrays: set[str] = field(default_factory=set)
    counts: dict[str, int] = field(
        default_factory=dict
    )  # sequence of messages (or any array): its length
    structure: list[int] = field(
        default_factory=list
    )  # offsets of the uint32 lengths that decide the layout


class ColumnDecoder:
    """Decodes lists of serialized messages of one type into :class:`Columns`."""

    def __init__(self, type_name: str, definition: str):
        package, name = split_type_name(type_name)
        self.type_name = type_name
        self.root = field_plans(split_definition(definition, type_name))[f'{package}/{name}']

    # -- one message ----------------------------------------------------------------

    def layout(self, data: bytes) -> Layout:
        """Walk one message with the field plan and say where everything is."""
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(
                f'{self.type_name}: not a CDR message (encapsulation {bytes(data[:4]).hex()})'
            )
        little = data[1] == 1
        layout = Layout(little)
        u32 = struct.Struct('<I' if little else '>I')

        def length_at(position: int) -> int:
            layout.structure.append(position + 4)
            (value,) = u32.unpack_from(data, position + 4)
            return value

        def walk(fields, position: int, prefix: str) -> int:
            for name, primitive, nested, length, is_array in fields:
                path = prefix + name
                count = 1
                if is_array:
                    if length is None:
                        position += -position % 4
                        count = length_at(position)
                        position += 4
                    else:
                        count = length
                    layout.counts[path] = count
                if primitive == 'string':
                    items = []
                    for _ in range(count):
                        position += -position % 4
                        size = length_at(position)
                        items.append((position + 8, max(size - 1, 0)))
                        position += 4 + size
                    layout.strings[path] = items
                    if is_array:
                        layout.string_arrays.add(path)
                elif primitive is not None:
                    size = _DTYPES[primitive][1]
                    if count:
                        position += -position % size
                    layout.numbers[path] = (primitive, position + 4, count, is_array)
                    position += size * count
                else:
                    for index in range(count):
                        position = walk(
                            nested, position, f'{path}[{index}].' if is_array else f'{path}.'
                        )
            return position

        try:
            end = walk(self.root, 0, '')
        except (struct.error, IndexError) as error:
            raise CdrError(
                f'{self.type_name}: message does not decode with its schema: {error}'
            ) from None
        if end + 4 > len(data):
            raise CdrError(
                f'{self.type_name}: message does not decode with its schema: '
                f'needs {end + 4} bytes, has {len(data)}'
            )
        return layout

    # -- many messages -----------------------------------------------------------------

    def decode(self, messages: list[bytes], strings: bool = False) -> 'Columns':
        """Every message of ``messages`` (serialized CDR), as columns in the same order."""
        columns = Columns(len(messages))
        if not messages:
            return columns
        lengths = np.fromiter(map(len, messages), dtype=np.int64, count=len(messages))
        order = np.argsort(lengths, kind='stable')
        bounds = np.flatnonzero(np.diff(lengths[order])) + 1
        for rows in np.split(order, bounds):
            size = int(lengths[rows[0]])
            block = np.frombuffer(
                b''.join([messages[i] for i in rows.tolist()]), dtype=np.uint8
            ).reshape(len(rows), size)
            self._decode_block(block, rows, columns, strings)
        return columns

    def _decode_block(
        self, block: np.ndarray, rows: np.ndarray, columns: 'Columns', strings: bool
    ) -> None:
        remaining = np.arange(len(rows))
        templates = 0
        while len(remaining):
            first = int(remaining[0])
            layout = self.layout(block[first].tobytes())
            if templates < MAX_TEMPLATES:
                key = np.array(
                    [0, 1] + [o + k for o in layout.structure for k in range(4)], dtype=np.intp
                )
                sub = block[remaining][:, key]
                same = np.all(sub == block[first, key], axis=1)
                matched, remaining = remaining[same], remaining[~same]
            else:
                matched, remaining = remaining[:1], remaining[1:]
            templates += 1
            self._extract(layout, block[matched], rows[matched], columns, strings)

    @staticmethod
    def _extract(
        layout: Layout, block: np.ndarray, rows: np.ndarray, columns: 'Columns', strings: bool
    ) -> None:
        order = '<' if layout.little else '>'
        n = len(rows)
        for path, (primitive, offset, count, is_array) in layout.numbers.items():
            code, size = _DTYPES[primitive]
            raw = np.ascontiguousarray(block[:, offset:offset + size * count])
            values = raw.view(np.dtype(order + code)).reshape(n, count)
            columns._add(path, rows, values if is_array else values[:, 0], is_array)
        for path, count in layout.counts.items():
            columns._add_count(path, rows, count)
        if strings:
            for path, items in layout.strings.items():
                texts = [[bytes(row[o:o + s]).decode() for o, s in items] for row in block]
                columns._add_strings(
                    path, rows, texts if path in layout.string_arrays else [t[0] for t in texts]
                )


class Columns:
    """Decoded fields of N messages; see the module docstring for paths and padding."""

    def __init__(self, n: int):
        self.n = n
        self._pieces: dict[str, list] = {}
        self._arrays: set[str] = set()
        self._counts: dict[str, np.ndarray] = {}
        self._strings: dict[str, list] = {}
        self._cache: dict[str, np.ndarray] = {}

    def _add(self, path, rows, values, is_array):
        self._pieces.setdefault(path, []).append((rows, values))
        if is_array:
            self._arrays.add(path)
            self._add_count(path, rows, values.shape[1])

    def _add_count(self, path, rows, count):
        counts = self._counts.get(path)
        if counts is None:
            counts = self._counts[path] = np.zeros(self.n, dtype=np.int64)
        counts[rows] = count

    def _add_strings(self, path, rows, texts):
        target = self._strings.setdefault(path, [None] * self.n)
        for row, text in zip(rows.tolist(), texts):
            target[row] = text

    def paths(self) -> list[str]:
        return sorted(set(self._pieces) | set(self._counts) | set(self._strings))

    def __contains__(self, path: str) -> bool:
        return path in self._pieces

    def __getitem__(self, path: str) -> np.ndarray:
        """Return a numeric field of every message: (N,) or (N, k); absent: NaN (floats) or 0."""
        if path in self._cache:
            return self._cache[path]
        pieces = self._pieces.get(path)
        if pieces is None:
            raise KeyError(path)
        dtype = np.result_type(*[v.dtype for _, v in pieces])
        fill = np.nan if dtype.kind == 'f' else 0
        if path in self._arrays:
            width = max(v.shape[1] for _, v in pieces)
            out = np.full((self.n, width), fill, dtype=dtype)
            for rows, values in pieces:
                out[rows, : values.shape[1]] = values
        else:
            out = np.full(self.n, fill, dtype=dtype)
            for rows, values in pieces:
                out[rows] = values
        self._cache[path] = out
        return out

    def first(self, path: str) -> np.ndarray:
        """Element 0 of an array field per message, NaN where the array is empty (or absent)."""
        values = self[path] if path in self else np.zeros((self.n, 0))
        out = np.full(self.n, np.nan)
        if values.shape[1]:
            out[:] = values[:, 0]
            out[self.count(path) == 0] = np.nan
        return out

    def count(self, path: str) -> np.ndarray:
        """Length of an array or sequence field per message (0 where absent)."""
        counts = self._counts.get(path)
        return counts if counts is not None else np.zeros(self.n, dtype=np.int64)

    def strings(self, path: str) -> list:
        return self._strings.get(path, [None] * self.n)


def stamps_ns(columns: Columns, prefix: str = 'header.stamp') -> np.ndarray:
    """Int64 ns of a builtin_interfaces/Time field (sec, nanosec) for every message."""
    return columns[f'{prefix}.sec'].astype(np.int64) * 1_000_000_000 + columns[
        f'{prefix}.nanosec'
    ].astype(np.int64)


@lru_cache(maxsize=64)
def column_decoder_for(type_name: str, definition: str) -> ColumnDecoder:
    return ColumnDecoder(type_name, definition)
