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
What a viewer draws of the pendulum at one instant (no ROS, no plotting library).

One definition of the picture for the marker node (RViz, Foxglove) and the
animation: the pivot at the origin of the ``world`` frame, the pendulum swinging
in the vertical x-z plane (z up), the bob at

    x = l sin(theta),  z = -l cos(theta)   (m),

so theta = 0 hangs down and theta = pi is upright. The visible window
|theta - pi| <= w is an arc just outside the bob's circle, the sensor-denied rest
of the circle a shaded sector, the bob red while a feedforward burn is on, and a
caption names the phase:

* ``burn``: the feedforward command is non-zero;
* ``denied``: outside the visible window (no sensor sample exists);
* ``caught``: in view, inside the feedback region, after at least one excursion
  out of view (before the first excursion the pendulum is just ``in view``);
* ``in view``: otherwise.

The phase needs the history (an excursion happened), hence :class:`PhaseTracker`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from .dynamics import angle_from_upright
from .feedback import FeedbackRegion
from .params import PendulumParams

PHASES = ('in view', 'denied', 'burn', 'caught')
ARC_RADIUS = 1.15  # of the rod length: the window arc lies just outside the bob's circle
DENIED_RADIUS = 1.25  # of the rod length: the shaded sensor-denied sector's radius
ARC_POINTS = 33  # points of the window arc
DENIED_SEGMENTS = 48  # triangles of the denied sector
BOB_DIAMETER = 0.12  # of the rod length
ROD_WIDTH = 0.03  # of the rod length
TEXT_HEIGHT = 0.12  # of the rod length

# RGBA in [0, 1]: one colour per thing, shared by every viewer.
COLORS = {
    'rod': (0.25, 0.25, 0.25, 1.0),
    'pivot': (0.1, 0.1, 0.1, 1.0),
    'window': (0.13, 0.55, 0.13, 1.0),
    'denied': (0.5, 0.5, 0.5, 0.25),
    'bob': (0.12, 0.35, 0.75, 1.0),
    'bob burn': (0.85, 0.1, 0.1, 1.0),
    'text': (0.1, 0.1, 0.1, 1.0),
}


def bob_position(theta, length: float):
    """Return the bob's (x, z), m, of angle ``theta`` (rad) on a rod of ``length`` m."""
    return length * np.sin(theta), -length * np.cos(theta)


def window_angles(params: PendulumParams, points: int = ARC_POINTS) -> np.ndarray:
    """Return angles (rad) along the visible window, pi - w ... pi + w."""
    w = params.visible_half_width
    return np.linspace(math.pi - w, math.pi + w, points)


def denied_angles(params: PendulumParams, segments: int = DENIED_SEGMENTS) -> np.ndarray:
    """Return angles (rad) along the sensor-denied rest of the circle, pi + w ... 3 pi - w."""
    w = params.visible_half_width
    return np.linspace(math.pi + w, 3 * math.pi - w, segments + 1)


def phase_of(visible: bool, burning: bool, caught: bool) -> str:
    """Return the phase name of one instant (see the module docstring for the order)."""
    if burning:
        return 'burn'
    if not visible:
        return 'denied'
    return 'caught' if caught else 'in view'


class PhaseTracker:
    """
    Follow a run instant by instant and name its phase.

    ``update(theta, omega, burning)`` with the true state (rad, rad/s) and whether
    the feedforward burn is on returns one of :data:`PHASES`.
    """

    def __init__(self, params: PendulumParams, region: FeedbackRegion | None = None):
        self.params = params
        self.region = region or FeedbackRegion.for_params(params)
        self.excursions = 0
        self.visible = True

    def update(self, theta: float, omega: float, burning: bool) -> str:
        visible = abs(angle_from_upright(theta)) <= self.params.visible_half_width
        if self.visible and not visible:
            self.excursions += 1
        self.visible = visible
        caught = visible and self.excursions > 0 and bool(self.region.contains(theta, omega))
        return phase_of(visible, burning, caught)


def phases(
    theta: Sequence[float],
    omega: Sequence[float],
    burning: Sequence[bool],
    params: PendulumParams,
) -> list[str]:
    """Return the phase of every instant of a run (arrays of equal length, in time order)."""
    tracker = PhaseTracker(params)
    return [tracker.update(float(a), float(b), bool(c)) for a, b, c in zip(theta, omega, burning)]


@dataclass(frozen=True)
class Shape:
    """
    One thing to draw, in the world frame's x-z plane (m).

    ``kind``: ``line`` (a polyline through ``points``), ``triangles`` (each three
    ``points`` one filled triangle), ``sphere`` (centre ``points[0]``), or ``text``
    (at ``points[0]``). ``size``: line width, sphere diameter or text height (m).
    """

    name: str
    kind: str
    points: tuple[tuple[float, float], ...]
    color: tuple[float, float, float, float]
    size: float
    text: str = ''


def scene(
    t: float, theta: float, burning: bool, phase: str, params: PendulumParams
) -> list[Shape]:
    """
    Return what to draw at time ``t`` (s) with the pendulum at ``theta`` (rad).

    Always the same shapes in the same order (a viewer may key them by name):
    the denied sector, the window arc, the rod, the pivot, the bob, the caption.
    """
    if phase not in PHASES:
        raise ValueError(f'phase must be one of {", ".join(PHASES)}, got {phase!r}')
    length = params.length
    arc = window_angles(params)
    ax, az = bob_position(arc, ARC_RADIUS * length)
    sector = denied_angles(params)
    sx, sz = bob_position(sector, DENIED_RADIUS * length)
    triangles = []
    for k in range(len(sector) - 1):
        triangles += [
            (0.0, 0.0),
            (float(sx[k]), float(sz[k])),
            (float(sx[k + 1]), float(sz[k + 1])),
        ]
    bx, bz = bob_position(theta, length)
    bob = (float(bx), float(bz))
    caption = f't = {t:.2f} s  {phase}'
    return [
        Shape('denied', 'triangles', tuple(triangles), COLORS['denied'], 0.0),
        Shape(
            'window',
            'line',
            tuple(zip(ax.tolist(), az.tolist())),
            COLORS['window'],
            2 * ROD_WIDTH * length,
        ),
        Shape('rod', 'line', ((0.0, 0.0), bob), COLORS['rod'], ROD_WIDTH * length),
        Shape('pivot', 'sphere', ((0.0, 0.0),), COLORS['pivot'], 0.5 * BOB_DIAMETER * length),
        Shape(
            'bob',
            'sphere',
            (bob,),
            COLORS['bob burn'] if burning else COLORS['bob'],
            BOB_DIAMETER * length,
        ),
        Shape(
            'phase',
            'text',
            ((0.0, (DENIED_RADIUS + 0.25) * length),),
            COLORS['text'],
            TEXT_HEIGHT * length,
            caption,
        ),
    ]
