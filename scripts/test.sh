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

# THE test command: set up the checkout, then run the whole pytest suite in its
# environment. Extra arguments go to pytest (e.g. scripts/test.sh -k layout -x); an
# argument naming a path under test/ runs only that (scripts/test.sh test/test_layers.py).
# A first argument --compat runs it in the second test environment instead, a ROS 2
# Jazzy install's Python stack (.venv-compat/, requirements-compat.txt; docs/compat.md).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ "${1:-}" = "--compat" ]; then
  shift
  "$root/scripts/setup.sh" --compat
  export PENDULUM_ROS_COMPAT=1
else
  "$root/scripts/setup.sh"
  unset PENDULUM_ROS_COMPAT
fi
# shellcheck source=scripts/env.sh
source "$root/scripts/env.sh"
cd "$root"

# -P: don't put the checkout root on sys.path, so the tests import pendulum_ros the
# way every node process does, from the colcon install (PYTHONPATH), not by accident.
targets=(test/)
for argument in "$@"; do
  case "$argument" in
    test/*|./test/*) targets=() ;;  # the caller names what to run
  esac
done
status=0
python -P -m pytest "${targets[@]}" "$@" || status=$?

if [ "$status" -eq 5 ]; then
  echo "test: ERROR: pytest collected no tests; a test command that tests nothing fails" >&2
  exit 1
fi
exit "$status"
