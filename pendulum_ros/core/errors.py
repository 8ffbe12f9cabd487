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
Exceptions raised by the core on bad input.

Every error names what is wrong (the field, row or file) and what is allowed, so
that a command-line tool or a node can show it to a user as one line.
"""


class PendulumError(ValueError):
    """Base class of the core's input errors."""


class ParameterError(PendulumError):
    """A physical or controller parameter is missing, unknown or out of range."""


class TableError(PendulumError):
    """A protocol table is malformed: the message names the row and field."""


class StateError(PendulumError):
    """A state (angle, angular velocity) is not a finite number."""
