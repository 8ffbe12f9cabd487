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

# The uncertain world of scripts/start.sh: its options (pendulum-ros simulate's names,
# given here as name=value without the dashes) checked against core/uncertainty.py
# before anything starts. Needs scripts/env.sh sourced.

# world_settings NAME=VALUE...: prints the world's one-line description (what the story
# says), then the plant's arguments, one a line (-p, uncertainty.<field>:=<value>, ...),
# only for the fields given. A bad value: one line on stderr naming it, exit status 2.
world_settings() {
  python -P - "$@" <<'PYTHON'
import argparse
import sys

from pendulum_ros.cli.simulate import noise_pair, UNCERTAINTY_OPTIONS
from pendulum_ros.core.errors import ParameterError
from pendulum_ros.core.uncertainty import load_uncertainty
from pendulum_ros.paths import default_params_file

changes = {}
try:
    for argument in sys.argv[1:]:
        option, _, text = argument.partition('=')
        if option == 'seed':
            if not text.isdigit():
                raise ParameterError(f'--seed {text!r}: expected a whole number >= 0')
            changes['seed'] = int(text)
        elif option == 'sensor-noise':
            try:
                angle, rate = noise_pair(text)
            except argparse.ArgumentTypeError as error:
                raise ParameterError(f'--sensor-noise {text!r}: {error}') from None
            changes['sensor_noise_angle'], changes['sensor_noise_rate'] = angle, rate
        else:
            try:
                value = float(text)
            except ValueError:
                raise ParameterError(f'--{option} {text!r}: not a number') from None
            changes[UNCERTAINTY_OPTIONS[option.replace('-', '_')]] = value
    world = load_uncertainty(default_params_file()).replace(**changes)
except ParameterError as error:
    print(f'start: {error}', file=sys.stderr)
    raise SystemExit(2)
print(world.describe())
for field in changes:
    print('-p')
    print(f'uncertainty.{field}:={getattr(world, field)!r}')
PYTHON
}
