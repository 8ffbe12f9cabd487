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
Online learning of feedforward protocols from what the sensor sees.

The paper's continuous exploration (section "Learning timing-triggered
control", Fig. 5), done without resetting the simulation: every trip out of
view is a trial of one (t1, tau) for the velocity bin the pendulum left in.
The modules, in the order a trial meets them:

* :mod:`.config` -- :class:`LearnerConfig`, what to learn and how;
* :mod:`.trials` -- :class:`TrialPlan`, :class:`Trial`, :class:`BinState`,
  :func:`estimate_trial_cost`;
* :mod:`.catch_window` -- :class:`CatchWindow`, the return energies that are caught;
* :mod:`.strategy`, :mod:`.paper_strategy`, :mod:`.bisect_strategy` -- what to try
  next; :mod:`.strategies` resolves a strategy's name, built in (``'bisect'``,
  ``'paper'``) or ``'package.module:ClassName'`` (the extension point); on a plant
  that is not the model the bisect strategy corrects the model from its trials
  (:mod:`.seen_plant`) and finds the slowest catchable exit (:mod:`.floor_search`);
* :mod:`.learner` -- :class:`OnlineLearner`, the state machine the learner node
  runs, with :mod:`.pump` (in view), :mod:`.recovery` (out of view, overdue),
  :mod:`.acceptance` (on a plant that is not the model: a catch that holds, the
  speeds nothing catches), :mod:`.bins` (bins split and retired), :mod:`.tables`
  (the trigger's table) and :mod:`.state_file` (persistence);
* :mod:`.session` -- a whole session in one process (the reference for the graph);
* :mod:`.report` -- a learned table's true cost against the offline optima.

``session`` and ``report`` are imported as submodules (the report needs scipy).
"""

from .bisect_strategy import BisectStrategy, DESCENT_AIM
from .catch_window import CatchWindow
from .config import LearnerConfig
from .learner import OnlineLearner
from .paper_strategy import PaperStrategy
from .state_file import LearnerStateError, STATE_FORMAT
from .strategies import STRATEGIES, strategy_class
from .strategy import Strategy
from .tables import VERIFY_WINDOW
from .trials import BinState, estimate_trial_cost, Trial, TrialPlan

__all__ = [
    'BinState',
    'BisectStrategy',
    'CatchWindow',
    'DESCENT_AIM',
    'estimate_trial_cost',
    'LearnerConfig',
    'LearnerStateError',
    'OnlineLearner',
    'PaperStrategy',
    'STATE_FORMAT',
    'STRATEGIES',
    'Strategy',
    'strategy_class',
    'Trial',
    'TrialPlan',
    'VERIFY_WINDOW',
]
