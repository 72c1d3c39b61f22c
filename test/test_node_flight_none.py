# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
aeroelastic_node with ``flight:=none``: in the regime from the start, as ``simulate`` is.

A real node on ``use_sim_time`` whose ``/clock`` the test steps on the 200 Hz output grid, so
every tick lands on a sample time of the offline run: the recording must equal ``simulate``
without ``--flight`` (the paper's always-active setting) sample for sample.
"""

import time

from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import CONFIG, Listener, run_cli, start, stop

pytestmark = pytest.mark.ros
PAPER = CONFIG / 'paper_example.yaml'
RATE = 200.0
STEP_NS = 5_000_000          # 1 / RATE
START_NS = 1_000_000_000     # /clock starts at 1 s: the node's t = 0 is its first tick there


def publish_clock(listener, steps: int, node) -> None:
    """Step /clock from START_NS by STEP_NS, slowly enough that every step is one tick."""
    from rosgraph_msgs.msg import Clock
    pub = listener.node.create_publisher(Clock, '/clock', 10)
    deadline = time.monotonic() + 60
    while pub.get_subscription_count() == 0:
        assert time.monotonic() < deadline and node.poll() is None, 'the node never subscribed'
        time.sleep(0.05)
    time.sleep(0.5)
    for k in range(steps):
        t_ns = START_NS + k * STEP_NS
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        pub.publish(msg)
        time.sleep(0.004)


def test_flight_none_is_in_the_regime_from_the_start_and_matches_simulate(tmp_path):
    bag = tmp_path / 'none'
    node = start('lv_aeroelastic.ros.node', '--params-file', str(PAPER),
                 '-p', 'flight:=none', '-p', f'rate_hz:={RATE}', '-p', 'use_sim_time:=true',
                 '-p', f'record_path:={bag}')
    listener = Listener('clock_source')
    try:
        publish_clock(listener, 401, node)   # 2 s of simulated time
        time.sleep(0.5)
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    live = read_run(bag)
    # ticks on the grid (a tick may be skipped under load, never off the grid)
    k = np.round(live.time_s * RATE).astype(int)
    np.testing.assert_allclose(live.time_s, k / RATE, rtol=0, atol=1e-12)
    assert k[0] == 0 and live.time_s.size > 200 and k[-1] >= 300
    assert live.regime_active.all()      # in the regime from the first sample, never left
    assert np.abs(live.force).max() > 0.5   # and the flow-state force acts
    csv = tmp_path / 'offline.csv'
    run_cli('simulate', '--params', str(PAPER), '--duration', '2.5', '--rate', str(RATE),
            '--csv', str(csv))
    ref = read_run(csv)
    assert ref.regime_active.all()
    for name in ('displacement', 'velocity', 'force', 'envelope', 'amplitude'):
        np.testing.assert_allclose(getattr(live, name), getattr(ref, name)[k], rtol=0,
                                   atol=1e-9, err_msg=name)
