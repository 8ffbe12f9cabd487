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

# Sourced by the start scripts (after scripts/env.sh): every argument and file is checked
# here before anything starts, and a node that dies at start-up ends the script at once.
#
#   check_arguments PROG KIND=VALUE...   one checked value a line, in the order given;
#                                        a bad one: one line on stderr, exit status 2
#   track NAME LOG                       after starting a node in the background: watch it
#   dead_node PID PROG                   the same check as watch_nodes, once, not waiting
#   quiet_jobs, loud_jobs                before starting the nodes, after watching them
#   watch_nodes PID PROG [LOG PATTERN]   wait for PID (the node whose end is the run's end)
#                                        or until its LOG has a line matching PATTERN; if
#                                        another tracked node ends first, print its
#                                        one-line reason and return 2
#
# Kinds (docs/hostile_input.md has the table):
#   speed=V       a kick, rad/s, finite, in [-50, 50]; printed as a ROS double (3 -> 3.0)
#   time=S        a time from the start, s, in [0, 3600]
#   duration=S    simulated seconds, in (0, 3600]
#   table=FILE    a protocol table that loads (core.protocols.load_table); printed absolute
#   name=NAME     a run's folder name: letters, digits, '.', '_', '-', not starting with '.'
#   folder=DIR    a folder for runs: created if missing, and a file can be created in it
#   logdir=DIR    the same for ROS_LOG_DIR (the nodes' logs)
#   range=A-B     boundary speeds to learn, 0 <= A < B <= 50 rad/s; printed as A then B
#   strategy=S    a learner strategy (bisect, paper, package.module:ClassName)
#   seed=N        a whole number in [0, 2^31-1]
#   node=NAME     a node executable of this package (live.sh), a name not a path
#   before=T,D    T (a checked time) is before D (a checked duration); prints nothing
#   domain=ID     ROS_DOMAIN_ID, a whole number in [0, 232]; prints nothing
check_arguments() {
  python -P - "$@" <<'PYTHON'
import math
import os
from pathlib import Path
import re
import sys
import tempfile

prog, arguments = sys.argv[1], sys.argv[2:]
NAME = re.compile(r'[A-Za-z0-9_][A-Za-z0-9._-]{0,99}')


class Refused(Exception):
    pass


def number(option, text, low, high, above=False):
    try:
        value = float(text)
    except ValueError:
        raise Refused(f'{option} {text!r}: not a number') from None
    if not math.isfinite(value):
        raise Refused(f'{option} {text!r}: not a finite number')
    if value < low or (above and value == low) or value > high:
        bracket = '(' if above else '['
        raise Refused(f'{option} {text!r}: out of range, allowed {bracket}{low:g}, {high:g}]')
    return value


def double(value):
    """ROS parameters are typed: '3' would be an integer, '1e-05' a string."""
    text = repr(float(value))
    if 'e' in text and '.' not in text.split('e')[0]:
        mantissa, exponent = text.split('e')
        text = f'{mantissa}.0e{exponent}'
    return text


def check(kind, text):
    option = {'speed': '--kick', 'time': '--kick-time'}.get(kind, f'--{kind}')
    if kind == 'speed':
        return [double(number(option, text, -50.0, 50.0))]
    if kind == 'time':
        return [double(number(option, text, 0.0, 3600.0))]
    if kind == 'duration':
        return [double(number(option, text, 0.0, 3600.0, above=True))]
    if kind == 'before':  # before=T,D: a kick time inside the run
        kick_time, duration = (float(part) for part in text.split(','))
        if kick_time >= duration:
            raise Refused(
                f'--kick-time {kick_time:g} s is not before the end of the run '
                f'(--duration {duration:g} s)'
            )
        return []
    if kind == 'domain':
        if not re.fullmatch(r'[0-9]{1,3}', text) or int(text) > 232:
            raise Refused(f'ROS_DOMAIN_ID {text!r}: expected a whole number in [0, 232]')
        return []
    if kind == 'seed':
        if not re.fullmatch(r'[0-9]{1,10}', text) or int(text) > 2**31 - 1:
            raise Refused(f'--seed {text!r}: expected a whole number in [0, 2147483647]')
        return [str(int(text))]
    if kind == 'name':
        if not NAME.fullmatch(text):
            raise Refused(
                f'--name {text!r}: a name, not a path: up to 100 letters, digits, '
                "'.', '_' or '-', not starting with '.' or '-'"
            )
        return [text]
    if kind == 'node':
        folder = Path(os.environ['PENDULUM_ROS_PREFIX']) / 'lib' / 'pendulum_ros'
        nodes = sorted(p.name for p in folder.iterdir() if p.name != 'pendulum-ros')
        if text not in nodes:
            raise Refused(f'node {text!r}: not a node of this package; one of {", ".join(nodes)}')
        return [text]
    if kind == 'table':
        from pendulum_ros.core.errors import PendulumError
        from pendulum_ros.core.protocols import load_table

        try:
            load_table(text)
        except PendulumError as error:
            raise Refused(f'--table: {error}') from None
        return [str(Path(text).resolve())]
    if kind in ('folder', 'logdir'):
        folder = Path(text)
        what = '--record-dir' if kind == 'folder' else 'ROS_LOG_DIR'
        try:
            folder.mkdir(parents=True, exist_ok=True)
            handle, probe = tempfile.mkstemp(prefix='.probe.', dir=folder)
        except OSError as error:
            raise Refused(f'{what} {text!r}: cannot create a file there ({error.strerror})')
        os.close(handle)
        os.unlink(probe)
        return [str(folder.resolve())] if kind == 'folder' else []
    if kind == 'range':
        from pendulum_ros.core.errors import PendulumError
        from pendulum_ros.core.learning import LearnerConfig

        low, sep, high = text.partition('-')
        if not sep:
            raise Refused(f'--range {text!r}: expected A-B in rad/s, e.g. 0-5')
        values = [number(f'--range {text!r}: speed', part, 0.0, 50.0) for part in (low, high)]
        try:
            LearnerConfig(v_min=values[0], v_max=values[1])
        except PendulumError as error:
            raise Refused(f'--range {text!r}: {error}') from None
        return [double(v) for v in values]
    if kind == 'strategy':
        from pendulum_ros.core.errors import PendulumError
        from pendulum_ros.core.learning import strategy_class

        try:
            strategy_class(text)
        except PendulumError as error:
            raise Refused(f'--strategy {text!r}: {error}') from None
        return [text]
    raise Refused(f'internal: unknown kind {kind!r}')


lines = []
try:
    for argument in arguments:
        kind, _, text = argument.partition('=')
        if kind == 'before':  # the values checked just before it
            text = f'{float(lines[-2])},{float(lines[-1])}'
        lines += check(kind, text)
except Refused as error:
    print(f'{prog}: {error}'.replace('\n', ' '), file=sys.stderr)
    raise SystemExit(2)
print('\n'.join(lines))
PYTHON
}

# NODE_NAMES[pid]=name and NODE_LOGS[pid]=log file of each tracked node.
declare -A NODE_NAMES=() NODE_LOGS=()
track() {
  NODE_NAMES[$!]=$1
  NODE_LOGS[$!]=$2
}

# The one-line reason a node gave for ending: its last 'error' line, else its last line.
node_reason() {
  local log=$1 line
  line="$(grep -a ': error: ' "$log" 2>/dev/null | tail -n 1 || true)"
  [ -n "$line" ] || line="$(grep -av '^[[:space:]]*$' "$log" 2>/dev/null | tail -n 1 || true)"
  printf '%s' "${line:-no message (see $log)}"
}

# quiet_jobs / loud_jobs: around the part of a script where its nodes run. Bash reports
# a background job killed by a signal in a line of its own on stderr, whenever it reaps
# it; quiet_jobs keeps the script's stderr in fd 3 and sends fd 2 to /dev/null, so that
# a dead node is said once, in watch_nodes' or dead_node's line (written to fd 3).
quiet_jobs() {
  exec 3>&2 2>/dev/null
}
loud_jobs() {
  exec 2>&3
}

# dead_node MAIN PROG: if a tracked node other than MAIN has ended, print its one-line
# reason (to fd 3: call quiet_jobs first) and return 2; else return 0 at once.
dead_node() {
  local main=$1 prog=$2 pid status reason
  for pid in "${!NODE_NAMES[@]}"; do
    [ "$pid" = "$main" ] && continue
    if ! kill -0 "$pid" 2>/dev/null; then
      status=0
      wait "$pid" || status=$?
      reason="$(node_reason "${NODE_LOGS[$pid]}")"
      if [ "$status" -gt 128 ] && [ "${reason#no message}" != "$reason" ]; then
        reason="killed by signal $((status - 128)) (see ${NODE_LOGS[$pid]})"
      fi
      echo "$prog: the ${NODE_NAMES[$pid]} node ended (exit $status) before the run did: $reason" >&3
      return 2
    fi
  done
  return 0
}

watch_nodes() {
  local main=$1 prog=$2 done_log=${3:-} done_pattern=${4:-} grace
  while kill -0 "$main" 2>/dev/null; do
    if [ -n "$done_log" ] && grep -qa "$done_pattern" "$done_log" 2>/dev/null; then
      return 0  # the run is over: nodes may end with it
    fi
    if ! _all_alive "$main"; then
      # A node that ends with the run (it saw the end first) is no fault: give the run's
      # end a second to show before calling it one.
      for grace in 1 2 3 4 5 6 7 8 9 10; do
        kill -0 "$main" 2>/dev/null || return 0
        [ -n "$done_log" ] && grep -qa "$done_pattern" "$done_log" 2>/dev/null && return 0
        sleep 0.1
      done
      dead_node "$main" "$prog" || return 2
    fi
    sleep 0.1
  done
  return 0
}

# _all_alive MAIN: whether every tracked node besides MAIN still runs.
_all_alive() {
  local pid
  for pid in "${!NODE_NAMES[@]}"; do
    [ "$pid" = "$1" ] || kill -0 "$pid" 2>/dev/null || return 1
  done
  return 0
}
