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
Helpers shared by the subcommands: their parsers, arguments, and progress printing.

Argument types refuse bad input with one message naming the value; the common
options (``--params``, ``--out``, ``--json``) are added by one function each, so
that every subcommand spells them alike.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import stat
import sys
import tempfile

from ..core.files import json_text  # noqa: F401 - the subcommands' JSON, re-exported
from ..core.params import eigenvector_aligned_rate_gain, load_params, PendulumParams
from ..core.protocols import load_table, ProtocolTable
from ..paths import default_params_file, default_table_file


class UsageError(Exception):
    """Bad command-line input; ``main()`` prints it as one line and exits 2."""


def finite_float(text: str) -> float:
    """Argparse type: a finite float (refuses nan and inf with a clear message)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f'{text!r} is not a finite number')
    return value


def positive_float(text: str) -> float:
    """Argparse type: a finite float > 0."""
    value = finite_float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f'{text!r} must be > 0')
    return value


def whole_number(text: str) -> int:
    """Argparse type: an integer written in decimal digits (an optional sign)."""
    try:
        return int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a whole number') from None


def in_range(low: float, high: float, unit: str = '', integer: bool = False, above: bool = False):
    """
    Return an argparse type: a finite number within a declared range.

    ``low <= value <= high`` (``low < value`` with ``above``); ``integer`` for a
    whole number. A value outside is refused with the allowed interval and unit,
    e.g. ``'1e9' is out of range: allowed (0, 3600] s``.
    """
    low_text, high_text = (str(v) if isinstance(v, int) else f'{v:g}' for v in (low, high))
    shown = f'{"(" if above else "["}{low_text}, {high_text}]{" " + unit if unit else ""}'

    def parse(text: str):
        value = whole_number(text) if integer else finite_float(text)
        if value < low or (above and value == low) or value > high:
            raise argparse.ArgumentTypeError(f'{text!r} is out of range: allowed {shown}')
        return value

    parse.__name__ = 'integer' if integer else 'number'
    parse.allowed = shown
    return parse


#: Ranges of the numeric options every subcommand spells alike.
SEED = in_range(0, 2**31 - 1, integer=True)
DURATION = in_range(0.0, 3600.0, 's', above=True)  # simulated seconds
SPEED = in_range(-50.0, 50.0, 'rad/s')  # any angular velocity of the pendulum, rad/s


def writable_path(text: str) -> Path:
    """
    Argparse type: a file path that can be written, checked before any work starts.

    Refused: an empty name; a path that exists and is not a regular file (a
    directory, device, FIFO, socket, or a symlink, which would be replaced); a
    folder that does not exist or in which no file can be created (tried with a
    temporary file, removed at once: ``os.access`` says yes to root everywhere).
    """
    if not text:
        raise argparse.ArgumentTypeError('empty file name')
    path = Path(text)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as error:
        raise argparse.ArgumentTypeError(f'{text!r}: {error.strerror}') from None
    if mode is not None and stat.S_ISDIR(mode):
        raise argparse.ArgumentTypeError(f'{text!r} is a directory, expected a file path')
    if mode is not None and not stat.S_ISREG(mode):
        kind = 'a symlink' if stat.S_ISLNK(mode) else 'not a regular file'
        raise argparse.ArgumentTypeError(f'{text!r} exists and is {kind}; refusing to replace it')
    folder = path.parent if str(path.parent) else Path('.')
    if not folder.is_dir():
        raise argparse.ArgumentTypeError(f'folder {str(folder)!r} does not exist')
    try:
        handle, probe = tempfile.mkstemp(prefix='.probe.', dir=folder)
    except OSError as error:
        raise argparse.ArgumentTypeError(
            f'folder {str(folder)!r}: cannot create a file there ({error.strerror})'
        ) from None
    os.close(handle)
    os.unlink(probe)
    return path


def input_file(text: str) -> Path:
    """
    Argparse type: a file to read, checked before any work starts.

    It must exist and be a regular file (a directory, FIFO or device is refused:
    reading a FIFO would wait forever). What it holds is judged by its loader.
    """
    if not text:
        raise argparse.ArgumentTypeError('empty file name')
    try:
        mode = os.stat(text).st_mode
    except OSError as error:
        raise argparse.ArgumentTypeError(f'cannot read {text!r} ({error.strerror})') from None
    if stat.S_ISDIR(mode):
        raise argparse.ArgumentTypeError(f'{text!r} is a directory, expected a file')
    if not stat.S_ISREG(mode):
        raise argparse.ArgumentTypeError(f'{text!r} is not a regular file')
    return Path(text)


def shown(text) -> str:
    """
    Return ``text`` safe to print on a terminal: control characters escaped.

    Names read from files (topics, types, protocol names of a recording) may
    hold escape codes or newlines; they are printed as Python escapes (x1b, n).
    """
    text = str(text)
    return text if text.isprintable() else text.encode('unicode_escape').decode('ascii')


def stderr_progress(message: str) -> None:
    """Print a progress line of a core computation to stderr (the CLI's progress callback)."""
    print(message, file=sys.stderr, flush=True)


def add_subcommand(subparsers, name: str, summary: str, doc: str) -> argparse.ArgumentParser:
    """
    Add the parser of subcommand ``name``: ``summary`` in the list, ``doc``'s body as description.

    ``doc`` is the subcommand module's docstring; its second paragraph (after the
    title line) describes the command.
    """
    return subparsers.add_parser(name, help=summary, description=doc.split('\n\n')[1])


def add_params_argument(parser: argparse.ArgumentParser) -> None:
    """Add --params FILE, the parameter file (default: the shipped one)."""
    parser.add_argument(
        '--params',
        type=input_file,
        default=None,
        metavar='FILE',
        help='parameter file (ROS 2 params YAML); default: the shipped config/pendulum.yaml',
    )


def params_from_arguments(args: argparse.Namespace) -> PendulumParams:
    """Load the parameters named by :func:`add_params_argument`."""
    return load_params(args.params or default_params_file())


def add_output_arguments(
    parser: argparse.ArgumentParser, metavar: str, what: str, required: bool = False
) -> None:
    """Add --out FILE (a writable path; ``what`` says what is written) and --json."""
    parser.add_argument(
        '--out', type=writable_path, required=required, metavar=metavar, help=what
    )
    parser.add_argument('--json', action='store_true', help='JSON summary on stdout')


def add_table_argument(
    parser: argparse.ArgumentParser,
    what: str = 'protocol table YAML; default: the shipped config/protocols.yaml',
) -> None:
    """Add --table FILE, a protocol table (``what`` is its help text)."""
    parser.add_argument('--table', type=input_file, default=None, metavar='FILE', help=what)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --params, --table and --gain-design: what every simulating command needs."""
    add_params_argument(parser)
    add_table_argument(parser)
    parser.add_argument(
        '--gain-design',
        choices=('printed', 'eigenvector'),
        default='printed',
        help="feedback gain k2: the paper's printed 309.9 (default) or k1/sqrt(-g/l), "
        'which aligns a closed-loop eigenvector with the homoclinic orbit',
    )


def model_from_arguments(args: argparse.Namespace) -> tuple[PendulumParams, ProtocolTable, Path]:
    """Load the parameters and table named by :func:`add_model_arguments`."""
    params = params_from_arguments(args)
    if args.gain_design == 'eigenvector':
        params = params.replace(feedback_gain_rate=eigenvector_aligned_rate_gain(params))
    table_path = args.table or default_table_file()
    return params, load_table(table_path), table_path


def truncation_status(run, prog: str) -> int:
    """
    Return a command's status after it used a run (``recording.mcap_run.McapRun``).

    0 if the file was complete and held nothing else; else one line on stderr
    saying what was recovered or what was ignored (bytes after the closing magic:
    another file appended), and 2.
    """
    recovery = run.recovery
    if recovery.complete and not recovery.ignored_bytes:
        return 0
    if recovery.complete:
        print(
            f'{prog}: error: {run.path}: {recovery.ignored_bytes} bytes after its closing magic '
            'were ignored (another file appended?); only the first recording was read',
            file=sys.stderr,
        )
    else:
        print(f'{prog}: error: {run.path}: {recovery.describe()}', file=sys.stderr)
    return 2
