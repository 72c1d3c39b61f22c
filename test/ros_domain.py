# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A DDS domain of this process's own: the lock files of test/conftest.py and tools/bench.py.

An exclusive ``flock`` on ``/tmp/lv_aeroelastic_ros_domain_<id>.lock``, held until the process
exits, and, for runs that take no lock (older checkouts, the demo), no UDP port of the domain's
participants bound on the host.
"""

import fcntl
import os
from pathlib import Path
import random
import tempfile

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
