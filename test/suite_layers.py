# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Each test's layer, as a pytest marker: ``pytest -m core`` (``make test-core``) runs one layer.

A test module belongs to the highest layer it uses, in the package's order core < storage <
sweep < cli < ros (cli stands for the top: cli.py, plotting.py). What it uses is
read from its imports (anywhere in the file) and from the processes it starts: a
``lv_aeroelastic.ros.*`` module name or a ROS 2 import (rclpy, message packages) is ros, the
command (``-m lv_aeroelastic``, ros_helpers.run_cli) is cli. ``-m core`` thus runs the tests
that need only the core, ``-m "core or storage"`` those that need no more than storage. A
module may say its layer itself (``LAYER = 'storage'``); the linters are ``lint``.
"""

import ast
import functools
from pathlib import Path

LAYERS = ('core', 'storage', 'sweep', 'cli', 'ros')
LINT = 'lint'
_PACKAGE = {'core': 'core', 'storage': 'storage', 'sweep': 'sweep', 'ros': 'ros',
            'cli': 'cli', 'plotting': 'cli', '__main__': 'cli'}
# ROS 2 Python packages a test may import (the message packages among them)
_ROS = ('rclpy', 'rosbag2_py', 'rosidl_runtime_py', 'builtin_interfaces', 'std_msgs',
        'std_srvs', 'sensor_msgs', 'diagnostic_msgs', 'rosgraph_msgs', 'rcl_interfaces',
        'lifecycle_msgs', 'foxglove')
_HELPERS = {'start': 'ros', 'Listener': 'ros', 'step_clock': 'ros', 'wait_subscribed': 'ros',
            'run_cli': 'cli'}


def _module_layer(name: str) -> str:
    parts = name.split('.')
    if parts[0] == 'lv_aeroelastic':
        return _PACKAGE.get(parts[1], 'core') if len(parts) > 1 else 'core'
    return 'ros' if parts[0] in _ROS else 'core'


@functools.lru_cache(maxsize=None)
def file_layer(path: Path) -> str:
    """Return the layer of the test module at ``path`` (see the module's docstring)."""
    tree = ast.parse(path.read_text(), str(path))
    used = {'core'}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            used.update(_module_layer(alias.name) for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            if node.module == 'lv_aeroelastic':
                used.update(_PACKAGE.get(alias.name, 'core') for alias in node.names)
            elif node.module == 'ros_helpers':
                used.update(_HELPERS.get(alias.name, 'core') for alias in node.names)
            else:
                used.add(_module_layer(node.module))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if node.value in ('lv_aeroelastic', 'lv_aeroelastic.cli'):
                used.add('cli')   # python -m lv_aeroelastic ...
            elif node.value.startswith('lv_aeroelastic.ros.'):
                used.add('ros')   # a node started as a process
        elif isinstance(node, ast.Assign) and len(node.targets) == 1 and \
                isinstance(node.targets[0], ast.Name) and node.targets[0].id == 'LAYER' and \
                isinstance(node.value, ast.Constant):
            return node.value.value
    return max(used, key=LAYERS.index)


def mark_layers(items) -> None:
    """
    Add each collected test's layer marker (``lint`` for the linters); order them by layer.

    The highest layers first (ros, then cli: the tests that start processes and wait on
    them), each module's tests kept together and in their order: run side by side
    (pytest-xdist takes the files in this order), the short core tests fill in at the end
    instead of a long file starting last.
    """
    import pytest
    rank = {layer: -LAYERS.index(layer) for layer in LAYERS}
    rank[LINT] = -len(LAYERS)   # the linters read the whole tree: long, so first
    order = {}
    for item in items:
        if item.get_closest_marker('linter'):
            layer = LINT
        elif item.get_closest_marker('ros'):
            continue   # marked so by hand (a test of a module of another layer)
        else:
            layer = file_layer(Path(item.fspath))
        item.add_marker(getattr(pytest.mark, layer))
    for item in items:
        path = Path(item.fspath)
        layer = LINT if item.get_closest_marker('linter') else file_layer(path)
        order.setdefault(path, (rank[layer], len(order)))
    items.sort(key=lambda item: order[Path(item.fspath)])
