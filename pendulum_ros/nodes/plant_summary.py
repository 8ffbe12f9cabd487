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

"""The plant node's closing figures: the ``PLANT_SUMMARY {json}`` line's content."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .plant import PlantNode


def plant_summary(node: PlantNode, started_wall: float | None, loop_figures: dict) -> dict:
    """
    Return the run's figures (the PLANT_SUMMARY line).

    ``started_wall``: time.monotonic() at tick 0 (None: no tick ran);
    ``loop_figures``: the clock mode's loop's counts.
    """
    wall = time.monotonic() - started_wall if started_wall else 0.0
    simulated = node.plant.t_ns * 1e-9
    result = {
        'mode': node.mode,
        'ticks': node.plant.tick,
        'simulated_s': simulated,
        'wall_s': wall,
        'speed_ratio': simulated / wall if wall > 0 else None,
        'samples': node.stats['samples'],
        'kicks': node.stats['kicks'],
        'stale': node.stats['stale'],
        **loop_figures,
        'final_state': {'theta': node.plant.theta % (2 * math.pi), 'omega': node.plant.omega},
        'final_theta_unwrapped': node.plant.theta,
        'origin_ns': node.origin_ns,
    }
    if node.timing is not None:
        result.update(node.timing.summary())
    return result
