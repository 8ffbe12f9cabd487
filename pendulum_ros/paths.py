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

"""Where the shipped configuration lives, in a checkout and in a ROS install."""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_NAME = 'pendulum_ros'


def config_dir() -> Path:
    """
    Return the package's ``config/`` folder.

    In a checkout (and a colcon ``--symlink-install``) it sits next to the
    Python package; in a plain ROS install it is ``share/pendulum_ros/config``,
    found through the ament index.
    """
    source_tree = Path(__file__).resolve().parent.parent / 'config'
    if source_tree.is_dir():
        return source_tree
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError as error:  # pragma: no cover - only without any ROS
        raise FileNotFoundError(
            'pendulum_ros config/ not found next to the package and no ament index'
        ) from error
    return Path(get_package_share_directory(PACKAGE_NAME)) / 'config'


def default_params_file() -> Path:
    """``config/pendulum.yaml``: the physical parameters every node shares."""
    return config_dir() / 'pendulum.yaml'


def default_table_file() -> Path:
    """``config/protocols.yaml``: the protocol table the controllers use by default."""
    return config_dir() / 'protocols.yaml'


def fastdds_profile_file() -> Path:
    """``config/fastdds.xml``: the Fast DDS profile (a 0.1 s writer heartbeat)."""
    return config_dir() / 'fastdds.xml'


FASTDDS_PROFILE_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'  # the name Fast DDS 2.x (Jazzy) reads


def use_fastdds_profile() -> None:
    """
    Point Fast DDS at :func:`fastdds_profile_file` unless the caller chose a profile.

    Must run before the process's first DDS participant (``rclpy.init``): Fast DDS
    reads the variable once, when it loads its profiles.
    """
    os.environ.setdefault(FASTDDS_PROFILE_VARIABLE, str(fastdds_profile_file()))
