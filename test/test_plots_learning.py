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
`pendulum-ros plot RUN` on a recorded learning session draws the paper's Fig. 5.

One session per module (1.6-2.4 rad/s, seed 1: about 20 s wall):
recorder, feedback, feedforward, learner and plant as real processes in lockstep,
the way scripts/learn.sh starts them, recorded as MCAP.
"""

import json
import os
import signal
from types import SimpleNamespace

from graph_harness import start, stop
import numpy as np
from pendulum_ros.cli import main
from pendulum_ros.cli.plot import plot_learning
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.paths import default_params_file, default_table_file
from pendulum_ros.plotting.learning import learning_figure
from pendulum_ros.recording.learning import is_learning_run, LEARNER_COMMAND_TOPIC, learner_record
from pendulum_ros.recording.run import load_run
import pytest

pytest.importorskip('pendulum_ros.nodes.learner')

PARAMS = load_params(default_params_file())
V_MIN, V_MAX = 1.6, 2.4


@pytest.fixture(scope='module')
def learning_session(tmp_path_factory):
    # A domain of its own, as the ros_env fixture gives each test (that one is per test,
    # this session is shared by the module's tests; same helper as test_recording_graph).
    from conftest import fresh_domain_id

    env = {**os.environ, 'PYTHONUNBUFFERED': '1', 'ROS_DOMAIN_ID': str(fresh_domain_id())}
    folder = tmp_path_factory.mktemp('learning_session')
    logs = folder / 'logs'
    logs.mkdir()
    processes = {
        'recorder': start(
            'recorder', env, logs, use_sim_time=True, output=str(folder / 'recording')
        ),
        'feedback': start('feedback', env, logs, use_sim_time=True, wait_for_recorders=1),
        'feedforward': start('feedforward', env, logs, use_sim_time=True, wait_for_recorders=1),
        'learner': start(
            'learner',
            env,
            logs,
            use_sim_time=True,
            v_min=V_MIN,
            v_max=V_MAX,
            seed=1,
            wait_for_recorders=1,
            state_file=str(folder / 'learner_state.json'),
            output_dir=str(folder),
        ),
        'plant': start(
            'plant',
            env,
            logs,
            clock_mode='lockstep',
            command_sources=['feedback', 'feedforward', 'learner'],
            stale_timeout=30.0,
            wait_for_recorders=1,
        ),
    }
    try:
        processes['learner'].wait(timeout=90)
    finally:
        for name in (
            'learner',
            'plant',
            'feedback',
            'feedforward',
            'recorder',
        ):  # recorder last: it takes what is left
            stop(processes[name], sig=signal.SIGTERM)
    assert (folder / 'learner_summary.json').exists(), (logs / 'learner.log').read_text()[-3000:]
    return folder


def test_a_learning_recording_is_plotted_as_fig5_in_png_and_svg(
    learning_session, tmp_path, capsys
):
    for suffix in ('.png', '.svg'):
        out = tmp_path / f'fig5{suffix}'
        assert (
            main(['plot', str(learning_session / 'recording'), '--out', str(out), '--json']) == 0
        )
        info = json.loads(capsys.readouterr().out)
        assert info['figure'] == 'fig5' and info['learned_rows'] == len(
            load_table(learning_session / 'learned_table.yaml')
        )
        assert out.stat().st_size > 20_000
    assert (tmp_path / 'fig5.png').read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert b'<svg' in (tmp_path / 'fig5.svg').read_bytes()[:1000]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        'fig5.png',
        'fig5.svg',
    ]  # nothing half-written left


def test_fig5_draws_one_bar_per_learned_row_and_the_learning_curve_ends_at_the_trial_count(
    learning_session,
):
    run = load_run(learning_session / 'recording')
    assert is_learning_run(run)
    learned = load_table(learning_session / 'learned_table.yaml')
    summary = json.loads((learning_session / 'learner_summary.json').read_text())
    stored = json.loads((learning_session / 'learner_state.json').read_text())['trials']
    result = learning_figure(run, PARAMS, load_table(default_table_file()), 'shipped table')
    data, figure = result.data, result.figure
    # (b): a bar per learned row, at its t1 .. t1 + tau, and drawn as such
    assert [(b[1], b[2], b[3], b[4]) for b in data['bars']] == [
        (r.v_min, r.v_max, r.t1, r.tau) for r in learned
    ]
    bars_axis = figure.axes[1]
    patches = [p for p in bars_axis.patches if p.get_gid() == 'learned_protocol']
    assert len(patches) == len(learned)
    for patch, row in zip(patches, learned):
        assert patch.get_x() == pytest.approx(row.t1) and patch.get_width() == pytest.approx(
            max(row.tau, 0.004)
        )
    # (c), (d): designed trials 1..N, N = the learner's count; all of the range covered at the end
    designed = [t for t in stored if t['purpose'] != 'free']
    assert (
        data['trials'] == list(range(1, summary['trials'] + 1))
        and len(designed) == summary['trials']
    )
    assert data['trips'] == summary['trips'] == len(stored)
    assert data['covered'][-1] == pytest.approx(V_MAX - V_MIN)
    assert np.all(np.diff(data['covered']) >= 0)
    # a finished bin has a protocol: never more finished than the learner's published count,
    # equal at the end
    assert np.all(np.array(data['bins_finished']) <= np.array(data['bins_covered']))
    assert (
        data['bins_finished'][-1]
        == data['bins_covered'][-1]
        == summary['bins_covered']
        == len(learned)
    )
    assert data['cost'] == pytest.approx([t['estimated_cost'] for t in designed])
    cover_axis = figure.axes[2]
    assert cover_axis.lines[0].get_xdata()[-1] == summary['trials']
    assert cover_axis.get_xlim()[1] >= summary['trials']
    # (a): burns and the learner's energy servo are both there
    assert data['samples_burning'] > 0 and data['samples_learner'] > 0
    assert data['state_source'] == 'ground truth'
    import matplotlib.pyplot as plt

    plt.close(figure)


def test_fig5_can_show_the_offline_optimum_at_the_row_centres(learning_session, tmp_path):
    run = load_run(learning_session / 'recording')
    data = plot_learning(run, tmp_path / 'fig5.pdf', PARAMS, None, optimum=True)
    speeds, t1, tau, caught = data['optimum']
    # The learner split 1.6-2.0 at its no-burn limit (1.85 rad/s):
    # rows 1.6-1.85, 1.85-2.0, 2.0-2.4.
    learned = load_table(learning_session / 'learned_table.yaml')
    assert [(r.v_min, r.v_max) for r in learned] == [(1.6, 1.85), (1.85, 2.0), (2.0, 2.4)]
    assert speeds == pytest.approx([1.725, 1.925, 2.2]) and all(caught)
    assert (
        tau[0] == 0.0 and tau[1] > 0.0 and tau[2] > tau[1]
    )  # no burn needed at 1.725 rad/s, longer ones above 1.88
    assert (tmp_path / 'fig5.pdf').read_bytes()[:5] == b'%PDF-'


def test_only_a_run_with_learner_topics_is_a_learning_run():
    def fake(*topics):
        return SimpleNamespace(mcap=SimpleNamespace(topics=lambda: dict.fromkeys(topics)))

    assert not is_learning_run(
        fake('/joint_states', '/pendulum/command/feedforward', '/pendulum/feedforward/events')
    )
    assert is_learning_run(fake('/joint_states', LEARNER_COMMAND_TOPIC))
    assert is_learning_run(fake('/pendulum/learner/events'))


def test_the_learner_record_of_the_session_has_its_table_and_summary(learning_session):
    record = learner_record(load_run(learning_session / 'recording'))
    assert record.summary == json.loads((learning_session / 'learner_summary.json').read_text())
    assert [(r.v_min, r.v_max, r.t1, r.tau) for r in record.table] == [
        (r.v_min, r.v_max, r.t1, r.tau)
        for r in load_table(learning_session / 'learned_table.yaml')
    ]
