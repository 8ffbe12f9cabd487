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

# The main job: the ROS 2 node graph (plant, feedback, feedforward, monitor) from the
# colcon install tree, i.e. the executables `ros2 run pendulum_ros <node>` runs.
# Default: lockstep (deterministic sim time) with the shipped table and a Fig. 4-like
# kick of 3 rad/s from rest upright at 0.5 s; the monitor prints what happened.
# A recorder node runs beside the graph and writes the run as a rosbag2 bag folder
# (one MCAP file) under runs/ (docs/recording.md); --no-record turns it off.
# Every process it starts is stopped on exit, Ctrl-C or SIGTERM (the recorder cleanly:
# the file keeps its summary and index).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  cat <<USAGE
Usage: scripts/start.sh [--realtime] [--kick RAD_S] [--kick-time S] [--duration S]
                        [--table FILE] [--no-record] [--record-dir DIR] [--name NAME]
                        [--viewers N] [uncertain world options] [--help]

Starts the sensor-denied pendulum as a ROS 2 graph and prints the story of the run
(kick, boundary crossing, protocol fired with t1 and tau, return, caught or not).
  --realtime     plant on a 1 kHz wall-clock timer (default: lockstep, sim time)
  --kick RAD_S   velocity kick (default 3.0 rad/s); --kick-time S (default 0.5 s)
  --duration S   simulated seconds to run (default 4.0)
  --table FILE   protocol table (default: the shipped config/protocols.yaml)
  --no-record    do not record the run (default: record every topic of the graph)
  --record-dir DIR  folder for recorded runs (default: runs/ in the checkout)
  --name NAME    the run's folder name (default: run_<date-time>); must not exist yet
  --viewers N    readers already running beside the graph, e.g. pendulum-ros live-view
                 (0-9, default 0): the nodes wait for them as for the recorder, so that
                 they take no recorder's place and the recording misses nothing
The uncertain world (off by default; the same options as pendulum-ros simulate, each
over config/pendulum.yaml's uncertainty group; ranges in core/uncertainty.py):
  --seed N  --sensor-noise RAD[,RAD_S]  --noise-growth PER_RAD  --latency S  --jitter S
  --dropout P  --actuator-delay S  --actuator-gain G  --torque-noise NM  --disturbance NM
  --disturbance-time S  --mass-ratio R  --length-ratio R  --gravity-ratio R
  --friction NMS_RAD      e.g. --sensor-noise 0.01,0.1 --latency 0.02 --friction 0.02 --seed 3
The in-process reference of the same scenario: pendulum-ros simulate.
Environment: ROS_DOMAIN_ID (default: from the PID, 1..101), ROS_LOG_DIR (log/ros).
USAGE
}

mode=lockstep kick=3.0 kick_time=0.5 duration=4.0 table="" record=1 record_dir="" name=""
viewers=0
world=()  # option=value of the uncertain world, checked by world_settings (lib/world.sh)
need() { [ "$1" -ge 2 ] || { echo "start: $2 needs a value (see --help)" >&2; exit 2; }; }
while [ "$#" -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --realtime) mode=realtime; shift ;;
    --lockstep) mode=lockstep; shift ;;
    --kick) need "$#" "$1"; kick="$2"; shift 2 ;;
    --kick-time) need "$#" "$1"; kick_time="$2"; shift 2 ;;
    --duration) need "$#" "$1"; duration="$2"; shift 2 ;;
    --table) need "$#" "$1"; table="$2"; shift 2 ;;
    --no-record) record=0; shift ;;
    --record-dir) need "$#" "$1"; record_dir="$2"; shift 2 ;;
    --name) need "$#" "$1"; name="$2"; shift 2 ;;
    --viewers) need "$#" "$1"; viewers="$2"; shift 2 ;;
    --seed) need "$#" "$1"; world+=("seed=$2"); shift 2 ;;
    --sensor-noise|--noise-growth|--latency|--jitter|--dropout|--actuator-delay|--actuator-gain|--torque-noise|\
    --disturbance|--disturbance-time|--mass-ratio|--length-ratio|--gravity-ratio|--friction)
      need "$#" "$1"; world+=("${1#--}=$2"); shift 2 ;;
    *) echo "start: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if ! [[ "$viewers" =~ ^[0-9]$ ]]; then
  echo "start: --viewers must be a whole number from 0 to 9, got '$viewers'" >&2
  exit 2
fi

"$root/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$root/scripts/env.sh"
# shellcheck source=scripts/lib/checks.sh
source "$root/scripts/lib/checks.sh"
# Every argument and file, checked before anything starts (one line and exit 2 if bad).
checks=(speed="$kick" time="$kick_time" duration="$duration" before= domain="$ROS_DOMAIN_ID")
checks+=(table="${table:-$root/config/protocols.yaml}")
[ -n "$name" ] && checks+=(name="$name")
checked="$(check_arguments start "${checks[@]}")" || exit 2
mapfile -t checked <<<"$checked"
kick="${checked[0]}" kick_time="${checked[1]}" duration="${checked[2]}" table="${checked[3]}"
# shellcheck source=scripts/lib/world.sh
source "$root/scripts/lib/world.sh"
settings="$(world_settings "${world[@]}")" || exit 2  # one line on stderr, nothing started
world_story="${settings%%$'\n'*}"
mapfile -t world_parameters < <(printf '%s\n' "$settings" | tail -n +2)
if [ "$record" = 1 ]; then  # last: it creates the folder if it is missing
  record_dir="$(check_arguments start folder="${record_dir:-$root/runs}" logdir="$ROS_LOG_DIR")" || exit 2
else
  check_arguments start logdir="$ROS_LOG_DIR" >/dev/null || exit 2
fi
bin="$PENDULUM_ROS_PREFIX/lib/pendulum_ros"
sim=false
[ "$mode" = lockstep ] && sim=true
run_dir=""
if [ "$record" = 1 ]; then
  run_dir="$record_dir/${name:-run_$(date +%Y_%m_%d-%H_%M_%S)}"
  if [ -e "$run_dir" ]; then
    echo "start: $run_dir exists already; choose another --name" >&2
    exit 2
  fi
fi
# Typed topics: the recorder subscribes at once, before any publisher exists, and the
# plant and controllers (wait_for_recorders) report ready only when it is matched, so
# nothing is missed.
# Anything else that appears in the graph is recorded too (discovery).
topics="'/joint_states:sensor_msgs/msg/JointState','/pendulum/ground_truth:sensor_msgs/msg/JointState'"
topics+=",'/pendulum/command/feedback:trajectory_msgs/msg/JointTrajectory'"
topics+=",'/pendulum/command/feedforward:trajectory_msgs/msg/JointTrajectory'"
topics+=",'/pendulum/feedforward/events:diagnostic_msgs/msg/DiagnosticArray:transient_local'"
topics+=",'/pendulum/protocol_table:std_msgs/msg/String:transient_local'"
topics+=",'/pendulum/world:std_msgs/msg/String:transient_local'"
topics+=",'/pendulum/disturbance:sensor_msgs/msg/JointState','/pendulum/kick:std_msgs/msg/Float64'"
topics+=",'/pendulum/markers:visualization_msgs/msg/MarkerArray'"
[ "$mode" = lockstep ] && topics+=",'/clock:rosgraph_msgs/msg/Clock'"

# shellcheck source=scripts/lib/processes.sh
source "$root/scripts/lib/processes.sh"
recorder=""
recorder_summary() {  # the recorder's last line, then where the run is and what to do with it
  grep '^recorder: wrote' "$logs/recorder.log" 2>/dev/null || true
  if [ -f "$run_dir/metadata.yaml" ]; then
    echo "start: recorded to $(ls "$run_dir"/*.mcap) (a rosbag2 bag folder: $run_dir)"
  elif [ -d "$run_dir" ]; then
    echo "start: recorder did not finish; what it wrote: $run_dir (see $logs/recorder.log)"
  fi
  echo "start: look at it (after \`source scripts/env.sh\`):"
  echo "  pendulum-ros inspect $run_dir"
  echo "  pendulum-ros plot $run_dir --out $run_dir/fig4.png"
}
discard=""  # set when the run never started: its folder is removed on exit
cleanup() {
  trap - INT TERM EXIT
  stop_processes
  if [ -n "$discard" ] && [ -n "$run_dir" ]; then
    rm -rf -- "$run_dir"
  elif [ -n "$recorder" ]; then
    recorder_summary
  fi
  recorder=""
}
trap 'cleanup; exit 130' INT
trap 'cleanup; exit 143' TERM
trap cleanup EXIT

echo "start: $mode graph, kick ${kick} rad/s at ${kick_time} s, ${duration} s, table $table (ROS_DOMAIN_ID=$ROS_DOMAIN_ID)"
echo "start: uncertainty: $world_story"
logs="$ROS_LOG_DIR/start-$$"
mkdir -p "$logs"
quiet_jobs  # until the run has started: a node that dies is said once, by watch_nodes
recorders=$((2 + viewers))  # the monitor, the markers node and the viewers subscribe them too
recorded=$viewers  # recorders the controllers (and markers) wait for on the topics they publish
if [ "$record" = 1 ]; then
  echo "start: recording to $run_dir"
  "$bin/recorder" --ros-args -p use_sim_time:=$sim -p output:="$run_dir" -p "topics:=[$topics]" \
      >"$logs/recorder.log" 2>&1 &
  recorder=$!; pids+=("$recorder"); track recorder "$logs/recorder.log"
  recorders=$((3 + viewers))
  recorded=$((1 + viewers))
fi
"$bin/monitor" --ros-args -p use_sim_time:=$sim -p table_file:="$table" >"$logs/monitor.out" 2>"$logs/monitor.err" &
monitor=$!; pids+=("$monitor"); track monitor "$logs/monitor.err"
tail -s 0.1 -n +1 -f --pid="$monitor" "$logs/monitor.out" &  # the story, live; kept for the exit status
story=$!
# The outcome the scenario should have: the in-process reference of the same options.
reference_options=()
for setting in "${world[@]}"; do reference_options+=("--${setting%%=*}" "${setting#*=}"); done
(  # in a watcher that ends it if this script is killed (it is no node: no parent-death signal)
  "$bin/pendulum-ros" simulate --table "$table" --kick "$kick" --kick-time "$kick_time" \
      --duration "$duration" "${reference_options[@]}" >"$logs/reference.out" 2>&1 &
  simulate=$!
  trap 'kill -TERM "$simulate" 2>/dev/null; wait "$simulate" 2>/dev/null; exit 143' TERM  # reaped: no zombie
  while kill -0 "$simulate" 2>/dev/null; do
    kill -0 $$ 2>/dev/null || { kill -TERM "$simulate"; break; }
    sleep 0.2
  done
  wait "$simulate" 2>/dev/null
) &
reference=$!; pids+=("$reference")
# The pendulum for RViz and Foxglove (/pendulum/markers, 50 Hz of sim time); docs/viewing.md.
"$bin/markers" --ros-args -p use_sim_time:=$sim -p wait_for_recorders:=$recorded >"$logs/markers.log" 2>&1 &
pids+=($!); track markers "$logs/markers.log"
"$bin/feedback" --ros-args -p use_sim_time:=$sim -p wait_for_recorders:=$recorded >"$logs/feedback.log" 2>&1 &
pids+=($!); track feedback "$logs/feedback.log"
"$bin/feedforward" --ros-args -p use_sim_time:=$sim -p table_file:="$table" -p wait_for_recorders:=$recorded \
    >"$logs/feedforward.log" 2>&1 &
pids+=($!); track feedforward "$logs/feedforward.log"
"$bin/plant" --ros-args -p clock_mode:=$mode -p duration:="$duration" -p wait_for_recorders:=$recorders \
    -p "kick_times:=[$kick_time]" -p "kick_sizes:=[$kick]" "${world_parameters[@]}" \
    >"$logs/plant.log" 2>&1 &
plant=$!; pids+=("$plant"); track plant "$logs/plant.log"

status=0
# A node that ends before the run has started (e.g. refused at start-up) ends the script
# at once with its one-line reason; the others are stopped on exit. Once the plant runs,
# nothing but the plant ends the run: a controller that dies is stale to the plant, an
# observer (recorder, monitor, markers) that dies must not disturb it (docs/graph.md).
watch_nodes "$plant" start "$logs/plant.log" 'all sources ready\|^PLANT_SUMMARY' || { discard=1; exit 2; }
loud_jobs
wait_for_plant "$plant" "$logs/plant.log" || status=$?
if [ "$status" -ne 0 ]; then
  grep -q '^PLANT_SUMMARY' "$logs/plant.log" || discard=1  # it never ran
  echo "start: the plant node ended (exit $status): $(node_reason "$logs/plant.log") (log: $logs/plant.log)" >&2
  [ -n "$discard" ] && exit "$status"
fi
sleep 0.3  # the monitor's last messages
kill -TERM "$monitor" 2>/dev/null || true
wait_bounded "$monitor" 10 2>/dev/null || true
wait "$story" 2>/dev/null || true
# The exit status (docs/graph.md): 0 the story's outcome is the scenario's (the reference's),
# 1 it is not (or was not told), 2 refused before the run, 3 as expected but the recording
# is incomplete, 130/143 interrupted, else the plant's own status.
outcome() { grep -o -m 1 -E '^(caught|NOT caught)' "$1" 2>/dev/null || echo 'no outcome'; }
wait_bounded "$reference" 60 >/dev/null 2>&1 || true
expected="$(outcome "$logs/reference.out")" told="$(outcome "$logs/monitor.out")"
if [ "$status" -eq 0 ] && [ "$told" != "$expected" ]; then
  echo "start: the run's outcome ($told) is not the scenario's ($expected, pendulum-ros simulate with the same options): exit 1" >&2
  status=1
fi
grep '^PLANT_SUMMARY' "$logs/plant.log" | sed 's/^PLANT_SUMMARY /plant: /' || true
echo "start: logs in $logs"
if [ -n "$recorder" ]; then  # it takes what DDS still holds, then writes summary, index, metadata.yaml
  kill -TERM "$recorder" 2>/dev/null || true
  wait_bounded "$recorder" 10 || true
  recorder_summary
  recorder=""
  if [ "$status" -eq 0 ] && [ ! -f "$run_dir/metadata.yaml" ]; then
    echo "start: the recording is incomplete (the recorder ended during the run): exit 3" >&2
    status=3
  elif [ "$status" -eq 0 ]; then  # a finished file can still lack messages: count them
    published="$(grep -m 1 '^PLANT_SUMMARY' "$logs/plant.log" | sed 's/^PLANT_SUMMARY //')" || true
    checked=0
    if [ -z "$published" ]; then
      echo "the plant printed no summary to count them against" >"$logs/inspect.err"
      checked=2
    else
      "$bin/pendulum-ros" inspect "$run_dir" --plant-summary "$published" \
          >"$logs/inspect.txt" 2>"$logs/inspect.err" || checked=$?
    fi
    if [ "$checked" -eq 3 ]; then
      echo "start: the recording is incomplete: $(sed 's/^pendulum-ros inspect: error: //' "$logs/inspect.err"): exit 3" >&2
      status=3
    elif [ "$checked" -ne 0 ]; then
      echo "start: could not count the recording's messages: $(head -n 1 "$logs/inspect.err"): exit 3" >&2
      status=3
    else
      echo "start: the recording holds every ground-truth message and sample the plant published"
    fi
  fi
fi
exit "$status"
