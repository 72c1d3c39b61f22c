# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
aeroelastic_node with ``flight:=none``: in the regime from the start, as ``simulate`` is.

A real node on ``use_sim_time`` whose ``/clock`` the test steps on the 200 Hz output grid, so
every tick lands on a sample time of the offline run: the recording must equal ``simulate``
without ``--flight`` (the paper's always-active setting) sample for sample. Such a recording
holds no Mach: ``simulate --flight BAG`` replays it in the regime throughout (with its gimbal
commands, for a lockstep run), and ``flight_replay`` refuses it in one line.
"""

import subprocess
import sys
import time

from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import CONFIG, Listener, ROOT, run_cli, start, stop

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
    assert k[0] == 0 and live.time_s.size > 100 and k[-1] >= 300   # ticks skipped under load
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
    # the recording replays as it ran: in the regime throughout, as simulate without a flight
    replay = tmp_path / 'replay.csv'
    run_cli('simulate', '--params', str(PAPER), '--flight', str(bag), '--duration', '2.5',
            '--rate', str(RATE), '--csv', str(replay))
    assert replay.read_bytes() == csv.read_bytes()
    # without --duration: nothing in such a bag says how long to hold it
    proc = run_cli('simulate', '--params', str(PAPER), '--flight', str(bag), check=False)
    assert proc.returncode == 2 and 'flight:=none' in proc.stderr and '--duration' in proc.stderr
    # a node playing that bag as its flight is in the regime throughout too
    again = tmp_path / 'again'
    played = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                             '--params-file', str(PAPER), '-p', f'flight:={bag}',
                             '-p', 'duration_s:=0.3', '-p', f'record_path:={again}'],
                            capture_output=True, text=True, timeout=60)
    assert played.returncode == 0, played.stderr
    assert read_run(again).regime_active.all()
    replay_node = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.replay',
                                  '--ros-args', '-p', f'flight:={bag}'],
                                 capture_output=True, text=True, timeout=60)
    assert replay_node.returncode == 2 and 'no Mach samples' in replay_node.stderr
    assert len(replay_node.stderr.strip().splitlines()) == 1, replay_node.stderr


@pytest.mark.ros
def test_a_lockstep_run_with_flight_none_replays_with_its_commands(tmp_path):
    """In lockstep with the flight software, no Mach at all: the commands replay (1e-9)."""
    sys.path.insert(0, str(ROOT / 'tools'))
    import hil   # tools/hil.py: the lockstep bench's own functions
    bag = tmp_path / 'lockstep_none'
    hil.run_lockstep(bag, hil.node_args(hil.VEHICLE, 'none', 1.0, bag),
                     hil.fsw_args(hil.GAIN, None), timeout=300)
    live = read_run(bag)
    assert live.regime_active.all()
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(hil.VEHICLE), '--flight', str(bag), '--duration', '1',
            '--rate', str(hil.FRAME_HZ), '--csv', str(csv))
    offline = read_run(csv)
    assert offline.regime_active.all() and offline.time_s.size == live.time_s.size
    assert np.abs(live.extra['gimbal_main_rad']).max() > 1e-5   # the loop did act
    for column in ('fairing_deflection_m', 'q_bending_1', 'gimbal_main_rad'):
        scale = float(np.abs(live.extra[column]).max())
        np.testing.assert_allclose(offline.extra[column], live.extra[column], rtol=0,
                                   atol=1e-9 * scale, err_msg=column)
