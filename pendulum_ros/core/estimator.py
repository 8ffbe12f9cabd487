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
The passage estimator: every visible sample, the model between them.

An extended Kalman filter on (theta, theta') over one visible passage. Between
two samples (by their stamps, so a late, jittered or lost sample changes only
what is known, never when) the state and its covariance P are carried by the
very RK4 step the plant integrates, with its tangent-linear map F and an
optional rate random walk (``process_noise`` q, (rad/s)^2/s)::

    x <- rk4(x, u),   P <- F P F^T + q [[dt^3/3, dt^2/2], [dt^2/2, dt]]

with u the torque the controllers held since the previous sample: the feedback
command (the feedback law on the state the feedback controller used: its raw
sample, or this estimate when the feedback is filtered) plus the burn of the
firing in force, saturated. So the same filter serves the coasting passage, the
stretch under feedback and the swing out of view: the estimate is carried
across it and the return into view starts from the prediction, not from one
noisy sample. A sample updates x and P with the sensor's believed noise,
sigma_theta and sigma_omega times 1 + growth |theta - pi|. A passage starts
afresh (x = the sample, P = its noise) at the first sample, after a gap of more
than ``reset_gap`` s (default 10 s: never in a run of ours) and when a sample is
further from the prediction than ``gate`` (normalised innovation squared: a
kick the model did not know). With ``bias_gate`` > 0 (sigmas) it also starts afresh
when the angle or rate innovations of ``BIAS_WINDOW`` samples in a row, each over its
predicted sigma, sum to more than ``bias_gate`` sqrt(BIAS_WINDOW): a torque the filter
is not told of (a learner pumping in view) leans every innovation the same way while
P, with no process noise, shrinks until no single sample is gated (the mean test of
filter consistency). A sensor believed noiseless makes the estimate
the sample itself: the paper's last-sample rule is this filter's zero-noise
limit, and with zero noise both give bit for bit the same firings.

:func:`crossing_ahead` carries an estimate forward, coasting, to the window
edge: the boundary speed |theta'_0| at the edge (the tables' speed; the
paper's rule takes the last sample's, up to |theta''| dt ~ 0.01 rad/s off), the
crossing time, and their sigmas from P. :func:`energy_speed` is the boundary
speed from energy conservation with its sigma, without stepping (what firing on
certainty checks every sample).

With ``feedback_predict`` (latency compensation) the feedback acts not on the
state at the sample's stamp but on that state carried to the tick it is acted
at, by the same step with the torques the plant held meanwhile (the feedback's
own commands by when they acted, and the burn in force); the model between
samples holds those torques too. Either estimator: under the last-sample rule
the carried state is the sample's.

The scalar functions (here and in :mod:`~pendulum_ros.core.estimator_steps`)
take and return plain floats: the compiled trial kernel
(:mod:`pendulum_ros.core.passage_kernel`) compiles these very functions.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

from .errors import ParameterError
from .estimator_steps import (
    innovation_scores,
    kalman_update,
    measurement_variances,
    model_step,
    tangent_step,
)
from .feedback import CommandHistory, FeedbackController, FeedbackRegion
from .params import PendulumParams
from .sensing import Measurement

ESTIMATORS = ('last_sample', 'passage')
SETTING_RANGES = {  # allowed [low, high] of each number of EstimatorSettings
    'noise_angle': (0.0, 1.0), 'noise_rate': (0.0, 10.0), 'noise_growth': (0.0, 100.0),
    'process_noise': (0.0, 1e3), 'margin': (0.0, 10.0), 'certainty': (0.0, 10.0),
    'reset_gap': (1e-3, 10.0), 'gate': (1.0, 1e6), 'bias_gate': (0.0, 100.0),
}  # fmt: skip
LOOKAHEAD_STEPS = 60  # control periods searched ahead for the edge by a margin firing
CERTAINTY_STEPS = 2000  # control periods searched ahead for the edge by a certain firing
#: Samples whose innovation scores the bias test sums (``EstimatorSettings.bias_gate``).
BIAS_WINDOW = 50


@dataclass(frozen=True)
class EstimatorSettings:
    """
    Which estimate the controllers decide on, and what the estimator believes.

    ``estimator``: ``last_sample`` (the paper's rule, the default) or
    ``passage`` (this module's filter). The noise fields are the sensor's
    believed sigmas (rad, rad/s, 1/rad); ``process_noise`` (rad^2/s^3) the rate
    random walk; ``margin`` (sigmas) fires a sample whose predicted next angle
    is within ``margin`` sigma of the edge (the true last sample is not missed);
    ``feedback_filter`` gives the feedback controller the estimate instead of
    the raw sample; ``certainty`` (rad/s, 0: off) fires once on the first
    sample whose boundary-speed sigma is at most this, keeping it for the
    passage; ``reset_gap`` (s), ``gate`` (1) and ``bias_gate`` (sigmas of a
    ``BIAS_WINDOW`` sum of innovation scores, 0: off) start a new passage.
    ``feedback_predict`` (latency compensation, either estimator) carries the state
    the feedback acts on from its stamp to the tick it is acted at, with the model
    and the torques held since (:class:`~pendulum_ros.core.feedback.CommandHistory`).
    """

    estimator: str = 'last_sample'
    noise_angle: float = 0.0  # rad
    noise_rate: float = 0.0  # rad/s
    noise_growth: float = 0.0  # 1/rad
    process_noise: float = 0.0  # rad^2/s^3
    margin: float = 3.0  # sigmas
    feedback_filter: bool = False
    certainty: float = 0.0  # rad/s, 0 = off
    reset_gap: float = 10.0  # s
    gate: float = 50.0  # normalised innovation squared
    feedback_predict: bool = False
    bias_gate: float = 0.0  # sigmas of a BIAS_WINDOW sum of innovation scores, 0 = off

    def __post_init__(self) -> None:
        if self.estimator not in ESTIMATORS:
            raise ParameterError(
                f'estimator must be one of {", ".join(ESTIMATORS)}, got {self.estimator!r}'
            )
        for name in ('feedback_filter', 'feedback_predict'):
            value = getattr(self, name)
            if not isinstance(value, bool):
                raise ParameterError(
                    f"estimator setting '{name}' must be true or false, got {value!r}"
                )
        for name, (low, high) in SETTING_RANGES.items():
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and low <= value <= high):
                raise ParameterError(
                    f"estimator setting '{name}' = {value!r} must be in [{low:g}, {high:g}]"
                )

    @property
    def passage(self) -> bool:
        """Tell whether the controllers decide on the passage estimate."""
        return self.estimator == 'passage'

    @classmethod
    def believing(cls, uncertainty, **changes) -> 'EstimatorSettings':
        """Return settings whose believed sensor noise is ``uncertainty``'s (its datasheet)."""
        values = {
            'noise_angle': uncertainty.sensor_noise_angle,
            'noise_rate': uncertainty.sensor_noise_rate,
            'noise_growth': uncertainty.sensor_noise_growth,
        }
        values.update(changes)
        return cls(**values)


@dataclass(frozen=True)
class Estimate:
    """The state at stamp ``t_ns`` (rad, rad/s) and its covariance (rad^2, rad^2/s, rad^2/s^2)."""

    t_ns: int
    theta: float
    omega: float
    p00: float
    p01: float
    p11: float
    samples: int  # samples of this passage so far

    @property
    def state(self) -> tuple[float, float, float, float, float]:
        """Return (theta, omega, p00, p01, p11), the scalar functions' first arguments."""
        return self.theta, self.omega, self.p00, self.p01, self.p11


@dataclass(frozen=True)
class Crossing:
    """Where an estimate meets the window edge, coasting: speed (rad/s), time (ns), sigmas."""

    boundary_speed: float  # rad/s, signed: the speed at the edge (the table's |theta'_0|)
    crossing_time_ns: int
    sigma_speed: float  # rad/s
    sigma_time: float  # s


def energy_speed(theta, omega, p00, p01, p11, a, window):
    """
    Return (boundary speed rad/s, its sigma) from energy: v^2 = omega^2 + 2 a (cos th - cos th_b).

    th_b is the edge the state moves toward (pi + sign(omega) window); v is 0
    when the energy does not reach it.
    """
    edge = math.pi + math.copysign(window, omega)
    square = omega * omega + 2.0 * a * (math.cos(theta) - math.cos(edge))
    if square <= 0.0:
        return 0.0, math.inf
    speed = math.sqrt(square)
    g0 = -a * math.sin(theta) / speed
    g1 = omega / speed
    variance = g0 * g0 * p00 + 2.0 * g0 * g1 * p01 + g1 * g1 * p11
    return speed, math.sqrt(max(variance, 0.0))


def crossing_ahead(theta, omega, p00, p01, p11, a, inertia, dt, q, window, steps):
    """
    Coast an estimate up to ``steps`` RK4 steps to the window edge.

    Returns (found, steps before the crossing j, fraction s in [0, dt] s (< 0
    for an estimate already past the edge), the
    signed speed at the edge rad/s, sigma of the crossing time s, sigma of that
    speed rad/s). The crossing within step j solves the quadratic of
    :func:`~pendulum_ros.core.sensing.predicted_exit_time_ns` (the same
    arithmetic), so that j = 0 is that function's answer.
    """
    for j in range(steps):
        nxt = tangent_step(theta, omega, p00, p01, p11, 0.0, a, inertia, dt, q)
        if abs(nxt[0] % (2.0 * math.pi) - math.pi) > window:
            offset = theta % (2.0 * math.pi) - math.pi
            distance = math.copysign(window, omega) - offset
            alpha = a * math.sin(theta) + 0.0 / inertia
            discriminant = omega * omega + 2.0 * alpha * distance
            if omega == 0.0 or discriminant < 0.0:
                s = dt
            else:
                s = 2.0 * distance / (omega + math.copysign(math.sqrt(discriminant), omega))
            # An estimate already past the edge crossed it before its stamp: s < 0.
            s = min(max(s, -dt * steps), dt)
            speed = omega + alpha * s
            ratio = alpha / speed if speed != 0.0 else 0.0
            sigma_time = math.sqrt(max(p00, 0.0)) / max(abs(speed), 1e-9)
            variance = p11 - 2.0 * ratio * p01 + ratio * ratio * p00
            return True, j, s, speed, sigma_time, math.sqrt(max(variance, 0.0))
        theta, omega, p00, p01, p11 = nxt
    return False, steps, 0.0, omega, math.inf, math.inf


class PassageEstimator:
    """
    The filter of the module docstring, sample by sample (stamps in integer ns).

    :meth:`update` takes each sample in delivery order and returns the
    :class:`Estimate` at its stamp. ``feedback`` is the feedback controller
    whose command the model holds between samples.
    """

    def __init__(
        self,
        params: PendulumParams,
        settings: EstimatorSettings,
        region: FeedbackRegion | None = None,
    ):
        self.params = params
        self.settings = settings
        self.feedback = FeedbackController(params, region)
        # The last-sample rule (an estimate is its sample) also under ``feedback_predict``.
        self.exact = not settings.passage or settings.noise_angle == settings.noise_rate == 0.0
        self.gap_ns = int(round(settings.reset_gap * 1e9))
        q = settings.process_noise  # the model's constants as tangent_step takes them
        self.model = (params.gravity_over_length, params.inertia, params.control_period, q)
        self.estimate: Estimate | None = None
        self.held_torque = 0.0  # N m, the feedback command since the last sample
        self.history = CommandHistory() if settings.feedback_predict else None
        self.acted = None  # (theta, omega): the state the feedback acts on (carried to now)
        self.started = False  # the last update began a new passage
        self.bias = (0.0, 0.0, 0)  # innovation scores summed (angle, rate) and their count

    def update(self, sample: Measurement, burn=None, now_ns: int | None = None) -> Estimate:
        """
        Take one sample, acted on at ``now_ns`` (default: its stamp); return the estimate.

        The estimate is the state at the sample's stamp.

        ``burn`` is the feedforward burn in force since the previous sample
        (a :class:`~pendulum_ros.core.controller.Firing`, or the feedback node's
        :class:`~pendulum_ros.core.feedforward_view.Burn` with the same
        ``burn_start_ns``, ``burn_end_ns`` and ``torque``; None: none); its burn is
        part of the torque the model holds across the gap.
        """
        s, p = self.settings, self.params
        history = self.history
        dt_ns = p.control_period_ns
        previous = self.estimate
        noise = (s.noise_angle, s.noise_rate, s.noise_growth)
        fresh = (
            self.exact
            or previous is None
            or sample.t_ns <= previous.t_ns
            or sample.t_ns - previous.t_ns > self.gap_ns
        )
        if not fresh:
            steps = (sample.t_ns - previous.t_ns) // dt_ns
            held = [self.held_torque] * steps
            if history is not None:  # what the plant held: the commands by when they acted
                held = history.torques(previous.t_ns, steps, dt_ns)
            theta, omega, p00, p01, p11 = self._carry(previous.state, previous.t_ns, held, burn)
            # The noise's growth at the prediction (at the sample's own angle the weights
            # would follow the noise: a bias toward upright).
            r_theta, r_omega = measurement_variances(theta % (2.0 * math.pi) - math.pi, *noise)
            state = kalman_update(
                theta, omega, p00, p01, p11, sample.theta, sample.omega, r_theta, r_omega, s.gate
            )
            fresh = state[2] < 0.0
            if not fresh and s.bias_gate > 0.0:
                fresh = self._biased(
                    innovation_scores(
                        theta, omega, p00, p11, sample.theta, sample.omega, r_theta, r_omega
                    )
                )
        if fresh:
            r_theta, r_omega = measurement_variances(sample.theta - math.pi, *noise)
            state = (sample.theta, sample.omega, r_theta, 0.0, r_omega)
            self.bias = (0.0, 0.0, 0)
        count = 1 if fresh else previous.samples + 1
        self.started = fresh
        self.estimate = Estimate(sample.t_ns, *state, count)
        used = self.estimate if s.feedback_filter else sample
        self.acted = (used.theta, used.omega)
        if history is not None:
            now_ns = max(sample.t_ns, sample.t_ns if now_ns is None else now_ns)
            held = history.torques(sample.t_ns, (now_ns - sample.t_ns) // dt_ns, dt_ns)
            self.acted = self._carry(self.acted, sample.t_ns, held, burn, model_step)
        self.held_torque = self.feedback.command(*self.acted)
        if history is not None:
            history.hold(now_ns, self.held_torque)
        return self.estimate

    def hold(self, torque: float) -> None:
        """
        Hold ``torque`` (N m) from the last sample to the next, instead of the feedback's.

        For a caller told what the plant really holds (the learner's trial meter: the
        feedback and the learner's pump, saturated); the burn of the firing in force is
        still added on top. Not with ``feedback_predict`` (whose history is the feedback's).
        """
        self.held_torque = torque

    def _biased(self, scores: tuple[float, float]) -> bool:
        """Add a sample's innovation scores; tell whether a full window leans too far."""
        angle, rate, count = self.bias
        angle, rate, count = angle + scores[0], rate + scores[1], count + 1
        if count < BIAS_WINDOW:
            self.bias = (angle, rate, count)
            return False
        self.bias = (0.0, 0.0, 0)
        return max(abs(angle), abs(rate)) > self.settings.bias_gate * math.sqrt(BIAS_WINDOW)

    def _carry(self, state, t_ns: int, held: list[float], burn, step=tangent_step) -> tuple:
        """
        Carry (theta, omega, P) from ``t_ns`` a period per ``held`` torque (plus ``burn``'s).

        ``step`` :func:`~.estimator_steps.model_step`: (theta, omega) alone, the same bits.
        """
        p = self.params
        constants = self.model if step is tangent_step else self.model[:3]
        for torque in held:
            if burn is not None and burn.burn_start_ns <= t_ns < burn.burn_end_ns:
                torque = torque + burn.torque
            torque = min(max(torque, -p.max_torque), p.max_torque)
            state = step(*state, torque, *constants)
            t_ns += p.control_period_ns
        return state

    def feedback_state(self, sample: Measurement) -> tuple[float, float]:
        """Return the (theta, omega) the feedback controller acts on for ``sample``."""
        if (self.settings.feedback_filter or self.history is not None) and self.acted is not None:
            return self.acted
        return sample.theta, sample.omega

    def near_edge(self) -> bool:
        """Tell whether the estimate's next step may leave the window (within the margin)."""
        e, p = self.estimate, self.params
        theta, _, p00, _, _ = tangent_step(*e.state, 0.0, *self.model)
        offset = abs(theta % (2.0 * math.pi) - math.pi)
        return offset > p.visible_half_width - self.settings.margin * math.sqrt(max(p00, 0.0))

    def certain(self) -> bool:
        """Tell whether the estimate moves outward with boundary-speed sigma <= certainty."""
        e, p = self.estimate, self.params
        _, sigma = energy_speed(*e.state, p.gravity_over_length, p.visible_half_width)
        outward = (e.theta % (2.0 * math.pi) - math.pi) * e.omega > 0.0
        return outward and sigma <= self.settings.certainty

    def crossing(self, steps: int = CERTAINTY_STEPS) -> Crossing | None:
        """Return where the current estimate meets the edge, coasting; None if not in ``steps``."""
        e, p = self.estimate, self.params
        if e is None:
            return None
        found, j, s, speed, sigma_time, sigma_speed = crossing_ahead(
            *e.state, *self.model, p.visible_half_width, steps
        )
        if not found:
            return None
        crossing_ns = e.t_ns + j * p.control_period_ns + int(round(s * 1e9))
        return Crossing(speed, crossing_ns, sigma_speed, sigma_time)
