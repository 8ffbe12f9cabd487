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
An animation of a recorded run: the pendulum swinging beside its phase plane and torque.

Left, the pendulum as :mod:`pendulum_ros.core.scene` draws it (the visible window
as an arc, the sensor-denied sector shaded, the bob red while the feedforward
burn is on); right, the phase plane (theta - pi against theta', the window and
the feedback region) with the trajectory growing, and the applied torque u(t)
below it; the title says the time and the phase. From the recording alone: the
ground truth (every tick) and the feedforward command.

Frame k shows the run at t_k = start + k * speed / fps (s after the run's
origin), k = 0 ... floor((end - start) * fps / speed): real time at speed 1.
GIF through Pillow, MP4 (H.264, yuv420p) through imageio-ffmpeg's encoder.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Callable, Iterator

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.dynamics import angle_from_upright  # noqa: E402
from ..core.feedback import FeedbackRegion  # noqa: E402
from ..core.files import atomic_output  # noqa: E402
from ..core.params import PendulumParams  # noqa: E402
from ..core.scene import bob_position, COLORS, phases, scene  # noqa: E402

FORMATS = ('.gif', '.mp4')
FIGURE_SIZE = (9.6, 4.0)  # in: 768 x 320 px at the default dpi (both divisible by 16)
DPI = 80  # px per in
TRAJECTORY_COLOR = '0.15'
TORQUE_COLOR = '0.15'
NOW_COLOR = (0.95, 0.6, 0.0)  # the current point on the phase plane and torque trace


# Colours that appear only in later frames (the burning bob, the current point), in 0..255.
PALETTE_COLORS = [
    tuple(int(round(255 * c)) for c in color[:3])
    for color in (COLORS['bob burn'], COLORS['bob'], NOW_COLOR)
]


class AnimationError(ValueError):
    """Bad animation input (times, rate, format); the message says which and why."""


@dataclass(frozen=True)
class RunFrames:
    """What the animation shows, one entry per frame (s, rad, rad/s, N m, bool, str)."""

    t: np.ndarray  # frame times, s after the run's origin
    index: np.ndarray  # the ground-truth tick shown in each frame
    theta: np.ndarray  # every tick: the true angle
    omega: np.ndarray
    torque: np.ndarray  # every tick: the applied torque held over it
    truth_t: np.ndarray  # every tick's time, s after the origin
    burning: np.ndarray  # every tick: the feedforward command is non-zero
    phase: list[str]  # every tick's phase (core.scene)


def frame_times(start: float, end: float, fps: float, speed: float) -> np.ndarray:
    """Return the run times (s) of the frames: start + k speed / fps, up to end."""
    if not (fps > 0 and speed > 0):
        raise AnimationError(f'fps and speed must be > 0, got fps={fps}, speed={speed}')
    if not end > start:
        raise AnimationError(f'--end ({end} s) must be after --start ({start} s)')
    count = int(math.floor((end - start) * fps / speed + 1e-9)) + 1
    return start + np.arange(count) * (speed / fps)


def run_frames(
    run,
    params: PendulumParams,
    start: float = 0.0,
    end: float | None = None,
    fps: float = 25.0,
    speed: float = 1.0,
) -> RunFrames:
    """
    Return the frames of a recorded run (``recording.run.RecordedRun``) between start and end.

    ``end`` None: the run's last ground-truth tick. Refuses a run without ground
    truth (out of view the sensor says nothing to draw) and times outside it.
    """
    if len(run.truth_ns) == 0:
        raise AnimationError(
            f'{run.mcap.path}: no /pendulum/ground_truth in the run: nothing to animate '
            'out of view (record the ground truth, as scripts/start.sh does)'
        )
    truth_t = (run.truth_ns - run.origin_ns) * 1e-9
    last = float(truth_t[-1])
    end = last if end is None else end
    if not 0.0 <= start <= last:
        raise AnimationError(f'--start {start} s is outside the run (0 ... {last:.3f} s)')
    if end > last + 1e-9:
        raise AnimationError(f"--end {end} s is after the run's end ({last:.3f} s)")
    t = frame_times(start, end, fps, speed)
    index = np.clip(np.searchsorted(truth_t, t + 1e-9, side='right') - 1, 0, len(truth_t) - 1)
    burning = run.held_command('feedforward', run.truth_ns) != 0.0
    return RunFrames(
        t=t,
        index=index,
        theta=run.truth_theta,
        omega=run.truth_omega,
        torque=run.truth_torque,
        truth_t=truth_t,
        burning=burning,
        phase=phases(run.truth_theta, run.truth_omega, burning, params),
    )


def broken_at_wraps(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Insert NaN where x jumps by more than pi (a wrap of theta - pi), so no line crosses."""
    jumps = np.flatnonzero(np.abs(np.diff(x)) > math.pi) + 1
    return np.insert(x, jumps, np.nan), np.insert(y, jumps, np.nan)


class Animator:
    """A figure drawn once and updated frame by frame; :meth:`frame` returns RGB pixels."""

    def __init__(self, frames: RunFrames, params: PendulumParams, dpi: int = DPI):
        self.frames, self.params = frames, params
        self.figure = plt.figure(figsize=FIGURE_SIZE, dpi=dpi)
        grid = self.figure.add_gridspec(2, 2, width_ratios=(1.0, 1.35), height_ratios=(1.6, 1.0))
        self.pendulum = self.figure.add_subplot(grid[:, 0])
        self.plane = self.figure.add_subplot(grid[0, 1])
        self.torque_axes = self.figure.add_subplot(grid[1, 1])
        self.figure.subplots_adjust(
            left=0.02, right=0.98, top=0.88, bottom=0.13, wspace=0.2, hspace=0.45
        )
        self.offset = angle_from_upright(frames.theta)
        self._draw_static()
        # Blitting: the static picture is rendered once; each frame restores it and draws
        # only what moves (a sixth of the time of a full draw per frame).
        self.moving = [
            self.trajectory,
            self.now_point,
            self.torque_line,
            self.now_line,
            self.rod,
            self.pivot,
            self.bob,
            self.title,
        ]
        for artist in self.moving:
            artist.set_animated(True)
        self.figure.canvas.draw()
        self.background = self.figure.canvas.copy_from_bbox(self.figure.bbox)

    def _draw_static(self) -> None:
        frames, params = self.frames, self.params
        length = params.length
        shapes = {s.name: s for s in scene(0.0, math.pi, False, 'in view', params)}
        axes = self.pendulum
        triangles = np.array(shapes['denied'].points).reshape(-1, 3, 2)
        for triangle in triangles:
            axes.fill(triangle[:, 0], triangle[:, 1], color=COLORS['denied'], lw=0)
        arc = np.array(shapes['window'].points)
        axes.plot(arc[:, 0], arc[:, 1], color=COLORS['window'][:3], lw=4, solid_capstyle='butt')
        circle = np.linspace(0, 2 * math.pi, 181)
        cx, cz = bob_position(circle, length)
        axes.plot(cx, cz, color='0.8', lw=0.8, ls=':')
        (self.rod,) = axes.plot([0, 0], [0, length], color=COLORS['rod'][:3], lw=3)
        (self.pivot,) = axes.plot([0], [0], 'o', color=COLORS['pivot'][:3], ms=6)
        (self.bob,) = axes.plot([0], [length], 'o', ms=16, mec='none')
        axes.set_aspect('equal')
        limit = 1.35 * length
        axes.set_xlim(-limit, limit)
        axes.set_ylim(-limit, limit)
        axes.axis('off')
        plane = self.plane
        w = params.visible_half_width
        plane.axvspan(-w, w, color=COLORS['window'][:3], alpha=0.12, lw=0)
        region = FeedbackRegion.for_params(params).vertices()
        plane.fill(
            region[:, 0] - math.pi, region[:, 1], color=COLORS['window'][:3], alpha=0.3, lw=0
        )
        plane.set_xlim(-math.pi, math.pi)
        span = max(1.0, float(np.max(np.abs(frames.omega[: frames.index[-1] + 1]))) * 1.1)
        plane.set_ylim(-span, span)
        plane.set_xlabel(r'$\theta - \pi$ (rad)', labelpad=1)
        plane.set_ylabel(r"$\theta'$ (rad/s)")
        (self.trajectory,) = plane.plot([], [], color=TRAJECTORY_COLOR, lw=1.2)
        (self.now_point,) = plane.plot([], [], 'o', color=NOW_COLOR, ms=6)
        torque = self.torque_axes
        t0, t1 = frames.t[0], frames.t[-1]
        torque.set_xlim(t0, max(t1, t0 + 1e-3))
        u_max = params.max_torque
        torque.set_ylim(-1.15 * u_max, 1.15 * u_max)
        torque.set_xlabel('t (s)', labelpad=1)
        torque.set_ylabel('u (N m)')
        torque.axhline(0.0, color='0.7', lw=0.6)
        (self.torque_line,) = torque.plot(
            [], [], color=TORQUE_COLOR, lw=1.2, drawstyle='steps-post'
        )
        (self.now_line,) = torque.plot([], [], color=NOW_COLOR, lw=1.0)
        self.title = self.figure.suptitle('', fontsize=12)

    def frame(self, k: int) -> np.ndarray:
        """Draw frame ``k`` and return it as an (height, width, 3) uint8 array."""
        frames = self.frames
        i = int(frames.index[k])
        first = int(np.searchsorted(frames.truth_t, frames.t[0] - 1e-9))
        theta = float(frames.theta[i])
        x, z = bob_position(theta, self.params.length)
        self.rod.set_data([0.0, x], [0.0, z])
        burning = bool(frames.burning[i])
        self.bob.set_data([x], [z])
        self.bob.set_color(COLORS['bob burn' if burning else 'bob'][:3])
        px, py = broken_at_wraps(self.offset[first:i + 1], frames.omega[first:i + 1])
        self.trajectory.set_data(px, py)
        self.now_point.set_data([self.offset[i]], [frames.omega[i]])
        self.torque_line.set_data(frames.truth_t[first:i + 1], frames.torque[first:i + 1])
        self.now_line.set_data([frames.t[k]] * 2, [-3.4, 3.4])
        self.title.set_text(f't = {frames.t[k]:5.2f} s    {frames.phase[i]}')
        canvas = self.figure.canvas
        canvas.restore_region(self.background)
        for artist in self.moving:
            self.figure.draw_artist(artist)
        return np.asarray(canvas.buffer_rgba())[:, :, :3].copy()

    def close(self) -> None:
        plt.close(self.figure)


def rendered(frames: RunFrames, params: PendulumParams, dpi: int = DPI) -> Iterator[np.ndarray]:
    """Yield every frame's RGB pixels in order."""
    animator = Animator(frames, params, dpi)
    try:
        for k in range(len(frames.t)):
            yield animator.frame(k)
    finally:
        animator.close()


def write_animation(
    frames: RunFrames,
    params: PendulumParams,
    path: str | Path,
    fps: float,
    dpi: int = DPI,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """
    Write the animation to ``path`` (.gif or .mp4) atomically; return the frames written.

    ``fps``: frames per second of the file. ``progress(done, total)`` after each frame.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise AnimationError(f'{path}: animation format must be one of {", ".join(FORMATS)}')
    total = len(frames.t)

    def counted() -> Iterator[np.ndarray]:
        for k, pixels in enumerate(rendered(frames, params, dpi)):
            yield pixels
            if progress is not None:
                progress(k + 1, total)

    with atomic_output(path, suffix=suffix) as temporary:
        if suffix == '.gif':
            write_gif(counted(), temporary, fps)
        else:
            write_mp4(counted(), temporary, fps)
    return total


def write_gif(pixels: Iterator[np.ndarray], path: Path, fps: float) -> None:
    """Write RGB frames as a looping GIF (one shared palette: no flicker, a smaller file)."""
    from PIL import Image

    images, palette = [], None
    for frame in pixels:
        image = Image.fromarray(frame)
        if palette is None:  # the first frame and a strip of every colour a later frame shows
            strip = np.repeat(np.array(PALETTE_COLORS, dtype=np.uint8), 8, axis=0)
            strip = np.repeat(strip[:, None, :], frame.shape[1], axis=1)
            source = Image.fromarray(np.vstack([frame, strip]))
            palette = source.quantize(colors=64, method=Image.Quantize.MEDIANCUT)
        images.append(image.quantize(palette=palette, dither=Image.Dither.NONE))
    duration = max(10, int(round(1000.0 / fps / 10.0)) * 10)  # ms; GIF counts in 10 ms
    images[0].save(
        path,
        format='GIF',
        save_all=True,
        append_images=images[1:],
        duration=duration,
        loop=0,
        optimize=False,
    )


def write_mp4(pixels: Iterator[np.ndarray], path: Path, fps: float) -> None:
    """Write RGB frames as an H.264 MP4 with imageio-ffmpeg's bundled encoder."""
    import imageio_ffmpeg

    writer = None
    try:
        for frame in pixels:
            if writer is None:
                height, width = frame.shape[:2]
                writer = imageio_ffmpeg.write_frames(
                    str(path),
                    (width, height),
                    fps=fps,
                    codec='libx264',
                    pix_fmt_out='yuv420p',
                    output_params=['-f', 'mp4'],
                    macro_block_size=1,
                    ffmpeg_log_level='error',
                )
                writer.send(None)
            writer.send(np.ascontiguousarray(frame))
    finally:
        if writer is not None:
            writer.close()
