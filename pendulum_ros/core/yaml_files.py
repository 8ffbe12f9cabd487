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
Read our YAML documents (tables, parameter files, topic payloads) safely.

Every YAML document pendulum_ros reads from a file or a topic goes through
:func:`load_yaml_text` or :func:`load_yaml_file`. Beyond ``yaml.safe_load``
they refuse, each in one line naming the place: a document over
:data:`MAX_YAML_BYTES`, bytes that are not UTF-8, anchors and aliases (our files
never use them; refusing them stops every alias bomb), a key repeated in one
mapping (YAML forbids it; PyYAML lets the last one win silently), and nesting
deeper than :data:`MAX_YAML_DEPTH` (which would otherwise end in a
RecursionError). A syntax error reads ``SOURCE:LINE:COLUMN: not valid YAML
(problem)``. One reading differs from ``yaml.safe_load``: a plain scalar in
exponent notation without a dot (``1e-9``, ``2E3``) is a float, as YAML 1.2 and
rcl's parameter files read it, not the string PyYAML's YAML 1.1 rules make of it.

The caller passes its own exception class (``error``), so a table stays a
:class:`~pendulum_ros.core.errors.TableError` and a parameter file a
:class:`~pendulum_ros.core.errors.ParameterError`.
"""

from __future__ import annotations

from pathlib import Path
import re
import stat
from typing import Any

import yaml

from .errors import PendulumError

#: Largest YAML document accepted, bytes (the shipped files are a few KB).
MAX_YAML_BYTES = 1024 * 1024

#: Deepest nesting of sequences and mappings accepted (the shipped files use 4).
MAX_YAML_DEPTH = 32


class YamlError(PendulumError):
    """A YAML document is refused; the message is one line naming where and why."""


class _Refusal(yaml.MarkedYAMLError):
    """Valid YAML that our documents never contain (anchors, deep nesting, duplicate keys)."""


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses anchors, aliases, deep nesting and duplicate keys."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.depth = 0

    def compose_node(self, parent, index):  # noqa: D102 (PyYAML's hook)
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, 'anchor', None) is not None:
            raise _Refusal(
                problem='anchors and aliases (&name, *name) are not accepted',
                problem_mark=event.start_mark,
            )
        if not isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            return super().compose_node(parent, index)
        # Count before descending, so a deep document is refused after reading only
        # MAX_YAML_DEPTH openings and the recursive composer never runs deep.
        self.depth += 1
        if self.depth > MAX_YAML_DEPTH:
            raise _Refusal(
                problem=f'nested deeper than {MAX_YAML_DEPTH} levels',
                problem_mark=event.start_mark,
            )
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def construct_mapping(self, node, deep=False):  # noqa: D102 (PyYAML's hook)
        first_seen = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                earlier = first_seen.get(key)
            except TypeError:  # unhashable: the base class says so with its line
                continue
            if earlier is not None:
                raise _Refusal(
                    problem=f'duplicate key {key!r} (first at line {earlier.line + 1})',
                    problem_mark=key_node.start_mark,
                )
            first_seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) needs a dot in a float's mantissa; YAML 1.2 and rcl do not.
_StrictLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$'),
    list('-+0123456789.'),
)


def _one_line(text: str) -> str:
    return ' '.join(str(text).split())


def _where(source: str, text: str, error: yaml.YAMLError) -> str:
    """Return ``SOURCE:LINE:COLUMN`` of a PyYAML error (1-based), or ``SOURCE`` alone."""
    mark = getattr(error, 'problem_mark', None) or getattr(error, 'context_mark', None)
    if mark is not None:
        return f'{source}:{mark.line + 1}:{mark.column + 1}'
    position = getattr(error, 'position', None)  # a ReaderError has a character offset
    if isinstance(position, int):
        before = text[:position]
        line = before.count('\n') + 1
        return f'{source}:{line}:{position - before.rfind(chr(10))}'
    return source


def _problem(error: yaml.YAMLError) -> str:
    if isinstance(error, yaml.MarkedYAMLError):
        problem = error.problem or 'syntax error'
        if problem.startswith('but ') and error.context:  # 'expected X' + 'but found Y'
            problem = f'{error.context} {problem}'
        return _one_line(problem)
    if isinstance(error, yaml.reader.ReaderError):
        code = error.character if isinstance(error.character, int) else ord(error.character)
        return f'unacceptable character #x{code:04x}'
    return _one_line(error)


def load_yaml_text(text: str | bytes, source: str, error: type[Exception] = YamlError) -> Any:
    """
    Parse one YAML document of ours, refusing what our documents never contain.

    Parameters
    ----------
    text : str or bytes
        The document; bytes must be UTF-8.
    source : str
        What the document is (a path, a topic name), the start of every message.
    error : type of Exception
        The class raised on refusal, called with the one-line message.

    Returns
    -------
    Any
        The document's value (``None`` for an empty document).

    Raises
    ------
    error
        The document is too large, not UTF-8, uses anchors or aliases, repeats a
        key, nests deeper than :data:`MAX_YAML_DEPTH` or is not valid YAML.

    """
    size = len(text) if isinstance(text, bytes) or len(text) > MAX_YAML_BYTES else None
    if size is None:
        size = len(text.encode('utf-8', errors='surrogatepass'))
    if size > MAX_YAML_BYTES:
        raise error(f'{source}: {size} bytes is over the limit of {MAX_YAML_BYTES} bytes')
    if isinstance(text, bytes):
        try:
            text = text.decode('utf-8')
        except UnicodeDecodeError as undecodable:
            raise error(
                f'{source}: not UTF-8 text (byte 0x{text[undecodable.start]:02x} '
                f'at offset {undecodable.start})'
            ) from None
    loader = None
    try:
        loader = _StrictLoader(text)  # its reader refuses control characters at once
        return loader.get_single_data()
    except _Refusal as refusal:
        raise error(f'{_where(source, text, refusal)}: {refusal.problem}') from None
    except yaml.YAMLError as invalid:
        raise error(
            f'{_where(source, text, invalid)}: not valid YAML ({_problem(invalid)})'
        ) from None
    except (ValueError, RecursionError) as invalid:  # e.g. an integer of 5,000 digits
        raise error(f'{source}: not valid YAML ({_one_line(invalid)})') from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_file(
    path: str | Path,
    error: type[Exception] = YamlError,
    what: str = 'YAML file',
) -> Any:
    """
    Read and parse a YAML file of ours (:func:`load_yaml_text`), its path the source.

    The size is checked before the file is read, and only regular files are
    read (a FIFO or a device could block or never end). ``what`` names the file
    in the message when it cannot be read, e.g. ``'protocol table'``.
    """
    path = Path(path)
    try:
        info = path.stat()  # before opening: opening a FIFO would block
        if not stat.S_ISREG(info.st_mode):
            raise error(f'{path}: cannot read {what} (not a regular file)')
        if info.st_size > MAX_YAML_BYTES:
            raise error(
                f'{path}: {info.st_size} bytes is over the limit of {MAX_YAML_BYTES} bytes'
            )
        with path.open('rb') as stream:
            data = stream.read(MAX_YAML_BYTES + 1)  # + 1: a file that grew is still refused
    except OSError as unreadable:
        raise error(f'{path}: cannot read {what} ({unreadable.strerror})') from None
    return load_yaml_text(data, str(path), error)
