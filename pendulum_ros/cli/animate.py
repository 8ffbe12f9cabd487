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
``pendulum-ros animate RUN --out run.gif|run.mp4``: a recorded run as an animation.

The pendulum swinging (the visible window and the sensor-denied region on its
circle, the bob red while the feedforward burn is on) beside the phase plane
with the trajectory growing and the torque trace; time and phase in the title.
From the recording alone (its ground truth and feedforward command). Real time
by default; --speed 0.5 is slow motion, --fps the file's frame rate, --start and
--end (s after the run's origin) a part of the run. GIF through Pillow, MP4
through imageio-ffmpeg.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import time

from .common import (
    add_params_argument,
    add_subcommand,
    finite_float,
    in_range,
    params_from_arguments,
    truncation_status,
    UsageError,
    writable_path,
)


def register(subparsers) -> None:
    parser = add_subcommand(
        subparsers, 'animate', 'a recorded run as a GIF or MP4 animation', __doc__
    )
    parser.add_argument('path', type=Path, metavar='RUN', help='run folder or .mcap file')
    parser.add_argument(
        '--out', type=writable_path, required=True, metavar='FILE', help='.gif or .mp4 to write'
    )
    parser.add_argument(
        '--speed',
        type=in_range(0.01, 100.0),
        default=1.0,
        help='run seconds per second of animation (default 1: real time)',
    )
    parser.add_argument(
        '--fps',
        type=in_range(1.0, 100.0, 'frames/s'),
        default=25.0,
        help='frames per second of the file (default 25)',
    )
    parser.add_argument(
        '--start',
        type=finite_float,
        default=0.0,
        metavar='S',
        help="first instant shown, s after the run's origin (default 0)",
    )
    parser.add_argument(
        '--end',
        type=finite_float,
        default=None,
        metavar='S',
        help="last instant shown (default: the run's end)",
    )
    parser.add_argument(
        '--dpi',
        type=in_range(20, 300, integer=True),
        default=80,
        help='pixels per inch of the 9.6 x 4 in figure (default 80)',
    )
    add_params_argument(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Write the animation; return 2 if the run was truncated (the file is still written)."""
    from ..plotting.animation import AnimationError, FORMATS, run_frames, write_animation
    from ..recording.run import load_run

    if args.out.suffix.lower() not in FORMATS:
        raise UsageError(
            f'pendulum-ros animate: error: --out {args.out}: the format must be one of '
            f'{", ".join(FORMATS)}'
        )
    params = params_from_arguments(args)
    began = time.monotonic()
    recorded = load_run(args.path)
    try:
        frames = run_frames(recorded, params, args.start, args.end, args.fps, args.speed)
    except AnimationError as error:
        raise UsageError(f'pendulum-ros animate: error: {error}') from None
    count = write_animation(frames, params, args.out, args.fps, args.dpi)
    print(
        f'animate: {count} frames ({frames.t[0]:.3f} ... {frames.t[-1]:.3f} s of the run, '
        f'{args.fps:g} frames/s, speed {args.speed:g}) to {args.out} in '
        f'{time.monotonic() - began:.1f} s',
        file=sys.stderr,
    )
    return truncation_status(recorded.mcap, 'pendulum-ros animate')
