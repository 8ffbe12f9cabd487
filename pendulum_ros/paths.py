"""Where the shipped configuration lives, in a checkout and in a ROS install."""

from __future__ import annotations

from pathlib import Path

PACKAGE_NAME = "pendulum_ros"


def config_dir() -> Path:
    """The package's ``config/`` folder.

    In a checkout (and a colcon ``--symlink-install``) it sits next to the
    Python package; in a plain ROS install it is ``share/pendulum_ros/config``,
    found through the ament index.
    """
    source_tree = Path(__file__).resolve().parent.parent / "config"
    if source_tree.is_dir():
        return source_tree
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError as error:  # pragma: no cover - only without any ROS
        raise FileNotFoundError("pendulum_ros config/ not found next to the package and no ament index") from error
    return Path(get_package_share_directory(PACKAGE_NAME)) / "config"


def default_params_file() -> Path:
    """``config/pendulum.yaml``: the physical parameters every node shares."""
    return config_dir() / "pendulum.yaml"


def default_table_file() -> Path:
    """``config/protocols.yaml``: the protocol table the controllers use by default."""
    return config_dir() / "protocols.yaml"
