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
Figures of the paper, drawn headless with matplotlib (Agg), one module per family.

| module         | what                                                             |
|----------------|------------------------------------------------------------------|
| ``save``       | :func:`~.save.save_figure`: every figure written atomically      |
| ``paper``      | Fig. 1 (DP policy map) and Fig. 3 (protocols), from core results |
| ``run``        | Fig. 4 and the phase portrait of a recorded run                  |
| ``learning``   | Fig. 5 of a recorded learning session                            |
| ``catch_rate`` | catch rate and failure reasons of a sweep, against each axis     |

Each figure is a function ``figure_...(...) -> matplotlib.figure.Figure``
taking computed results (core objects or a recorded run from
:mod:`pendulum_ros.recording`); it draws and does nothing else. The commands
that load inputs and write files are in ``cli/plot.py``.
"""

import matplotlib

matplotlib.use('Agg')  # headless, before any submodule imports pyplot
