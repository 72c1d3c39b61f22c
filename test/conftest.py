# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Shared fixtures; DDS isolation for every test that starts nodes.

Isolation has two layers. The whole pytest session gets a DDS domain that no other run on the
host holds: an exclusive ``flock`` on ``/tmp/lv_aeroelastic_ros_domain_<id>.lock``, held until
this process exits, and, for runs that take no lock (older checkouts, the demo), no UDP port of
the domain's participants bound on the host. It is set in the environment here, before any test
module (or rclpy) is imported, and inherited by every node process. Inside the session every
test gets a namespace of its own (test/ros_helpers.py), so a node that outlives its test is not
heard by the next one.
"""

import os
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))
from ros_domain import allocate_domain  # noqa: E402, I100 (tools/bench.py takes one too)

# node processes started by the tests import the same source tree
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])

# An explicit ROS_DOMAIN_ID (a CI job's own) is kept; otherwise one is allocated. A
# pytest-xdist worker is a session of its own and always takes its own domain: the one it
# inherits (the controller's, or a CI job's) would be shared by all workers (/clock).
if 'ROS_DOMAIN_ID' not in os.environ or os.environ.get('PYTEST_XDIST_WORKER'):
    os.environ['ROS_DOMAIN_ID'] = str(allocate_domain())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')


# Test modules that still name their topics and services absolutely ('/displacement') and so
# run their nodes in the root namespace (their session's domain is still their own). A module
# can also say so itself with ``ROS_ROOT_NAMESPACE = True``. To be made relative, then removed.
ROOT_NAMESPACE_MODULES = ('test_live_view',)


def pytest_collection_modifyitems(config, items):
    """Mark each test with its layer (test/suite_layers.py): ``pytest -m core`` runs one."""
    from suite_layers import mark_layers
    mark_layers(items)


@pytest.fixture(autouse=True)
def ros_namespace(request):
    """Give each test's nodes and listeners a namespace of their own (ros_helpers.start)."""
    import ros_helpers
    module = request.module
    if module.__name__ in ROOT_NAMESPACE_MODULES or getattr(module, 'ROS_ROOT_NAMESPACE', False):
        ros_helpers.NAMESPACE = ''
        return ''
    return ros_helpers.fresh_namespace()


@pytest.fixture
def paper():
    """Return the paper's example of Figs. 7-9 (2 Hz, 1 %, 10 ms, z_cr = 0.5, z_ic = 1)."""
    from lv_aeroelastic.core.params import make_parameters
    return make_parameters({'frequency_hz': 2.0, 'damping_ratio': 0.01, 'flow_lag_s': 0.01,
                            'critical_deflection': 0.5, 'initial_displacement': 1.0})
