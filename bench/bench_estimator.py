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
Catch-rate trials per second with the passage estimator, against the Python reference.

Ratios against baselines run in the same process, in CPU (process) time and wall
time (this machine is shared): the compiled passage kernel
(``core/passage_kernel.py``) against the reference simulator with the same
estimator (one trial at a time, ``reference_trial``), and against the compiled
last-sample kernel on the same trials. World: sensor noise (0.03 rad, 0.3 rad/s).

Run: PYTHONPATH=. python bench/bench_estimator.py [--trials N] [--reference N]
"""

import argparse
import time

from pendulum_ros.core.estimator import EstimatorSettings
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.robustness import (
    batch_trials,
    instrument_settings,
    reference_trial,
    trial_kicks,
    TrialScenario,
)
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_table_file


def timed(function):
    """Return (wall s, CPU s) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    """Print trials/s of the three engines and their ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--trials', type=int, default=2000)
    parser.add_argument('--reference', type=int, default=5)
    args = parser.parse_args()
    params, table, scenario = PendulumParams(), load_table(default_table_file()), TrialScenario()
    world = Uncertainty(sensor_noise_angle=0.03, sensor_noise_rate=0.3)
    passage = instrument_settings(
        EstimatorSettings(estimator='passage', feedback_filter=True), world
    )
    kicks = trial_kicks(world.seed, args.trials, scenario)
    for settings in (None, passage):  # compile (or load the cache) before timing
        batch_trials(params, table, world, scenario, kicks[:2], settings=settings)
    rows = {
        'last-sample kernel': (
            args.trials,
            timed(lambda: batch_trials(params, table, world, scenario, kicks)),
        ),
        'passage kernel': (
            args.trials,
            timed(lambda: batch_trials(params, table, world, scenario, kicks, settings=passage)),
        ),
        'passage reference (Python)': (
            args.reference,
            timed(
                lambda: [
                    reference_trial(params, table, world, scenario, kicks[i], i, passage)
                    for i in range(args.reference)
                ]
            ),
        ),
    }
    rates = {}
    for name, (count, (wall, cpu)) in rows.items():
        rates[name] = (count / wall, count / cpu)
        print(f'{name:28s} {count / wall:9.1f} trials/s wall  {count / cpu:9.1f} trials/s CPU')
    kernel, reference = rates['passage kernel'], rates['passage reference (Python)']
    print(f'passage kernel / reference: {kernel[1] / reference[1]:.0f}x (CPU)')
    ratio = kernel[1] / rates['last-sample kernel'][1]
    print(f'passage kernel / last-sample kernel: {ratio:.2f} (CPU)')


if __name__ == '__main__':
    main()
