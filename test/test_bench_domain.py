# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""tools/bench.py takes a free DDS domain by the tests' lock files (test/ros_domain.py)."""

import os
import subprocess
import sys

from ros_helpers import ROOT

# in a process of its own, as `make bench` runs: load bench.py, then try its domain's lock
PROBE = """
import fcntl, os, sys
sys.path.insert(0, sys.argv[1])
import bench
domain = int(os.environ['ROS_DOMAIN_ID'])
lock = open(f'/tmp/lv_aeroelastic_ros_domain_{domain}.lock', 'a')
try:
    fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    held = False
except OSError:
    held = True   # by bench's own open file: a second open of it cannot lock it
print(domain, held)
"""


def probe(env):
    proc = subprocess.run([sys.executable, '-c', PROBE, str(ROOT / 'tools')], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    domain, held = proc.stdout.split()
    return int(domain), held == 'True'


def test_bench_holds_a_domain_of_its_own():
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    domain, held = probe(env)
    assert held and 1 <= domain <= 101
    # never this session's (whose lock the test process holds)
    assert domain != int(os.environ['ROS_DOMAIN_ID'])


def test_bench_keeps_an_explicit_domain():
    env = dict(os.environ, ROS_DOMAIN_ID='7')
    assert probe(env)[0] == 7   # a CI job's own id is kept


# tools/hil.py and tools/demo.py (make hil, make demo) take one the same way, for their nodes
TOOL_PROBE = """
import fcntl, os, sys
sys.path.insert(0, sys.argv[1])
import demo, hil
domains = [hil.ros_env()['ROS_DOMAIN_ID'], hil.ros_env()['ROS_DOMAIN_ID'],
           demo.own_domain({})['ROS_DOMAIN_ID'], demo.own_domain({'ROS_DOMAIN_ID': '7'})[
               'ROS_DOMAIN_ID']]
held = []
for domain in domains[:3]:
    lock = open(f'/tmp/lv_aeroelastic_ros_domain_{domain}.lock', 'a')
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.append(False)
    except OSError:
        held.append(True)
print(*domains, *held)
"""


def test_hil_and_demo_hold_a_domain_of_their_own():
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    proc = subprocess.run([sys.executable, '-c', TOOL_PROBE, str(ROOT / 'tools')], env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    words = proc.stdout.split()
    hil_first, hil_again, demo, explicit = (int(w) for w in words[:4])
    assert words[4:] == ['True'] * 3   # each held by the tool's process, not just drawn
    assert hil_first == hil_again      # one domain for both of make hil's runs
    assert demo != hil_first and explicit == 7
    assert int(os.environ['ROS_DOMAIN_ID']) not in (hil_first, demo)
