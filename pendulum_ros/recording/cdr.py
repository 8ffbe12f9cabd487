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
The reference CDR decoder: ``mcap-ros2-support`` (``mcap_ros2``), from a file's own schema.

The decoder is built from the complete ros2msg definition text a file embeds
(see :mod:`.schema`), so reading a run needs neither ROS nor generated message
code. Values come back as ``mcap_ros2`` message objects (fields as attributes,
arrays as lists). The column fast path (:mod:`.columns`) is checked against it.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Callable

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from .schema import SchemaError

Decoder = Callable[[bytes], object]


class CdrError(SchemaError):
    """A message that does not decode with its schema."""


@lru_cache(maxsize=64)
def decoder_for(type_name: str, definition: str) -> Decoder:
    """Return a function bytes -> message object for ``type_name`` described by ``definition``."""
    schema = Schema(id=0, name=type_name, encoding='ros2msg', data=definition.encode())
    try:
        decode_message = DecoderFactory().decoder_for('cdr', schema)
    except Exception as error:  # the vendored rosidl parser raises its own kinds
        raise SchemaError(f'{type_name}: cannot read its schema: {error}') from None

    def decode(data: bytes):
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise CdrError(
                f'{type_name}: not a CDR message (encapsulation {bytes(data[:4]).hex()})'
            )
        try:
            return decode_message(data)
        except Exception as error:  # struct, index and unicode errors of a cut message
            raise CdrError(
                f'{type_name}: message does not decode with its schema: {error}'
            ) from None

    return decode
