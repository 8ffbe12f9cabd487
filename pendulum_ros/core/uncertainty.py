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
The uncertain world: what the plant does that the controllers' model does not say.

:class:`~pendulum_ros.core.params.PendulumParams` is what the controllers, the
optimiser and the trigger *believe*; :class:`Uncertainty` is how the world
differs from it. Every field is off by default, and with every field off the
plant runs today's exact code path (bit for bit the same runs).

| field                            | unit      | default | allowed      |
|----------------------------------|-----------|---------|--------------|
| ``seed``                         |           | 0       | [0, 2^31-1]  |
| ``sensor_noise_angle``           | rad       | 0       | [0, 1]       |
| ``sensor_noise_rate``            | rad/s     | 0       | [0, 10]      |
| ``sensor_noise_growth``          | 1/rad     | 0       | [0, 100]     |
| ``sensor_latency``               | s         | 0       | [0, 1]       |
| ``sensor_jitter``                | s         | 0       | [0, 1]       |
| ``sensor_dropout``               | 1         | 0       | [0, 1]       |
| ``actuator_delay``               | s         | 0       | [0, 1]       |
| ``actuator_gain``                | 1         | 1       | [0, 10]      |
| ``torque_noise``                 | N m       | 0       | [0, 100]     |
| ``disturbance_torque``           | N m       | 0       | [0, 100]     |
| ``disturbance_correlation_time`` | s         | 0.1     | [0.001, 100] |
| ``mass_ratio``                   | 1         | 1       | [0.1, 10]    |
| ``length_ratio``                 | 1         | 1       | [0.1, 10]    |
| ``gravity_ratio``                | 1         | 1       | [0.1, 10]    |
| ``friction``                     | N m s/rad | 0       | [0, 10]      |

Meanings (:data:`UNCERTAINTY_SPECS` has them word for word): Gaussian sensor
noise sigmas on theta and theta', both multiplied by 1 + growth |theta - pi|;
a sample is delivered ``sensor_latency`` + jitter (uniform in [0,
``sensor_jitter``], order kept) after the instant it describes, stamped with
that instant, or lost with probability ``sensor_dropout``; commands act
``actuator_delay`` later (rounded up to whole control periods), scaled by
``actuator_gain``, plus Gaussian ``torque_noise`` every tick; the plant's true
m, l, g are the model's times the ratios, and it has viscous ``friction``.

The disturbance is band-limited: first-order filtered white noise (an
Ornstein-Uhlenbeck process sampled each tick), d_0 = sigma z_0 and
d_k = a d_(k-1) + sigma sqrt(1 - a^2) z_k with a = exp(-dt / T), so its
stationary standard deviation is sigma and its power falls off above 1/(2 pi T)
Hz. It evolves every tick and acts only while the pendulum is outside the
visible window (the paper's "exogenous disturbances outside of the visible
region").

Random numbers: one seed, one independent stream per effect
(:data:`STREAMS`), each a PCG64 generator from ``SeedSequence(seed,
spawn_key=trial + (index,))`` -- exactly the children ``spawn`` would give -- and
each drawn once per control tick, in blocks of :data:`BLOCK_TICKS`. So enabling
one effect never changes another's numbers, trial ``i`` of a Monte Carlo run
(``trial = (i,)``) is reproducible alone, and a plant node can draw the same
numbers in the same tick order.

The world topic's text (``/pendulum/world``, what the plant announces and a
recording carries): :func:`uncertainty_to_yaml` writes a YAML mapping of the
seed and every field that differs from its default (so ``{seed: 0}`` is the
world with nothing on; ``disturbance_correlation_time`` appears when it is not
0.1 s); :func:`uncertainty_from_yaml` reads it back, missing fields at their
defaults, unknown fields refused. Floats are written exactly (repr), so the
round trip is bit for bit.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import math
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from .errors import ParameterError
from .params import (
    checked_number,
    dataclass_from_mapping,
    ParameterSpec,
    read_parameter_document,
)
from .yaml_files import load_yaml_text, YamlError

MAX_SEED = 2**31 - 1

#: Unit, description and range of every field of :class:`Uncertainty`.
UNCERTAINTY_SPECS: dict[str, ParameterSpec] = {
    'seed': ParameterSpec('', 'seed of every random stream of the uncertain world', 0, MAX_SEED),
    'sensor_noise_angle': ParameterSpec('rad', 'sigma of Gaussian noise on measured theta', 0, 1),
    'sensor_noise_rate': ParameterSpec(
        'rad/s', "sigma of Gaussian noise on measured theta'", 0, 10
    ),
    'sensor_noise_growth': ParameterSpec(
        '1/rad', 'noise sigmas are multiplied by 1 + growth * |theta - pi|', 0, 100
    ),
    'sensor_latency': ParameterSpec(
        's', 'a sample is delivered this long after the instant it describes', 0, 1
    ),
    'sensor_jitter': ParameterSpec(
        's', 'random extra delivery delay, uniform in [0, jitter], order kept', 0, 1
    ),
    'sensor_dropout': ParameterSpec('', 'probability that a sensor sample is lost', 0, 1),
    'actuator_delay': ParameterSpec(
        's', 'a command acts this much later (rounded up to whole control periods)', 0, 1
    ),
    'actuator_gain': ParameterSpec('', 'true torque delivered per N m commanded', 0, 10),
    'torque_noise': ParameterSpec(
        'N m', 'sigma of Gaussian torque added every control tick', 0, 100
    ),
    'disturbance_torque': ParameterSpec(
        'N m', 'sigma of the band-limited random torque acting outside the visible window', 0, 100
    ),
    'disturbance_correlation_time': ParameterSpec(
        's', 'correlation time T of the disturbance (first-order filtered noise)', 1e-3, 100
    ),
    'mass_ratio': ParameterSpec('', "the plant's true mass over the model's", 0.1, 10),
    'length_ratio': ParameterSpec('', "the plant's true length over the model's", 0.1, 10),
    'gravity_ratio': ParameterSpec('', "the plant's true gravity over the model's", 0.1, 10),
    'friction': ParameterSpec('N m s/rad', "viscous friction: torque -friction * theta'", 0, 10),
}

#: The random streams, one per effect, in spawn-key order (never reorder: it would
#: change every seeded run). Each is drawn once per tick whether or not it is used.
STREAMS = (
    'sensor_noise_angle',  # standard normal
    'sensor_noise_rate',  # standard normal
    'sensor_jitter',  # uniform [0, 1)
    'sensor_dropout',  # uniform [0, 1)
    'torque_noise',  # standard normal
    'disturbance',  # standard normal
)
UNIFORM_STREAMS = ('sensor_jitter', 'sensor_dropout')
BLOCK_TICKS = 1024


@dataclass(frozen=True)
class Uncertainty:
    """
    How the plant differs from the model (SI units); every field off by default.

    See the module table. Construction validates every field and raises
    :class:`ParameterError` naming the field and its allowed range.
    """

    seed: int = 0
    sensor_noise_angle: float = 0.0  # rad
    sensor_noise_rate: float = 0.0  # rad/s
    sensor_noise_growth: float = 0.0  # 1/rad
    sensor_latency: float = 0.0  # s
    sensor_jitter: float = 0.0  # s
    sensor_dropout: float = 0.0  # probability
    actuator_delay: float = 0.0  # s
    actuator_gain: float = 1.0  # N m per N m
    torque_noise: float = 0.0  # N m
    disturbance_torque: float = 0.0  # N m
    disturbance_correlation_time: float = 0.1  # s
    mass_ratio: float = 1.0
    length_ratio: float = 1.0
    gravity_ratio: float = 1.0
    friction: float = 0.0  # N m s/rad

    def __post_init__(self) -> None:
        for field in fields(self):
            value = checked_number(field.name, getattr(self, field.name), UNCERTAINTY_SPECS)
            if field.name == 'seed':
                if value != int(value):
                    raise ParameterError(f"parameter 'seed' = {value!r} must be a whole number")
                value = int(value)
            object.__setattr__(self, field.name, value)

    def enabled(self) -> dict[str, float]:
        """Return the fields that differ from the default (the seed excluded)."""
        default = Uncertainty()
        return {
            name: value
            for name, value in asdict(self).items()
            if name not in ('seed', 'disturbance_correlation_time')
            and value != getattr(default, name)
        }

    @property
    def active(self) -> bool:
        """Tell whether the world differs from the model at all."""
        return bool(self.enabled())

    @property
    def true_physics(self) -> bool:
        """Tell whether the plant's dynamics differ from the model's (mismatch or friction)."""
        return (self.mass_ratio, self.length_ratio, self.gravity_ratio, self.friction) != (
            1.0,
            1.0,
            1.0,
            0.0,
        )

    def stream_on(self, stream: str) -> bool:
        """Tell whether the random stream ``stream`` (one of :data:`STREAMS`) is used."""
        return {
            'sensor_noise_angle': self.sensor_noise_angle > 0.0,
            'sensor_noise_rate': self.sensor_noise_rate > 0.0,
            'sensor_jitter': self.sensor_jitter > 0.0,
            'sensor_dropout': self.sensor_dropout > 0.0,
            'torque_noise': self.torque_noise > 0.0,
            'disturbance': self.disturbance_torque > 0.0,
        }[stream]

    def replace(self, **changes: Any) -> 'Uncertainty':
        """Return a copy with some fields changed (validated like any construction)."""
        return uncertainty_from_mapping({**asdict(self), **changes})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    def describe(self) -> str:
        """One line: the effects that are on, with units, and the seed; or 'none'."""
        on = self.enabled()
        if not on:
            return 'none'
        parts = [
            f'{name} = {value:g} {UNCERTAINTY_SPECS[name].unit}'.rstrip()
            for name, value in on.items()
        ]
        if self.disturbance_torque > 0.0:
            parts.append(f'disturbance_correlation_time = {self.disturbance_correlation_time:g} s')
        return ', '.join(parts) + f' (seed {self.seed})'


def uncertainty_from_mapping(
    values: Mapping[str, Any], source: str = 'uncertainty'
) -> Uncertainty:
    """Build :class:`Uncertainty` from a mapping, refusing unknown keys (defaults: all off)."""
    return dataclass_from_mapping(Uncertainty, values, source, 'uncertainty field(s)')


def uncertainty_to_yaml(uncertainty: Uncertainty) -> str:
    """Return the world topic's YAML: the seed and every field that is not at its default."""
    default = Uncertainty()
    document = {'seed': uncertainty.seed}
    for field in fields(Uncertainty):
        value = getattr(uncertainty, field.name)
        if field.name != 'seed' and value != getattr(default, field.name):
            document[field.name] = value
    return yaml.safe_dump(document, sort_keys=False)


def uncertainty_from_yaml(text: str, source: str = 'world topic') -> Uncertainty:
    """
    Read the world topic's YAML back (:func:`uncertainty_to_yaml`'s format).

    Missing fields take their defaults; unknown fields, a document that is not
    a mapping and out-of-range values raise :class:`ParameterError` naming
    ``source``.
    """
    try:
        document = load_yaml_text(text, source)
    except YamlError as error:
        raise ParameterError(f'uncertainty settings are not YAML: {error}') from None
    if document is None:
        document = {}
    if not isinstance(document, dict):
        raise ParameterError(f'{source}: uncertainty settings must be a mapping of fields')
    return uncertainty_from_mapping(document, source=source)


def load_uncertainty(path: str | Path) -> Uncertainty:
    """
    Read the ``uncertainty`` group of a parameter file (all off when it has none).

    The group is a nested mapping under the parameters (ROS 2 reads it as the
    parameters ``uncertainty.<field>``); dotted keys ``uncertainty.<field>`` are
    accepted too.
    """
    document = read_parameter_document(path)
    group = document.get('uncertainty', {}) or {}
    if not isinstance(group, dict):
        raise ParameterError(f"{path}: 'uncertainty' must be a mapping of fields")
    group = dict(group)
    for key, value in document.items():
        if isinstance(key, str) and key.startswith('uncertainty.'):
            group[key.split('.', 1)[1]] = value
    return uncertainty_from_mapping(group, source=f'{path}: uncertainty')


def stream_generator(seed: int, trial: tuple[int, ...], stream: str) -> np.random.Generator:
    """Return the generator of ``stream`` for ``trial`` (``()`` for a single run)."""
    key = tuple(trial) + (STREAMS.index(stream),)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))


def draw_block(
    generator: np.random.Generator, stream: str, ticks: int = BLOCK_TICKS
) -> np.ndarray:
    """Draw the next ``ticks`` per-tick numbers of ``stream`` from ``generator``."""
    if stream in UNIFORM_STREAMS:
        return generator.random(ticks)
    return generator.standard_normal(ticks)


class TickStream:
    """One effect's random number per control tick, drawn in blocks on demand."""

    def __init__(self, seed: int, trial: tuple[int, ...], stream: str):
        self.stream = stream
        self.generator = stream_generator(seed, trial, stream)
        self.values = np.empty(0)

    def at(self, tick: int) -> float:
        """Return this stream's number for control tick ``tick`` (ticks asked in order)."""
        while tick >= len(self.values):
            self.values = np.concatenate([self.values, draw_block(self.generator, self.stream)])
        return float(self.values[tick])


def delivery_due_ns(stamps_ns, uncertainty: Uncertainty, dt_ns: int) -> list[int]:
    """
    Return when each sample (stamps in ns, in order, the lost ones left out) was due.

    The channel's rule (:class:`~pendulum_ros.core.world.UncertainWorld`): stamp +
    latency + jitter drawn at the sample's tick, never before the sample before it;
    a sample is delivered at the first tick at or after it. For readers of a run
    (the graph's record) that know the stamps and the settings, not the world.
    """
    latency_ns = int(round(uncertainty.sensor_latency * 1e9))
    jitter = TickStream(uncertainty.seed, (), 'sensor_jitter')
    due, last_due = [], -1
    for stamp in stamps_ns:
        due_ns = int(stamp) + latency_ns
        if uncertainty.sensor_jitter > 0.0:
            due_ns += int(round(jitter.at(int(stamp) // dt_ns) * uncertainty.sensor_jitter * 1e9))
        last_due = max(due_ns, last_due)
        due.append(last_due)
    return due


def true_model(params, uncertainty: Uncertainty) -> tuple[float, float, float]:
    """
    Return the plant's true (g/l in 1/s^2, m l^2 in kg m^2, friction in N m s/rad).

    With no mismatch these are exactly the model's ``gravity_over_length`` and
    ``inertia`` (the same floating-point operations).
    """
    mass = params.mass * uncertainty.mass_ratio
    length = params.length * uncertainty.length_ratio
    gravity = params.gravity * uncertainty.gravity_ratio
    return gravity / length, mass * length**2, uncertainty.friction


def true_rk4_step(theta, omega, torque, gravity_over_length, inertia, friction, dt):
    """
    Advance the true plant one RK4 step: theta'' = (g/l) sin theta + (u - c theta') / (m l^2).

    The same stages as :func:`pendulum_ros.core.dynamics.rk4_step`; with
    ``friction = 0`` the results are bit for bit its results (``b - 0.0 = b``).
    Floats or arrays (rad, rad/s, N m; s).
    """
    a = gravity_over_length
    b = torque / inertia
    f = friction / inertia
    k1_theta = omega
    k1_omega = a * np.sin(theta) + (b - f * k1_theta)
    k2_theta = omega + 0.5 * dt * k1_omega
    k2_omega = a * np.sin(theta + 0.5 * dt * k1_theta) + (b - f * k2_theta)
    k3_theta = omega + 0.5 * dt * k2_omega
    k3_omega = a * np.sin(theta + 0.5 * dt * k2_theta) + (b - f * k3_theta)
    k4_theta = omega + dt * k3_omega
    k4_omega = a * np.sin(theta + dt * k3_theta) + (b - f * k4_theta)
    theta_next = theta + dt / 6.0 * (k1_theta + 2.0 * k2_theta + 2.0 * k3_theta + k4_theta)
    omega_next = omega + dt / 6.0 * (k1_omega + 2.0 * k2_omega + 2.0 * k3_omega + k4_omega)
    return theta_next, omega_next


def ticks_of(delay: float, dt_ns: int) -> int:
    """Return a delay (s) as whole control ticks, rounded up (0 s -> 0 ticks)."""
    return int(math.ceil(round(delay * 1e9) / dt_ns - 1e-9)) if delay > 0 else 0


def disturbance_coefficients(uncertainty: Uncertainty, dt: float) -> tuple[float, float]:
    """Return (a, sigma sqrt(1 - a^2)) of the disturbance recursion d_k = a d_(k-1) + b z_k."""
    a = math.exp(-dt / uncertainty.disturbance_correlation_time)
    return a, uncertainty.disturbance_torque * math.sqrt(1.0 - a * a)
