# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Shared fixtures; DDS isolation for every test that starts nodes."""

import os
from pathlib import Path
import random
import sys

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))
# node processes started by the tests import the same source tree
os.environ['PYTHONPATH'] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p])

# One DDS domain per test run, on loopback only, so parallel runs never hear each other.
os.environ.setdefault('ROS_DOMAIN_ID', str(random.Random(os.getpid()).randint(1, 101)))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp')


@pytest.fixture
def paper():
    """Return the paper's example of Figs. 7-9 (2 Hz, 1 %, 10 ms, z_cr = 0.5, z_ic = 1)."""
    from lv_aeroelastic.core.params import make_parameters
    return make_parameters({'frequency_hz': 2.0, 'damping_ratio': 0.01, 'flow_lag_s': 0.01,
                            'critical_deflection': 0.5, 'initial_displacement': 1.0})
