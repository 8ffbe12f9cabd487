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
A whole online learning session in one process: plant, feedback, trigger, learner.

The in-process reference for the learner node, as :mod:`simulator` is for the
control graph: per control step the plant is observed, the feedback and the
feedforward trigger act on the sample exactly as in the simulator, the
learner acts on it, a table the learner changed is handed to the trigger
(effective from the next sample), and the plant (:class:`~pendulum_ros.core.plant.Plant`,
as in the simulator and the plant node) integrates the saturated sum of the held
commands (:func:`~pendulum_ros.core.controller.applied_torque`).
"""

from __future__ import annotations

from dataclasses import dataclass
import json
import math
from pathlib import Path
from typing import Callable

import numpy as np

from .config import LearnerConfig
from .learner import OnlineLearner
from .session_end import SessionEnd
from ..controller import applied_torque, FeedforwardTrigger
from ..estimator import EstimatorSettings
from ..feedback import FeedbackController
from ..params import PendulumParams
from ..plant import Plant
from ..sensing import Measurement
from ..uncertainty import Uncertainty

TRAJECTORY_KEYS = ('t', 'theta', 'omega', 'torque', 'learner_torque')


def learner_takes_sample(learner: OnlineLearner, m: Measurement, t_ns: int) -> int:
    """
    Give ``learner`` sample ``m`` delivered at ``t_ns``; return when its command holds from.

    A late sample can leave one of its switches (a boost, the overdue deadline) due
    by ``t_ns``: it acts on them at ``t_ns`` at once, as at a wake-up, and its command
    holds from ``t_ns``; otherwise from the sample's stamp. The learner node does the same.
    """
    learner.on_sample(m, t_ns)
    wake_ns = learner.next_wakeup_ns(m.t_ns)
    if wake_ns is None or wake_ns > t_ns:
        return m.t_ns
    learner.on_time(t_ns)
    return t_ns


def next_action_ns(learner: OnlineLearner, t_ns: int, acted_ns: int, dt_ns: int) -> int | None:
    """
    Return when ``learner`` acts next without a sample after ``t_ns`` (ns), as here.

    The session asks the learner on every tick without a sample. Its own wake-up
    (:meth:`~.learner.OnlineLearner.next_wakeup_ns`) is the first such time that
    changes anything, except a switch already past that its command does not hold yet
    (the boost of an exit the passage trigger refired on a later sample, planned from
    before it): that comes in force at the first tick after it last acted
    (``acted_ns``; ``dt_ns`` the control period). The learner node announces this.
    """
    next_ns = learner.next_wakeup_ns(t_ns)
    tick_ns = (acted_ns // dt_ns + 1) * dt_ns
    if (next_ns is None or next_ns > tick_ns) and learner.command_at(tick_ns) != learner.command:
        return tick_ns
    return next_ns


@dataclass
class LearningSessionResult:
    """What a session produced: the learner, the simulated time, the trajectory if kept."""

    learner: OnlineLearner
    sim_time: float  # s of simulated time
    trajectory: dict[str, np.ndarray] | None  # TRAJECTORY_KEYS (decimated), None if not kept

    def summary(self) -> dict:
        """Return the learner's summary with the simulated time (s)."""
        return {**self.learner.summary(), 'sim_time': self.sim_time}


def run_learning_session(
    params: PendulumParams,
    config: LearnerConfig,
    max_sim_time: float = 3600.0,
    learner: OnlineLearner | None = None,
    state_path: str | Path | None = None,
    stop: Callable[[OnlineLearner], bool] | None = None,
    record_every: int = 0,
    initial_state: tuple[float, float] = (math.pi, 0.0),
    restart: Callable[[OnlineLearner, int], bool] | None = None,
    uncertainty: Uncertainty | None = None,
    settings: EstimatorSettings | None = None,
) -> LearningSessionResult:
    """
    Learn from rest upright until every bin is done (or ``max_sim_time`` s).

    ``learner`` continues an existing (e.g. resumed) learner; ``state_path``
    saves the learner after every trial; ``stop(learner)`` ends the session
    early when it returns True (checked after each trial); ``record_every`` > 0
    keeps every n-th step of the trajectory. ``restart(learner, t_ns)``, asked
    before each step: when True the learner is replaced by one resumed from its
    own state document, as a learner node killed and restarted there would be.
    The strategy is the one ``config.strategy`` names. ``uncertainty`` (default
    none: the plant is the model) is the true plant the session learns on
    (:class:`~pendulum_ros.core.world.UncertainWorld`): the learner, the feedback
    and the trigger get only its delivered samples (noisy, late, possibly lost),
    each in order, and keep the model ``params`` as their belief. ``settings``
    (default: the paper's last-sample rule) are the trigger's estimator settings
    (:class:`~pendulum_ros.core.estimator.EstimatorSettings`), the learner's mirror
    trigger's too; with ``feedback_filter`` the feedback acts on the estimate, with
    ``feedback_predict`` (latency compensation) on the sample or estimate carried to
    the tick it is acted at (the trigger's estimator keeps what the feedback held).
    """
    learner = learner or OnlineLearner(params, config, settings=settings)
    feedback = FeedbackController(params, learner.region)
    trigger = FeedforwardTrigger(params, learner.table, settings, learner.region)
    table_version = learner.table_version
    plant = Plant(params, initial_state, uncertainty=uncertainty)
    feedback_command = 0.0
    learner_command = 0.0
    steps = int(max_sim_time / params.control_period)
    trials_seen = len(learner.trials)
    session_end = SessionEnd()
    recorded: dict[str, list] = {key: [] for key in TRAJECTORY_KEYS}
    k = 0
    for k in range(steps):
        t_ns = plant.t_ns
        if restart is not None and restart(learner, t_ns):
            document = json.loads(json.dumps(learner.state_document()))  # the file's format
            learner = OnlineLearner.from_document(document, params, config, settings=settings)
        plant.begin_tick()
        ended = False
        for m in plant.delivered:  # late samples can arrive together: each in order
            trigger.on_sample(m, t_ns)
            state = (m.theta, m.omega)
            if trigger.estimator is not None:
                state = trigger.estimator.feedback_state(m)
            feedback_command = feedback.command(*state)
            learner_takes_sample(learner, m, t_ns)
            learner_command = learner.command
            if learner.table_version != table_version:
                trigger.set_table(learner.table)
                table_version = learner.table_version
            ended = ended or session_end.judge(learner, m) is not None
        if not plant.delivered:
            learner_command = learner.on_time(t_ns)
            if learner.table_version != table_version:
                trigger.set_table(learner.table)
                table_version = learner.table_version
        torque = applied_torque(
            (feedback_command, trigger.torque_at(t_ns), learner_command), params
        )
        if record_every and k % record_every == 0:
            row = (t_ns * 1e-9, plant.theta, plant.omega, torque, learner_command)
            for key, value in zip(TRAJECTORY_KEYS, row):
                recorded[key].append(value)
        plant.advance(torque)
        if len(learner.trials) != trials_seen:
            trials_seen = len(learner.trials)
            if state_path is not None:
                learner.save(state_path)
            if stop is not None and stop(learner):
                break
        if ended:
            break
    trajectory = {key: np.asarray(v) for key, v in recorded.items()} if record_every else None
    return LearningSessionResult(learner, (k + 1) * params.control_period, trajectory)
