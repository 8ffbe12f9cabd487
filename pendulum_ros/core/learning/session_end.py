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
When an online learning session is over: one rule for the learner node and the in-process session.

A session ends on the first sample after every bin is finished that lies in the
feedback region (the learned table has caught the pendulum), or, if the
finished table does not catch it, after :data:`MAX_TRIPS_AFTER_DONE` more
trials: then it ends uncaught rather than running on for ever.
"""

from __future__ import annotations

from enum import Enum

from .learner import OnlineLearner
from ..sensing import Measurement

MAX_TRIPS_AFTER_DONE = 3  # trials after the last bin finished before a session ends uncaught


class Ending(Enum):
    """Why a session ended."""

    CAUGHT = 'caught'
    GIVEN_UP = 'given up'


class SessionEnd:
    """The session's end rule, fed every sample the learner sees."""

    def __init__(self) -> None:
        self.finished_at_trial: int | None = None  # trials stored when every bin was done

    def judge(self, learner: OnlineLearner, sample: Measurement) -> Ending | None:
        """Return why the session ends at ``sample``, or None while it goes on."""
        if not learner.finished:
            return None
        if self.finished_at_trial is None:
            self.finished_at_trial = len(learner.trials)
        if learner.feedback.in_region(sample.theta, sample.omega):
            return Ending.CAUGHT
        if len(learner.trials) - self.finished_at_trial >= MAX_TRIPS_AFTER_DONE:
            return Ending.GIVEN_UP
        return None
