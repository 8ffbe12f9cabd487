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
Sweeps: a grid of experiments, every cell a task on Dask distributed.

Modules, in the order a sweep meets them: ``spec`` (the spec file, its fields
and cells), ``kinds`` (the in-process kinds robustness, learning, optimize),
``graph`` (the graph kind: a whole ROS graph per cell, ROS domains leased per
host), ``cell`` (one cell as a task; its folder, written atomically),
``runner`` (the Dask client, the progress bar, the loop over outcomes) and
``results`` (the tidy table as CSV and Parquet). See docs/sweeps.md.
"""

from __future__ import annotations

from pathlib import Path

from .cell import KINDS
from .results import read_sweep_file
from .spec import load_spec, spec_from_mapping, SweepSpec


def load_sweep_spec(path: str | Path) -> SweepSpec:
    """Read and check a spec file for every kind (one-line ParameterError if refused)."""
    return load_spec(path, KINDS)


def spec_of_folder(sweep_dir: str | Path) -> SweepSpec:
    """Return the checked spec of an existing sweep folder (its ``sweep.json``)."""
    path = Path(sweep_dir) / 'sweep.json'
    return spec_from_mapping(read_sweep_file(sweep_dir), str(path), Path(sweep_dir), KINDS)
