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
``pendulum-ros simulate``: the in-process reference simulation.

Default scenario (the paper's Fig. 4): the pendulum rests upright under
feedback, a velocity kick throws it out of the feedback region, it leaves the
visible window too fast to be held, the protocol for its boundary speed fires,
and feedback catches it when it comes back into view.

The uncertain world (core/uncertainty.py) is off unless the parameter file's
``uncertainty`` group or the options turn effects on, e.g. ``--sensor-noise
0.01,0.1 --latency 0.02 --friction 0.02 --seed 3``; the story names what was on.
"""

from __future__ import annotations

import argparse
from dataclasses import asdict
import math

from .common import (
    add_model_arguments,
    DURATION,
    finite_float,
    in_range,
    json_text,
    model_from_arguments,
    SEED,
    SPEED,
    UsageError,
    writable_path,
)
from .estimator_options import add_estimator_arguments, estimator_from_arguments
from ..core.controller import boundary_state
from ..core.files import atomic_write_text
from ..core.simulator import Kick, simulate
from ..core.story import run_story
from ..core.uncertainty import load_uncertainty, Uncertainty
from ..paths import default_params_file

#: Fig. 4-like default: a kick of 3 rad/s from rest upright leaves the window
#: at about 3.15 rad/s, inside the band of a burning protocol.
DEFAULT_KICK = 3.0  # rad/s
DEFAULT_KICK_TIME = 0.5  # s
ANGLE = in_range(-100.0, 100.0, 'rad')
KICK_TIME = in_range(0.0, 3600.0, 's')


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        'simulate',
        help='run the reference simulator (plant + hybrid controller in one process)',
        description=__doc__.split('\n\n')[1],
    )
    add_model_arguments(parser)
    add_uncertainty_arguments(parser)
    start = parser.add_argument_group('scenario')
    start.add_argument(
        '--boundary-speed',
        type=SPEED,
        metavar='RAD_S',
        help="start on the decision boundary leaving with this theta' (sign = direction); no kick",
    )
    start.add_argument(
        '--theta',
        type=ANGLE,
        default=math.pi,
        metavar='RAD',
        help='initial angle (default pi, upright)',
    )
    start.add_argument(
        '--omega',
        type=SPEED,
        default=0.0,
        metavar='RAD_S',
        help='initial angular velocity (default 0)',
    )
    start.add_argument(
        '--kick',
        type=SPEED,
        default=None,
        metavar='RAD_S',
        help=f'velocity kick (default {DEFAULT_KICK} rad/s, or none with --boundary-speed)',
    )
    start.add_argument(
        '--kick-time',
        type=KICK_TIME,
        default=DEFAULT_KICK_TIME,
        metavar='S',
        help='when the kick hits (default 0.5 s)',
    )
    start.add_argument(
        '--duration',
        type=DURATION,
        default=10.0,
        metavar='S',
        help='simulated time (default 10 s)',
    )
    add_estimator_arguments(parser)
    output = parser.add_argument_group('output')
    output.add_argument(
        '--json', action='store_true', help='print a JSON summary on stdout instead of text'
    )
    output.add_argument(
        '--out',
        type=writable_path,
        metavar='FILE.csv',
        help='write the trajectory (one row per control step) as CSV',
    )
    parser.set_defaults(run=run)


#: Command-line option -> Uncertainty field, for the options that set one field.
UNCERTAINTY_OPTIONS = {
    'noise_growth': 'sensor_noise_growth',
    'latency': 'sensor_latency',
    'jitter': 'sensor_jitter',
    'dropout': 'sensor_dropout',
    'actuator_delay': 'actuator_delay',
    'actuator_gain': 'actuator_gain',
    'torque_noise': 'torque_noise',
    'disturbance': 'disturbance_torque',
    'disturbance_time': 'disturbance_correlation_time',
    'mass_ratio': 'mass_ratio',
    'length_ratio': 'length_ratio',
    'gravity_ratio': 'gravity_ratio',
    'friction': 'friction',
}


def noise_pair(text: str) -> tuple[float, float]:
    """Argparse type: 'SIGMA_ANGLE,SIGMA_RATE' (rad, rad/s); one number sets the angle only."""
    parts = text.split(',')
    if len(parts) > 2:
        raise argparse.ArgumentTypeError(f'{text!r}: expected SIGMA_ANGLE[,SIGMA_RATE]')
    values = [finite_float(part) for part in parts]
    return (values[0], values[1] if len(values) == 2 else 0.0)


def add_uncertainty_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the uncertain world; each overrides the parameter file's field."""
    group = parser.add_argument_group(
        'uncertain world (off by default; ranges: pendulum_ros/core/uncertainty.py)'
    )
    group.add_argument(
        '--seed', type=SEED, metavar='N', help='seed of every random stream (default 0)'
    )
    group.add_argument(
        '--sensor-noise',
        type=noise_pair,
        metavar='RAD[,RAD_S]',
        help="sigmas of Gaussian sensor noise on theta and theta'",
    )
    helps = {
        'noise_growth': ('PER_RAD', 'noise sigmas times (1 + this * |theta - pi|)'),
        'latency': ('S', 'sensor latency: samples arrive this late, stamped with their instant'),
        'jitter': ('S', 'extra sensor delay, uniform in [0, S], order kept'),
        'dropout': ('P', 'probability that a sensor sample is lost'),
        'actuator_delay': ('S', 'commands act this much later'),
        'actuator_gain': ('G', 'true torque per N m commanded (default 1)'),
        'torque_noise': ('NM', 'sigma of Gaussian torque noise per tick'),
        'disturbance': ('NM', 'sigma of the band-limited random torque out of view'),
        'disturbance_time': ('S', 'correlation time of that torque (default 0.1 s)'),
        'mass_ratio': ('R', "plant's true mass over the model's"),
        'length_ratio': ('R', "plant's true length over the model's"),
        'gravity_ratio': ('R', "plant's true gravity over the model's"),
        'friction': ('NMS_RAD', 'viscous friction of the plant, N m s/rad'),
    }
    for option, (metavar, text) in helps.items():
        group.add_argument(
            '--' + option.replace('_', '-'), type=finite_float, metavar=metavar, help=text
        )


def uncertainty_from_arguments(args: argparse.Namespace) -> Uncertainty:
    """Return the parameter file's uncertainty group with the options' fields put over it."""
    uncertainty = load_uncertainty(args.params or default_params_file())
    changes = {
        field: getattr(args, option)
        for option, field in UNCERTAINTY_OPTIONS.items()
        if getattr(args, option) is not None
    }
    if args.seed is not None:
        changes['seed'] = args.seed
    if args.sensor_noise is not None:
        changes['sensor_noise_angle'], changes['sensor_noise_rate'] = args.sensor_noise
    return uncertainty.replace(**changes) if changes else uncertainty


def run(args: argparse.Namespace) -> int:
    params, table, table_path = model_from_arguments(args)
    uncertainty = uncertainty_from_arguments(args)
    if args.boundary_speed is not None:
        if args.boundary_speed == 0:
            raise_usage('--boundary-speed must be non-zero')
        initial = boundary_state(args.boundary_speed, params)
        kick_size = args.kick if args.kick is not None else 0.0
    else:
        initial = (args.theta, args.omega)
        kick_size = DEFAULT_KICK if args.kick is None else args.kick
    kicks = [Kick(args.kick_time, kick_size)] if kick_size else []
    settings = estimator_from_arguments(args, uncertainty)
    result = simulate(
        params, table, initial, args.duration, kicks, uncertainty=uncertainty, settings=settings
    )
    if args.out:
        atomic_write_text(args.out, result.trajectory.to_csv())
    if args.json:
        summary = result.summary()
        summary['table'] = str(table_path)
        summary['kicks'] = [{'t': k.t, 'delta_omega': k.delta_omega} for k in kicks]
        summary['uncertainty'] = uncertainty.to_dict()
        summary['estimator'] = asdict(settings)
        print(json_text(summary))
    else:
        print(run_story(result, kicks, table, table_path))
    return 0


def raise_usage(message: str):
    raise UsageError(f'pendulum-ros simulate: error: {message}')
