#!/usr/bin/env bash
# The main job: set up the checkout and run the benchmark.
# For now: the in-process reference simulation (`pendulum-ros simulate`). Later this
# starts the node graph (plant, feedback, feedforward, learner, recorder) from the
# same colcon install tree that `ros2 run pendulum_ros <node>` would use.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

usage() {
  cat <<USAGE
Usage: scripts/start.sh [--help] [--] [SIMULATE-ARGS...]

Sets up the checkout (scripts/setup.sh) and runs the sensor-denied pendulum
benchmark, currently the reference simulation:
  pendulum-ros simulate SIMULATE-ARGS...
Its own options: scripts/start.sh -- --help

Environment: ROS_DOMAIN_ID (default: derived from the PID, 1..101),
ROS_AUTOMATIC_DISCOVERY_RANGE (default LOCALHOST), ROS_LOG_DIR (default log/ros).
USAGE
}

simulate_args=()
while [ "$#" -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --) shift; simulate_args+=("$@"); break ;;
    *) simulate_args+=("$1"); shift ;;
  esac
done

"$root/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$root/scripts/env.sh"

# exec: the simulator gets our PID and receives SIGINT/SIGTERM directly. (When this
# starts several nodes in the background, it must trap and forward those signals:
# background jobs of a non-interactive shell ignore SIGINT.)
exec "$PENDULUM_ROS_PREFIX/lib/pendulum_ros/pendulum-ros" simulate "${simulate_args[@]}"
