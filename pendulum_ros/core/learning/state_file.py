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
The learner's state file: every trial, and the trip out of view in progress (JSON).

A restarted learner replays the stored trials through its strategy and reopens the
stored trip, from which the deadline and any recovery are recomputed exactly; so
it plans what the original would have planned next. A file is refused if it is
corrupt or was made with other physical parameters or another configuration.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import json
from pathlib import Path
from typing import Any

from .config import LearnerConfig
from .trials import Trial
from ..controller import Firing
from ..errors import PendulumError
from ..files import atomic_write_text
from ..params import PendulumParams
from ..sensing import Measurement

STATE_FORMAT = 'pendulum_ros/learner_state/1'


class LearnerStateError(PendulumError):
    """A learner state file is corrupt or belongs to another configuration."""


@dataclass(frozen=True)
class StoredTrip:
    """The trip out of view a learner was in when its state was written."""

    exit_sample: Measurement
    firing: Firing
    recovery_from_ns: int | None  # when its recovery was planned, None if not yet


def state_document(
    params: PendulumParams,
    config: LearnerConfig,
    trials: list[Trial],
    trip: StoredTrip | None,
) -> dict[str, Any]:
    """Return the JSON-ready state: format, parameters, configuration, trials, trip."""
    stored_trip = None
    if trip is not None:
        m = trip.exit_sample
        stored_trip = {
            'exit_sample': {'t_ns': m.t_ns, 'theta': m.theta, 'omega': m.omega},
            'firing': asdict(trip.firing),
            'recovery_from_ns': trip.recovery_from_ns,
        }
    return {
        'format': STATE_FORMAT,
        'params': params.to_dict(),
        'config': asdict(config),
        'trials': [asdict(t) for t in trials],
        'trip': stored_trip,
    }


def write_state_file(document: dict[str, Any], path: str | Path) -> None:
    """Write a state document to ``path``, atomically (JSON)."""
    atomic_write_text(path, json.dumps(document, indent=1) + '\n')


def read_state_file(path: str | Path) -> Any:
    """Return the JSON document of a state file; LearnerStateError if unreadable."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except OSError as error:
        raise LearnerStateError(f'{path}: cannot read learner state ({error.strerror})') from None
    except json.JSONDecodeError as error:
        raise LearnerStateError(
            f'{path}: corrupt learner state, not JSON ({error.msg} at line {error.lineno})'
        ) from None


def parse_state_document(
    document: Any, params: PendulumParams, config: LearnerConfig, origin: str
) -> tuple[list[Trial], StoredTrip | None]:
    """
    Return the trials and the trip in progress of a state document.

    Raises LearnerStateError (``origin`` names the document) if it is not a
    learner state, was made with other parameters or configuration, or is corrupt.
    """
    if not isinstance(document, dict) or document.get('format') != STATE_FORMAT:
        raise LearnerStateError(
            f'{origin}: not a learner state file (format must be {STATE_FORMAT!r})'
        )
    if document.get('params') != params.to_dict():
        raise LearnerStateError(
            f'{origin}: learner state was made with other physical parameters; refusing to mix'
        )
    if document.get('config') != asdict(config):
        raise LearnerStateError(
            f'{origin}: learner state was made with another learner configuration; '
            'refusing to mix'
        )
    try:
        trials = [Trial(**t) for t in document['trials']]
    except (KeyError, TypeError) as error:
        raise LearnerStateError(f'{origin}: corrupt trial record ({error})') from None
    trip = document.get('trip')  # absent in files written before trips were kept
    if trip is None:
        return trials, None
    try:
        sample = trip['exit_sample']
        exit_sample = Measurement(
            int(sample['t_ns']), float(sample['theta']), float(sample['omega'])
        )
        firing = Firing(**trip['firing'])
        recovery_from = trip['recovery_from_ns']
        recovery_from = None if recovery_from is None else int(recovery_from)
    except (KeyError, TypeError, ValueError) as error:
        raise LearnerStateError(
            f'{origin}: corrupt record of the trip in progress ({error})'
        ) from None
    return trials, StoredTrip(exit_sample, firing, recovery_from)
