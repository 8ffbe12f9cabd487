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
Progress reports of long core computations: a callable the caller passes in.

Core never prints: the optimiser, the minimal set and the DP solver report
one-line progress messages to a :data:`Progress` callable (the CLI's prints
to stderr); :func:`silent` is the default that drops them.
"""

from __future__ import annotations

from typing import Callable

Progress = Callable[[str], None]  # takes one line of progress text


def silent(message: str) -> None:
    """Drop a progress message (the default of every core function that reports)."""
