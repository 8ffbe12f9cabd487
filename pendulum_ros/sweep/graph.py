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
The ``graph`` kind: a whole lockstep ROS graph run per cell, on the worker's host.

``scenario: start`` runs ``scripts/start.sh`` (plant, feedback, feedforward,
monitor and, with ``record``, the recorder) for the cell's kick, duration,
table and uncertain world; ``scenario: learn`` runs ``scripts/learn.sh`` (a
whole online learning session). The script's output, its node logs and its run
or session folder are the cell's files.

Each running graph holds a ROS domain of its own (:func:`lease_domain`): a
lock file per domain id under one folder per host and user, taken with
``flock``. The lock's descriptor is handed to the script, so every process of
the graph holds it: the domain stays taken until the last of them is gone, even
if the worker that started it was killed. Discovery stays on the host
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), so graphs never see each other.
"""

from __future__ import annotations

from dataclasses import dataclass
import fcntl
import json
import math
import os
from pathlib import Path
import random
import shutil
import signal
import subprocess
import time
import uuid

from .kinds import check_learning, Kind, learner_config, WORLD
from .spec import choice, existing_file, Field, flag, number, text, whole
from ..core.catch_rate import GRID_FIELDS
from ..core.dynamics import angle_from_upright
from ..core.errors import ParameterError
from ..core.simulator import CATCH_ANGLE_TOLERANCE, CATCH_RATE_TOLERANCE
from ..core.uncertainty import Uncertainty

#: ROS domain ids a graph may take (1..101: 0 is everybody's default, > 101 may
#: collide with ephemeral ports on Linux).
DOMAIN_POOL = range(1, 102)
DOMAIN_DIR_VARIABLE = 'PENDULUM_ROS_DOMAIN_DIR'
DOMAIN_ATTEMPTS = 3  # domains a graph cell tries when its plant finds another graph there
DOMAIN_COLLISION_SIGNS = ('two graphs in one domain', 'a second graph or a second node')
ROOT = Path(__file__).resolve().parent.parent.parent
START_FIGURES = (
    'caught',
    'revolutions',
    'final_theta',
    'final_omega',
    'samples',
    'ticks',
    'matches_reference',
)
#: start.sh's exit statuses that are a run's outcome, not a failure (docs/graph.md): 0 the
#: story is the reference's, 1 it is not, 3 as expected but the recording is incomplete.
START_OUTCOMES = (0, 1, 3)
LEARN_FIGURES = (
    'trials',
    'trips',
    'failed',
    'stuck',
    'recovered',
    'bins_covered',
    'bins',
    'complete',
)
START_ONLY = ('kick', 'kick_time', 'duration', 'table', 'record', *GRID_FIELDS)
LEARN_ONLY = ('strategy', 'v_min', 'v_max', 'cost')
START_OPTIONS = {'sensor_noise_growth': 'noise-growth', 'sensor_latency': 'latency'}
START_OPTIONS.update(
    sensor_jitter='jitter',
    sensor_dropout='dropout',
    disturbance_torque='disturbance',
    disturbance_correlation_time='disturbance-time',
)


def domain_dir() -> Path:
    """Return the host-wide folder of the domain locks (``$PENDULUM_ROS_DOMAIN_DIR``)."""
    default = Path('/tmp') / f'pendulum_ros-domains-{os.getuid()}'
    return Path(os.environ.get(DOMAIN_DIR_VARIABLE, default))


@dataclass
class DomainLease:
    """A ROS domain id held through ``fd`` (a flock'ed lock file) until :meth:`release`."""

    domain_id: int
    fd: int

    def release(self) -> None:
        """Give the domain back (the lock lasts while a child still holds ``fd``)."""
        if self.fd >= 0:
            os.close(self.fd)
            self.fd = -1


def lease_domain(directory: Path | None = None, pool=DOMAIN_POOL) -> DomainLease:
    """
    Take a ROS domain id that no other running graph on this host holds.

    The ids are tried from a random one on, so sweeps and tests that pick
    their domains otherwise rarely meet ours; raises RuntimeError when all are taken.
    """
    directory = directory or domain_dir()
    directory.mkdir(mode=0o700, parents=True, exist_ok=True)
    ids = list(pool)
    start = random.SystemRandom().randrange(len(ids))
    for domain_id in ids[start:] + ids[:start]:
        fd = os.open(directory / f'{domain_id}.lock', os.O_RDWR | os.O_CREAT, 0o600)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        high = fcntl.fcntl(fd, fcntl.F_DUPFD, 200)  # out of the way of the scripts' own fds
        os.close(fd)
        os.ftruncate(high, 0)
        os.write(high, f'{os.getpid()} {time.time():.3f}\n'.encode())
        return DomainLease(domain_id, high)
    raise RuntimeError(f'every ROS domain id of {pool} is in use on this host ({directory})')


def domain_taken(domain_id: int, directory: Path | None = None) -> bool:
    """Tell whether a running graph holds ``domain_id`` (tries its lock without waiting)."""
    path = (directory or domain_dir()) / f'{domain_id}.lock'
    if not path.exists():
        return False
    fd = os.open(path, os.O_RDWR)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def check_graph(values: dict) -> None:
    """Refuse a field of the other scenario and values the scripts would refuse."""
    scenario = values['scenario']
    other = LEARN_ONLY if scenario == 'start' else START_ONLY
    given = [name for name in other if values.get(name) is not None]
    if given:
        raise ParameterError(f"'{given[0]}' is not a field of scenario {scenario}")
    if scenario == 'start':
        Uncertainty(**{n: values[n] for n in GRID_FIELDS if values.get(n) is not None})
        if values.get('duration') is not None and values['duration'] <= 0:
            raise ParameterError(f"'duration' must be > 0 s, got {values['duration']:g}")
    else:
        check_learning(values)


def script_command(values: dict, folder: Path) -> tuple[list[str], Path | None]:
    """Return the script's command line and, for ``learn``, where it puts its session."""
    get = values.get
    if not (ROOT / 'scripts' / 'start.sh').is_file():
        raise RuntimeError(f'graph cells need the checkout with scripts/ ({ROOT} has none)')
    if values['scenario'] == 'start':
        command = [
            str(ROOT / 'scripts' / 'start.sh'),
            '--kick',
            repr(3.0 if get('kick') is None else get('kick')),
        ]
        command += ['--kick-time', repr(0.5 if get('kick_time') is None else get('kick_time'))]
        command += ['--duration', repr(get('duration') or 4.0), '--seed', str(values['seed'])]
        if get('table'):
            command += ['--table', get('table')]
        if get('record') is False:
            command.append('--no-record')
        else:
            command += ['--record-dir', str(folder), '--name', 'run']
        if get('sensor_noise_angle') is not None or get('sensor_noise_rate') is not None:
            noise = f'{get("sensor_noise_angle") or 0.0!r},{get("sensor_noise_rate") or 0.0!r}'
            command += ['--sensor-noise', noise]
        for name in GRID_FIELDS:
            if get(name) is not None and not name.startswith('sensor_noise_'):
                option = START_OPTIONS.get(name, name.replace('_', '-'))
                command += [f'--{option}', repr(get(name))]
        return command, None
    config = learner_config(values)
    name = f'sweep_{uuid.uuid4().hex}'
    command = [str(ROOT / 'scripts' / 'learn.sh'), '--range', f'{config.v_min!r}-{config.v_max!r}']
    command += ['--strategy', config.strategy, '--seed', str(values['seed']), '--name', name]
    if not get('cost'):
        command.append('--no-cost')
    return command, ROOT / 'runs' / name


def run_script(
    command: list[str],
    folder: Path,
    lease: DomainLease,
    timeout: float,
    outcomes: tuple[int, ...] = (0,),
) -> tuple[str, int]:
    """
    Run a graph script on the lease's domain, up to ``timeout`` s.

    Return its output and exit status; a status not in ``outcomes`` raises.
    """
    env = {
        **os.environ,
        'ROS_DOMAIN_ID': str(lease.domain_id),
        'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
        'ROS_LOG_DIR': str(folder / 'logs'),
        'PYTHONUNBUFFERED': '1',
    }
    log_path = folder / 'script.log'
    with open(log_path, 'w') as log:
        process = subprocess.Popen(
            command,
            env=env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            pass_fds=(lease.fd,),
            start_new_session=True,
        )
        try:
            status = process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            stop_group(process)
            raise TimeoutError(f'the graph did not finish within {timeout:g} s') from None
    output = log_path.read_text(errors='replace')
    if status not in outcomes:  # the script's own reason, and what its log ended with
        lines = [line.strip() for line in output.splitlines() if line.strip()]
        said = [line for line in lines if ' failed' in line or 'error' in line.lower()]
        tail = ' | '.join((said[:1] + lines[-3:]) or ['(no output)'])
        raise RuntimeError(f'{Path(command[0]).name} exited with {status}: {tail}')
    return output, status


def group_alive(process: subprocess.Popen) -> bool:
    """Tell whether a process of the script's group is left (reaping the script itself)."""
    process.poll()
    try:
        os.killpg(process.pid, 0)
    except ProcessLookupError:
        return False
    return True


def stop_group(process: subprocess.Popen, grace: float = 15.0) -> None:
    """SIGTERM the script's group (it stops its nodes), SIGKILL what is left after grace s."""
    for sig, wait in ((signal.SIGTERM, grace), (signal.SIGKILL, 5.0)):
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            break
        deadline = time.monotonic() + wait
        while group_alive(process) and time.monotonic() < deadline:
            time.sleep(0.05)
        if not group_alive(process):
            break
    process.wait()


def start_figures(output: str) -> dict:
    """
    Return a start.sh run's figures from the plant's own end-of-run summary.

    Caught: the final state held upright as the reference simulator judges it
    (within its angle and rate tolerances); revolutions: bottoms crossed from
    the start upright. The monitor's story (in ``script.log``) is not used: it
    is built from what the monitor received, which may miss the end of a run
    on a loaded host, while the plant's summary is the run itself. A run in
    which a controller went stale (no answer within the plant's wall-clock
    ``stale_timeout``, so its command was zeroed) is refused: it is not the
    lockstep scenario any more.
    """
    plant = next((line[7:] for line in output.splitlines() if line.startswith('plant: {')), None)
    if plant is None:
        raise RuntimeError('start.sh printed no plant summary (plant: {...})')
    summary = json.loads(plant)
    if summary.get('stale'):  # a source that missed its answer was zeroed: not the scenario
        first = summary['stale'][0]
        raise RuntimeError(
            f'the lockstep run went stale {len(summary["stale"])} time(s) (first: '
            f"{first['source']} at t = {first['t']:.3f} s did not answer within the plant's "
            'stale_timeout): the host is too loaded for this graph; '
            '--resume --retry-failed reruns it'
        )
    theta, omega = summary['final_state']['theta'], summary['final_state']['omega']
    unwrapped = summary['final_theta_unwrapped']
    return {
        'caught': bool(
            abs(angle_from_upright(theta)) <= CATCH_ANGLE_TOLERANCE
            and abs(omega) <= CATCH_RATE_TOLERANCE
        ),
        'revolutions': abs(math.floor(unwrapped / (2 * math.pi))),  # from pi: in turn 0
        'final_theta': theta,
        'final_omega': omega,
        'samples': summary['samples'],
        'ticks': summary['ticks'],
    }


def collided(error: RuntimeError) -> bool:
    """Tell whether a script failed because its plant found another graph in its domain."""
    return any(sign in str(error) for sign in DOMAIN_COLLISION_SIGNS)


def run_graph(values: dict, folder: Path, timeout: float) -> dict:
    """
    Run the cell's graph on a leased domain; return its figures and ``domain_id``.

    A graph started by anything but a sweep (a test, a hand-started script)
    may hold a domain of the pool without its lock; the plant refuses to run
    beside it. Then the run is tried again on another domain (at most
    :data:`DOMAIN_ATTEMPTS` in all, within the cell's timeout); the refused
    attempt's output is kept as ``collision-N.log``.
    """
    deadline = time.monotonic() + timeout
    refused: list[DomainLease] = []  # held until the cell ends, so never leased again here
    try:
        for attempt in range(1, DOMAIN_ATTEMPTS + 1):
            command, session = script_command(values, folder)
            lease = lease_domain()
            try:
                output, status = run_script(
                    command,
                    folder,
                    lease,
                    max(deadline - time.monotonic(), 1.0),
                    START_OUTCOMES if session is None else (0,),
                )
            except RuntimeError as error:
                if not collided(error) or attempt == DOMAIN_ATTEMPTS:
                    lease.release()
                    raise
                refused.append(lease)
                os.replace(folder / 'script.log', folder / f'collision-{attempt}.log')
                shutil.rmtree(folder / 'logs', ignore_errors=True)
                shutil.rmtree(folder / 'run', ignore_errors=True)
                if session is not None:
                    shutil.rmtree(session, ignore_errors=True)
                continue
            finally:
                if session is not None and session.is_dir():
                    shutil.move(str(session), str(folder / 'session'))
            lease.release()
            break
    finally:
        for taken in refused:
            taken.release()
    if session is None:
        figures = {**start_figures(output), 'matches_reference': status != 1}
    else:
        summary = json.loads((folder / 'session' / 'learner_summary.json').read_text())
        figures = {key: summary[key] for key in LEARN_FIGURES}
    return {**figures, 'domain_id': lease.domain_id}


GRAPH = Kind(
    'graph',
    {
        'scenario': Field(choice('start', 'learn'), 'start', 'start.sh or learn.sh'),
        'kick': Field(number(-50.0, 50.0), None, 'start: kick, rad/s (default 3.0)'),
        'kick_time': Field(number(0.0, 1e4), None, 'start: kick time, s (default 0.5)'),
        'duration': Field(number(0.0, 1e5, above=True), None, 'start: simulated s (default 4)'),
        'table': Field(existing_file, None, 'start: protocol table'),
        'record': Field(flag, None, 'start: record the run (default true)'),
        **WORLD,
        'strategy': Field(text, None, 'learn: strategy (default bisect)'),
        'v_min': Field(number(0.0, 50.0), None, 'learn: lowest speed, rad/s (default 0)'),
        'v_max': Field(number(0.0, 50.0), None, 'learn: highest speed, rad/s (default 5)'),
        'cost': Field(flag, None, "learn: learn.sh's cost report (default false)"),
        'seed': Field(whole(), 0, 'seed of the uncertain world or the learner'),
    },
    {'start': START_FIGURES, 'learn': LEARN_FIGURES},
    check_graph,
    run_graph,
    own_timeout=True,
)
