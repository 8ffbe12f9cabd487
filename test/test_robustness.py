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

"""The catch-rate instrument against answers known independently, and batch == reference."""

import csv
import json
import math
import os
import subprocess
import sys

import numpy as np
from pendulum_ros.core.catch_rate import load_sweep, parse_axis
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table, make_table
from pendulum_ros.core.robustness import (
    batch_trials,
    judge_constants,
    reference_trial,
    summarise_trials,
    trial_kicks,
    TrialScenario,
    wilson_interval,
)
from pendulum_ros.core.trial_kernel import (
    CAUGHT,
    judge_tick,
    NOT_RETURNED,
    OUTCOMES,
    TOO_FAST,
    wrap,
)
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_table_file
import pytest

PARAMS = PendulumParams()
TABLE = load_table(default_table_file())
SCENARIO = TrialScenario()


def _batch(uncertainty, trials=400, scenario=SCENARIO):
    kicks = trial_kicks(uncertainty.seed, trials, scenario)
    return batch_trials(PARAMS, TABLE, uncertainty, scenario, kicks)


def test_without_uncertainty_the_shipped_table_catches_every_kick_of_its_range():
    outcomes = _batch(Uncertainty(), trials=2000)
    assert np.all(outcomes.reason == CAUGHT)
    summary = summarise_trials(outcomes)
    assert summary['catch_rate'] == 1.0 and summary['catch_rate_low'] > 0.998


def test_a_friction_that_eats_more_than_a_revolution_of_energy_leaves_nothing_to_catch():
    # 1 N m s/rad takes about c * |theta'| * 2 pi > 18 J per turn at 3 rad/s, more
    # than any kick of 3-5.9 rad/s gives (1/2 v^2 <= 17.4 J above upright).
    scenario = TrialScenario(kick_min=3.0, kick_max=5.9)
    outcomes = _batch(Uncertainty(friction=1.0), scenario=scenario)
    assert np.all(outcomes.reason == NOT_RETURNED)
    assert summarise_trials(outcomes)['catch_rate'] == 0.0


def test_a_noise_free_latency_shorter_than_every_t1_leaves_every_outcome_unchanged():
    # Kicks up to 5.1 rad/s leave view below 5.19 rad/s, where every protocol has
    # t1 >= 39 ms: a 5 ms latency delays no burn (the trigger times it from the stamp).
    scenario = TrialScenario(kick_min=1.0, kick_max=5.1)
    assert min(row.t1 for row in TABLE if row.v_min < 5.19 and row.burns) > 0.005
    plain = _batch(Uncertainty(), scenario=scenario)
    late = _batch(Uncertainty(sensor_latency=0.005), scenario=scenario)
    assert np.array_equal(plain.reason, late.reason) and np.all(late.reason == CAUGHT)


def test_two_runs_with_the_same_seed_are_identical_and_the_seed_matters():
    world = Uncertainty(seed=7, sensor_noise_angle=0.005, sensor_noise_rate=0.05)
    first, again = _batch(world, 200), _batch(world, 200)
    other = _batch(world.replace(seed=8), 200)
    assert np.array_equal(first.reason, again.reason) and np.array_equal(first.cost, again.cost)
    assert not np.array_equal(first.cost, other.cost)


WORLDS = [
    Uncertainty(),
    Uncertainty(seed=1, sensor_noise_angle=0.01, sensor_noise_rate=0.1),
    Uncertainty(seed=2, sensor_latency=0.012, sensor_jitter=0.006, sensor_dropout=0.2),
    Uncertainty(
        seed=3,
        actuator_delay=0.004,
        actuator_gain=0.93,
        torque_noise=0.2,
        disturbance_torque=0.3,
        disturbance_correlation_time=0.05,
    ),
    Uncertainty(seed=4, mass_ratio=1.08, length_ratio=0.95, gravity_ratio=1.02, friction=0.02),
    Uncertainty(
        seed=5,
        sensor_noise_angle=0.002,
        sensor_noise_rate=0.02,
        sensor_noise_growth=3.0,
        sensor_latency=0.003,
        sensor_jitter=0.002,
        sensor_dropout=0.05,
        actuator_delay=0.002,
        torque_noise=0.05,
        disturbance_torque=0.1,
        friction=0.01,
        mass_ratio=1.05,
    ),
]


@pytest.mark.parametrize('world', WORLDS, ids=lambda w: w.describe()[:60])
def test_the_batch_and_the_reference_simulator_agree_trial_by_trial(world):
    kicks = trial_kicks(world.seed, 40, SCENARIO)
    sample = [0, 7, 13, 26, 39]
    batch = batch_trials(PARAMS, TABLE, world, SCENARIO, kicks)
    for i in sample:
        reason, tick, cost = reference_trial(PARAMS, TABLE, world, SCENARIO, kicks[i], i)
        assert (OUTCOMES[batch.reason[i]], batch.decided_tick[i]) == (OUTCOMES[reason], tick)
        assert batch.cost[i] == cost  # same operations in the same order: bit for bit


def test_the_wilson_interval_matches_its_closed_form_values():
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson_interval(5, 10) == pytest.approx((0.23659, 0.76341), abs=1e-5)
    assert wilson_interval(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)


def test_the_kernel_wraps_angles_bit_for_bit_like_python():
    values = np.concatenate(
        [np.random.default_rng(0).uniform(-40, 40, 20000), [0.0, 2 * math.pi, -2 * math.pi]]
    )
    assert all(wrap(v) == v % (2 * math.pi) for v in values.tolist())


def test_a_grid_axis_names_a_field_and_is_range_checked():
    assert parse_axis('friction=0,0.02') == ('friction', [0.0, 0.02])
    with pytest.raises(ParameterError, match="'sensor_latency'.*\\[0, 1\\] s"):
        parse_axis('sensor_latency=0,2')
    with pytest.raises(ParameterError, match='FIELD=V1'):
        parse_axis('seed=1,2')


def test_the_command_writes_json_and_csv_for_every_table_and_grid_point(tmp_path):
    args = ['--trials', '60', '--grid', 'friction=0,0.05', '--grid', 'sensor_latency=0,0.01']
    args += ['--table', str(default_table_file()), '--table', str(default_table_file())]
    args += ['--json', str(tmp_path / 'r.json'), '--csv', str(tmp_path / 'r.csv')]
    result = subprocess.run(
        [sys.executable, '-m', 'pendulum_ros.cli', 'robustness', *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    document = load_sweep(tmp_path / 'r.json')
    assert len(document['points']) == 8 and document['axes']['friction'] == [0.0, 0.05]
    nominal = document['points'][0]
    assert nominal['values'] == {'friction': 0.0, 'sensor_latency': 0.0}
    assert nominal['catch_rate'] == 1.0 and nominal['trials'] == 60
    rows = list(csv.DictReader((tmp_path / 'r.csv').open()))
    assert len(rows) == 8 and float(rows[0]['catch_rate']) == 1.0
    assert 'catch 100.0 % [' in result.stdout
    json.dumps(document)  # plain JSON types only


def test_a_bad_grid_value_is_refused_in_one_line():
    result = subprocess.run(
        [sys.executable, '-m', 'pendulum_ros.cli', 'robustness', '--grid', 'friction=0,20'],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert "'friction'" in line and '[0, 10] N m s/rad' in line


def test_the_compiled_single_protocol_evaluation_equals_the_batch_evaluator_bit_for_bit():
    from pendulum_ros.core.evaluate import evaluate_protocols
    from pendulum_ros.core.trip_kernel import evaluate_protocol

    rng = np.random.default_rng(3)
    for _ in range(60):
        speed = rng.uniform(0.3, 6.5) * rng.choice([-1.0, 1.0])
        t1, tau = rng.uniform(0.0, 1.2), rng.uniform(0.0, 1.0)
        batch = evaluate_protocols(speed, t1, tau, PARAMS, horizon=6.0)
        single = evaluate_protocol(speed, t1, tau, PARAMS, horizon=6.0)
        for name in ('returned', 'caught', 'cost', 'return_time', 'return_theta', 'return_omega'):
            expected, got = getattr(batch, name), getattr(single, name)
            assert got.shape == expected.shape == ()
            assert np.array_equal(got, expected, equal_nan=True), (name, speed, t1, tau)
    with pytest.raises(ValueError, match='non-zero'):
        evaluate_protocol(0.0, 0.1, 0.1, PARAMS)


def test_the_compiled_batch_evaluation_equals_the_numpy_one_on_a_grid_in_both_directions():
    from pendulum_ros.core.evaluate import evaluate_protocols
    from pendulum_ros.core.trip_kernel import evaluate_protocols_compiled

    speeds = np.array([-5.5, -3.0, -1.2, 0.8, 2.6, 4.4, 6.3])[:, None, None]
    t1, tau = np.linspace(0.0, 0.8, 9)[None, :, None], np.linspace(0.0, 0.9, 7)[None, None, :]
    numpy_way = evaluate_protocols(speeds, t1, tau, PARAMS, horizon=5.0)
    compiled = evaluate_protocols_compiled(speeds, t1, tau, PARAMS, horizon=5.0)
    assert numpy_way.caught.any() and not numpy_way.caught.all()
    for name in ('returned', 'caught', 'cost', 'return_time', 'return_theta', 'return_omega'):
        expected, got = getattr(numpy_way, name), getattr(compiled, name)
        assert got.shape == expected.shape == (7, 9, 7)
        assert np.array_equal(got, expected, equal_nan=True), name


def test_without_the_compiler_the_kernel_runs_as_plain_python_with_the_same_results():
    world = Uncertainty(seed=6, sensor_noise_angle=0.002, sensor_latency=0.004, friction=0.01)
    script = (
        'import json, sys\n'
        'from pendulum_ros.core.params import PendulumParams\n'
        'from pendulum_ros.core.protocols import load_table\n'
        'from pendulum_ros.core.robustness import batch_trials, trial_kicks, TrialScenario\n'
        'from pendulum_ros.core.uncertainty import Uncertainty\n'
        'from pendulum_ros.paths import default_table_file\n'
        f'world = Uncertainty(**{world.to_dict()!r})\n'
        'kicks = trial_kicks(world.seed, 3, TrialScenario())\n'
        'o = batch_trials(PendulumParams(), load_table(default_table_file()), world,\n'
        '                 TrialScenario(), kicks)\n'
        'print(json.dumps([o.reason.tolist(), o.decided_tick.tolist(), o.cost.tolist()]))\n'
    )
    env = {**os.environ, 'NUMBA_DISABLE_JIT': '1'}  # numba's own switch: plain Python
    result = subprocess.run(
        [sys.executable, '-c', script], capture_output=True, text=True, timeout=600, env=env
    )
    assert result.returncode == 0, result.stderr
    reason, ticks, costs = json.loads(result.stdout)
    compiled = batch_trials(PARAMS, TABLE, world, SCENARIO, trial_kicks(world.seed, 3, SCENARIO))
    assert reason == compiled.reason.tolist() and ticks == compiled.decided_tick.tolist()
    assert costs == compiled.cost.tolist()


def _judge(path):
    """Feed (angle from upright rad, rate rad/s) tick by tick to the judge: (reason, tick)."""
    constants = judge_constants(PARAMS, SCENARIO)
    state = np.zeros(3, dtype=np.int64)
    for k, (offset, omega) in enumerate(path):
        reason = judge_tick(state, k, offset, omega, constants)
        if reason >= 0:
            return OUTCOMES[reason], k
    return None, len(path)


def test_each_failure_reason_is_given_for_the_state_sequence_that_defines_it():
    # The feedback region at the window edge (theta - pi = -0.3 rad) spans theta' in
    # [0, 1.88] rad/s toward upright; 1 ms ticks; settle window 2 s (2000 ticks).
    out = [(-0.5, 3.0)]  # kicked out of view
    assert _judge(out + [(-0.299, 2.5)]) == ('too_fast', 1)  # back, faster than the band
    assert _judge(out + [(-0.299, -0.5)]) == ('too_slow', 1)  # back, but moving away
    entered = out + [(-0.299, 1.0)]  # back inside the region: entered
    assert _judge(entered + [(-0.31, 1.0)]) == ('fell_out', 2)  # out of view again
    hovering = entered + [(0.05, -0.1)] * 2001  # in the region, never within tolerance
    assert _judge(hovering) == ('settled_late', 2001)
    assert _judge(entered + [(0.005, 0.01)]) == ('caught', 2)
    assert _judge(out + [(-0.5, 3.0)] * 4001) == ('not_returned', 4000)


def test_without_a_burn_every_fast_exit_comes_back_too_fast():
    # Energy is conserved out of view, so a pendulum that left faster than the region's
    # edge speed (1.88 rad/s) returns as fast: no burn, no catch, reason too_fast.
    no_burn = make_table([(0.0, 6.06, 0.0, 0.0)], prefix='N')
    scenario = TrialScenario(kick_min=2.5, kick_max=5.9)
    kicks = trial_kicks(0, 200, scenario)
    outcomes = batch_trials(PARAMS, no_burn, Uncertainty(), scenario, kicks)
    assert np.all(outcomes.reason == TOO_FAST)
