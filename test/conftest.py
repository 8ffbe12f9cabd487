"""Shared fixtures for tests that talk DDS or start ROS node processes.

Every test session gets its own ROS world: its own ``ROS_DOMAIN_ID``, discovery kept
on this host, and ROS logs in a temporary directory. These are written into
``os.environ`` (autouse, once per session), so rclpy in the test process and every
subprocess a test starts inherit them. For subprocesses, pass ``env=ros_env``.
"""
import os

import pytest

ROS_SAFE_DOMAIN_IDS = range(1, 102)  # 0 is everybody's default; > 101 may collide with ports on Linux


def session_domain_id() -> int:
    """A domain for this test process, from its PID: parallel runs differ with odds 100:1."""
    return ROS_SAFE_DOMAIN_IDS[os.getpid() % len(ROS_SAFE_DOMAIN_IDS)]


@pytest.fixture(scope='session', autouse=True)
def isolated_ros_world(tmp_path_factory):
    """Set ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_LOG_DIR for the session."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv('ROS_DOMAIN_ID', str(session_domain_id()))
        patch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        patch.setenv('ROS_LOG_DIR', str(tmp_path_factory.mktemp('ros_log')))
        yield


@pytest.fixture
def ros_env(isolated_ros_world) -> dict[str, str]:
    """Environment for a subprocess that runs ROS code: the isolated session world.

    A fresh copy per test; extend it as ``{**ros_env, 'NAME': 'value'}``.
    """
    # Unbuffered, so a test reading a child's stdout sees each line when it is printed.
    return {**os.environ, 'PYTHONUNBUFFERED': '1'}
