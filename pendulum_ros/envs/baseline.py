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
Score a policy on SensorDeniedPendulum-v0: catches and returns over seeded episodes.

``python -P -m pendulum_ros.envs.baseline [--episodes N] [--first-seed S]`` scores
the paper's Algorithm 1 (:class:`~pendulum_ros.envs.policies.Algorithm1Policy`
with the shipped table) on episodes seeded S, S + 1, ...; :func:`score` does the
same for any policy, a callable from observation to action.
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import dataclass
import sys

import gymnasium as gym
import numpy as np

from .pendulum import ENV_ID
from .policies import Algorithm1Policy


@dataclass(frozen=True)
class Score:
    """Per episode: its return (the negated cost J), its outcome and its length in steps."""

    returns: np.ndarray
    outcomes: tuple[str, ...]
    steps: np.ndarray

    def summary(self) -> str:
        """Return the score as two lines of text."""
        counts = Counter(self.outcomes)
        r = self.returns
        outcomes = ', '.join(f'{name} {n}' for name, n in sorted(counts.items()))
        return (
            f'{len(r)} episodes: {outcomes}\n'
            f'return (-J): mean {r.mean():.1f}, median {np.median(r):.1f}, '
            f'worst {r.min():.1f}, best {r.max():.1f}; steps: mean {self.steps.mean():.0f}, '
            f'longest {self.steps.max()} (1 step = 1 ms)'
        )


def score(env: gym.Env, policy, seeds) -> Score:
    """Run one episode per seed with ``policy`` (its ``reset()`` called first if it has one)."""
    returns, outcomes, steps = [], [], []
    for seed in seeds:
        observation, _ = env.reset(seed=int(seed))
        if hasattr(policy, 'reset'):
            policy.reset()
        total, count = 0.0, 0
        while True:
            observation, reward, terminated, truncated, info = env.step(policy(observation))
            total += reward
            count += 1
            if terminated or truncated:
                break
        returns.append(total)
        outcomes.append(info.get('outcome', 'truncated'))
        steps.append(count)
    return Score(np.array(returns), tuple(outcomes), np.array(steps))


def main(argv: list[str] | None = None) -> int:
    """Score Algorithm 1 on seeded episodes and print the result."""
    parser = argparse.ArgumentParser(
        prog='python -m pendulum_ros.envs.baseline', description=main.__doc__
    )
    parser.add_argument('--episodes', type=int, default=100, help='episodes (default 100)')
    parser.add_argument('--first-seed', type=int, default=0, help='seed of the first (0)')
    arguments = parser.parse_args(argv)
    if not 1 <= arguments.episodes <= 1_000_000:
        parser.error(f'--episodes must be in 1 .. 1000000, got {arguments.episodes}')
    if arguments.first_seed < 0:
        parser.error(f'--first-seed must be >= 0, got {arguments.first_seed}')
    env = gym.make(ENV_ID)
    policy = Algorithm1Policy(env.unwrapped.params)
    seeds = range(arguments.first_seed, arguments.first_seed + arguments.episodes)
    print(f'Algorithm 1, shipped table, seeds {seeds.start}..{seeds.stop - 1}')
    print(score(env, policy, seeds).summary())
    return 0


if __name__ == '__main__':
    sys.exit(main())
