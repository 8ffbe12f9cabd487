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
The estimator's options of ``simulate`` and ``robustness``.

``--estimator passage`` makes the controllers decide on the passage estimate
(:mod:`pendulum_ros.core.estimator`) instead of the last sample; the estimator
believes the sensor noise of the world it is given (``--sensor-noise``,
``--noise-growth`` or the parameter file's), nothing else of it.
"""

from __future__ import annotations

import argparse

from .common import finite_float
from ..core.estimator import ESTIMATORS, EstimatorSettings


def add_estimator_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options that choose and tune the controllers' estimator."""
    group = parser.add_argument_group("estimator (default: the paper's last-sample rule)")
    group.add_argument(
        '--estimator',
        choices=ESTIMATORS,
        default='last_sample',
        help='state the controllers decide on (default last_sample)',
    )
    group.add_argument(
        '--feedback-filter',
        action='store_true',
        help='with --estimator passage: the feedback acts on the estimate, not the raw sample',
    )
    group.add_argument(
        '--feedback-predict',
        action='store_true',
        help='latency compensation: the feedback acts on the sample carried to the tick it '
        'acts at (the model, the commands held since)',
    )
    group.add_argument(
        '--certainty',
        type=finite_float,
        default=0.0,
        metavar='RAD_S',
        help='with --estimator passage: fire once the boundary-speed sigma is at most this',
    )
    group.add_argument(
        '--estimator-margin',
        type=finite_float,
        default=EstimatorSettings().margin,
        metavar='SIGMA',
        help='fire a sample whose predicted next angle is this many sigma from the edge (3)',
    )
    group.add_argument(
        '--process-noise',
        type=finite_float,
        default=0.0,
        metavar='RAD2_S3',
        help="rate random walk of the estimator's model (default 0: the model is exact)",
    )
    group.add_argument(
        '--bias-gate',
        type=finite_float,
        default=0.0,
        metavar='SIGMA',
        help='with --estimator passage: restart a passage whose innovations lean one way, '
        'their 50-sample sum beyond this many sigma (default 0: off)',
    )


def estimator_from_arguments(args: argparse.Namespace, uncertainty) -> EstimatorSettings:
    """Return the settings the options give, believing ``uncertainty``'s sensor noise."""
    return EstimatorSettings.believing(
        uncertainty,
        estimator=args.estimator,
        feedback_filter=args.feedback_filter,
        feedback_predict=args.feedback_predict,
        certainty=args.certainty,
        margin=args.estimator_margin,
        process_noise=args.process_noise,
        bias_gate=args.bias_gate,
    )
