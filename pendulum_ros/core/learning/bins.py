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

"""How the learner's bins change: split where asked or a check failed, retired below the floor."""

from __future__ import annotations

import math

from .trials import BinState

FLOOR_RESOLUTION = 0.01  # rad/s: a bin is split at the floor rounded up to this


def split_finished_bin(
    bins: list[BinState], state: BinState, verifies: bool, min_width: float
) -> None:
    """
    Split a finished bin where its strategy asks, or in two if its verification failed.

    ``verifies``: the strategy checks bin edges. Halves are not made narrower than
    ``min_width`` (rad/s). ``bins`` is changed in place.
    """
    if not state.done:
        return
    if state.split_at is not None:
        middle = state.split_at
    elif verifies and not state.verified and state.protocol is not None:
        if state.v_high - state.v_low < 2 * min_width - 1e-9:
            return
        middle = round(0.5 * (state.v_low + state.v_high), 6)
    else:
        return
    index = bins.index(state)
    bins[index:index + 1] = [BinState(state.v_low, middle), BinState(middle, state.v_high)]


def retire_below_floor(
    bins: list[BinState], state: BinState, floor: float, min_width: float
) -> bool:
    """
    Retire or split a bin that reaches down to ``floor`` (rad/s); tell whether it changed.

    A bin wholly below the floor rounded up to :data:`FLOOR_RESOLUTION` (or within
    ``min_width`` above it) is done and uncovered; a wider one is split there, in
    ``bins``, its slow part to be retired next.
    """
    split = round(math.ceil(floor / FLOOR_RESOLUTION - 1e-9) * FLOOR_RESOLUTION, 6)
    if split > state.v_high - min_width + 1e-9:
        state.done = True
        state.protocol = None
        state.uncatchable = True
        return True
    if split <= state.v_low:
        return False
    index = bins.index(state)
    bins[index:index + 1] = [BinState(state.v_low, split), BinState(split, state.v_high)]
    return True
