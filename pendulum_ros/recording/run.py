"""A recorded run as arrays: sensor samples, ground truth, commands, firings, catches.

Topic names follow the graph's contract (docs/graph.md); every piece is
optional, so a run with only ``/joint_states`` still yields samples, firings
(re-derived with the core trigger, marked ``derived``) and catches. Times are
integer ns of the messages' own ``header.stamp`` (the plant's time: sim time in
lockstep, system time in realtime); :attr:`RecordedRun.origin_ns` is the first
plant tick, so ``(t_ns - origin_ns) * 1e-9`` is run time in s.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..core.controller import FeedforwardTrigger
from ..core.dynamics import angle_from_upright
from ..core.feedback import FeedbackRegion
from ..core.params import PendulumParams
from ..core.protocols import ProtocolTable, table_from_dict
from ..core.sensing import Measurement
from ..core.simulator import CATCH_ANGLE_TOLERANCE, CATCH_RATE_TOLERANCE
from .reader import McapRun, iter_decoded, open_run

JOINT_STATES_TOPIC = "/joint_states"
GROUND_TRUTH_TOPIC = "/pendulum/ground_truth"
EVENTS_TOPIC = "/pendulum/feedforward/events"
TABLE_TOPIC = "/pendulum/protocol_table"
DISTURBANCE_TOPIC = "/pendulum/disturbance"
COMMAND_PREFIX = "/pendulum/command/"
GAP_PERIODS = 20  # missing ticks that count as "out of view"
ANALYSED_TOPICS = {JOINT_STATES_TOPIC, GROUND_TRUTH_TOPIC, EVENTS_TOPIC, TABLE_TOPIC, DISTURBANCE_TOPIC}


def stamp_ns(header: dict) -> int:
    return header["stamp"]["sec"] * 1_000_000_000 + header["stamp"]["nanosec"]


@dataclass
class Commands:
    """One controller's answers: stamp (ns), effort (N m), next switch (ns, -1 = none)."""

    stamp_ns: np.ndarray
    effort: np.ndarray
    next_switch_ns: np.ndarray
    log_time: np.ndarray


@dataclass
class RecordedRun:
    mcap: McapRun
    sample_ns: np.ndarray  # /joint_states stamps
    theta: np.ndarray
    omega: np.ndarray
    truth_ns: np.ndarray  # ground truth stamps (empty if not recorded)
    truth_theta: np.ndarray
    truth_omega: np.ndarray
    truth_torque: np.ndarray  # torque held over the tick, N m
    commands: dict[str, Commands] = field(default_factory=dict)
    events: list[dict] = field(default_factory=list)  # decoded event key/values, in order
    tables: list[tuple[int, str]] = field(default_factory=list)  # (log time, YAML text)
    kicks: list[tuple[int, float]] = field(default_factory=list)  # (stamp ns, delta omega)

    @property
    def origin_ns(self) -> int:
        candidates = [a[0] for a in (self.truth_ns, self.sample_ns) if len(a)]
        return int(min(candidates)) if candidates else 0

    def recorded_firings(self) -> list[dict]:
        return [e for e in self.events if e.get("event") == "fired"]


def load_run(path: str | Path) -> RecordedRun:
    mcap = open_run(path)
    samples, truth, kicks, events, tables = [], [], [], [], []
    commands: dict[str, list] = {}
    wanted = set(ANALYSED_TOPICS) | {t for t in mcap.topics() if t.startswith(COMMAND_PREFIX)}
    for message, channel, value in iter_decoded(mcap, wanted):
        topic = channel.topic
        if topic == JOINT_STATES_TOPIC:
            if value["position"] and value["velocity"]:
                samples.append((stamp_ns(value["header"]), value["position"][0], value["velocity"][0]))
        elif topic == GROUND_TRUTH_TOPIC:
            effort = value["effort"][0] if value["effort"] else np.nan
            truth.append((stamp_ns(value["header"]), value["position"][0], value["velocity"][0], effort))
        elif topic.startswith(COMMAND_PREFIX):
            points = value.get("points") or []
            if not points or not points[0]["effort"]:
                continue
            stamp = stamp_ns(value["header"])
            next_ns = -1
            if len(points) > 1:
                offset = points[1]["time_from_start"]
                next_ns = stamp + offset["sec"] * 1_000_000_000 + offset["nanosec"]
            commands.setdefault(topic[len(COMMAND_PREFIX):], []).append((stamp, points[0]["effort"][0], next_ns, message.log_time))
        elif topic == EVENTS_TOPIC:
            for status in value.get("status", []):
                entry = {kv["key"]: kv["value"] for kv in status.get("values", [])}
                entry["message"] = status.get("message", "")
                events.append(entry)
        elif topic == TABLE_TOPIC:
            tables.append((message.log_time, value.get("data", "")))
        elif topic == DISTURBANCE_TOPIC:
            if value.get("velocity"):
                kicks.append((stamp_ns(value["header"]), value["velocity"][0]))
    samples.sort()
    truth.sort()
    s = np.array(samples, dtype=float).reshape(-1, 3)
    g = np.array(truth, dtype=float).reshape(-1, 4)
    return RecordedRun(
        mcap=mcap,
        sample_ns=np.array([x[0] for x in samples], dtype=np.int64), theta=s[:, 1], omega=s[:, 2],
        truth_ns=np.array([x[0] for x in truth], dtype=np.int64), truth_theta=g[:, 1], truth_omega=g[:, 2],
        truth_torque=g[:, 3],
        commands={name: Commands(*(np.array(col, dtype=np.int64 if i != 1 else float) for i, col in enumerate(zip(*rows))))
                  for name, rows in commands.items()},
        events=events, tables=tables, kicks=kicks,
    )


def recorded_table(run: RecordedRun) -> ProtocolTable | None:
    """The first protocol table the run carries on its table topic, if any."""
    import yaml

    for _, text in run.tables:
        try:
            return table_from_dict(yaml.safe_load(text), "recorded table")
        except Exception:  # a refused table is part of the record, not a table to use
            continue
    return None


def derived_firings(run: RecordedRun, params: PendulumParams, table: ProtocolTable) -> list:
    """Firings the core trigger makes on the recorded samples (what the node should have done)."""
    trigger = FeedforwardTrigger(params, table)
    fired = []
    for t, theta, omega in zip(run.sample_ns.tolist(), run.theta.tolist(), run.omega.tolist()):
        outcome = trigger.on_sample(Measurement(int(t), theta, omega))
        if outcome.fired is not None:
            fired.append(outcome.fired)
    return fired


def visible_stretches(sample_ns: np.ndarray, period_ns: int) -> list[tuple[int, int]]:
    """(first, last) sample index of each run of samples; a gap of more than GAP_PERIODS ticks splits
    (an excursion out of view lasts hundreds of ticks; realtime jitter a few)."""
    if len(sample_ns) == 0:
        return []
    breaks = np.flatnonzero(np.diff(sample_ns) > GAP_PERIODS * period_ns)
    starts = np.concatenate([[0], breaks + 1])
    ends = np.concatenate([breaks, [len(sample_ns) - 1]])
    return list(zip(starts.tolist(), ends.tolist()))


def catches(run: RecordedRun, params: PendulumParams, region: FeedbackRegion | None = None) -> list[dict]:
    """Every return into view, from the samples alone; ``caught`` if it came back in the
    feedback region and settled near upright (the simulator's tolerances) before leaving again."""
    region = region or FeedbackRegion.for_params(params)
    result = []
    stretches = visible_stretches(run.sample_ns, params.control_period_ns)
    origin = run.origin_ns
    for number, (first, last) in enumerate(stretches):
        if number == 0 and first == 0 and (len(run.truth_ns) == 0 or run.sample_ns[0] <= run.truth_ns[0]):
            continue  # the run started in view: not a return
        theta, omega = run.theta[first:last + 1], run.omega[first:last + 1]
        settled = (np.abs(angle_from_upright(theta)) <= CATCH_ANGLE_TOLERANCE) & (np.abs(omega) <= CATCH_RATE_TOLERANCE)
        settled_at = int(np.argmax(settled)) if settled.any() else None
        in_region = bool(region.contains(theta[0], omega[0]))
        result.append({
            "t": (int(run.sample_ns[first]) - origin) * 1e-9,
            "theta": float(theta[0]), "omega": float(omega[0]),
            "in_feedback_region": in_region,
            "caught": in_region and settled_at is not None,
            "settled_at": None if settled_at is None else (int(run.sample_ns[first + settled_at]) - origin) * 1e-9,
            "left_again": last < len(run.sample_ns) - 1,
        })
    return result
