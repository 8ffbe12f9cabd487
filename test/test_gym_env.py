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

"""SensorDeniedPendulum-v0: Gymnasium's checks, seeding, units, the Algorithm-1 baseline."""

import math
import os
import subprocess
import sys
import warnings

import gymnasium as gym
from gymnasium.utils.env_checker import check_env
import numpy as np
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.robustness import batch_trials, trial_kicks, TrialScenario
from pendulum_ros.core.trial_kernel import OUTCOMES
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.envs import (
    Algorithm1Policy,
    ENV_ID,
    ProtocolChoice,
    SensorDeniedPendulumEnv,
    SensorDeniedPendulumVectorEnv,
    TablePolicy,
)
from pendulum_ros.envs.baseline import main as baseline_main
from pendulum_ros.envs.policies import shipped_table
import pytest

PARAMS = PendulumParams()
SCENARIO = TrialScenario()
BATCH_SEED = 2020  # the seeded batch the baseline must catch whole
BATCH = 12  # trials
# What Gymnasium's checker says of any torque range other than [-1, 1] and of an
# unbounded rate: advice, not failures. Anything else it says fails the test.
KNOWN_ADVICE = ('symmetric and normalized space', 'minimum value is -infinity',
                'maximum value is infinity')


def run_episode(env, policy, **reset):
    """Run one episode; return (observations, rewards, outcome, steps)."""
    observation, _ = env.reset(**reset)
    if hasattr(policy, 'reset'):
        policy.reset()
    observations, rewards = [observation], []
    while True:
        observation, reward, terminated, truncated, info = env.step(policy(observation))
        observations.append(observation)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(observations), np.array(rewards), info.get('outcome'), len(rewards)


def checker_warnings(env) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        check_env(env)
    return [str(w.message) for w in caught]


def test_gymnasium_env_checker_passes_with_only_its_advice_on_the_spaces():
    for env, advice in (
        (gym.make(ENV_ID).unwrapped, KNOWN_ADVICE),
        (ProtocolChoice(gym.make(ENV_ID)), KNOWN_ADVICE + ('wrapper applied',)),
    ):
        unexpected = [m for m in checker_warnings(env) if not any(a in m for a in advice)]
        assert not unexpected


def test_registered_by_module_and_id_without_importing_the_package_first():
    code = (
        'import gymnasium as gym\n'
        "env = gym.make('pendulum_ros.envs:SensorDeniedPendulum-v0')\n"
        "vec = gym.make_vec('pendulum_ros.envs:SensorDeniedPendulum-v0', num_envs=3)\n"
        'print(type(env.unwrapped).__name__, type(vec).__name__, vec.num_envs)\n'
    )
    out = subprocess.run(
        [sys.executable, '-P', '-c', code], capture_output=True, text=True, env=os.environ,
        timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == [
        'SensorDeniedPendulumEnv', 'SensorDeniedPendulumVectorEnv', '3'
    ]


def test_spaces_carry_the_benchmarks_units_and_bounds():
    env = SensorDeniedPendulumEnv(PARAMS)
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == -3.0 and env.action_space.high[0] == 3.0  # N m
    assert env.observation_space.shape == (3,)
    assert env.observation_space.dtype == np.float64
    observations, _, _, _ = run_episode(env, lambda obs: np.zeros(1), options={'kick': 4.0})
    visible = observations[:, 2] == 1.0
    assert visible[0] and not visible.all()  # starts in view, then leaves it
    # In view: theta inside the window [pi - 0.3, pi + 0.3] rad; out of view: all zeros.
    assert np.all(np.abs(observations[visible, 0] - math.pi) <= 0.3)
    assert np.all(observations[~visible] == 0.0)
    assert observations[0, 1] == 4.0  # rad/s, the kick itself at t = 0


def test_reward_is_the_negated_cost_integrand_of_the_state_and_clipped_torque():
    env = SensorDeniedPendulumEnv(PARAMS)
    env.reset(options={'kick': 2.5})
    for torque in (0.0, 1.5, -7.0, 3.0):
        theta, omega = env.plant.theta, env.plant.omega
        _, reward, _, _, _ = env.step(np.array([torque]))
        applied = max(-3.0, min(3.0, torque))
        # e = E - E_upright, E = 1/2 m l^2 w^2 + m g l cos(theta), E_upright = -m g l = 10 J
        e = 0.5 * 1.0 * omega**2 + 1.0 * -10.0 * 1.0 * math.cos(theta) - 10.0
        assert reward == pytest.approx(-(1.0 * e**2 + 100.0 * applied**2) * 0.001, rel=1e-12)


def test_same_seed_same_episode_and_different_seeds_differ():
    def rollout(seed):
        env = SensorDeniedPendulumEnv(PARAMS, Uncertainty(sensor_noise_angle=0.002, seed=5))
        env.action_space.seed(seed)
        observation, info = env.reset(seed=seed)
        rows = [observation]
        for _ in range(400):
            observation, reward, terminated, _, _ = env.step(env.action_space.sample())
            rows.append(np.append(observation, reward))
            if terminated:
                break
        return info['kick'], rows

    kick_a, first = rollout(11)
    kick_b, second = rollout(11)
    assert kick_a == kick_b
    assert len(first) == len(second)
    assert all(np.array_equal(a, b) for a, b in zip(first, second))
    kick_c, _ = rollout(12)
    assert kick_c != kick_a
    assert SCENARIO.kick_min <= abs(kick_a) <= SCENARIO.kick_max


def test_algorithm_1_catches_every_trial_of_a_seeded_batch_at_the_instruments_cost():
    kicks = trial_kicks(BATCH_SEED, BATCH, SCENARIO)
    # The catch-rate instrument's compiled kernel judges the same trials independently.
    kernel = batch_trials(PARAMS, shipped_table(), Uncertainty(), SCENARIO, kicks)
    env = gym.make(ENV_ID, params=PARAMS)
    policy = Algorithm1Policy(PARAMS)
    for i, kick in enumerate(kicks):
        _, rewards, outcome, steps = run_episode(env, policy, options={'kick': float(kick)})
        assert outcome == 'caught', f'kick {kick:+.3f} rad/s: {outcome}'
        assert OUTCOMES[kernel.reason[i]] == 'caught'
        assert steps == kernel.decided_tick[i]
        assert -rewards.sum() == pytest.approx(kernel.cost[i], rel=1e-9)


def test_a_burn_never_taken_loses_a_fast_trial():
    env = ProtocolChoice(SensorDeniedPendulumEnv(PARAMS))
    env.reset(options={'kick': 5.0})
    _, _, terminated, _, info = env.step(np.zeros(2))  # t1 = tau = 0 s: no burn
    assert terminated and info['outcome'] == 'too_fast'


def test_protocol_choice_with_the_shipped_table_catches_what_algorithm_1_catches_at_its_cost():
    wrapped = ProtocolChoice(SensorDeniedPendulumEnv(PARAMS))
    raw = SensorDeniedPendulumEnv(PARAMS)
    table_policy, algorithm_1 = TablePolicy(), Algorithm1Policy(PARAMS)
    for seed in range(6):
        observation, info = wrapped.reset(seed=seed)
        assert observation[2] == 1.0  # a decision is taken on a visible sample
        decisions, total, steps = 0, 0.0, info['steps']
        while True:
            observation, reward, terminated, truncated, info = wrapped.step(
                table_policy(observation)
            )
            decisions, total, steps = decisions + 1, total + reward, steps + info['steps']
            if terminated or truncated:
                break
        _, rewards, outcome, raw_steps = run_episode(raw, algorithm_1, seed=seed)
        assert info['outcome'] == outcome == 'caught'
        assert decisions == 1  # one crossing, one protocol, caught on the return
        assert steps == raw_steps
        assert total == pytest.approx(rewards.sum(), rel=1e-12)


def test_vector_env_equals_the_scalar_env_through_ends_and_autoresets():
    n, seed, steps = 4, 30, 2700
    vector = SensorDeniedPendulumVectorEnv(n, PARAMS)
    scalars = [SensorDeniedPendulumEnv(PARAMS) for _ in range(n)]
    observations, _ = vector.reset(seed=seed)
    expected = [env.reset(seed=seed + i)[0] for i, env in enumerate(scalars)]
    policies = [Algorithm1Policy(PARAMS) for _ in range(n)]
    restart = np.zeros(n, dtype=bool)
    ends = 0
    for _ in range(steps):
        # Equal to round-off: numpy's array sin/cos may differ from the scalar ones in the
        # last bit, and the pendulum near upright grows such a difference over a run.
        np.testing.assert_allclose(observations, np.array(expected), rtol=1e-9, atol=1e-9)
        actions = np.array([policy(obs) for policy, obs in zip(policies, observations)])
        observations, rewards, terminated, truncated, infos = vector.step(actions)
        expected = []
        for i, env in enumerate(scalars):
            if restart[i]:  # NEXT_STEP autoreset: this step starts the next episode
                observation, _ = env.reset()
                policies[i].reset()
                reward, done = 0.0, False
            else:
                observation, reward, done, _, info = env.step(actions[i])
                if done:
                    assert infos['outcome'][i] == info['outcome']
                    ends += 1
            expected.append(observation)
            assert rewards[i] == pytest.approx(reward, rel=1e-9, abs=1e-12)
            assert terminated[i] == done
        restart = terminated.copy()
        assert not truncated.any()
    assert ends >= n  # every sub-environment went through at least one end


def test_refused_input_names_what_is_wrong():
    env = SensorDeniedPendulumEnv(PARAMS)
    with pytest.raises(RuntimeError, match='reset'):
        env.step(np.zeros(1))
    with pytest.raises(ValueError, match="'speed'.*allowed: kick"):
        env.reset(options={'speed': 3.0})
    with pytest.raises(ValueError, match="'kick' must be a finite"):
        env.reset(options={'kick': float('nan')})
    env.reset(seed=1)
    with pytest.raises(ValueError, match='finite torque'):
        env.step(np.array([np.inf]))
    with pytest.raises(ValueError, match='model world only'):
        SensorDeniedPendulumVectorEnv(2, PARAMS, uncertainty=Uncertainty(sensor_latency=0.01))


def test_the_baseline_scorer_prints_the_catches_and_refuses_a_bad_count(capsys):
    assert baseline_main(['--episodes', '2', '--first-seed', '3']) == 0
    out = capsys.readouterr().out
    assert 'seeds 3..4' in out and '2 episodes: caught 2' in out
    with pytest.raises(SystemExit) as stop:
        baseline_main(['--episodes', '0'])
    assert stop.value.code == 2
    assert '--episodes must be in 1 .. 1000000, got 0' in capsys.readouterr().err
