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

# Sourced by the start scripts: start node processes in the background and stop
# every one of them, whatever ends the script.
#
#   pids+=("$!")         after starting each process in the background
#   stop_processes       SIGTERM to all, up to 5 s for them to exit, then SIGKILL
#
# SIGTERM, not SIGINT: background jobs of a non-interactive shell start with SIGINT
# ignored (rclpy re-arms it, but nothing here has to rely on that). The recorder
# needs up to 4 s after SIGTERM to drain and close its file, hence the 5 s.
pids=()

stop_processes() {
  local pid alive
  for pid in "${pids[@]}"; do kill -TERM "$pid" 2>/dev/null || true; done
  for _ in $(seq 50); do
    alive=0
    for pid in "${pids[@]}"; do kill -0 "$pid" 2>/dev/null && alive=1; done
    [ "$alive" = 0 ] && break
    sleep 0.1
  done
  for pid in "${pids[@]}"; do kill -KILL "$pid" 2>/dev/null || true; done
  wait 2>/dev/null || true
}

# wait_bounded PID SECONDS: wait up to SECONDS for PID to exit, SIGKILL it after that;
# returns its exit status. A node that has done its job but hangs while shutting down
# its middleware must not hang the script.
wait_bounded() {
  local pid=$1 limit=$2 waited=0
  while kill -0 "$pid" 2>/dev/null && [ "$waited" -lt $((limit * 10)) ]; do
    sleep 0.1
    waited=$((waited + 1))
  done
  if kill -0 "$pid" 2>/dev/null; then
    echo "process $pid did not exit within $limit s: killed" >&2
    kill -KILL "$pid" 2>/dev/null || true
  fi
  wait "$pid"
}

# wait_for_plant PID LOG: wait for the plant to exit; once it has printed its
# PLANT_SUMMARY line (the run is over) allow it 10 s to exit before killing it.
wait_for_plant() {
  local pid=$1 log=$2
  while kill -0 "$pid" 2>/dev/null; do
    if grep -q '^PLANT_SUMMARY' "$log" 2>/dev/null; then
      wait_bounded "$pid" 10
      return
    fi
    sleep 0.1
  done
  wait "$pid"
}
