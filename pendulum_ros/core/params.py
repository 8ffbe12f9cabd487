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
Parameters of the benchmark: physics, sensing, cost and control, in SI units.

The defaults are the paper's. One file, ``config/pendulum.yaml``, holds them for
every node and tool; it is a ROS 2 parameter file (``/**: ros__parameters:``) so
that ``ros2 run ... --ros-args --params-file config/pendulum.yaml`` and
:func:`load_params` read the same values.

| field                  | symbol | unit        | default | allowed            |
|------------------------|--------|-------------|---------|--------------------|
| ``mass``               | m      | kg          | 1.0     | [0.001, 1000]      |
| ``length``             | l      | m           | 1.0     | [0.01, 100]        |
| ``gravity``            | g      | m/s^2       | -10.0   | [-100, -0.1]       |
| ``max_torque``         | u_max  | N m         | 3.0     | [0.001, 1000]      |
| ``visible_half_width`` | w      | rad         | 0.3     | [0.01, 3.0]        |
| ``energy_weight``      | Q      | 1/J^2 s     | 1.0     | [0, 1e6]           |
| ``effort_weight``      | R      | 1/(N m)^2 s | 100.0   | [0, 1e6]           |
| ``control_period``     | dt     | s           | 0.001   | [1e-5, 0.1]        |
| ``feedback_gain_angle``| k1     | N m/rad     | 1000.0  | [0, 1e6]           |
| ``feedback_gain_rate`` | k2     | N m s/rad   | 309.9   | [0, 1e6]           |

The sign convention is the paper's: ``m l^2 theta'' = m g l sin(theta) + u`` with
g < 0, so theta = 0 hangs down and theta = pi is the unstable upright point.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import math
from pathlib import Path
from typing import Any, Mapping

from .errors import ParameterError
from .yaml_files import load_yaml_file


@dataclass(frozen=True)
class ParameterSpec:
    """Unit, meaning and allowed closed range of one parameter."""

    unit: str
    description: str
    minimum: float
    maximum: float


#: Unit, description and range of every field of :class:`PendulumParams`. The
#: ROS nodes build their parameter descriptors (with ranges) from this table.
PARAMETER_SPECS: dict[str, ParameterSpec] = {
    'mass': ParameterSpec('kg', 'pendulum mass m (point mass on a massless rod)', 1e-3, 1e3),
    'length': ParameterSpec('m', 'rod length l', 1e-2, 1e2),
    'gravity': ParameterSpec(
        'm/s^2',
        "gravity g, negative in the paper's convention (theta = 0 hangs down)",
        -100.0,
        -0.1,
    ),
    'max_torque': ParameterSpec('N m', 'actuator saturation u_max, |u| <= u_max', 1e-3, 1e3),
    'visible_half_width': ParameterSpec(
        'rad', 'half-width w of the visible window |theta - pi| <= w', 0.01, 3.0
    ),
    'energy_weight': ParameterSpec(
        '1/(J^2 s)', 'cost weight Q on the energy error squared', 0.0, 1e6
    ),
    'effort_weight': ParameterSpec(
        '1/((N m)^2 s)', 'cost weight R on the torque squared', 0.0, 1e6
    ),
    'control_period': ParameterSpec(
        's', 'control and integration step dt (zero-order hold on the torque)', 1e-5, 0.1
    ),
    'feedback_gain_angle': ParameterSpec(
        'N m/rad', 'state-feedback gain k1 on theta - pi', 0.0, 1e6
    ),
    'feedback_gain_rate': ParameterSpec('N m s/rad', "state-feedback gain k2 on theta'", 0.0, 1e6),
}


def bound_text(value: float) -> str:
    """Return a range bound as people write it: ``2147483647``, ``0.001``, ``1e+06``."""
    if float(value).is_integer() and abs(value) < 1e12:
        return str(int(value))
    return f'{value:g}'


def checked_number(name: str, value: Any, specs: Mapping[str, ParameterSpec]) -> float:
    """
    Return ``value`` as a float if it is a finite number in the range of ``specs[name]``.

    Otherwise raise :class:`ParameterError` with one line naming the parameter,
    its allowed range and unit. Shared by every parameter group (physics here,
    the uncertain world in :mod:`pendulum_ros.core.uncertainty`).
    """
    spec = specs[name]
    unit = f' {spec.unit}' if spec.unit else ''
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(
            f"parameter '{name}' must be a number in [{bound_text(spec.minimum)}, "
            f'{bound_text(spec.maximum)}]{unit}, got {value!r}'
        )
    if not math.isfinite(value) or not spec.minimum <= value <= spec.maximum:
        raise ParameterError(
            f"parameter '{name}' = {value!r} is outside the allowed range "
            f'[{bound_text(spec.minimum)}, {bound_text(spec.maximum)}]{unit}'
        )
    return float(value)


@dataclass(frozen=True)
class PendulumParams:
    """
    The benchmark's parameters (SI units, paper defaults); see the module table.

    Construction validates every field and raises :class:`ParameterError`
    naming the field and its allowed range.
    """

    mass: float = 1.0  # kg
    length: float = 1.0  # m
    gravity: float = -10.0  # m/s^2
    max_torque: float = 3.0  # N m
    visible_half_width: float = 0.3  # rad
    energy_weight: float = 1.0  # 1/(J^2 s)
    effort_weight: float = 100.0  # 1/((N m)^2 s)
    control_period: float = 0.001  # s
    feedback_gain_angle: float = 1000.0  # N m/rad
    feedback_gain_rate: float = 309.9  # N m s/rad

    def __post_init__(self) -> None:
        for field in fields(self):
            value = checked_number(field.name, getattr(self, field.name), PARAMETER_SPECS)
            object.__setattr__(self, field.name, value)
        period_ns = self.control_period * 1e9
        if abs(period_ns - round(period_ns)) > 1e-6:
            raise ParameterError(
                f"parameter 'control_period' = {self.control_period!r} s must be a whole "
                'number of nanoseconds (ROS time is kept in integer nanoseconds)'
            )
        # Saturated feedback can only hold the upright point if its linear part
        # overcomes gravity: k1 > m (-g) l, and k2 > 0 for damping.
        gravity_stiffness = self.mass * -self.gravity * self.length
        if self.feedback_gain_angle <= gravity_stiffness:
            raise ParameterError(
                f"parameter 'feedback_gain_angle' = {self.feedback_gain_angle:g} N m/rad must "
                f'exceed m*(-g)*l = {gravity_stiffness:g} N m/rad or upright is not stabilised'
            )
        if self.feedback_gain_rate <= 0.0:
            raise ParameterError(
                f"parameter 'feedback_gain_rate' = {self.feedback_gain_rate:g} N m s/rad "
                'must be > 0'
            )

    # Derived quantities used throughout; cheap, so computed on demand.
    @property
    def inertia(self) -> float:
        """Moment of inertia m l^2 about the pivot, kg m^2."""
        return self.mass * self.length**2

    @property
    def gravity_over_length(self) -> float:
        """G / l in 1/s^2 (negative): theta'' = (g/l) sin(theta) + u / (m l^2)."""
        return self.gravity / self.length

    @property
    def upright_energy(self) -> float:
        """Energy of the upright equilibrium, -m g l, in J (10 J for the defaults)."""
        return -self.mass * self.gravity * self.length

    @property
    def control_period_ns(self) -> int:
        """Return the control period in integer nanoseconds."""
        return int(round(self.control_period * 1e9))

    @property
    def feedback_gain(self) -> tuple[float, float]:
        """(k1, k2) of u = -k1 (theta - pi) - k2 theta'."""
        return (self.feedback_gain_angle, self.feedback_gain_rate)

    def replace(self, **changes: Any) -> 'PendulumParams':
        """Return a copy with some fields changed (validated like any construction)."""
        return params_from_mapping({**asdict(self), **changes})

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


def params_from_mapping(values: Mapping[str, Any], source: str = 'parameters') -> PendulumParams:
    """
    Build :class:`PendulumParams` from a mapping, refusing unknown keys.

    Missing keys take the paper's defaults. ``source`` names where the mapping
    came from in error messages.
    """
    return dataclass_from_mapping(PendulumParams, values, source, 'parameter(s)')


def dataclass_from_mapping(kind: type, values: Mapping[str, Any], source: str, noun: str):
    """Build the dataclass ``kind`` from ``values``, refusing a key that names no field."""
    known = {field.name for field in fields(kind)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ParameterError(
            f'{source}: unknown {noun} {", ".join(map(repr, unknown))}; '
            f'known: {", ".join(sorted(known))}'
        )
    try:
        return kind(**dict(values))
    except ParameterError as error:  # a value out of range: say which file holds it
        if source == 'parameters' or str(error).startswith(source):
            raise
        raise ParameterError(f'{source}: {error}') from None


#: Parameter groups that share the file but are not physics; :func:`load_params`
#: leaves them to their own loaders (``uncertainty``: core/uncertainty.py).
PARAMETER_GROUPS = ('uncertainty',)


def read_parameter_document(path: str | Path) -> dict[str, Any]:
    """
    Read the parameter mapping of a ROS 2 parameter file or a plain YAML mapping.

    Accepted layouts: ``{"/**": {"ros__parameters": {...}}}`` (the one shipped
    in ``config/pendulum.yaml``), ``{<node name>: {"ros__parameters": {...}}}``
    with exactly one node, or a flat mapping of field names to values. Groups
    (:data:`PARAMETER_GROUPS`) stay nested mappings in the result.
    """
    path = Path(path)
    document = load_yaml_file(path, ParameterError, what='parameter file')
    if not isinstance(document, dict):
        raise ParameterError(f'{path}: expected a YAML mapping of parameters')
    if len(document) == 1:
        (section,) = document.values()
        if isinstance(section, dict) and set(section) == {'ros__parameters'}:
            document = section['ros__parameters']
            if not isinstance(document, dict):
                raise ParameterError(f"{path}: 'ros__parameters' must be a mapping")
    return document


def load_params(path: str | Path) -> PendulumParams:
    """
    Read the physics parameters from a parameter file (see :func:`read_parameter_document`).

    Parameter groups (the ``uncertainty`` group) are skipped here: the model the
    controllers believe never reads the plant's truth.
    """
    document = read_parameter_document(path)
    physics = {key: value for key, value in document.items() if key not in PARAMETER_GROUPS}
    return params_from_mapping(physics, source=str(path))


def eigenvector_aligned_rate_gain(
    params: PendulumParams, angle_gain: float | None = None
) -> float:
    """
    K2 that puts a closed-loop eigenvector on the homoclinic orbit at upright.

    Linearised about upright with x = (theta - pi, theta'), a = -g/l and
    b = 1/(m l^2): A - B K = [[0, 1], [a - b k1, -b k2]]. The homoclinic orbit
    arrives at upright along slope s = -sqrt(a). Requiring (1, s) to be an
    eigenvector (eigenvalue s) gives a - b k1 - b k2 s = s^2 = a, so
    ``k2 = k1 / sqrt(a)`` (316.2 N m s/rad for k1 = 1000). See docs/feedback.md
    for how this relates to the paper's printed 309.9.
    """
    k1 = params.feedback_gain_angle if angle_gain is None else float(angle_gain)
    return k1 / math.sqrt(-params.gravity_over_length)
