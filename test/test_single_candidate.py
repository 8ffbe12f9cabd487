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

"""Where the product prices a handful of protocols, the compiled trips give numpy's bits."""

import numpy as np
from pendulum_ros.core.evaluate import evaluate_protocols
from pendulum_ros.core.learning.report import bin_speeds, table_cost
from pendulum_ros.core.params import PendulumParams
from pendulum_ros.core.protocols import load_table
from pendulum_ros.paths import default_table_file

PARAMS = PendulumParams()


def test_table_cost_is_bit_for_bit_the_numpy_evaluation_of_the_same_protocols():
    table = load_table(default_table_file())
    checked = 0
    for row in table.protocols:
        if row.v_max <= row.v_min:
            continue
        speeds = bin_speeds(row.v_min, row.v_max)
        rows = [table.lookup(v) for v in speeds]
        t1 = np.array([table[r].t1 for r in rows])
        tau = np.array([table[r].tau for r in rows])
        numpy = evaluate_protocols(speeds, t1, tau, PARAMS, horizon=6.0)
        cost, caught, used = table_cost(table, speeds, PARAMS)
        assert cost == float(numpy.cost.mean())  # exact, not approximately
        assert caught == bool(numpy.caught.all()) and used == sorted(set(rows))
        checked += 1
    assert checked >= 10


def test_a_speed_no_row_covers_is_still_not_caught():
    table = load_table(default_table_file())
    beyond = np.array([table.coverage[1] + 1.0])
    cost, caught, used = table_cost(table, beyond, PARAMS)
    assert np.isnan(cost) and not caught and used == []
