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

# shellcheck shell=bash
# Source this (bash), don't run it: puts the checkout's venv and colcon install on the
# environment so that `import pendulum_ros`, rclpy and ament_index lookups all work,
# without a ROS distribution. scripts/setup.sh must have run once.
#
# With a real ROS 2 Jazzy already sourced, everything here is prepended, so the
# venv's Python 3.11 stack wins for our processes and the user's paths stay behind it.
# Safe under `set -euo pipefail`. colcon's install/local_setup.bash is not sourced on
# purpose: it expands unset variables (breaks `set -u`) and would add nothing beyond
# the three paths set below.

PENDULUM_ROS_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# PENDULUM_ROS_COMPAT=1 (scripts/test.sh --compat): the second test environment, the
# Jazzy Python stack of .venv-compat/ with its own trees build-compat/ install-compat/.
_pendulum_ros_suffix="${PENDULUM_ROS_COMPAT:+-compat}"
PENDULUM_ROS_PREFIX="$PENDULUM_ROS_ROOT/install$_pendulum_ros_suffix/pendulum_ros"
export PENDULUM_ROS_ROOT PENDULUM_ROS_PREFIX

# Prepend DIR to the :-list in variable NAME, dropping an earlier copy of DIR.
_pendulum_ros_prepend() {
  local name="$1" dir="$2" old
  old=":${!name:-}:"
  old="${old//":$dir:"/:}"
  old="${old#:}"
  old="${old%:}"
  export "$name=$dir${old:+:$old}"
}

_pendulum_ros_venv="$PENDULUM_ROS_ROOT/.venv$_pendulum_ros_suffix"
_pendulum_ros_site="$_pendulum_ros_venv/lib/python3.11/site-packages"

export VIRTUAL_ENV="$_pendulum_ros_venv"
unset PYTHONHOME
_pendulum_ros_prepend PATH "$_pendulum_ros_venv/bin"

# Native libraries of the wheels: <venv>/lib plus each site-packages/ros_*.libs.
# The wheels' own .pth hook (ros_wheels_bootstrapper) would compute the same list and
# re-exec every Python process once with it, but it joins the list through a set, so
# the order against a sourced /opt/ros/jazzy/lib is random. We set it here, venv
# first, and set the hook's guard variable so it skips the re-exec.
for _pendulum_ros_libs in "$_pendulum_ros_site"/ros_*.libs; do
  if [ -d "$_pendulum_ros_libs" ]; then
    _pendulum_ros_prepend LD_LIBRARY_PATH "$_pendulum_ros_libs"
  fi
done
_pendulum_ros_prepend LD_LIBRARY_PATH "$_pendulum_ros_venv/lib"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

# ament index: the wheels register rclpy, the messages and the RMW under the venv
# prefix; our package is found in its own colcon install prefix (front).
_pendulum_ros_prepend AMENT_PREFIX_PATH "$_pendulum_ros_venv"
_pendulum_ros_prepend AMENT_PREFIX_PATH "$PENDULUM_ROS_PREFIX"

# Python path, mirroring colcon's hooks for a --symlink-install ament_python build:
# build/pendulum_ros holds the egg-info (entry points) and a symlink pendulum_ros ->
# the source package, so edits need no rebuild; the install site-packages is colcon's
# regular entry. The venv site-packages goes in front of any sourced ROS PYTHONPATH
# (python3.12 there), which would otherwise shadow the venv's rclpy.
_pendulum_ros_prepend PYTHONPATH "$_pendulum_ros_site"
_pendulum_ros_prepend PYTHONPATH "$PENDULUM_ROS_PREFIX/lib/python3.11/site-packages"
_pendulum_ros_prepend PYTHONPATH "$PENDULUM_ROS_ROOT/build$_pendulum_ros_suffix/pendulum_ros"

# The venv has exactly one RMW; a sourced ROS may have chosen another one.
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
# Own DDS domain per run (1..101 is safe on Linux) so parallel runs don't hear each
# other; localhost-only discovery. Both keep a value the caller set.
# The domain: the first free one from this shell's PID % 101 + 1 on. Domain d's
# participants bind UDP ports 7400 + 250 d ... + 249 (the RTPS port mapping), so a
# domain with a bound port there is in use on this host. Two graphs that still meet in
# one domain (picked at the same instant, or chosen by hand) are refused by the plant.
_pendulum_ros_free_domain() {
  local used=" " hex port start d step
  while read -r hex; do
    port=$((16#$hex))
    [ "$port" -ge 7400 ] && used+="$(( (port - 7400) / 250 )) "
  done < <(awk 'FNR > 1 { split($2, a, ":"); print a[2] }' /proc/net/udp /proc/net/udp6 2>/dev/null)
  start=$(( $$ % 101 ))
  for step in $(seq 0 100); do
    d=$(( (start + step) % 101 + 1 ))
    case "$used" in *" $d "*) ;; *) echo "$d"; return ;; esac
  done
  echo $(( start + 1 ))  # all busy: the old rule
}
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(_pendulum_ros_free_domain)}"
unset -f _pendulum_ros_free_domain
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$PENDULUM_ROS_ROOT/log/ros}"
# Fast DDS profile: reliable writers heartbeat every 0.1 s, not 3 s (config/fastdds.xml
# says why). Every node also sets it itself; a profile the caller chose is kept.
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$PENDULUM_ROS_ROOT/config/fastdds.xml}"

# The command-line tool, as `ros2 run pendulum_ros pendulum-ros` would find it (a function,
# so the node executables next to it stay off PATH).
pendulum-ros() { "$PENDULUM_ROS_PREFIX/lib/pendulum_ros/pendulum-ros" "$@"; }

unset _pendulum_ros_venv _pendulum_ros_site _pendulum_ros_libs _pendulum_ros_suffix
unset -f _pendulum_ros_prepend
