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

"""Write a figure atomically: a temporary file in the same folder, then a rename."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt

from ..core.files import atomic_output

FORMATS = ('.png', '.svg', '.pdf')


def save_figure(figure, path: str | Path, dpi: int = 150, tight: bool = True) -> None:
    """
    Write ``figure`` to ``path`` in the format its suffix names, then close it.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure to write.
    path : str or Path
        Output file, ending in .png, .svg or .pdf. Written to a temporary file in
        the same folder and renamed (core.files.atomic_output), so a reader never
        sees half a figure and a failed write (a full disk) leaves none.
    dpi : int
        Resolution of raster output, dots per inch.
    tight : bool
        Crop the page to the drawn area (``bbox_inches='tight'``).

    """
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f'{path}: figure format must be one of {", ".join(FORMATS)}')
    try:
        with atomic_output(path, suffix=path.suffix) as temporary:
            figure.savefig(
                temporary,
                format=path.suffix[1:].lower(),
                dpi=dpi,
                bbox_inches='tight' if tight else None,
            )
    finally:
        plt.close(figure)
