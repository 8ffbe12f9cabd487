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
After scripts/setup.sh, pendulum_ros is laid out and found the way ROS expects.

The lookups are the ones `ros2 run` and `ros2 launch` do, done by hand (neither tool
is on PyPI), plus one real DDS exchange proving the venv's rclpy + Fast DDS works.
"""

import importlib
import importlib.metadata
import os
from pathlib import Path
import re
import runpy
import subprocess
import sys
import time
from unittest import mock
import xml.etree.ElementTree as ElementTree

from ament_index_python.packages import get_package_prefix, get_package_share_directory
import pytest

PACKAGE = 'pendulum_ros'
SOURCE_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def declared_console_scripts(monkeypatch) -> dict[str, str]:
    """Return {executable name: 'module:function'} as setup.py hands them to setuptools."""
    captured = {}
    monkeypatch.chdir(SOURCE_ROOT)  # setup.py globs config/ relative to itself
    with mock.patch('setuptools.setup', lambda **kwargs: captured.update(kwargs)):
        runpy.run_path(str(SOURCE_ROOT / 'setup.py'))
    specs = captured['entry_points']['console_scripts']
    return dict((part.strip() for part in spec.split('=', 1)) for spec in specs)


def test_ament_index_resolves_the_package_to_its_colcon_install_prefix():
    prefix = Path(get_package_prefix(PACKAGE))
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE).is_file()
    assert (prefix / 'lib' / PACKAGE).is_dir()
    # Found through the colcon install, not through a pip install into the venv.
    assert prefix.resolve() != Path(sys.prefix).resolve()


def test_installed_entry_points_are_the_ones_setup_py_declares(declared_console_scripts):
    installed = {
        entry_point.name: entry_point.value
        for entry_point in importlib.metadata.distribution(PACKAGE).entry_points
        if entry_point.group == 'console_scripts'
    }
    assert installed == declared_console_scripts, 'stale build: run scripts/setup.sh'


def test_every_declared_executable_is_where_ros2_run_looks(declared_console_scripts):
    # ros2run.api.get_executable_path: executable files in <prefix>/lib/<package>/.
    executable_dir = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE
    missing = [
        name
        for name in declared_console_scripts
        if not (executable_dir / name).is_file() or not os.access(executable_dir / name, os.X_OK)
    ]
    assert declared_console_scripts, 'setup.py declares no console scripts'
    assert missing == [], f'not executable in {executable_dir}'


def test_cli_executable_runs_through_its_installed_entry_point(ros_env):
    cli = Path(get_package_prefix(PACKAGE)) / 'lib' / PACKAGE / 'pendulum-ros'
    result = subprocess.run(
        [str(cli), '--help'],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    assert 'simulate' in result.stdout


def test_pendulum_ros_is_imported_from_the_built_package_not_the_source_root():
    import pendulum_ros

    # The import and the installed metadata must come from the same sys.path entry
    # (the colcon build), as they do in every node process.
    installed_base = Path(importlib.metadata.distribution(PACKAGE).locate_file(''))
    assert Path(pendulum_ros.__file__).parent.parent == installed_base


# `from pendulum_ros.x import a, b` or `import pendulum_ros.x` in a script's embedded Python.
SCRIPT_IMPORT = re.compile(
    r'^\s*(?:from\s+(pendulum_ros[\w.]*)\s+import\s+([\w, ]+)|import\s+(pendulum_ros[\w.]*))',
    re.MULTILINE,
)


def script_imports(text: str) -> list[tuple[str, list[str]]]:
    """Return (module, names) of every pendulum_ros import written in a shell script."""
    found = []
    for match in SCRIPT_IMPORT.finditer(text):
        if match.group(3):
            found.append((match.group(3), []))
        else:
            names = [name.strip() for name in match.group(2).split(',') if name.strip()]
            found.append((match.group(1), names))
    return found


def test_script_imports_are_parsed_from_embedded_python():
    text = "python -c '\nimport sys\nfrom pendulum_ros.nodes.qos import KICK_QOS, X\n'"
    assert script_imports(text + '\n  import pendulum_ros.paths\n') == [
        ('pendulum_ros.nodes.qos', ['KICK_QOS', 'X']),
        ('pendulum_ros.paths', []),
    ]


def test_every_pendulum_ros_import_in_the_scripts_resolves():
    scripts = sorted((SOURCE_ROOT / 'scripts').glob('*.sh'))
    scripts += sorted((SOURCE_ROOT / 'scripts' / 'lib').glob('*'))
    problems, checked = [], 0
    for script in scripts:
        for module_name, names in script_imports(script.read_text()):
            checked += 1
            try:
                module = importlib.import_module(module_name)
            except ImportError as error:
                problems.append(f'{script.name}: {module_name}: {error}')
                continue
            problems += [
                f'{script.name}: {module_name} has no {name}'
                for name in names
                if not hasattr(module, name)
            ]
    assert checked >= 2, 'no pendulum_ros import found in scripts/ (live.sh has one)'
    assert problems == [], '\n'.join(problems)


def test_share_directory_holds_package_xml_and_every_config_file():
    share = Path(get_package_share_directory(PACKAGE))
    assert ElementTree.parse(share / 'package.xml').findtext('name') == PACKAGE
    source_configs = {path.name for path in (SOURCE_ROOT / 'config').glob('*.yaml')}
    installed_configs = {path.name for path in (share / 'config').glob('*.yaml')}
    assert (share / 'config').is_dir()
    assert source_configs <= installed_configs, 'new config file: run scripts/setup.sh'


JOINT_STATE_PUBLISHER = """
import sys, time
import rclpy
from sensor_msgs.msg import JointState

rclpy.init()
node = rclpy.create_node('layout_test_publisher')
publisher = node.create_publisher(JointState, sys.argv[1], 10)
for index in range(int(sys.argv[2])):
    message = JointState()
    message.header.stamp = node.get_clock().now().to_msg()
    message.name = ['pendulum']
    message.position = [float(index)]  # rad
    message.velocity = [0.5]  # rad/s
    publisher.publish(message)
    time.sleep(0.02)  # s
rclpy.shutdown()
"""


def test_joint_states_reach_another_process_over_dds_in_the_session_domain_only(ros_env):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    topic = '/layout_test/joint_states'
    wanted = 5
    other_domain = int(os.environ['ROS_DOMAIN_ID']) % 101 + 1  # a different one in 1..101

    def listener(domain_id):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=domain_id)
        node = rclpy.create_node('layout_test_listener', context=context)
        received = []
        node.create_subscription(JointState, topic, received.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        return context, executor, received

    session, session_executor, received = listener(None)  # None: ROS_DOMAIN_ID
    other, other_executor, overheard = listener(other_domain)
    publisher = subprocess.Popen(
        [sys.executable, '-c', JOINT_STATE_PUBLISHER, topic, '1000'],
        env=ros_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 30.0  # s, discovery on a loaded machine
        while len(received) < wanted and time.monotonic() < deadline and publisher.poll() is None:
            session_executor.spin_once(timeout_sec=0.05)
            other_executor.spin_once(timeout_sec=0.0)
    finally:
        publisher.terminate()
        _, publisher_stderr = publisher.communicate(timeout=10)
        for context, executor in ((session, session_executor), (other, other_executor)):
            executor.shutdown()
            rclpy.shutdown(context=context)

    assert len(received) >= wanted, f'publisher stderr:\n{publisher_stderr}'
    assert all(message.name == ['pendulum'] for message in received)
    positions = [message.position[0] for message in received]
    assert positions == sorted(positions) and len(set(positions)) == len(positions)
    assert overheard == [], f'domain {other_domain} heard domain {os.environ["ROS_DOMAIN_ID"]}'
