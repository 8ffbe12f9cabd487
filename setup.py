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

"""Ament_python build of pendulum_ros (colcon build, or plain pip in a venv)."""

from glob import glob

from setuptools import find_packages, setup

PACKAGE_NAME = 'pendulum_ros'

# The command-line tool (simulate, optimize, dp, replay, plot, bench).
CLI_EXECUTABLES = [
    'pendulum-ros = pendulum_ros.cli:main',
]

# ROS node executables, one per line: 'plant = pendulum_ros.nodes.plant:main'.
# Each one becomes `ros2 run pendulum_ros <name>` (see setup.cfg for where).
NODE_EXECUTABLES = [
    'recorder = pendulum_ros.nodes.recorder:main',
    'plant = pendulum_ros.nodes.plant:main',
    'feedback = pendulum_ros.nodes.feedback:main',
    'feedforward = pendulum_ros.nodes.feedforward:main',
    'monitor = pendulum_ros.nodes.monitor:main',
    'learner = pendulum_ros.nodes.learner:main',
    'markers = pendulum_ros.nodes.markers:main',
]

setup(
    name=PACKAGE_NAME,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        # The ament index marker: how get_package_prefix() and ros2 find the package.
        ('share/ament_index/resource_index/packages', [f'resource/{PACKAGE_NAME}']),
        (f'share/{PACKAGE_NAME}', ['package.xml']),
        # Parameter files, protocol tables, the Fast DDS profile, the Foxglove layout and
        # the RViz config; a new file needs a rebuild to show up.
        (
            f'share/{PACKAGE_NAME}/config',
            sorted(glob('config/*.yaml'))
            + ['config/fastdds.xml', 'config/fastdds_network.xml']
            + ['config/foxglove_layout.json', 'config/pendulum.rviz'],
        ),
    ],
    # Supported ranges, tested at both ends: requirements.txt (the newest) and
    # requirements-compat.txt (a ROS 2 Jazzy install's own; docs/compat.md). colcon installs
    # none of them, rosdep those package.xml names; `pip install .[gym,sweep,viewers]` all.
    install_requires=[
        'setuptools',
        'numpy>=1.26,<2.5',
        'scipy>=1.11,<1.18',
        'PyYAML>=6.0,<7',
        'matplotlib>=3.6,<3.12',
        'mcap>=1.6',
        'mcap-ros2-support>=0.6',
        'zstandard>=0.26',
        'lz4>=4.4',
    ],
    zip_safe=True,
    maintainer='pendulum_ros maintainers',
    maintainer_email='maintainers@users.noreply.pendulumros.example',
    description='Sensor-denied inverted pendulum with timing-based feedforward '
    '(after Mohren, Daniel & Brunton, IEEE L-CSS 2020).',
    license='Apache-2.0',
    extras_require={
        'compiled': ['numba>=0.68'],  # the catch-rate kernel; plain Python without it
        'gym': ['gymnasium>=1.4,<2'],
        'sweep': ['dask>=2026.11', 'distributed>=2026.11', 'pyarrow>=25', 'tqdm>=4.70'],
        'viewers': ['foxglove-sdk>=0.30', 'pillow>=10.2', 'imageio-ffmpeg>=0.8'],
        'test': ['pytest', 'rosbags>=0.11', 'websockets>=17'],
    },
    entry_points={
        'console_scripts': CLI_EXECUTABLES + NODE_EXECUTABLES,
    },
)
