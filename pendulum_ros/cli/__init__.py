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
``pendulum-ros``: the project's command-line tool.

Each subcommand is a module of this package with ``register(subparsers)``
that adds its parser and sets ``run`` (a function of the parsed arguments
returning the exit status). Add a subcommand by adding its module name to
``SUBCOMMANDS``.

Exit status: 0 success, 1 the run itself failed (e.g. not caught where the
caller asked for a catch), 2 bad input -- always one line on stderr, never a
traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .common import UsageError
from ..core.errors import PendulumError

SUBCOMMANDS = (
    'simulate',
    'optimize',
    'minimal_set',
    'dp',
    'plot',
    'inspection',
    'replay',
    'robustness',
    'animate',
    'live_view',
    'sweep',
)


class OneLineParser(argparse.ArgumentParser):
    """Argparse, but errors are a single line (no usage dump) and exit 2."""

    def error(self, message: str):  # noqa: D401 - argparse API
        raise UsageError(f'{self.prog}: error: {message}')


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog='pendulum-ros',
        description='Sensor-denied inverted pendulum benchmark (Mohren, Daniel & Brunton 2020).',
    )
    subparsers = parser.add_subparsers(
        dest='command', metavar='COMMAND', parser_class=OneLineParser
    )
    subparsers.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f'{__name__}.{name}').register(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return int(args.run(args) or 0)
    except UsageError as error:
        print(error, file=sys.stderr)
        return 2
    except PendulumError as error:
        print(f'pendulum-ros: error: {error}', file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. piped into head: the reader is gone, not an error of ours
        return 0
    except KeyboardInterrupt:
        print('pendulum-ros: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
