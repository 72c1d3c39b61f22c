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

import fcntl
import os
from pathlib import Path
import random
import sys
import tempfile

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))
# node processes started by the tests import the same source tree
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])

# Fast DDS on localhost: domains 0-232 exist, but above 101 the participants' unicast ports
# (7400 + 250 d + 10 + 2 p) reach the kernel's ephemeral range (32768 up); 0 is every ROS
# user's default. So 1-101.
DOMAINS = range(1, 102)
LOCK_DIR = Path(tempfile.gettempdir())
_held = []  # the open lock file: the lock lives as long as this process


def _bound_udp_ports() -> set[int]:
    """Return the local UDP ports bound on the host (IPv4 and IPv6)."""
    ports = set()
    for table in ('/proc/net/udp', '/proc/net/udp6'):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            fields = line.split()
            if len(fields) > 1:
                ports.add(int(fields[1].rsplit(':', 1)[1], 16))
    return ports


def _domain_in_use(domain: int, ports: set[int]) -> bool:
    """Whether a participant of ``domain`` holds a unicast port (RTPS port mapping)."""
    base = 7400 + 250 * domain
    return any(base + 10 <= p < base + 250 for p in ports)


def allocate_domain() -> int:
    """
    Return a domain id that this process now holds and no other run on the host uses.

    Tried in a random order (two sessions starting together rarely try the same id first);
    the lock is taken before the port check so two lock-taking runs can never share an id,
    and a domain whose ports are bound (a run without the lock) is given back and skipped.
    """
    order = list(DOMAINS)
    random.Random(os.getpid() ^ int.from_bytes(os.urandom(4), 'little')).shuffle(order)
    for domain in order:
        path = LOCK_DIR / f'lv_aeroelastic_ros_domain_{domain}.lock'
        try:
            handle = open(path, 'a')
        except OSError:
            continue
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        if _domain_in_use(domain, _bound_udp_ports()):
            handle.close()
            continue
        _held.append(handle)
        return domain
    raise RuntimeError(f'no free ROS domain in {DOMAINS.start}-{DOMAINS.stop - 1} on this host')


# An explicit ROS_DOMAIN_ID (a CI job's own) is kept; otherwise one is allocated.
if 'ROS_DOMAIN_ID' not in os.environ:
    os.environ['ROS_DOMAIN_ID'] = str(allocate_domain())
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')


# Test modules that still name their topics and services absolutely ('/displacement') and so
# run their nodes in the root namespace (their session's domain is still their own). A module
# can also say so itself with ``ROS_ROOT_NAMESPACE = True``. To be made relative, then removed.
ROOT_NAMESPACE_MODULES = ('test_live_view',)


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
