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
Strategies that exist only for the tests, injected by name.

A strategy is named ``'module:ClassName'`` in ``LearnerConfig.strategy`` (or the learner
node's ``strategy`` parameter); with this directory on ``sys.path`` (pytest puts it there;
the graph tests add it to ``PYTHONPATH``) the name
``'learning_strategies:OverBleedFirstStrategy'`` selects the class below.
"""

import numpy as np
from pendulum_ros.core.learning import BinState, BisectStrategy, TrialPlan

#: The over-bleeding first trial of a bin (s): t1 and tau. It bleeds about all the
#: energy of a 2-2.4 rad/s exit, so the pendulum never comes back into view by itself.
OVERBLEED = (0.1, 0.8)

#: The name that selects OverBleedFirstStrategy (with this directory on sys.path).
OVERBLEED_STRATEGY = 'learning_strategies:OverBleedFirstStrategy'


class OverBleedFirstStrategy(BisectStrategy):
    """
    Burn far too long in the first trial of each bin, then behave as ``bisect``.

    The pendulum is then lost out of view and the learner must recover it.
    """

    OVERBLEED = OVERBLEED

    def propose(self, state: BinState, rng: np.random.Generator) -> TrialPlan | None:
        """Propose the over-bleeding burn for a bin's first trial, else what bisect would."""
        if not state.trials:
            t1, tau = self.OVERBLEED
            middle = 0.5 * (state.v_low + state.v_high)
            return TrialPlan(state.v_low, state.v_high, middle, t1, tau, 'search')
        return super().propose(state, rng)
