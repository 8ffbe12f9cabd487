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
Strategies by name: the two built in, and the extension point for others.

``LearnerConfig.strategy`` (and the learner node's ``strategy`` parameter) names the
exploration strategy:

* ``'bisect'`` (default) -- :class:`~.bisect_strategy.BisectStrategy`;
* ``'paper'`` -- :class:`~.paper_strategy.PaperStrategy`;
* ``'package.module:ClassName'`` -- any :class:`~.strategy.Strategy` subclass
  importable from ``sys.path`` (for a node process: its ``PYTHONPATH``). It is
  constructed as ``ClassName(params, config, window)`` and must be a pure function
  of the trials it sees, so that a resumed learner plans what the original would
  have. The tests inject ``'learning_strategies:OverBleedFirstStrategy'`` this way
  (test/learning_strategies.py).

:func:`strategy_class` resolves a name; it is the only place names are read.
"""

from __future__ import annotations

import importlib

from .bisect_strategy import BisectStrategy
from .paper_strategy import PaperStrategy
from .strategy import Strategy
from ..errors import PendulumError

BUILT_IN_STRATEGIES = {'bisect': BisectStrategy, 'paper': PaperStrategy}
STRATEGIES = tuple(BUILT_IN_STRATEGIES)  # the built-in names


def strategy_class(name: str) -> type[Strategy]:
    """
    Return the strategy class that ``name`` names.

    Parameters
    ----------
    name : str
        ``'bisect'``, ``'paper'`` or ``'package.module:ClassName'``.

    Raises
    ------
    PendulumError
        Naming the value, when it is neither a built-in name nor an importable
        Strategy subclass.

    """
    if name in BUILT_IN_STRATEGIES:
        return BUILT_IN_STRATEGIES[name]
    expected = ', '.join(repr(n) for n in STRATEGIES) + " or 'package.module:ClassName'"
    module_name, colon, class_name = name.partition(':') if isinstance(name, str) else ('', '', '')
    if not (colon and module_name and class_name):
        raise PendulumError(f'strategy {name!r} is unknown; expected {expected}')
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise PendulumError(
            f'strategy {name!r}: cannot import module {module_name!r} ({error})'
        ) from None
    found = getattr(module, class_name, None)
    if not (isinstance(found, type) and issubclass(found, Strategy)):
        raise PendulumError(
            f'strategy {name!r}: {module_name}.{class_name} is not a Strategy subclass'
        )
    return found
