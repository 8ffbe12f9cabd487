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
Sweep specs refused in one line, failed cells recorded, ROS domains never shared.

In process and fast: a bad spec file or option is refused by ``pendulum-ros
sweep`` with exit status 2, one line naming the field, and no sweep folder; a
cell that raises or runs out of time is a failed row with its message, and the
sweep's files say so; a ROS domain lease is exclusive on the host and lasts as
long as any process of the graph that holds it.
"""

import csv
import json
import subprocess
import sys
import time

import pytest

BAD_SPECS = [
    ('kind: nope\naxes: {}\n', "kind: 'nope' must be one of"),
    ('kind: robustness\naxes: {friction: [-1]}\n', 'friction'),
    ('kind: robustness\naxes: {frictoin: [0]}\n', 'axes.frictoin: not a field of kind robustness'),
    ('kind: robustness\naxes: {friction: []}\n', 'axes.friction: must be a non-empty list'),
    ('kind: robustness\naxes: {friction: [0, 0.0]}\n', 'axes.friction: values must be distinct'),
    ('kind: robustness\nsettings: {friction: 0.1}\naxes: {friction: [0]}\n', 'also given'),
    ('kind: robustness\nsettings: {trials: 0}\naxes: {}\n', 'settings.trials'),
    ('kind: robustness\naxes: {friction: ["x"]}\n', "axes.friction: 'x' is not a number"),
    ('kind: robustness\naxes: {}\nextra: 1\n', "unknown key 'extra'"),
    ('kind: robustness\naxes: {table: [missing.yaml]}\n', 'no such file'),
    ('kind: robustness\naxes: {seed: {from: 3, to: 1}}\n', 'axes.seed'),
    ('kind: robustness\ntimeout: 0\naxes: {}\n', 'timeout'),
    ('kind: robustness\naxes: [friction]\n', 'axes: must be a mapping'),
    ('kind: learning\naxes: {strategy: [bisect, nosuch]}\n', 'strategy=nosuch'),
    ('kind: learning\naxes: {v_max: [0.0]}\n', 'v_max=0.0'),
    ('kind: learning\naxes: {acceptance: [settle, maybe]}\n', "axes.acceptance: 'maybe' must be"),
    ('kind: learning\nsettings: {true_plant: 1}\naxes: {}\n', 'settings.true_plant: 1 must be'),
    ('kind: learning\naxes: {floor_search: [true, 2]}\n', 'axes.floor_search: 2 must be'),
    ('kind: robustness\nsettings: {estimator: kalman}\naxes: {}\n', "'kalman' must be one of"),
    ('kind: optimize\naxes: {hops: [1, 2]}\n', "'speed'"),
    ('kind: graph\nsettings: {scenario: learn}\naxes: {kick: [1.0]}\n', "'kick' is not a field"),
    ('kind: graph\naxes: {scenario: [start, learn]}\n', 'axes.scenario'),
    ('kind: [robustness\n', 'not valid YAML'),
    ('kind: robustness\nkind: learning\naxes: {}\n', 'duplicate key'),
    ('- kind\n', 'must be a mapping with kind and axes'),
]


@pytest.mark.parametrize('text, expected', BAD_SPECS)
def test_a_bad_spec_is_one_line_naming_the_field_and_exit_2(text, expected, tmp_path, capsys):
    from pendulum_ros.cli import main

    spec = tmp_path / 'spec.yaml'
    spec.write_text(text)
    out = tmp_path / 'out'
    assert main(['sweep', str(spec), '--out', str(out)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0] and str(spec) in lines[0], lines
    assert not out.exists()


@pytest.mark.parametrize(
    'arguments, expected',
    [
        ([], 'either SPEC.yaml or --resume'),
        (['--resume', '{tmp}'], 'not a sweep folder'),
        (['{spec}', '--scheduler', 'localhost:8786'], 'tcp://HOST:PORT'),
        (['{spec}', '--workers', '0'], 'whole number of workers'),
        (['{spec}', '--retry-failed'], '--retry-failed goes with --resume'),
        (['{spec}', '--out', '{tmp}'], 'exists already'),
        (['{spec}', '--out', '{tmp}/no/such/out'], 'does not exist'),
    ],
)
def test_bad_options_are_one_line_and_exit_2(arguments, expected, tmp_path, capsys):
    from pendulum_ros.cli import main

    spec = tmp_path / 'spec.yaml'
    spec.write_text('kind: robustness\naxes: {friction: [0]}\n')
    argv = [a.format(tmp=tmp_path, spec=spec) for a in arguments]
    assert main(['sweep', *argv]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and expected in lines[0], lines


def learning_task(**values) -> dict:
    from pendulum_ros.sweep.kinds import LEARNING_FIGURES

    settings = {'max_sim_time': 7200.0, 'seed': 1, 'v_min': 0.0, 'v_max': 1.0, **values}
    return {
        'kind': 'learning',
        'cell': 0,
        'coords': {'seed': 1},
        'seed': 1,
        'values': settings,
        'columns': list(LEARNING_FIGURES),
        'timeout': 600.0,
    }


def test_a_cell_that_raises_or_times_out_is_a_failed_row_with_its_message(tmp_path):
    from pendulum_ros.sweep import spec_from_mapping
    from pendulum_ros.sweep.cell import finished_cells, KINDS, run_cell, write_cell
    from pendulum_ros.sweep.results import table_rows, write_results

    raising = learning_task(strategy='no.such.module:Strategy')  # only the worker imports it
    outcome = run_cell(raising)
    assert outcome['status'] == 'failed'
    assert 'no.such.module' in outcome['error'] and '\n' not in outcome['error']
    assert set(outcome['figures'].values()) == {None}
    slow = {**learning_task(), 'timeout': 0.01}
    late = run_cell(slow)
    assert late['status'] == 'failed' and 'did not finish within 0.01 s' in late['error']
    ok = run_cell(learning_task())
    assert ok['status'] == 'ok' and ok['figures']['complete'] is True
    assert 'learned_table.yaml' in ok['files'] and 'learner_state.json' in ok['files']

    spec = spec_from_mapping(
        {'kind': 'learning', 'settings': {'v_max': 1.0}, 'axes': {'seed': [1, 2, 3]}},
        'spec',
        tmp_path,
        KINDS,
    )
    assert write_cell(tmp_path, {**ok, 'cell': 0})
    assert write_cell(tmp_path, {**late, 'cell': 1})
    assert not write_cell(tmp_path, {**ok, 'cell': 1})  # a second outcome is dropped
    rows = table_rows(spec, finished_cells(tmp_path))
    write_results(tmp_path, spec, rows)
    with open(tmp_path / 'results.csv', newline='') as stream:
        table = list(csv.DictReader(stream))
    assert [r['status'] for r in table] == ['ok', 'failed', 'unfinished']
    assert 'did not finish' in table[1]['error'] and table[1]['trials'] == ''
    assert table[0]['trials'] == str(ok['figures']['trials'])
    assert json.loads((tmp_path / 'cells' / '00000' / 'result.json').read_text())['files'] == [
        'learned_table.yaml',
        'learner_state.json',
    ]


def test_a_domain_is_leased_once_and_held_by_every_process_of_its_graph(tmp_path):
    from pendulum_ros.sweep.graph import domain_taken, lease_domain, run_script

    pool = range(40, 43)
    leases = [lease_domain(tmp_path, pool) for _ in pool]
    assert sorted(lease.domain_id for lease in leases) == list(pool)
    with pytest.raises(RuntimeError, match='in use'):
        lease_domain(tmp_path, pool)
    # A lease handed to a process that outlives the lease's owner stays taken.
    child = subprocess.Popen(
        [sys.executable, '-c', 'import time; time.sleep(30)'], pass_fds=(leases[0].fd,)
    )
    leases[0].release()
    assert domain_taken(leases[0].domain_id, tmp_path)
    child.kill()
    child.wait()
    assert not domain_taken(leases[0].domain_id, tmp_path)
    assert lease_domain(tmp_path, pool).domain_id == leases[0].domain_id
    # A script past its timeout is stopped with all its children, which held the lease.
    leases[1].release()
    lease = lease_domain(tmp_path, pool)
    script = ['bash', '-c', 'sleep 30 & sleep 30 & wait']
    start = time.monotonic()
    with pytest.raises(TimeoutError, match='within 0.5 s'):
        run_script(script, tmp_path, lease, timeout=0.5)
    lease.release()
    assert time.monotonic() - start < 20
    assert not domain_taken(lease.domain_id, tmp_path)


def test_a_graph_that_meets_another_graph_in_its_domain_runs_on_another(tmp_path, monkeypatch):
    from pendulum_ros.sweep import graph

    monkeypatch.setenv(graph.DOMAIN_DIR_VARIABLE, str(tmp_path / 'locks'))
    tried = tmp_path / 'tried'
    script = tmp_path / 'fake_start.sh'
    script.write_text(
        '#!/bin/bash\n'
        f'echo "domain $ROS_DOMAIN_ID"\n'
        f'if [ ! -e {tried} ]; then touch {tried}\n'
        '  echo "plant: error: another plant publishes /pendulum/ground_truth: two graphs in '
        'one domain would steer each other"; exit 2\nfi\n'
        'echo \'plant: {"ticks": 10, "samples": 3, "stale": [], "final_state": '
        '{"theta": 3.141592653589793, "omega": 0.0}, "final_theta_unwrapped": 3.14159}\'\n'
    )
    script.chmod(0o755)
    monkeypatch.setattr(graph, 'script_command', lambda values, folder: ([str(script)], None))
    folder = tmp_path / 'cell'
    folder.mkdir()
    figures = graph.run_graph({'scenario': 'start'}, folder, timeout=60)
    first = (folder / 'collision-1.log').read_text()
    assert 'two graphs in one domain' in first
    assert figures['ticks'] == 10 and figures['caught'] is True and figures['revolutions'] == 0
    assert f'domain {figures["domain_id"]}\n' in (folder / 'script.log').read_text()
    assert f'domain {figures["domain_id"]}\n' not in first  # another domain the second time


def spec_tasks(mapping: dict, base) -> list[dict]:
    from pendulum_ros.sweep import spec_from_mapping
    from pendulum_ros.sweep.cell import KINDS
    from pendulum_ros.sweep.runner import tasks_of

    return tasks_of(spec_from_mapping(mapping, 'spec', base, KINDS))


def test_a_robustness_cell_runs_the_estimator_it_names_as_the_command_does(tmp_path):
    """The sweep's estimator fields reach the instrument: its figures are the command's."""
    from pendulum_ros.cli import main
    from pendulum_ros.sweep.cell import run_cell

    noise = {'sensor_noise_angle': 0.003, 'sensor_noise_rate': 0.03, 'trials': 200}
    tasks = spec_tasks(
        {
            'kind': 'robustness',
            'settings': {**noise, 'feedback_filter': True},
            'axes': {'estimator': ['last_sample', 'passage']},
        },
        tmp_path,
    )
    caught = [run_cell(task)['figures']['caught'] for task in tasks]
    out = tmp_path / 'passage.json'
    argv = ['robustness', '--trials', '200', '--sensor-noise', '0.003,0.03', '--estimator',
            'passage', '--feedback-filter', '--json', str(out)]
    assert main(argv) == 0
    [point] = json.loads(out.read_text())['points']
    [row] = point['tables'] if 'tables' in point else [point]
    assert caught[1] == row['caught'], (caught, row)
    # The paper's last-sample rule loses most of these trials at 3 mrad: the field is used.
    assert caught[0] < 0.9 * caught[1], caught


def test_a_learning_cell_with_true_plant_learns_as_for_true_plant_does(tmp_path):
    """``true_plant`` gives ``LearnerConfig.for_true_plant`` with the cell's fields on top."""
    from pendulum_ros.core.learning import LearnerConfig
    from pendulum_ros.core.learning.session import run_learning_session
    from pendulum_ros.core.params import PendulumParams
    from pendulum_ros.core.uncertainty import Uncertainty
    from pendulum_ros.sweep.cell import run_cell

    world = {'friction': 0.02, 'v_min': 0.8, 'v_max': 1.2, 'max_sim_time': 1800.0}
    tasks = spec_tasks(
        {
            'kind': 'learning',
            'settings': world,
            'axes': {'true_plant': [False, True], 'noisy_sensor': [False, True]},
        },
        tmp_path,
    )
    trials = {
        (task['values']['true_plant'], task['values']['noisy_sensor']): run_cell(task)[
            'figures'
        ]['trials']
        for task in tasks
    }

    def direct(make):
        config = make(seed=0, v_min=0.8, v_max=1.2)
        run = run_learning_session(
            PendulumParams(), config, max_sim_time=1800.0,
            uncertainty=Uncertainty(seed=0, friction=0.02),
        )  # fmt: skip
        return run.summary()['trials']

    assert trials[True, False] == direct(LearnerConfig.for_true_plant), trials
    assert trials[False, False] != trials[True, False], trials  # the nominal rules differ
    # noisy_sensor wins over true_plant: for_noisy_sensor (no floor search here) either way
    assert trials[False, True] == trials[True, True] == direct(LearnerConfig.for_noisy_sensor)
    assert trials[True, True] != trials[True, False], trials
