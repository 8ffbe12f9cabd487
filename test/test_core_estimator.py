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
The passage estimator against what is known without it.

Truth comes from integrating the model itself (fine steps to the edge); noise is
drawn here, not by the code under test. Checked: the estimate of the boundary
speed and crossing time is unbiased and its reported sigma matches the spread
over many noisy passages; zero noise gives the last-sample rule bit for bit; a
latency shorter than t1 leaves the burn instants unchanged and a late burn says
how late; the compiled kernel equals the reference simulator with the estimator
on; the filtered feedback's command noise is far below the raw one's.
"""

import dataclasses
import math

import numpy as np
from pendulum_ros.core.controller import boundary_state, FeedforwardTrigger
from pendulum_ros.core.dynamics import angular_acceleration, rk4_step
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.estimator import EstimatorSettings, PassageEstimator
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.core.robustness import (
    batch_trials,
    instrument_settings,
    reference_trial,
    trial_kicks,
    TrialScenario,
)
from pendulum_ros.core.sensing import is_visible, Measurement
from pendulum_ros.core.simulator import Kick, simulate
from pendulum_ros.core.uncertainty import Uncertainty
from pendulum_ros.paths import default_table_file
import pytest

PARAMS = PendulumParams()
TABLE = load_table(default_table_file())
PASSAGE = EstimatorSettings(estimator='passage')


def true_crossing(theta, omega, t_ns):
    """Integrate the model in 1 us steps from (theta, omega) at t_ns to the edge: (t s, speed)."""
    h = 1e-6
    t = t_ns * 1e-9
    while True:
        theta_next, omega_next = rk4_step(theta, omega, 0.0, PARAMS, dt=h)
        if not is_visible(theta_next, PARAMS):
            # Linear within the last microsecond.
            edge = math.pi + math.copysign(PARAMS.visible_half_width, omega)
            s = (edge - theta) / omega
            return t + s, omega + float(angular_acceleration(theta, 0.0, PARAMS)) * s
        theta, omega, t = theta_next, omega_next, t + h


def noisy_passage(rng, speed, sigma_angle, sigma_rate, growth):
    """Coast from upright at ``speed``; return the estimator after the last visible sample."""
    believed = {'noise_angle': sigma_angle, 'noise_rate': sigma_rate, 'noise_growth': growth}
    estimator = PassageEstimator(PARAMS, dataclasses.replace(PASSAGE, **believed))
    theta, omega, t_ns = math.pi + 0.02, speed, 0
    dt_ns = PARAMS.control_period_ns
    while True:
        scale = 1.0 + growth * abs(theta - math.pi)  # the sigmas grow away from upright
        sample = Measurement(
            t_ns,
            theta + sigma_angle * scale * rng.standard_normal(),
            omega + sigma_rate * scale * rng.standard_normal(),
        )
        estimator.update(sample)
        theta_next, omega_next = rk4_step(theta, omega, 0.0, PARAMS)
        if not is_visible(theta_next, PARAMS):
            return estimator, (theta, omega, t_ns)
        theta, omega, t_ns = float(theta_next), float(omega_next), t_ns + dt_ns


@pytest.mark.parametrize(
    'speed, sigma_angle, sigma_rate, growth',
    [(4.0, 0.03, 0.3, 0.0), (2.5, 0.01, 0.1, 0.0), (3.0, 0.005, 0.05, 30.0)],
    ids=['fast', 'slow', 'growing-noise'],
)
def test_the_boundary_speed_and_crossing_time_are_unbiased_with_the_reported_sigma(
    speed, sigma_angle, sigma_rate, growth
):
    rng = np.random.default_rng(7)
    speed_errors, time_errors, sigma_speed, sigma_time = [], [], [], []
    for _ in range(300):
        estimator, last = noisy_passage(rng, speed, sigma_angle, sigma_rate, growth)
        crossing = estimator.crossing()
        t_true, v_true = true_crossing(*last)
        speed_errors.append(crossing.boundary_speed - v_true)
        time_errors.append(crossing.crossing_time_ns * 1e-9 - t_true)
        sigma_speed.append(crossing.sigma_speed)
        sigma_time.append(crossing.sigma_time)
    for errors, sigmas in ((speed_errors, sigma_speed), (time_errors, sigma_time)):
        errors = np.array(errors)
        spread = errors.std()
        # Unbiased: the mean error is within 4 standard errors of zero.
        assert abs(errors.mean()) <= 4.0 * spread / math.sqrt(len(errors)), errors.mean()
        # Calibrated: the reported sigma is the spread, to the sampling error of 300 passages.
        assert 0.8 <= np.mean(sigmas) / spread <= 1.25, (np.mean(sigmas), spread)
    # ...and far better than one sample: at least 5x below the sensor's rate sigma.
    assert np.std(speed_errors) < sigma_rate * (1.0 + growth * 0.3) / 5


@pytest.mark.parametrize(
    'world',
    [{}, {'sensor_latency': 0.02, 'sensor_dropout': 0.1, 'seed': 4}],
    ids=['model', 'late-and-lossy'],
)
def test_without_noise_the_passage_estimator_is_the_last_sample_rule_bit_for_bit(world):
    uncertainty = Uncertainty(**world)
    runs = [
        simulate(
            PARAMS,
            TABLE,
            (math.pi, 0.0),
            3.0,
            [Kick(0.5, kick)],
            uncertainty=uncertainty,
            settings=settings,
        )
        for kick in (3.0, -4.4)
        for settings in (None, EstimatorSettings.believing(uncertainty, estimator='passage'))
    ]
    for paper, passage in (runs[0:2], runs[2:4]):
        assert paper.firings and paper.firings == passage.firings
        np.testing.assert_array_equal(paper.trajectory.torque, passage.trajectory.torque)
        np.testing.assert_array_equal(paper.trajectory.theta, passage.trajectory.theta)
        assert paper.cost == passage.cost


def held_with_an_untold_torque(pump, bias_gate, seconds=20.0):
    """
    Hold the pendulum upright under the filter's feedback plus ``pump`` N m it is not told.

    The pump is a 0.5 Hz sine (a learner's, in view); the noise (0.01 rad, 0.1 rad/s) is
    drawn here. Returns (passages begun, RMS (angle rad, rate rad/s) error of the last 5 s).
    """
    rng = np.random.default_rng(1)
    settings = EstimatorSettings.believing(
        Uncertainty(sensor_noise_angle=0.01, sensor_noise_rate=0.1),
        estimator='passage',
        bias_gate=bias_gate,
    )
    estimator = PassageEstimator(PARAMS, settings)
    theta, omega, t_ns = math.pi + 0.01, 0.0, 0
    started, errors = 0, []
    for k in range(int(seconds / PARAMS.control_period)):
        sample = Measurement(
            t_ns, theta + 0.01 * rng.standard_normal(), omega + 0.1 * rng.standard_normal()
        )
        estimate = estimator.update(sample)
        started += estimator.started
        errors.append((estimate.theta - theta, estimate.omega - omega))
        # The plant holds the feedback the filter models, plus the pump it does not know of.
        torque = estimator.held_torque + pump * math.sin(2.0 * math.pi * k / 2000)
        torque = min(max(torque, -PARAMS.max_torque), PARAMS.max_torque)
        theta, omega = (float(x) for x in rk4_step(theta, omega, torque, PARAMS))
        t_ns += PARAMS.control_period_ns
    return started, np.sqrt((np.array(errors[-5000:]) ** 2).mean(axis=0))


def test_the_bias_test_restarts_a_filter_told_nothing_of_a_torque_and_never_a_right_one():
    # A right model: 20 s of samples (400 windows), no restart but the first sample.
    started, errors = held_with_an_untold_torque(0.0, bias_gate=5.0)
    assert started == 1
    np.testing.assert_array_equal(errors, held_with_an_untold_torque(0.0, bias_gate=0.0)[1])
    # A torque it is not told of: without the test the filter, certain of its model
    # (no process noise), keeps one passage and lags the truth by about the sensor's
    # sigma; with it, it restarts from the samples and follows them.
    plain_started, plain = held_with_an_untold_torque(1.0, bias_gate=0.0)
    gated_started, gated = held_with_an_untold_torque(1.0, bias_gate=5.0)
    assert plain_started <= 2 and gated_started >= 10
    assert plain[0] > 0.01 and gated[0] < plain[0] / 3
    assert gated[1] < plain[1] / 2


def in_force(result):
    """Return the firings that reached their burn (each passage's last one)."""
    return [f for f in result.firings if f.burns][-1:]


@pytest.mark.parametrize('settings', [None, PASSAGE], ids=['last_sample', 'passage'])
def test_a_latency_shorter_than_t1_leaves_the_burn_instants_unchanged(settings):
    # From a coasting state (out of the feedback region): nothing acts before the firing.
    start = (math.pi + 0.05, 3.4)
    noise = {'seed': 2, 'sensor_noise_angle': 0.005, 'sensor_noise_rate': 0.05}
    runs = {}
    for latency in (0.0, 0.02):
        world = Uncertainty(**noise, sensor_latency=latency)
        chosen = None if settings is None else EstimatorSettings.believing(world, **{
            'estimator': 'passage'
        })
        runs[latency] = simulate(PARAMS, TABLE, start, 1.0, uncertainty=world, settings=chosen)
    fired = {latency: in_force(run) for latency, run in runs.items()}
    assert fired[0.0] and fired[0.0][0].t1 > 0.02
    assert [(f.burn_start_ns, f.burn_end_ns) for f in fired[0.02]] == [
        (f.burn_start_ns, f.burn_end_ns) for f in fired[0.0]
    ]
    assert all(f.late_ns == 0 for f in fired[0.0] + fired[0.02])


def test_a_burn_decided_after_its_start_reports_how_late():
    table = dataclasses.replace(
        TABLE, protocols=tuple(dataclasses.replace(p, t1=0.0) for p in TABLE.protocols)
    )
    theta, omega = boundary_state(3.4, PARAMS)
    sample = Measurement(1_000_000_000, theta - 0.001, omega)
    on_time = FeedforwardTrigger(PARAMS, table).on_sample(sample).fired
    late = FeedforwardTrigger(PARAMS, table).on_sample(sample, now_ns=1_020_000_000).fired
    assert on_time.late_ns == 0 and on_time.burns
    # The same burn, timed from the stamp, started 20 ms after the stamp less the
    # crossing's offset: that is how late it is.
    assert (late.burn_start_ns, late.burn_end_ns) == (on_time.burn_start_ns, on_time.burn_end_ns)
    assert late.late_ns == 1_020_000_000 - on_time.burn_start_ns > 19_000_000


WORLDS = [
    {'seed': 3, 'sensor_noise_angle': 0.03, 'sensor_noise_rate': 0.3},
    {
        'seed': 5,
        'sensor_noise_angle': 0.01,
        'sensor_noise_rate': 0.1,
        'sensor_noise_growth': 3.0,
        'sensor_latency': 0.003,
        'sensor_jitter': 0.002,
        'sensor_dropout': 0.1,
        'friction': 0.01,
    },
]


@pytest.mark.parametrize(
    'world, bias_gate',
    [(WORLDS[0], 0.0), (WORLDS[1], 0.0), (WORLDS[1], 3.0)],
    ids=['noise', 'everything', 'everything, bias test'],
)
def test_the_passage_kernel_and_the_reference_simulator_agree_trial_by_trial(world, bias_gate):
    uncertainty = Uncertainty(**world)
    scenario = TrialScenario()
    settings = instrument_settings(
        EstimatorSettings(estimator='passage', feedback_filter=True, bias_gate=bias_gate),
        uncertainty,
    )
    kicks = trial_kicks(uncertainty.seed, 3, scenario)
    batch = batch_trials(PARAMS, TABLE, uncertainty, scenario, kicks, settings=settings)
    for i, kick in enumerate(kicks):
        reason, tick, cost = reference_trial(
            PARAMS, TABLE, uncertainty, scenario, kick, i, settings
        )
        assert (reason, tick) == (batch.reason[i], batch.decided_tick[i])
        assert cost == batch.cost[i]
    if bias_gate:  # in use: the friction the model lacks restarts passages, other costs
        plain = dataclasses.replace(settings, bias_gate=0.0)
        other = batch_trials(PARAMS, TABLE, uncertainty, scenario, kicks, settings=plain)
        assert (other.cost != batch.cost).any()


LATE_WORLDS = {
    'latency': ({'seed': 4, 'sensor_latency': 0.02}, 'last_sample'),
    'latency and noise': (
        {
            'seed': 6,
            'sensor_noise_angle': 0.005,
            'sensor_noise_rate': 0.05,
            'sensor_latency': 0.015,
            'sensor_jitter': 0.003,
            'sensor_dropout': 0.05,
        },
        'passage',
    ),
}


@pytest.mark.parametrize('world, estimator', LATE_WORLDS.values(), ids=list(LATE_WORLDS))
def test_the_kernel_carries_late_samples_to_now_as_the_reference_simulator_does(world, estimator):
    uncertainty = Uncertainty(**world)
    scenario = TrialScenario(kick_min=0.5, kick_max=4.0, return_time=2.0, settle_time=1.0)
    template = EstimatorSettings(
        estimator=estimator, feedback_filter=estimator == 'passage', feedback_predict=True
    )
    settings = instrument_settings(template, uncertainty)
    kicks = trial_kicks(uncertainty.seed, 2, scenario)
    batch = batch_trials(PARAMS, TABLE, uncertainty, scenario, kicks, settings=settings)
    for i, kick in enumerate(kicks):
        reason, tick, cost = reference_trial(
            PARAMS, TABLE, uncertainty, scenario, kick, i, settings
        )
        assert (reason, tick) == (batch.reason[i], batch.decided_tick[i])
        assert cost == batch.cost[i]
    # The carrying is in use: without it the same trials cost otherwise (other torques).
    plain = batch_trials(
        PARAMS, TABLE, uncertainty, scenario, kicks,
        settings=dataclasses.replace(settings, feedback_predict=False),
    )  # fmt: skip
    assert (plain.cost != batch.cost).any()


def late_hold(settings, latency=0.02, duration=4.0):
    """Hold a pendulum released 0.05 rad from upright under sensor latency; return the run."""
    world = Uncertainty(seed=1, sensor_latency=latency)
    return simulate(
        PARAMS, TABLE, (math.pi + 0.05, 0.0), duration, uncertainty=world, settings=settings
    )


def test_feedback_carried_to_now_comes_to_rest_where_the_raw_sample_chatters_at_u_max():
    raw = late_hold(None)
    carried = late_hold(EstimatorSettings(feedback_predict=True))
    last_second = slice(-1000, None)
    # K = [1000, 309.9] on a 20 ms old sample: a limit cycle, the command switching
    # between the actuator's limits for ever.
    assert np.std(raw.trajectory.torque[last_second]) > 1.0
    assert np.abs(raw.trajectory.torque[last_second]).max() == PARAMS.max_torque
    # Carried to the tick it acts at, the same law brings it to rest.
    assert np.abs(carried.trajectory.torque[last_second]).max() < 1e-3
    assert abs(carried.final_state[0] - math.pi) < 1e-5 and abs(carried.final_state[1]) < 1e-4


def test_without_latency_carrying_the_sample_to_now_changes_nothing():
    plain = simulate(PARAMS, TABLE, (math.pi, 0.0), 3.0, [Kick(0.0, 2.6)])
    carried = simulate(
        PARAMS, TABLE, (math.pi, 0.0), 3.0, [Kick(0.0, 2.6)],
        settings=EstimatorSettings(feedback_predict=True),
    )  # fmt: skip
    assert plain.firings == carried.firings
    assert np.array_equal(plain.trajectory.theta, carried.trajectory.theta)
    assert np.array_equal(plain.trajectory.torque, carried.trajectory.torque)


def test_the_filtered_feedback_holds_upright_with_far_less_command_noise():
    world = Uncertainty(seed=1, sensor_noise_angle=0.01, sensor_noise_rate=0.1)
    torques = {}
    for filtered in (False, True):
        settings = EstimatorSettings.believing(
            world, estimator='passage', feedback_filter=filtered
        )
        run = simulate(PARAMS, TABLE, (math.pi, 0.0), 2.0, uncertainty=world, settings=settings)
        torques[filtered] = run.trajectory.torque[500:]
        assert abs(run.final_state[0] - math.pi) < 0.05
    # Raw: 10 N m of command noise against a 3 N m actuator, i.e. saturated chatter.
    assert np.std(torques[False]) > 1.0
    assert np.std(torques[True]) < 0.1 * np.std(torques[False])


def test_firing_on_certainty_decides_before_the_edge_and_keeps_its_firing():
    world = Uncertainty(seed=2, sensor_noise_angle=0.01, sensor_noise_rate=0.1)
    settings = EstimatorSettings.believing(world, estimator='passage', certainty=0.05)
    run = simulate(PARAMS, TABLE, (math.pi + 0.05, 3.4), 0.5, uncertainty=world, settings=settings)
    margin = EstimatorSettings.believing(world, estimator='passage')
    edge = simulate(PARAMS, TABLE, (math.pi + 0.05, 3.4), 0.5, uncertainty=world, settings=margin)
    assert len(run.firings) == 1  # decided once, kept for the passage
    assert run.firings[0].sigma_speed <= 0.05
    # It came earlier than the last samples' firings of the fixed-window rule, and
    # chose the same protocol.
    assert run.firings[0].sigma_speed > edge.firings[-1].sigma_speed
    assert run.firings[0].protocol_name == edge.firings[-1].protocol_name


@pytest.mark.parametrize(
    'changes, named',
    [
        ({'estimator': 'kalman'}, 'estimator'),
        ({'noise_angle': -0.1}, 'noise_angle'),
        ({'margin': 11.0}, 'margin'),
        ({'certainty': float('nan')}, 'certainty'),
        ({'feedback_predict': 'yes'}, 'feedback_predict'),
    ],
)
def test_bad_estimator_settings_are_refused_naming_the_setting(changes, named):
    with pytest.raises(ParameterError, match=named):
        EstimatorSettings(**changes)
