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
Steps per second of SensorDeniedPendulum-v0: the vector env against the scalar one.

Ratios against a baseline run in the same process: N scalar environments stepped
one after the other (what ``gymnasium.make_vec(..., vectorization_mode='sync')``
does) against the one vector environment on the batch core, both with zero
torque from the same seeds. Wall and CPU (process) time are both printed: this
machine is shared.

Run: python -P bench/bench_gym_env.py [--envs N] [--steps K] (after source scripts/env.sh)
"""

import argparse
import time

import gymnasium as gym
import numpy as np
from pendulum_ros.envs import ENV_ID, SensorDeniedPendulumVectorEnv


def timed(function):
    """Return (wall s, CPU s) of one call."""
    wall, cpu = time.perf_counter(), time.process_time()
    function()
    return time.perf_counter() - wall, time.process_time() - cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    parser.add_argument('--envs', type=int, default=64)
    parser.add_argument('--steps', type=int, default=1000)
    arguments = parser.parse_args()
    n, steps = arguments.envs, arguments.steps
    sync = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode='sync')
    vector = SensorDeniedPendulumVectorEnv(n)
    zeros = np.zeros((n, 1))

    def run(envs):
        envs.reset(seed=1)
        for _ in range(steps):
            envs.step(zeros)

    run(vector)  # the judge's compiled code loaded once before timing
    results = {name: timed(lambda envs=envs: run(envs)) for name, envs in
               (('sync (scalar envs)', sync), ('vector (batch core)', vector))}
    for name, (wall, cpu) in results.items():
        print(f'{name:20s} {n * steps / wall:10.0f} steps/s wall, {n * steps / cpu:10.0f} CPU')
    (sync_wall, sync_cpu), (vector_wall, vector_cpu) = results.values()
    print(f'vector / sync: {sync_wall / vector_wall:.1f}x wall, {sync_cpu / vector_cpu:.1f}x CPU '
          f'({n} envs, {steps} steps)')


if __name__ == '__main__':
    main()
