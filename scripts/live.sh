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

# A live realtime session, one node per terminal (the way it runs on a robot):
#   terminal 1: scripts/live.sh plant        (add -p kick_times:=[1.0] -p kick_sizes:=[3.0])
#   terminal 2: scripts/live.sh feedback
#   terminal 3: scripts/live.sh feedforward  (add -p table_file:=/path/table.yaml)
#   terminal 4: scripts/live.sh monitor
#   terminal 5: scripts/live.sh kick 3.0     (knock it out of the feedback region)
# Every terminal must share ROS_DOMAIN_ID (default here: 42). Ctrl-C stops a node cleanly.
# With a real ROS 2 install the same is: ros2 run pendulum_ros plant --ros-args -p clock_mode:=realtime
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
"$root/scripts/setup.sh"
# shellcheck source=scripts/env.sh
source "$root/scripts/env.sh"
if [ "$#" -eq 0 ]; then
  echo 'live.sh: usage: scripts/live.sh plant|feedback|feedforward|monitor [--ros-args ...] | kick RAD_S' >&2
  exit 2
fi
node="$1"
shift
# shellcheck source=scripts/lib/checks.sh
source "$root/scripts/lib/checks.sh"
# A node is a name of this package's executables, never a path; the domain a number.
if [ "$node" = kick ]; then
  check_arguments live.sh domain="$ROS_DOMAIN_ID" >/dev/null || exit 2
else
  check_arguments live.sh node="$node" domain="$ROS_DOMAIN_ID" >/dev/null || exit 2
fi
if [ "$node" = kick ]; then
  exec python -c '
import math, sys
try:
    size = float(sys.argv[1])  # rad/s
except ValueError:
    size = math.nan
if not (math.isfinite(size) and abs(size) <= 50.0):
    print(f"live.sh: error: kick size {sys.argv[1]!r} is not a number of rad/s in [-50, 50]",
          file=sys.stderr)
    sys.exit(2)
import rclpy
from std_msgs.msg import Float64
from pendulum_ros.core.topics import KICK_TOPIC
from pendulum_ros.nodes.qos import KICK_QOS
rclpy.init()
node = rclpy.create_node("kick")
publisher = node.create_publisher(Float64, KICK_TOPIC, KICK_QOS)
import time
deadline = time.monotonic() + 5.0
while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
    time.sleep(0.05)
publisher.publish(Float64(data=size))
time.sleep(0.5)
rclpy.shutdown()
' "${1:-}"
fi
extra=()
[ "$node" = plant ] && extra=(-p clock_mode:=realtime)
exec "$PENDULUM_ROS_PREFIX/lib/pendulum_ros/$node" --ros-args "${extra[@]}" "$@"
