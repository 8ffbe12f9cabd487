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
The in-process kinds of cell: ``robustness``, ``learning`` and ``optimize``.

Each kind is a :class:`Kind`: its fields (what a spec may set or sweep, with
defaults), the figures a cell reports (the results table's columns), ``check``
(the same validation as the command line's, for one cell's values) and ``run``
(one cell: values in, figures out, its own files written into a folder). The
graph kind lives in :mod:`pendulum_ros.sweep.graph`.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import fields as dataclass_fields
import json
from pathlib import Path
from typing import Callable

from .spec import choice, existing_file, Field, flag, number, number_pair, text, whole
from ..core.catch_rate import GRID_FIELDS
from ..core.errors import ParameterError
from ..core.estimator import ESTIMATORS, EstimatorSettings
from ..core.files import atomic_write_text
from ..core.learning.config import ACCEPTANCE_RULES, LearnerConfig
from ..core.optimize_settings import OptimizeSettings
from ..core.params import load_params
from ..core.trial_kernel import OUTCOMES
from ..core.uncertainty import load_uncertainty, Uncertainty
from ..paths import default_params_file, default_table_file


@dataclass(frozen=True)
class Kind:
    """
    A kind of cell: fields, figures (results columns), check(values), run(values, folder).

    ``figures`` is a tuple, or a mapping from the ``scenario`` setting to one;
    with ``own_timeout``, ``run`` takes the cell's timeout (s) as a third
    argument and enforces it itself (it runs processes it can stop).
    """

    name: str
    fields: dict
    figures: tuple | dict
    check: Callable[[dict], None]
    run: Callable[..., dict]
    own_timeout: bool = False

    def columns(self, settings: dict) -> tuple:
        """Return the figures a cell of a spec with these ``settings`` reports."""
        if isinstance(self.figures, dict):
            return self.figures[settings['scenario']]
        return self.figures


SEED = Field(whole(), 0, 'seed of the cell (default: the spec seed)')
PARAMS = Field(existing_file, None, 'parameter file (default: the shipped config/pendulum.yaml)')
WORLD = {name: Field(number(), None, f'uncertainty field {name}') for name in GRID_FIELDS}


#: The controllers' estimator (``simulate --estimator ...``); it believes the cell's sensor noise.
ESTIMATOR = {
    'estimator': Field(choice(*ESTIMATORS), 'last_sample', 'state the controllers decide on'),
    'feedback_filter': Field(flag, False, 'with estimator passage: feedback on the estimate'),
    'feedback_predict': Field(flag, False, 'feedback on the sample carried to now (latency)'),
    'bias_gate': Field(number(0.0, 100.0), 0.0, 'sigmas: restart a passage that leans one way'),
}


def estimator_settings(values: dict, uncertainty: Uncertainty) -> EstimatorSettings | None:
    """Return the cell's estimator settings (None: the paper's rule, nothing carried)."""
    changes = {name: values.get(name, field.default) for name, field in ESTIMATOR.items()}
    if changes == {name: field.default for name, field in ESTIMATOR.items()}:
        return None
    return EstimatorSettings.believing(uncertainty, **changes)


def world(values: dict, params_file) -> Uncertainty | None:
    """Return the uncertain world of a cell: the parameter file's, with the cell's fields."""
    changes = {name: values[name] for name in GRID_FIELDS if values.get(name) is not None}
    base = load_uncertainty(params_file or default_params_file())
    return base.replace(**changes, seed=values['seed'])


def parameters(values: dict):
    """Return the model of a cell: its parameter file's, or the shipped one's."""
    return load_params(values.get('params') or default_params_file())


# --------------------------------------------------------------------- robustness

ROBUSTNESS_FIGURES = (
    'trials',
    'caught',
    'catch_rate',
    'catch_rate_low',
    'catch_rate_high',
    'mean_cost_caught',
    *OUTCOMES[1:],
    'undecided',
)


def check_robustness(values: dict) -> None:
    """Refuse an uncertain world or kick range the ``robustness`` command would refuse."""
    from ..core.robustness import TrialScenario

    uncertainty = Uncertainty(**{n: values[n] for n in GRID_FIELDS if values.get(n) is not None})
    TrialScenario(*values['kick_range'])
    estimator_settings(values, uncertainty)


def run_robustness(values: dict, folder: Path) -> dict:
    """Run the cell's Monte Carlo trials; write trials.csv (kick, outcome, tick, cost)."""
    from ..core.protocols import load_table
    from ..core.robustness import batch_trials, summarise_trials, trial_kicks, TrialScenario

    params = parameters(values)
    table = load_table(values.get('table') or default_table_file())
    scenario = TrialScenario(*values['kick_range'])
    kicks = trial_kicks(values['seed'], values['trials'], scenario)
    uncertainty = world(values, values.get('params'))
    settings = estimator_settings(values, uncertainty)
    outcomes = batch_trials(params, table, uncertainty, scenario, kicks, settings=settings)
    lines = ['kick_rad_s,outcome,decided_tick,cost']
    for kick, reason, tick, cost in zip(
        kicks, outcomes.reason, outcomes.decided_tick, outcomes.cost
    ):
        name = OUTCOMES[reason] if reason >= 0 else 'undecided'
        lines.append(f'{kick!r},{name},{tick},{cost!r}')
    atomic_write_text(folder / 'trials.csv', '\n'.join(lines) + '\n')
    summary = summarise_trials(outcomes)
    figures = {key: summary[key] for key in ROBUSTNESS_FIGURES[:6]}
    figures.update({name: summary['outcomes'][name] for name in OUTCOMES[1:]})
    figures['undecided'] = summary['undecided']
    return figures


ROBUSTNESS = Kind(
    'robustness',
    {
        **WORLD,
        'seed': SEED,
        'trials': Field(whole(1, 10**8), 1000, 'trials per cell'),
        'kick_range': Field(number_pair(0.0, 50.0), [1.0, 5.9], 'kick speeds, rad/s'),
        'table': Field(existing_file, None, 'protocol table (default: the shipped one)'),
        'params': PARAMS,
        **ESTIMATOR,
    },
    ROBUSTNESS_FIGURES,
    check_robustness,
    run_robustness,
)

# ----------------------------------------------------------------------- learning

LEARNER_FIELDS = {f.name: f for f in dataclass_fields(LearnerConfig)}
LEARNING_FIGURES = (
    'trials',
    'trips',
    'failed',
    'stuck',
    'recovered',
    'bins_covered',
    'bins_unverified',
    'bins',
    'complete',
    'sim_time',
)


def learner_field(name: str) -> Field:
    """Return the spec field of a LearnerConfig field, converted by the type of its default."""
    default = LEARNER_FIELDS[name].default
    if name == 'strategy':
        convert = text
    elif name == 'acceptance':
        convert = choice(*ACCEPTANCE_RULES)
    elif isinstance(default, bool):
        convert = flag
    else:
        convert = number()
    return Field(convert, None, f'learner {name}')


def learner_config(values: dict) -> LearnerConfig:
    """
    Return the cell's LearnerConfig (refused by it in one line if out of range).

    ``true_plant``: ``LearnerConfig.for_true_plant`` with the cell's fields on top;
    ``noisy_sensor``: ``LearnerConfig.for_noisy_sensor`` (the learner node's parameters).
    """
    make = LearnerConfig
    if values.get('noisy_sensor'):
        make = LearnerConfig.for_noisy_sensor
    elif values.get('true_plant'):
        make = LearnerConfig.for_true_plant
    return make(**{k: values[k] for k in LEARNER_FIELDS if values.get(k) is not None})


def check_learning(values: dict) -> None:
    """Refuse a learner setting, an uncertain world or estimator the learner would refuse."""
    learner_config(values)
    uncertainty = Uncertainty(**{n: values[n] for n in GRID_FIELDS if values.get(n) is not None})
    estimator_settings(values, uncertainty)


def run_learning(values: dict, folder: Path) -> dict:
    """Run one in-process learning session; write learned_table.yaml and learner_state.json."""
    from ..core.learning.session import run_learning_session
    from ..core.protocols import save_table

    uncertainty = world(values, values.get('params'))
    result = run_learning_session(
        parameters(values),
        learner_config(values),
        max_sim_time=values['max_sim_time'],
        uncertainty=uncertainty if uncertainty.active else None,
        settings=estimator_settings(values, uncertainty),
    )
    save_table(result.learner.learned_table(), folder / 'learned_table.yaml')
    result.learner.save(folder / 'learner_state.json')
    summary = result.summary()
    return {key: summary[key] for key in LEARNING_FIGURES}


LEARNING = Kind(
    'learning',
    {
        **{name: learner_field(name) for name in LEARNER_FIELDS if name != 'seed'},
        'true_plant': Field(flag, False, 'learn as for a plant that is not the model'),
        'noisy_sensor': Field(flag, False, 'true_plant through a noisy sensor (wider margins)'),
        **WORLD,
        **ESTIMATOR,
        'seed': SEED,
        'max_sim_time': Field(number(0.0, 1e6, above=True), 7200.0, 'simulated s at most'),
        'params': PARAMS,
    },
    LEARNING_FIGURES,
    check_learning,
    run_learning,
)

# ----------------------------------------------------------------------- optimize

SETTINGS_FIELDS = {f.name: f for f in dataclass_fields(OptimizeSettings)}
OPTIMIZE_FIGURES = ('t1', 'tau', 'cost', 'caught', 'surrogate_value', 'map_minimum')


def optimize_settings(values: dict) -> OptimizeSettings:
    """Return the cell's optimiser settings (whole-number fields stay whole)."""
    changes = {}
    for name, spec_field in SETTINGS_FIELDS.items():
        if values.get(name) is not None:
            value = values[name]
            changes[name] = int(value) if spec_field.type in (int, 'int') else value
    return OptimizeSettings(**changes)


def check_optimize(values: dict) -> None:
    """Refuse a speed of 0 or an optimiser setting out of range."""
    if values.get('speed') in (None, 0.0):
        raise ParameterError("optimize: 'speed' (rad/s, non-zero) must be set or swept")
    optimize_settings(values)


def run_optimize(values: dict, folder: Path) -> dict:
    """Optimise (t1, tau) for the cell's boundary speed; write optimum.json."""
    from ..core.optimize import optimize_speeds

    result = optimize_speeds(
        [values['speed']], parameters(values), optimize_settings(values), seed=values['seed']
    )
    row = result.rows[0]
    figures = {key: getattr(row, key) for key in OPTIMIZE_FIGURES}
    atomic_write_text(folder / 'optimum.json', json.dumps(figures, indent=1) + '\n')
    return figures


OPTIMIZE = Kind(
    'optimize',
    {
        'speed': Field(number(-50.0, 50.0), None, 'boundary speed, rad/s'),
        **{
            name: Field(
                whole() if name in ('hops', 'refine_radius') else number(),
                None,
                f'optimiser {name}',
            )
            for name in SETTINGS_FIELDS
        },
        'seed': SEED,
        'params': PARAMS,
    },
    OPTIMIZE_FIGURES,
    check_optimize,
    run_optimize,
)

KINDS_IN_PROCESS = {kind.name: kind for kind in (ROBUSTNESS, LEARNING, OPTIMIZE)}
