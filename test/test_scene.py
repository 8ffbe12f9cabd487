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

"""The viewers' picture (core.scene) and the animation's frame times, without ROS."""

import math

import numpy as np
from pendulum_ros.core.params import load_params
from pendulum_ros.core.scene import PHASES, PhaseTracker, scene
from pendulum_ros.paths import default_params_file
from pendulum_ros.plotting.animation import AnimationError, frame_times
import pytest

PARAMS = load_params(default_params_file())
W = PARAMS.visible_half_width  # rad


def shapes_at(theta, burning=False, phase='in view'):
    return {s.name: s for s in scene(1.0, theta, burning, phase, PARAMS)}


@pytest.mark.parametrize(
    'theta, expected',
    [
        (0.0, (0.0, -1.0)),
        (math.pi, (0.0, 1.0)),
        (math.pi / 2, (1.0, 0.0)),
        (-math.pi / 2, (-1.0, 0.0)),
    ],
)
def test_the_bob_hangs_down_at_zero_and_stands_up_at_pi(theta, expected):
    bob = shapes_at(theta)['bob'].points[0]
    assert bob == pytest.approx(expected, abs=1e-12)
    assert shapes_at(theta)['rod'].points == ((0.0, 0.0), bob)


def angle_of(point):
    """Return the pendulum angle (rad, [0, 2 pi)) of an x-z point: x = sin, z = -cos."""
    return math.atan2(point[0], -point[1]) % (2 * math.pi)


def test_the_window_arc_spans_exactly_the_visible_window_above_the_pivot():
    arc = shapes_at(math.pi)['window'].points
    angles = [angle_of(p) for p in arc]
    assert min(angles) == pytest.approx(math.pi - W) and max(angles) == pytest.approx(math.pi + W)
    assert all(p[1] > 0 for p in arc)  # above the pivot: upright is up


def test_the_denied_sector_covers_the_rest_of_the_circle_and_nothing_of_the_window():
    points = shapes_at(math.pi)['denied'].points
    assert len(points) % 3 == 0
    rim = [p for p in points if p != (0.0, 0.0)]
    offsets = [abs(angle_of(p) - math.pi) for p in rim]
    assert min(offsets) == pytest.approx(W)  # its edges are the window's edges
    assert max(offsets) == pytest.approx(math.pi, abs=0.07)  # and it reaches hanging down
    # the triangles' angular widths add up to the whole denied angle
    total = 0.0
    for k in range(0, len(points), 3):
        a, b = angle_of(points[k + 1]), angle_of(points[k + 2])
        total += (b - a) % (2 * math.pi)
    assert total == pytest.approx(2 * math.pi - 2 * W)


def test_the_bob_is_red_only_while_burning_and_the_caption_names_time_and_phase():
    calm, burning = shapes_at(1.0)['bob'].color, shapes_at(1.0, True, 'burn')['bob'].color
    assert burning[0] > 0.8 and burning[2] < 0.2 and calm[2] > calm[0]
    assert shapes_at(1.0, True, 'burn')['phase'].text == 't = 1.00 s  burn'
    with pytest.raises(ValueError, match='phase must be one of'):
        scene(0.0, 0.0, False, 'flying', PARAMS)


def test_phases_of_a_kicked_swing_round_and_catch():
    tracker = PhaseTracker(PARAMS)
    trajectory = [
        (math.pi, 0.0, False, 'in view'),  # resting upright: in view, not yet caught
        (math.pi + 0.1, 3.0, False, 'in view'),
        (math.pi + 0.5, 3.0, False, 'denied'),
        (0.0, 6.0, True, 'burn'),
        (1.0, 4.0, False, 'denied'),
        (math.pi - 0.6, 2.0, False, 'denied'),
        (math.pi - 0.29, 1.7, False, 'caught'),  # back inside the feedback region
        (math.pi, 0.0, False, 'caught'),
    ]
    assert [tracker.update(t, w, b) for t, w, b, _ in trajectory] == [e for *_, e in trajectory]
    assert {e for *_, e in trajectory} == set(PHASES)
    # back in view but outside the feedback region (too fast) is in view, not caught
    assert PhaseTracker(PARAMS).update(math.pi, 5.0, False) == 'in view'


def test_frame_times_are_real_time_by_default_and_refuse_nonsense():
    times = frame_times(0.5, 2.0, fps=10.0, speed=1.0)
    assert len(times) == 16 and times[0] == 0.5 and times[-1] == pytest.approx(2.0)
    assert np.allclose(np.diff(times), 0.1)
    assert len(frame_times(0.0, 4.0, fps=25.0, speed=2.0)) == 51  # twice as fast: half the frames
    with pytest.raises(AnimationError, match='after --start'):
        frame_times(2.0, 1.0, 10.0, 1.0)
    with pytest.raises(AnimationError, match='must be > 0'):
        frame_times(0.0, 1.0, 0.0, 1.0)


def test_the_rviz_config_shows_every_shape_of_the_markers_topic_in_frame_world():
    from pathlib import Path

    from pendulum_ros.core.topics import MARKERS_TOPIC
    import yaml

    config = yaml.safe_load(
        (Path(__file__).resolve().parent.parent / 'config' / 'pendulum.rviz').read_text()
    )
    manager = config['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'world'
    (display,) = [d for d in manager['Displays'] if d['Class'].endswith('/MarkerArray')]
    assert display['Enabled'] and display['Topic']['Value'] == MARKERS_TOPIC
    assert display['Namespaces'] == {
        s.name: True for s in scene(0.0, 0.0, False, 'in view', PARAMS)
    }
    view = manager['Views']['Current']  # an orbit camera on -y: the x-z plane, z up
    assert view['Pitch'] == 0 and view['Yaw'] == pytest.approx(1.5 * math.pi)
