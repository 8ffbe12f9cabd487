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
Shared fixtures for tests that talk DDS or start ROS node processes.

Every test session gets its own ROS world: its own ``ROS_DOMAIN_ID``, discovery kept
on this host, and ROS logs in a temporary directory. These are written into
``os.environ`` (autouse, once per session), so rclpy in the test process and every
subprocess a test starts inherit them. For subprocesses, pass ``env=ros_env``.
"""

import itertools
import os

from pendulum_ros.paths import fastdds_profile_file, FASTDDS_PROFILE_VARIABLE
import pytest

ROS_SAFE_DOMAIN_IDS = range(
    1, 102
)  # 0 is everybody's default; > 101 may collide with ports on Linux


def session_domain_id() -> int:
    """Return a domain for this test process, from its PID (parallel runs differ 100:1)."""
    return ROS_SAFE_DOMAIN_IDS[os.getpid() % len(ROS_SAFE_DOMAIN_IDS)]


@pytest.fixture(scope='session', autouse=True)
def isolated_ros_world(tmp_path_factory):
    """
    Give the session a ROS world of its own.

    ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_LOG_DIR and the Fast DDS profile.
    """
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('ROS_DOMAIN_ID', str(session_domain_id()))
        patch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        patch.setenv('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros_log')))
        # The nodes' Fast DDS profile (0.1 s heartbeat) for rclpy in this process too.
        patch.setenv(
            FASTDDS_PROFILE_VARIABLE,
            os.environ.get(FASTDDS_PROFILE_VARIABLE, str(fastdds_profile_file())),
        )
        yield


_tests_so_far = itertools.count(1)


def fresh_domain_id() -> int:
    """
    Return a domain of its own for one test.

    The session's, stepped by 37 (coprime to 101) per test, so a session walks
    through all 101 domains before it reuses one.
    """
    step = next(_tests_so_far)
    return ROS_SAFE_DOMAIN_IDS[(session_domain_id() - 1 + 37 * step) % len(ROS_SAFE_DOMAIN_IDS)]


@pytest.fixture
def ros_env(isolated_ros_world, monkeypatch) -> dict[str, str]:
    """
    Environment for a subprocess that runs ROS code, on a domain of the test's own.

    DDS keeps a participant that was killed (SIGKILL) alive until its lease runs
    out, and its subscriptions still count as matched: a plant waiting for "one
    more subscriber" would start early, for a ghost of the previous test. So every
    test that asks for ``ros_env`` gets its own ``ROS_DOMAIN_ID``, also in this
    process's ``os.environ`` (for rclpy contexts the test creates itself).
    A fresh copy per test; extend it as ``{**ros_env, 'NAME': 'value'}``.
    """
    monkeypatch.setenv('ROS_DOMAIN_ID', str(fresh_domain_id()))
    # Unbuffered, so a test reading a child's stdout sees each line when it is printed.
    return {**os.environ, 'PYTHONUNBUFFERED': '1'}
