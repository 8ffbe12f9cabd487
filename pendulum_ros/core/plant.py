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
The plant's stepping, shared by the reference simulator and the plant node.

One control tick k (time t_k = k dt, integer ns) is, in this order:

1. :meth:`Plant.begin_tick` -- apply the velocity kicks due at t_k, let the
   sensor observe the state (a :class:`~pendulum_ros.core.sensing.Measurement`
   inside the visible window, ``None`` outside);
2. the controllers answer (in process, or over ROS);
3. :meth:`Plant.advance` -- one RK4 step with the saturated torque held over
   [t_k, t_k+1).

With an active :class:`~pendulum_ros.core.uncertainty.Uncertainty` the plant's
:class:`~pendulum_ros.core.world.UncertainWorld` sits in steps 1 and 3: the
samples delivered at t_k (noisy, possibly late, possibly none) are
:attr:`Plant.delivered`, oldest first, and :meth:`Plant.advance` applies the
actuator (delay, gain, noise), the disturbance and the true dynamics. With
none (the default) the plant runs exactly the code path it always ran.

Because the simulator and the node call exactly this, a lockstep run of the
graph integrates the same floating-point operations as the reference.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from .dynamics import rk4_step
from .errors import PendulumError
from .params import PendulumParams
from .sensing import check_state, Measurement, observe
from .uncertainty import Uncertainty
from .world import UncertainWorld


@dataclass(frozen=True)
class Kick:
    """
    A disturbance: a change of the angular velocity at a given time.

    At time ``t`` (s, rounded up to a control step) ``delta_omega`` (rad/s) is
    added to the angular velocity.
    """

    t: float
    delta_omega: float


def kick_tick(t: float, dt_ns: int) -> int:
    """Return the control tick at which a kick scheduled for ``t`` s is applied (rounded up)."""
    return int(math.ceil(t * 1e9 / dt_ns - 1e-9))


def kick_schedule(kicks: Sequence[Kick], dt_ns: int) -> dict[int, float]:
    """{tick: summed delta_omega (rad/s)}; kicks landing on one tick add up."""
    schedule: dict[int, float] = {}
    for kick in kicks:
        if not (math.isfinite(kick.t) and kick.t >= 0 and math.isfinite(kick.delta_omega)):
            raise PendulumError(
                f'kick {kick} must have a finite time >= 0 s and a finite rad/s change'
            )
        tick = kick_tick(kick.t, dt_ns)
        schedule[tick] = schedule.get(tick, 0.0) + kick.delta_omega
    return schedule


def steps_for(duration: float, params: PendulumParams) -> int:
    """Count the control ticks in ``duration`` s (the last partial one included)."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise PendulumError(f'duration must be a positive number of seconds, got {duration!r}')
    return int(math.ceil(duration / params.control_period - 1e-9))


class Plant:
    """The pendulum as the plant integrates it: state (theta unwrapped rad, rad/s) at tick k."""

    def __init__(
        self,
        params: PendulumParams,
        initial_state: tuple[float, float],
        kicks: Sequence[Kick] = (),
        uncertainty: Uncertainty | None = None,
        trial: tuple[int, ...] = (),
    ):
        """
        Start at ``initial_state`` (rad, rad/s) at tick 0.

        ``uncertainty`` (default: none) is how the world differs from
        ``params``; ``trial`` keys its random streams (``(i,)`` for trial i of
        a Monte Carlo run, ``()`` for a single run).
        """
        theta, omega = (float(v) if isinstance(v, (int, float)) else v for v in initial_state)
        check_state(theta, omega)
        self.params = params
        self.dt_ns = params.control_period_ns
        self.theta = theta
        self.omega = omega
        self.tick = 0
        self.kicks = kick_schedule(kicks, self.dt_ns)
        self.pending_kick = 0.0  # rad/s, run-time kicks waiting for the next tick
        active = uncertainty is not None and uncertainty.active
        self.world = UncertainWorld(params, uncertainty, trial) if active else None
        self.delivered: list[Measurement] = []  # samples delivered at this tick, oldest first

    @property
    def t_ns(self) -> int:
        return self.tick * self.dt_ns

    def kick_now(self, delta_omega: float) -> None:
        """Kick the pendulum by ``delta_omega`` rad/s at the start of the next tick."""
        if not math.isfinite(delta_omega):
            raise PendulumError(f'kick must be a finite rad/s change, got {delta_omega!r}')
        self.pending_kick += delta_omega

    def begin_tick(self) -> tuple[float, Measurement | None]:
        """
        Apply the kicks due now; return (kick applied rad/s, the newest sample delivered).

        Without uncertainty the sample is the state at t_k (None out of view).
        With it, every sample due by t_k is in :attr:`delivered` (oldest
        first, each stamped with the instant it describes) and the newest is
        returned (None when nothing arrives).
        """
        kick = self.kicks.pop(self.tick, 0.0) + self.pending_kick
        self.pending_kick = 0.0
        if kick:
            self.omega += kick
        if self.world is None:
            measurement = observe(self.t_ns, self.theta, self.omega, self.params)
            self.delivered = [] if measurement is None else [measurement]
            return kick, measurement
        self.delivered = self.world.sense(self.tick, self.t_ns, self.theta, self.omega)
        return kick, (self.delivered[-1] if self.delivered else None)

    def advance(self, torque: float) -> None:
        """Integrate one control period with ``torque`` (N m, the saturated command) held."""
        if self.world is None:
            theta, omega = rk4_step(self.theta, self.omega, torque, self.params)
        else:
            applied = self.world.applied_torque(self.tick, torque, self.theta)
            theta, omega = self.world.step(self.theta, self.omega, applied)
        self.theta, self.omega = float(theta), float(omega)
        self.tick += 1
