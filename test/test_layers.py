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
The package's layers, read from its import statements (docs/architecture.md).

Bottom up: core < envs < recording < plotting < nodes < sweep < cli. A module imports from its own
layer or below, never above; a name with a leading underscore stays in its module;
rclpy's private internals are reached only through ``nodes/rclpy_adapter.py``; core
and envs import no ROS at all. Each rule is checked on the real tree and, so that the check
itself is known to work, on a small made-up module that breaks it.
"""

import ast
from pathlib import Path

import pytest

PACKAGE_ROOT = Path(__file__).resolve().parent.parent / 'pendulum_ros'
LAYERS = ('core', 'envs', 'recording', 'plotting', 'nodes', 'sweep', 'cli')  # bottom up
ROS_FREE_LAYERS = (0, 1)  # core; envs (Gymnasium users need no ROS install)
FREE_MODULES = {'paths'}  # package-level helpers any layer may use (they import no layer)
RCLPY_ADAPTER = 'pendulum_ros.nodes.rclpy_adapter'
PRIVATE_RCLPY = ('rclpy.impl', 'rclpy._rclpy_pybind11', 'rclpy.wait_set')
# rclpy entities' C handles and what is reached through them (Subscription.handle.take_message)
PRIVATE_RCLPY_ATTRIBUTES = ('handle', 'take_message')
ROS_MODULES = ('rclpy', 'rcl_interfaces', 'builtin_interfaces', 'rosgraph_msgs', 'std_msgs',
               'sensor_msgs', 'trajectory_msgs', 'diagnostic_msgs', 'visualization_msgs')
MAX_MODULE_LINES = 400
MAX_NODE_MODULE_LINES = 250


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE_ROOT.parent).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def imports_of(module: str, source: str, is_package: bool = False):
    """Yield (line, imported module, imported names) for every import statement."""
    package = module.split('.') if is_package else module.split('.')[:-1]
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = '.'.join(base + ([node.module] if node.module else []))
            else:
                target = node.module
            yield node.lineno, target, tuple(alias.name for alias in node.names)


def layer_of(module: str) -> int | None:
    parts = module.split('.')
    if parts[0] != 'pendulum_ros' or len(parts) < 2 or parts[1] in FREE_MODULES:
        return None
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else None


def violations(module: str, source: str, is_package: bool = False) -> list[str]:
    """Every broken layering rule in one module's source, as one line each."""
    found = []
    own_layer = layer_of(module)
    for line, target, names in imports_of(module, source, is_package):
        where = f'{module}:{line}'
        target_layer = layer_of(target)
        if own_layer is not None and target_layer is not None and target_layer > own_layer:
            found.append(f'{where} imports {target} from a higher layer')
        if target.startswith('pendulum_ros') and target != module:
            for name in names:
                if name.startswith('_') and not name.startswith('__'):
                    found.append(f'{where} imports the private name {name} from {target}')
            last = target.rsplit('.', 1)[-1]
            if last.startswith('_') and not last.startswith('__'):
                found.append(f'{where} imports the private module {target}')
        if module != RCLPY_ADAPTER and target.startswith(PRIVATE_RCLPY):
            found.append(f'{where} uses rclpy internals ({target}) outside {RCLPY_ADAPTER}')
        if own_layer in ROS_FREE_LAYERS and target.split('.')[0] in ROS_MODULES:
            found.append(f'{where} imports ROS ({target}) into the ROS-free {LAYERS[own_layer]}')
    return found


def private_attribute_uses(module: str, source: str) -> list[str]:
    """Every access to an rclpy-internal attribute (``x.handle``, ``x.take_message``)."""
    if module == RCLPY_ADAPTER:
        return []
    return [
        f'{module}:{node.lineno} uses .{node.attr} (rclpy internals) outside {RCLPY_ADAPTER}'
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.Attribute) and node.attr in PRIVATE_RCLPY_ATTRIBUTES
    ]


def package_modules():
    for path in sorted(PACKAGE_ROOT.rglob('*.py')):
        yield path, module_name(path)


def test_the_tree_is_what_the_rules_are_checked_on():
    names = {name for _, name in package_modules()}
    assert {'pendulum_ros.core.dynamics', 'pendulum_ros.nodes.plant', 'pendulum_ros.cli'} <= names
    assert RCLPY_ADAPTER in names


def test_every_import_runs_downward_and_stays_public():
    problems = []
    for path, module in package_modules():
        problems += violations(module, path.read_text(), path.name == '__init__.py')
    assert not problems, '\n'.join(problems)


def test_no_rclpy_handle_is_reached_outside_the_adapter():
    problems = []
    for path, module in package_modules():
        problems += private_attribute_uses(module, path.read_text())
    assert not problems, '\n'.join(problems)


@pytest.mark.parametrize(
    'source',
    [
        'message = subscription.handle.take_message(kind, False)',
        'wait_set.add_subscription(self.samples.handle)',
        'take = getattr(x, "y").take_message',
    ],
)
def test_the_attribute_check_catches_a_handle_outside_the_adapter(source):
    found = private_attribute_uses('pendulum_ros.nodes.plant', source)
    assert found and all('rclpy internals' in line for line in found), found
    assert private_attribute_uses(RCLPY_ADAPTER, source) == []


def test_the_attribute_check_passes_public_attributes():
    assert private_attribute_uses('pendulum_ros.nodes.plant', 'x = node.handler.count') == []


@pytest.mark.parametrize(
    ('module', 'source', 'complaint'),
    [
        ('pendulum_ros.nodes.monitor', 'from ..cli.simulate import story', 'higher layer'),
        ('pendulum_ros.core.sensing', 'import pendulum_ros.recording.run', 'higher layer'),
        ('pendulum_ros.core.x', 'from .simulator import _summarise', 'private name'),
        ('pendulum_ros.nodes.plant', 'from rclpy.impl.implementation_singleton import x', 'rclpy'),
        ('pendulum_ros.core.x', 'from sensor_msgs.msg import JointState', 'ROS-free'),
        ('pendulum_ros.envs.x', 'import rclpy', 'ROS-free envs'),
        ('pendulum_ros.envs.x', 'from ..recording.run import load_run', 'higher layer'),
    ],
)
def test_the_check_catches_a_module_that_breaks_a_rule(module, source, complaint):
    found = violations(module, source)
    assert len(found) == 1 and complaint in found[0], found


def test_a_downward_or_same_layer_import_is_allowed():
    assert violations('pendulum_ros.cli.plot', 'from ..plotting.run import figure_run') == []
    assert violations('pendulum_ros.recording.run', 'from ..core.topics import TABLE_TOPIC') == []
    assert violations('pendulum_ros.nodes.plant', 'from .rclpy_adapter import SampleWaitSet') == []


def test_modules_are_small_enough_to_read_at_one_sitting():
    too_long = []
    for path, module in package_modules():
        lines = len(path.read_text().splitlines())
        is_node_module = module.startswith('pendulum_ros.nodes.')
        limit = MAX_NODE_MODULE_LINES if is_node_module else MAX_MODULE_LINES
        if lines > limit:
            too_long.append(f'{module}: {lines} lines (at most {limit})')
    assert not too_long, '\n'.join(too_long)
