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

"""The uncertain world: off by default, validated, seeded, each effect doing what it says."""

import math
import re

import numpy as np
from pendulum_ros.core.dynamics import rk4_step
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.params import load_params, PendulumParams
from pendulum_ros.core.plant import Plant
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.core.uncertainty import (
    load_uncertainty,
    true_rk4_step,
    Uncertainty,
    UNCERTAINTY_SPECS,
)
from pendulum_ros.core.world import UncertainWorld
from pendulum_ros.paths import default_params_file, default_table_file
import pytest

PARAMS = PendulumParams()
TABLE = load_table(default_table_file())
UPRIGHT = (math.pi, 0.0)
FIG4 = [Kick(0.5, 3.0)]


def _run(uncertainty, duration=4.0, kicks=FIG4):
    return simulate(PARAMS, TABLE, UPRIGHT, duration, kicks, uncertainty=uncertainty)


def test_everything_is_off_by_default_and_in_the_shipped_file():
    assert not Uncertainty().active
    assert load_uncertainty(default_params_file()) == Uncertainty()
    assert load_params(default_params_file()) == PendulumParams()


def test_with_everything_off_the_run_is_bit_for_bit_the_model_run():
    plain = _run(None)
    off = _run(Uncertainty(seed=5))
    for name in ('theta', 'omega', 'torque', 'mode', 'visible'):
        assert np.array_equal(getattr(plain.trajectory, name), getattr(off.trajectory, name))
    assert off.uncertainty is None and plain.cost == off.cost


def test_without_friction_the_true_plant_step_is_bit_for_bit_the_model_step():
    rng = np.random.default_rng(0)
    theta, omega, torque = (
        rng.uniform(-7, 7, 1000),
        rng.uniform(-6, 6, 1000),
        rng.uniform(-3, 3, 1000),
    )
    model = rk4_step(theta, omega, torque, PARAMS)
    true = true_rk4_step(theta, omega, torque, -10.0, 1.0, 0.0, 0.001)
    assert np.array_equal(model[0], true[0]) and np.array_equal(model[1], true[1])


@pytest.mark.parametrize(
    'field, value',
    [
        ('sensor_noise_angle', -0.1),
        ('sensor_latency', 2.0),
        ('sensor_dropout', 1.5),
        ('friction', math.nan),
        ('mass_ratio', 0.0),
        ('disturbance_correlation_time', 0.0),
        ('seed', -1),
    ],
)
def test_a_bad_field_is_refused_in_one_line_naming_it_and_its_range(field, value):
    with pytest.raises(ParameterError) as error:
        Uncertainty(**{field: value})
    message = str(error.value)
    spec = UNCERTAINTY_SPECS[field]
    assert '\n' not in message and f"'{field}'" in message
    low, high = re.search(r'\[(\S+), (\S+)\]', message).groups()  # the range as written
    assert (float(low), float(high)) == (spec.minimum, spec.maximum)


def test_an_unknown_field_in_the_file_group_is_refused(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    uncertainty:\n      frction: 0.1\n')
    with pytest.raises(ParameterError, match="unknown uncertainty field.*'frction'"):
        load_uncertainty(path)
    path.write_text(
        '/**:\n  ros__parameters:\n    mass: 1.0\n    uncertainty:\n      friction: 0.1\n'
    )
    assert load_uncertainty(path).friction == 0.1 and load_params(path) == PendulumParams()


def test_two_runs_with_the_same_seed_are_identical_and_another_seed_differs():
    world = Uncertainty(seed=3, sensor_noise_angle=0.01, sensor_noise_rate=0.1, torque_noise=0.05)
    first, again, other = _run(world), _run(world), _run(world.replace(seed=4))
    assert np.array_equal(first.trajectory.theta, again.trajectory.theta)
    assert not np.array_equal(first.trajectory.theta, other.trajectory.theta)


def _samples(uncertainty, ticks=200, state=(math.pi + 0.1, 0.0)):
    world = UncertainWorld(PARAMS, uncertainty)
    return [world.sense(k, k * 1_000_000, *state) for k in range(ticks)]


def test_enabling_one_effect_leaves_the_random_numbers_of_another_unchanged():
    noise = Uncertainty(seed=1, sensor_noise_angle=0.02)
    alone = [s[0].theta for s in _samples(noise)]
    with_more = _samples(noise.replace(sensor_noise_rate=0.3, torque_noise=1.0, friction=0.1))
    assert alone == [s[0].theta for s in with_more]
    spread = np.std(np.array(alone) - (math.pi + 0.1))
    assert 0.015 < spread < 0.025  # sigma = 0.02 rad


def test_noise_grows_with_the_distance_from_upright():
    far = _samples(
        Uncertainty(sensor_noise_rate=0.1, sensor_noise_growth=10.0), 400, (math.pi + 0.2, 0.0)
    )
    spread = np.std([s[0].omega for s in far])
    assert 0.25 < spread < 0.35  # 0.1 * (1 + 10 * 0.2)


def test_a_late_sample_arrives_latency_later_stamped_with_its_instant():
    delivered = _samples(Uncertainty(sensor_latency=0.02), ticks=40)
    assert all(d == [] for d in delivered[:20])
    assert [s.t_ns for s in delivered[20]] == [0] and delivered[39][0].t_ns == 19_000_000


def test_jitter_keeps_the_order_and_never_delivers_early():
    delivered = _samples(Uncertainty(sensor_latency=0.005, sensor_jitter=0.01, seed=2), ticks=500)
    stamps = [(k, s.t_ns) for k, arrived in enumerate(delivered) for s in arrived]
    assert [t for _, t in stamps] == sorted(t for _, t in stamps)
    assert all(k * 1_000_000 - t >= 5_000_000 for k, t in stamps)
    assert max(k * 1_000_000 - t for k, t in stamps) > 10_000_000  # some jitter happened
    assert any(len(arrived) > 1 for arrived in delivered)  # queued samples arrive together


def test_dropouts_lose_about_their_share_of_samples_and_a_certain_dropout_all_of_them():
    kept = sum(len(d) for d in _samples(Uncertainty(sensor_dropout=0.3), ticks=2000))
    assert 1300 < kept < 1500
    assert all(d == [] for d in _samples(Uncertainty(sensor_dropout=1.0)))


def test_the_actuator_delays_scales_and_the_disturbance_acts_only_out_of_view():
    world = UncertainWorld(PARAMS, Uncertainty(actuator_delay=0.003, actuator_gain=0.5))
    applied = [world.applied_torque(k, float(k + 1), math.pi) for k in range(6)]
    assert applied == [0.0, 0.0, 0.0, 0.5, 1.0, 1.5]
    out = UncertainWorld(
        PARAMS, Uncertainty(disturbance_torque=0.2, disturbance_correlation_time=0.05)
    )
    torques = np.array([out.applied_torque(k, 0.0, 0.0) for k in range(20000)])
    assert 0.15 < np.std(torques) < 0.25
    lag = np.corrcoef(torques[:-50], torques[50:])[0, 1]
    assert abs(lag - math.exp(-1.0)) < 0.1  # correlation e^(-50 ms / T)
    seen = UncertainWorld(PARAMS, Uncertainty(disturbance_torque=0.2))
    assert all(seen.applied_torque(k, 0.0, math.pi) == 0.0 for k in range(100))


def test_friction_takes_energy_out_and_mismatch_changes_the_swing():
    def swing(uncertainty):
        plant = Plant(PARAMS, (0.5, 0.0), uncertainty=uncertainty)
        for _ in range(3000):
            plant.begin_tick()
            plant.advance(0.0)
        return plant.theta, plant.omega

    nominal = swing(None)
    damped = swing(Uncertainty(friction=0.5))
    longer = swing(Uncertainty(length_ratio=1.1))
    energy = [0.5 * w * w - 10.0 * math.cos(t) for t, w in (nominal, damped)]
    assert energy[1] < energy[0] - 0.1
    assert abs(longer[0] - nominal[0]) > 0.01
    heavier = swing(Uncertainty(mass_ratio=2.0))  # unforced: the mass cancels
    assert heavier == pytest.approx(nominal, abs=1e-12)


def test_the_simulator_hands_late_samples_to_the_controller_and_names_the_world_in_the_story():
    from pendulum_ros.core.story import run_story

    world = Uncertainty(seed=3, sensor_latency=0.002, friction=0.01)
    result = _run(world)
    assert result.uncertainty == world
    story = run_story(result, FIG4, TABLE, 'table.yaml')
    assert 'uncertainty: sensor_latency = 0.002 s, friction = 0.01 N m s/rad (seed 3)' in story
