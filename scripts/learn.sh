#!/usr/bin/env bash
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

# A whole online learning session in the lockstep node graph (plant, feedback,
# feedforward, learner, recorder), recorded as MCAP under runs/<session>/, with the
# learned table, its minimal set and a cost report against the offline optimum.
# Every process it starts is stopped on exit, Ctrl-C or SIGTERM.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  cat <<USAGE
Usage: scripts/learn.sh [--range V_MIN-V_MAX] [--strategy bisect|paper|MODULE:CLASS] [--seed N]
                        [--name SESSION] [--no-cost] [--true-plant] [--noisy-sensor]
                        [--world-seed N]
                        [uncertain world options] [estimator options] [--help]

Learns feedforward protocols online from rest upright, in lockstep (sim time),
with nothing but the sensor: the learner pumps energy in view, tries one (t1, tau)
per trip out of view, recovers a pendulum it lost, until every 0.4 rad/s bin of
the range has a verified protocol.
  --range A-B     boundary speeds to learn, rad/s (default 0-5)
  --strategy S    bisect (default: bisection on tau, burn centred on the bottom)
                  or paper (the paper's t1 x tau grid), or package.module:ClassName
                  (a Strategy subclass importable from the learner's PYTHONPATH)
  --seed N        seed of the trial speeds (default 1)
  --name SESSION  folder runs/SESSION (default learn_<strategy>_s<seed>_<date-time>)
  --no-cost       skip the cost report (about 50 s for 0-5 rad/s)
  --true-plant    learn for a plant that is not the model (LearnerConfig.for_true_plant)
  --noisy-sensor  --true-plant through a noisy sensor: wider margins, no floor search
                  (LearnerConfig.for_noisy_sensor)
  --world-seed N  seed of the uncertain world's random streams (default: the file's)
The uncertain world (off by default; the plant's, as in scripts/start.sh and
pendulum-ros simulate): --sensor-noise RAD[,RAD_S] --noise-growth PER_RAD --latency S
--jitter S --dropout P --actuator-delay S --actuator-gain G --torque-noise NM
--disturbance NM --disturbance-time S --mass-ratio R --length-ratio R --gravity-ratio R
--friction NMS_RAD.
The controllers' estimator (default: the paper's last-sample rule; pendulum-ros simulate's
options, believing the world's sensor noise; feedback, feedforward and the learner's mirror
of the trigger all get it, from one /** parameters file): --estimator last_sample|passage
--feedback-filter --feedback-predict --certainty RAD_S --estimator-margin SIGMA
--process-noise RAD2_S3 --bias-gate SIGMA.
Writes into runs/SESSION/: recording/ (MCAP, rosbag2 folder), learner_state.json,
learned_table.yaml, minimal_table.yaml, learner_summary.json, cost_report.txt,
estimator.yaml (the controllers' parameters file), logs/.
Figure 5 from it: pendulum-ros plot runs/SESSION/recording --out fig5.png
USAGE
}

range="0-5" strategy=bisect seed=1 name="" cost=1 true_plant=false noisy_sensor=false
world=()  # option=value of the uncertain world, checked by world_settings (lib/world.sh)
estimator=()  # option=value of the controllers' estimator, checked below
need() { [ "$1" -ge 2 ] || { echo "learn: $2 needs a value (see --help)" >&2; exit 2; }; }
while [ "$#" -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --range) need "$#" "$1"; range="$2"; shift 2 ;;
    --strategy) need "$#" "$1"; strategy="$2"; shift 2 ;;
    --seed) need "$#" "$1"; seed="$2"; shift 2 ;;
    --name) need "$#" "$1"; name="$2"; shift 2 ;;
    --no-cost) cost=0; shift ;;
    --true-plant) true_plant=true; shift ;;
    --noisy-sensor) true_plant=true noisy_sensor=true; shift ;;
    --world-seed) need "$#" "$1"; world+=("seed=$2"); shift 2 ;;
    --sensor-noise|--noise-growth|--latency|--jitter|--dropout|--actuator-delay|--actuator-gain|--torque-noise|\
    --disturbance|--disturbance-time|--mass-ratio|--length-ratio|--gravity-ratio|--friction)
      need "$#" "$1"; world+=("${1#--}=$2"); shift 2 ;;
    --estimator|--certainty|--estimator-margin|--process-noise|--bias-gate)
      need "$#" "$1"; estimator+=("${1#--}=$2"); shift 2 ;;
    --feedback-filter|--feedback-predict) estimator+=("${1#--}=true"); shift ;;
    *) echo "learn: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

"$root/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$root/scripts/env.sh"
# shellcheck source=scripts/lib/checks.sh
source "$root/scripts/lib/checks.sh"
bin="$PENDULUM_ROS_PREFIX/lib/pendulum_ros"
name="${name:-learn_${strategy//[^A-Za-z0-9]/_}_s${seed}_$(date +%Y%m%d-%H%M%S)}"
# Every argument checked before anything starts or is created (one line and exit 2 if bad).
checked="$(check_arguments learn seed="$seed" name="$name" domain="$ROS_DOMAIN_ID" \
  range="$range" strategy="$strategy" folder="$root/runs")" || exit 2
mapfile -t checked <<<"$checked"
# shellcheck source=scripts/lib/world.sh
source "$root/scripts/lib/world.sh"
settings="$(world_settings "${world[@]}" 2> >(sed 's/^start:/learn:/' >&2))" || exit 2
world_story="${settings%%$'\n'*}"
mapfile -t world_parameters < <(printf '%s\n' "$settings" | tail -n +2)
# The estimator's settings, believing the world's sensor noise: its one-line story, then
# the /** parameters file of the three controllers (written once the session folder is).
estimator_settings="$(python -P - "${world_parameters[@]}" -- "${estimator[@]}" <<'PY'
import ast
import math
import sys

import yaml

from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.estimator import ESTIMATORS, EstimatorSettings, SETTING_RANGES
from pendulum_ros.core.uncertainty import load_uncertainty
from pendulum_ros.nodes.estimator_parameters import DESCRIPTIONS, describe_estimator
from pendulum_ros.paths import default_params_file

split = sys.argv.index('--')
world_arguments, options = sys.argv[1:split], sys.argv[split + 1:]
NUMBERS = {
    'certainty': 'certainty', 'estimator-margin': 'margin', 'process-noise': 'process_noise',
    'bias-gate': 'bias_gate',
}
try:
    changes = {}
    for argument in world_arguments:  # -p, uncertainty.<field>:=<value> (checked already)
        if argument.startswith('uncertainty.'):
            field, _, text = argument[len('uncertainty.'):].partition(':=')
            changes[field] = ast.literal_eval(text)
    world = load_uncertainty(default_params_file()).replace(**changes)
    chosen = {}
    for argument in options:
        option, _, text = argument.partition('=')
        if option == 'estimator':
            if text not in ESTIMATORS:
                raise ParameterError(f"--estimator {text!r}: must be one of {', '.join(ESTIMATORS)}")
            chosen['estimator'] = text
        elif option in ('feedback-filter', 'feedback-predict'):
            chosen[option.replace('-', '_')] = True
        else:
            field = NUMBERS[option]
            try:
                value = float(text)
            except ValueError:
                raise ParameterError(f'--{option} {text!r}: not a number') from None
            if not math.isfinite(value):
                raise ParameterError(f'--{option} {text!r}: not a finite number')
            low, high = SETTING_RANGES[field]
            if not low <= value <= high:
                raise ParameterError(f'--{option} {text!r}: out of range, allowed [{low:g}, {high:g}]')
            chosen[field] = value
    settings = EstimatorSettings.believing(world, **chosen)
except ParameterError as error:
    print(f'learn: {error}', file=sys.stderr)
    raise SystemExit(2)
parameters = {
    'estimator': settings.estimator,
    'feedback_filter': settings.feedback_filter,
    'feedback_predict': settings.feedback_predict,
    **{f'estimator_{name}': float(getattr(settings, name)) for name in DESCRIPTIONS},
}
print(describe_estimator(settings))
print(yaml.safe_dump({'/**': {'ros__parameters': parameters}}, sort_keys=False), end='')
PY
)" || exit 2
estimator_story="${estimator_settings%%$'\n'*}"
v_min="${checked[2]}" v_max="${checked[3]}"
session="$root/runs/$name"
if [ -e "$session" ]; then echo "learn: $session exists; choose another --name" >&2; exit 2; fi
mkdir -p "$session/logs"
logs="$session/logs"
printf '%s\n' "${estimator_settings#*$'\n'}" >"$session/estimator.yaml"

# shellcheck source=scripts/lib/processes.sh
source "$root/scripts/lib/processes.sh"
discard=""  # set when the session never started: its folder is removed on exit
cleanup() {
  trap - INT TERM EXIT
  stop_processes
  if [ -n "$discard" ]; then rm -rf -- "$session"; fi
}
trap 'cleanup; exit 130' INT
trap 'cleanup; exit 143' TERM
trap cleanup EXIT

echo "learn: $strategy over ${v_min}-${v_max} rad/s, seed $seed, lockstep; session $session (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
echo "learn: uncertainty: $world_story${world[*]:+; learner for the true plant: $true_plant, noisy sensor: $noisy_sensor}"
echo "learn: controllers: $estimator_story ($session/estimator.yaml)"
quiet_jobs  # while the nodes run: a node that dies is said once, by dead_node
sim=(--ros-args -p use_sim_time:=true)
recorded=(-p wait_for_recorders:=1)  # controllers report ready once the recorder is matched
estimated=(--params-file "$session/estimator.yaml")  # the same estimator for all three
"$bin/recorder" "${sim[@]}" -p output:="$session/recording" >"$logs/recorder.log" 2>&1 &
recorder=$!; pids+=("$recorder"); track recorder "$logs/recorder.log"
# The feedback gives a dead feedforward up when the plant does (its stale_timeout, below).
"$bin/feedback" "${sim[@]}" "${recorded[@]}" "${estimated[@]}" -p feedforward_timeout:=30.0 \
    >"$logs/feedback.log" 2>&1 &
pids+=($!); track feedback "$logs/feedback.log"
"$bin/feedforward" "${sim[@]}" "${recorded[@]}" "${estimated[@]}" >"$logs/feedforward.log" 2>&1 &
pids+=($!); track feedforward "$logs/feedforward.log"
"$bin/learner" "${sim[@]}" "${recorded[@]}" "${estimated[@]}" -p v_min:="$v_min" -p v_max:="$v_max" -p strategy:="$strategy" -p seed:="$seed" \
    -p state_file:="$session/learner_state.json" -p output_dir:="$session" -p true_plant:="$true_plant" \
    -p noisy_sensor:="$noisy_sensor" \
    >"$logs/learner.log" 2>&1 &
learner=$!; pids+=("$learner"); track learner "$logs/learner.log"
"$bin/plant" --ros-args -p clock_mode:=lockstep -p "command_sources:=[feedback,feedforward,learner]" \
    -p stale_timeout:=30.0 -p wait_for_recorders:=1 "${world_parameters[@]}" >"$logs/plant.log" 2>&1 &
plant=$!; pids+=("$plant"); track plant "$logs/plant.log"

started=$(date +%s)
status=0
# Progress every 30 s (wall) from the learner's state file, while it runs.
last=0
while kill -0 "$learner" 2>/dev/null; do
  sleep 1
  if ! dead_node "$learner" learn; then  # a node ended before the session did
    [ -f "$session/learner_state.json" ] || discard=1  # nothing learned: leave nothing
    exit 2
  fi
  if [ $(( $(date +%s) - last )) -ge 30 ] && [ -f "$session/learner_state.json" ]; then
    last=$(date +%s)
    python -P -c 'import json,sys; t=json.load(open(sys.argv[1]))["trials"]; print(f"learn:   {len(t)} trips so far, {sum(x["purpose"] != "free" for x in t)} designed trials", flush=True)' \
        "$session/learner_state.json" || true
  fi
done
wait "$learner" || status=$?
loud_jobs
if [ "$status" -ne 0 ]; then
  [ -f "$session/learner_state.json" ] || discard=1  # refused at start-up: leave nothing
  echo "learn: the learner node ended (exit $status): $(node_reason "$logs/learner.log")" >&2
  exit "$status"
fi
wall=$(( $(date +%s) - started ))
kill -TERM "$plant" 2>/dev/null || true
wait_bounded "$plant" 10 2>/dev/null || true
kill -TERM "$recorder" 2>/dev/null || true
wait_bounded "$recorder" 10 || true
grep '^recorder:' "$logs/recorder.log" || true

python -P - "$session" "$cost" "$wall" <<'PY'
import json, sys
from pathlib import Path

from pendulum_ros.core.learning import LearnerConfig
from pendulum_ros.core.learning.report import cost_against_optimum, format_bin_costs
from pendulum_ros.core.params import load_params
from pendulum_ros.core.protocols import load_table
from pendulum_ros.paths import default_params_file, default_table_file

session, with_cost, wall = Path(sys.argv[1]), sys.argv[2] == "1", int(sys.argv[3])
summary = json.loads((session / "learner_summary.json").read_text())
table = load_table(session / "learned_table.yaml")
minimal = load_table(session / "minimal_table.yaml")
v_min, v_max = summary["range"]
print(f"learn: {summary['trips']} trips out of view ({summary['trials']} designed trials), "
      f"{summary['bins_covered']}/{summary['bins']} bins, {summary['stuck']} lost and recovered; {wall} s wall")
print(f"learn: learned table {session / 'learned_table.yaml'} ({len(table)} rows), "
      f"minimal set {session / 'minimal_table.yaml'} ({len(minimal)} protocols):")
for p in minimal:
    print(f"  {p.name}: {p.v_min:.2f}-{p.v_max:.2f} rad/s  t1 = {p.t1:.4f} s  tau = {p.tau:.4f} s")
if with_cost:
    bins = LearnerConfig(v_min=v_min, v_max=v_max).bins()
    costs = cost_against_optimum(table, load_params(default_params_file()), bins=bins, reference=load_table(default_table_file()))
    lines = format_bin_costs(costs)
    (session / "cost_report.txt").write_text("\n".join(lines) + "\n")
    print("learn: true cost per bin (ground truth, for the report only) against the offline optimum:")
    print("\n".join(lines))
print(f"learned {v_min:.2f}-{v_max:.2f} rad/s in {summary['trials']} trials ({summary['failed']} failed, {summary['recovered']} recovered)")
PY
