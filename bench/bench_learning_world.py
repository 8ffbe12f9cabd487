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
Learning on the true plant: offline table against learned table, catch rate on that plant.

Run: source scripts/env.sh && python bench/bench_learning_world.py [--seeds 1,2,3] [--plants ...]

Per plant (an uncertain world, ``core/uncertainty.py``) and learner seed: one in-process
learning session on that plant (``run_learning_session(uncertainty=...)``, bisect,
0..5 rad/s, ``LearnerConfig.for_true_plant``; the nominal row with the default
configuration, the reproduction's), then the catch-rate instrument (``batch_trials``,
the compiled kernel) on the same plant for the shipped offline table
(``config/protocols.yaml``, designed on the model) and for the session's learned table,
on the same kicks. Kicks 1.0-4.85 rad/s, so that every boundary speed lies in the
learned range (<= 5 rad/s). Under sensor noise every controller (the learner's mirror,
the session's, the instrument's) uses the passage estimator with filtered feedback, and
the learner keeps wider margins (``LearnerConfig.for_noisy_sensor``). Under sensor latency every
feedback acts on the sample carried to the tick it acts at (``feedback_predict``).
Prints a line per session as it ends, then one row per plant; asserts nothing.
"""

import argparse
from concurrent.futures import as_completed, ProcessPoolExecutor
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from pendulum_ros.core.estimator import EstimatorSettings  # noqa: E402
from pendulum_ros.core.learning import LearnerConfig  # noqa: E402
from pendulum_ros.core.learning.session import run_learning_session  # noqa: E402
from pendulum_ros.core.params import PendulumParams  # noqa: E402
from pendulum_ros.core.protocols import load_table  # noqa: E402
from pendulum_ros.core.robustness import (  # noqa: E402
    batch_trials,
    summarise_trials,
    trial_kicks,
    TrialScenario,
)
from pendulum_ros.core.uncertainty import Uncertainty  # noqa: E402
from pendulum_ros.paths import default_table_file  # noqa: E402

#: The plants of issue 12 section 4 (fields of Uncertainty).
PLANTS = {
    'nominal': {},
    'friction 0.02': {'friction': 0.02},
    'friction 0.05': {'friction': 0.05},
    'gain 0.9': {'actuator_gain': 0.9},
    'gain 1.1': {'actuator_gain': 1.1},
    'mass 0.9': {'mass_ratio': 0.9},
    'mass 1.1': {'mass_ratio': 1.1},
    'length 0.9': {'length_ratio': 0.9},
    'length 1.1': {'length_ratio': 1.1},
    'noise 0.01,0.1': {'sensor_noise_angle': 0.01, 'sensor_noise_rate': 0.1},
    'noise 0.005,0.05': {'sensor_noise_angle': 0.005, 'sensor_noise_rate': 0.05},
    'latency 0.02': {'sensor_latency': 0.02},
}
#: Under sensor noise the controllers (and the learner's mirror) use the passage
#: estimator believing the true sigmas, with filtered feedback and the bias test (the
#: trigger's filter is not told the learner's pump torque: without the test it went
#: 244,000 samples on one passage and stopped firing, seed 3); the offline table is
#: judged with the same controllers.
NOISY = {'noise 0.01,0.1', 'noise 0.005,0.05'}
BIAS_GATE = 5.0  # sigmas (EstimatorSettings.bias_gate)
#: Under sensor latency every feedback (the session's, the learner's mirror, the
#: instrument's for both tables) acts on the sample carried to the tick it acts at
#: (``EstimatorSettings.feedback_predict``).
LATE = {'latency 0.02'}
SCENARIO = TrialScenario(kick_min=1.0, kick_max=4.85)  # boundary speeds <= 5 rad/s
MAX_SIM_TIME = 3600.0  # s: a session still going after a simulated hour counts as stuck


def settings_for(plant: str) -> EstimatorSettings | None:
    """Return the controllers' estimator settings on a plant (None: the paper's rule)."""
    if plant in LATE:
        return EstimatorSettings(feedback_predict=True)
    if plant not in NOISY:
        return None
    world = PLANTS[plant]
    return EstimatorSettings(
        estimator='passage',
        noise_angle=world['sensor_noise_angle'],
        noise_rate=world['sensor_noise_rate'],
        feedback_filter=True,
        bias_gate=BIAS_GATE,
    )


def config_for(plant: str, seed: int) -> LearnerConfig:
    """Return the learner configuration of a plant's session."""
    if plant == 'nominal':
        return LearnerConfig(seed=seed)
    if plant in NOISY:
        return LearnerConfig.for_noisy_sensor(seed=seed)  # wider margins, no floor search
    return LearnerConfig.for_true_plant(seed=seed)


def catch_rate(params, table, plant: str, trials: int) -> tuple[float, dict]:
    """Return the instrument's catch rate (%) of ``table`` on ``plant`` and its failures."""
    uncertainty = Uncertainty(seed=0, **PLANTS[plant])
    kicks = trial_kicks(0, trials, SCENARIO)
    outcomes = batch_trials(
        params, table, uncertainty, SCENARIO, kicks, settings=settings_for(plant)
    )
    summary = summarise_trials(outcomes)
    failures = {k: v for k, v in summary['outcomes'].items() if v and k != 'caught'}
    return 100.0 * summary['catch_rate'], failures


def one_session(job):
    """Learn on one plant with one seed; judge the learned and the offline table there."""
    plant, seed, trials = job
    params = PendulumParams()
    uncertainty = Uncertainty(seed=seed, **PLANTS[plant])
    start = time.perf_counter()
    result = run_learning_session(
        params,
        config_for(plant, seed),
        max_sim_time=MAX_SIM_TIME,
        uncertainty=uncertainty,
        settings=settings_for(plant),
    )
    summary = result.summary()
    summary['wall_s'] = time.perf_counter() - start
    summary['plant'] = plant
    summary['learned'] = catch_rate(params, result.learner.minimal_table(), plant, trials)
    summary['offline'] = catch_rate(params, load_table(default_table_file()), plant, trials)
    return summary


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seeds', default='1,2,3', help='learner seeds, comma-separated')
    parser.add_argument('--plants', nargs='*', default=list(PLANTS), choices=list(PLANTS))
    parser.add_argument('--trials', type=int, default=1000, help='instrument trials per table')
    parser.add_argument('--workers', type=int, default=2)
    args = parser.parse_args()
    seeds = [int(s) for s in args.seeds.split(',')]
    jobs = [(plant, seed, args.trials) for plant in args.plants for seed in seeds]
    start = time.perf_counter()
    print(
        f'instrument: {args.trials} trials per table, kicks {SCENARIO.kick_min}-'
        f'{SCENARIO.kick_max} rad/s, seed 0; sessions bisect 0-5 rad/s', flush=True
    )
    results = []
    with ProcessPoolExecutor(args.workers) as pool:
        for done in as_completed([pool.submit(one_session, job) for job in jobs]):
            s = done.result()
            results.append(s)
            floor = s.get('uncatchable_below')
            print(
                f'  {s["plant"]}, seed {s["seed"]}: {s["trials"]} trials, {s["trips"]} trips, '
                f'{s["failed"]} failed, {s["stuck"]}/{s["recovered"]} stuck/recovered trips, '
                f'{s["bins_unverified"]} unverified bins, {s["plans_given_up"]} plans given up, '
                f'{s["sim_time"]:.0f} s sim, {s["wall_s"]:.0f} s wall; learned '
                f'{s["learned"][0]:.1f} % {s["learned"][1] or ""}; offline '
                f'{s["offline"][0]:.1f} % {s["offline"][1] or ""}'
                + (f'; no catch below {floor:.3f} rad/s' if floor else ''),
                flush=True,
            )
    wall = time.perf_counter() - start
    print(f'{len(jobs)} sessions in {wall:.0f} s wall ({args.workers} workers)')
    print('| plant | offline table catch % | learned table catch %, median (min) | '
          'trials, median (max) | stuck sessions | wall s per session, median |')
    print('|---|---|---|---|---|---|')
    for plant in args.plants:
        rows = sorted((s for s in results if s['plant'] == plant), key=lambda s: s['seed'])
        rates = [s['learned'][0] for s in rows]
        stuck = [s for s in rows if s['sim_time'] >= MAX_SIM_TIME]
        trials = [s['trials'] for s in rows]
        print(
            f'| {plant} | {rows[0]["offline"][0]:.1f} | {np.median(rates):.1f} ({min(rates):.1f}) '
            f'| {np.median(trials):.0f} ({max(trials)}) | {len(stuck)} | '
            f'{np.median([s["wall_s"] for s in rows]):.0f} |'
        )


if __name__ == '__main__':
    main()
