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
Saturated state feedback near upright and its feedback region.

Control law (paper, section II-A), x = (theta - pi, theta')::

    u = sat(-k1 x1 - k2 x2),   |u| <= u_max

applied only inside the feedback region, zero outside it (Algorithm 1). The
feedback region is the paper's Fig. 3c parallelogram inside the visible window,
vertices (pi - w, 0), (pi - w, h), (pi + w, 0), (pi + w, -h) in (rad, rad/s)
with w = 0.3 rad and h = 1.88 rad/s::

    |x1| <= w   and   |x2 + (h / 2w) x1| <= h / 2

Its slanted edges have slope -h/2w = -3.13 1/s, close to the homoclinic
orbit's -sqrt(-g/l) = -3.16 1/s at upright. :func:`measure_basin` checks on a
grid which states the saturated law really brings upright (docs/feedback.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .dynamics import angle_from_upright, rk4_step, saturate
from .params import PendulumParams
from .sensing import is_visible


@dataclass(frozen=True)
class FeedbackRegion:
    """
    The paper's parallelogram feedback region (Fig. 3c).

    ``half_width`` (rad) is its extent in theta - pi, ``edge_speed`` (rad/s)
    the height h of its vertical edges at theta = pi -+ half_width.
    """

    half_width: float = 0.3  # rad
    edge_speed: float = 1.88  # rad/s

    @classmethod
    def for_params(cls, params: PendulumParams, edge_speed: float = 1.88) -> 'FeedbackRegion':
        return cls(half_width=params.visible_half_width, edge_speed=edge_speed)

    @property
    def slope(self) -> float:
        """Slope of the slanted edges in the (theta, theta') plane, 1/s."""
        return -self.edge_speed / (2.0 * self.half_width)

    def contains(self, theta, omega):
        """Tell where (theta, omega) lies in the region (vectorised; edges included)."""
        offset = angle_from_upright(theta)
        inside_window = np.abs(offset) <= self.half_width
        inside_band = np.abs(omega - self.slope * offset) <= 0.5 * self.edge_speed
        return inside_window & inside_band

    def vertices(self) -> np.ndarray:
        """Return the four corners as (theta, theta') rows, rad and rad/s, counter-clockwise."""
        w, h = self.half_width, self.edge_speed
        return np.array([[np.pi - w, 0.0], [np.pi + w, -h], [np.pi + w, 0.0], [np.pi - w, h]])


def feedback_law(theta, omega, params: PendulumParams):
    """Saturated u = -k1 (theta - pi) - k2 theta', N m, everywhere (no gating)."""
    k1, k2 = params.feedback_gain
    return saturate(-k1 * angle_from_upright(theta) - k2 * omega, params)


class FeedbackController:
    """
    The feedback half of Algorithm 1: saturated -Kx in the region, zero outside.

    Stateless apart from its configuration; the feedback node calls
    :meth:`command` on every sample, and so does the reference simulator.
    """

    def __init__(self, params: PendulumParams, region: FeedbackRegion | None = None):
        self.params = params
        self.region = region or FeedbackRegion.for_params(params)

    def in_region(self, theta: float, omega: float) -> bool:
        return bool(self.region.contains(theta, omega))

    def command(self, theta: float, omega: float) -> float:
        """Torque (N m) for a measured state: -Kx saturated inside the region, else 0."""
        if not self.in_region(theta, omega):
            return 0.0
        return float(feedback_law(theta, omega, self.params))


class CommandHistory:
    """
    The torques a controller commanded, by the instant the plant holds each from (ns).

    What carries a late sample (sensor latency) to the tick it is acted at: the
    plant held, since the sample's stamp, what was commanded then, not what is
    commanded now. Before the first command the torque is 0.
    """

    def __init__(self):
        self.entries: list[tuple[int, float]] = [(-(2**62), 0.0)]  # (t_ns, N m), in time order

    def hold(self, t_ns: int, torque: float) -> None:
        """Record ``torque`` held from ``t_ns`` on (a later one at the same tick replaces it)."""
        while len(self.entries) > 1 and self.entries[-1][0] >= t_ns:
            self.entries.pop()
        self.entries.append((t_ns, torque))

    def torques(self, t_ns: int, steps: int, period_ns: int) -> list[float]:
        """Return the torque (N m) held at each of ``steps`` periods from ``t_ns`` on (prunes)."""
        entries = self.entries
        while len(entries) > 1 and entries[1][0] <= t_ns:
            entries.pop(0)
        held = []
        i = 0
        for j in range(steps):
            while i + 1 < len(entries) and entries[i + 1][0] <= t_ns + j * period_ns:
                i += 1
            held.append(entries[i][1])
        return held


@dataclass(frozen=True)
class BasinMeasurement:
    """
    Result of :func:`measure_basin` on a grid of (theta - pi, theta').

    ``captured[i, j]`` is True when the state (pi + offsets[i], rates[j]) is
    brought within the tolerance of upright without leaving the visible window.
    """

    offsets: np.ndarray  # rad, theta - pi
    rates: np.ndarray  # rad/s
    captured: np.ndarray  # bool, shape (len(offsets), len(rates))


def measure_basin(
    params: PendulumParams,
    offsets: np.ndarray | None = None,
    rates: np.ndarray | None = None,
    horizon: float = 6.0,
    angle_tolerance: float = 1e-3,
    rate_tolerance: float = 1e-2,
) -> BasinMeasurement:
    """
    Measure which in-window states the saturated feedback brings upright.

    Every grid state is simulated at once (batch RK4, ``params.control_period``
    steps) under the saturated law for ``horizon`` s. A state counts as
    captured if it never leaves the visible window (outside it there is no
    measurement to feed back) and ends within ``angle_tolerance`` rad and
    ``rate_tolerance`` rad/s of upright.

    Parameters
    ----------
    params : PendulumParams
        The model; its feedback gains and visible window are the ones measured.
    offsets : ndarray, optional
        Grid of theta - pi, rad; default 61 points across the window.
    rates : ndarray, optional
        Grid of theta', rad/s; default 121 points over [-4, 4].
    horizon : float
        Simulated time per state, s.
    angle_tolerance, rate_tolerance : float
        How close to upright (rad, rad/s) a captured state ends.

    """
    if offsets is None:
        offsets = np.linspace(-params.visible_half_width, params.visible_half_width, 61)
    if rates is None:
        rates = np.linspace(-4.0, 4.0, 121)
    offsets = np.asarray(offsets, dtype=float)
    rates = np.asarray(rates, dtype=float)
    grid_offset, grid_rate = np.meshgrid(offsets, rates, indexing='ij')
    theta = np.pi + grid_offset
    omega = grid_rate.copy()
    stayed_visible = np.ones(theta.shape, dtype=bool)
    for _ in range(int(round(horizon / params.control_period))):
        theta, omega = rk4_step(theta, omega, feedback_law(theta, omega, params), params)
        stayed_visible &= is_visible(theta, params)
    settled = (np.abs(angle_from_upright(theta)) <= angle_tolerance) & (
        np.abs(omega) <= rate_tolerance
    )
    return BasinMeasurement(offsets, rates, stayed_visible & settled)
