# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""aeroelastic_node and flight_replay as real processes over real DDS (isolated domain)."""

import math
import os
import subprocess
import sys
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.config import load_params_file
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.run_bag_read import read_changes
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import CONFIG, Listener, ns, ROOT, start, stop

pytestmark = pytest.mark.ros
VEHICLE = str(CONFIG / 'default_vehicle.yaml')


@pytest.fixture
def listener():
    node = Listener()
    yield node
    node.close()


def wait_subscribed(publisher, timeout=20.0):
    deadline = time.monotonic() + timeout
    while publisher.get_subscription_count() == 0:
        assert time.monotonic() < deadline, 'the node never subscribed'
        time.sleep(0.05)


def publish_ramp(listener, m0, m1, duration, aoa=0.01, rate=100.0):
    from std_msgs.msg import Float64
    mach = listener.node.create_publisher(Float64, 'mach', 10)
    alpha = listener.node.create_publisher(Float64, 'angle_of_attack', 10)
    wait_subscribed(mach)
    wait_subscribed(alpha)
    time.sleep(0.3)
    start_t = time.monotonic()
    while True:
        t = time.monotonic() - start_t
        if t > duration:
            break
        alpha.publish(Float64(data=aoa))
        mach.publish(Float64(data=m0 + (m1 - m0) * t / duration))
        time.sleep(1.0 / rate)
    return mach, alpha


RAMP = {'initial_displacement': 2.0, 'buffet_rms_scale': [0.0] * 5}


def test_mach_ramp_through_the_regime_matches_offline(tmp_path, listener):
    """
    No force outside the regime, growth inside, ring-down after; equal to the offline run.

    The mode starts at z = 2 without buffet, so its amplitude at the entry (after the
    wall-clock time the publisher takes to start, free decay at zeta w = 0.126 1/s) lies between
    z_cr = 0.25 and the limit cycle's 3.99 (Eq. 30) for any start-up under 16 s: it grows in
    the regime, as Eq. (25) says from the entry on. Eq. (25) averages over the phase at which
    the flow starts switching, so a single entry scatters about it: in 1000 offline runs of
    entries 0.3-16 s after the start, 1-3.5 s in the band and publishing stalls, the amplitude
    at the exit was within 27 % of it (median -1 %): 35 % allowed. With the buffet the growth
    is a draw of the buffet's phase at the entry, which the wall clock picks; the buffet's
    live runs are checked against offline elsewhere.
    """
    bag = tmp_path / 'ramp'
    # Mach fresh for 5 s: a stale-input exit happens at a live tick and is not in the
    # recording, and a loaded machine stalls the test's publishing loop now and then
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p',
                 f'record_path:={bag}', '-p', 'input_timeout_s:=5.0',
                 *[a for k, v in RAMP.items() for a in ('-p', f'{k}:={v}')])
    try:
        publish_ramp(listener, 0.80, 1.00, 4.0)  # 0.05 Mach/s: about 2 s in the regime
        time.sleep(1.0)
    finally:
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    run = read_run(bag)
    active = run.regime_active.astype(bool)
    # the regime as the recorded Mach samples (at their arrival times) call it: from the first
    # at or above mach_min to the first above mach_max + mach_hysteresis; the node's flag is
    # sampled at its ticks, so each edge is seen at the first tick after it
    flight = read_flight(bag)
    t_in = flight.time_s[np.flatnonzero(flight.mach >= 0.85)[0]]
    t_out = flight.time_s[np.flatnonzero(flight.mach > 0.95 + 0.005)[0]]
    assert t_out - t_in > 1.0                  # the ramp spent time in the band
    assert np.array_equal(active, (run.time_s >= t_in) & (run.time_s < t_out))
    entry = np.flatnonzero(active)[0]
    exit_ = np.flatnonzero(active)[-1]
    assert np.all(run.force[:entry] == 0.0)
    # the exit falls between the last active sample and the next tick; the force then ramps
    # out in dt = 10 ms: allow dt plus a few tick periods
    after = run.time_s > run.time_s[exit_] + 0.015
    assert np.all(run.force[after] == 0.0)
    assert run.amplitude[exit_] > run.amplitude[entry]   # grows in the regime, as Eq. (25)
    assert abs(run.amplitude[exit_] / run.envelope[exit_] - 1.0) < 0.35
    tail = run.time_s > run.time_s[exit_] + 0.3
    assert np.abs(run.displacement[tail]).max() < 3.0 and np.all(np.isfinite(run.displacement))

    # the same inputs, at their recorded arrival times, through the offline core
    params = make_parameters(dict(load_params_file(VEHICLE), **RAMP))
    sim = Simulation(params, always_active=False)
    offline = sim.run(flight=flight, times=run.time_s)
    # identical arithmetic but for the float time base: 1e-6 is far above round-off
    assert np.max(np.abs(offline.displacement - run.displacement)) < 1e-6
    assert np.max(np.abs(offline.force - run.force)) < 1e-6


def diagnostics(listener, after=0):
    """Return the key-values and status of the latest /diagnostics heard (index >= after)."""
    heard = listener.got('/diagnostics')
    if len(heard) <= after:
        return None, None
    status = heard[-1][1].status[0]
    return {v.key: v.value for v in status.values}, status


def wait_diagnostics(listener, condition, timeout=30.0):
    """Wait until the latest /diagnostics satisfies ``condition(kv)``; return (kv, status)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        kv, status = diagnostics(listener)
        if kv is not None and condition(kv):
            return kv, status
        time.sleep(0.05)
    kv, _ = diagnostics(listener)
    raise AssertionError(f'diagnostics never satisfied the condition; last: {kv}')


def test_bad_inputs_are_dropped_and_counted(listener):
    """
    Every non-finite or unphysical input is dropped and counted: exactly, over reliable QoS.

    Each round sends the 7 bad values and one valid Mach (8 messages, within the node's
    reliable input depth of 10) and waits until /diagnostics counts them, so no message can be
    lost to a full queue however slow the machine. (Between rounds Mach may go stale: that is
    not what is counted.) Then valid Mach brings the regime back, and when it stops the node
    leaves the regime after input_timeout_s and says why.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    listener.listen(Float64, 'displacement')
    listener.listen(DiagnosticArray, '/diagnostics')
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', 'sensor_qos:=false')
    rounds = 4
    try:
        mach = listener.node.create_publisher(Float64, 'mach', 10)
        alpha = listener.node.create_publisher(Float64, 'angle_of_attack', 10)
        wait_subscribed(mach)
        wait_subscribed(alpha)
        bad = [(mach, math.nan), (mach, math.inf), (mach, -0.5), (mach, 1e9),
               (alpha, 10.0), (alpha, -math.inf), (alpha, math.nan)]
        for done in range(1, rounds + 1):
            for pub, value in bad:
                pub.publish(Float64(data=value))
            mach.publish(Float64(data=0.9))
            kv, _ = wait_diagnostics(listener,
                                     lambda kv: int(kv['dropped_inputs']) >= 7 * done)
            assert int(kv['dropped_inputs']) == 7 * done      # each once, nothing else
        assert node.poll() is None, 'the node died'
        # valid Mach (0.9) is taken: sent every 0.1 s until /diagnostics shows the regime
        deadline = time.monotonic() + 30.0
        while True:
            mach.publish(Float64(data=0.9))
            kv, _ = diagnostics(listener)
            if kv is not None and kv['regime'] == 'active':
                break
            assert time.monotonic() < deadline, f'never active: {kv}'
            time.sleep(0.1)
        assert int(kv['dropped_inputs']) == 7 * rounds      # none of the valid ones counted
        assert all(math.isfinite(float(kv[k])) for k in ('displacement', 'amplitude'))
        values = [m.data for _, m in listener.got('displacement')]
        assert values and all(math.isfinite(v) for v in values)
        exits = int(kv['stale_input_exits'])
        # then Mach stops: after input_timeout_s the node leaves the regime and says why
        kv, status = wait_diagnostics(listener, lambda kv: kv['regime'] == 'inactive')
        assert 'stale input' in status.message and status.level == bytes([1])
        assert int(kv['stale_input_exits']) == exits + 1
    finally:
        stop(node)


def zero_crossings(t, z):
    """Return the times where z changes sign, interpolated linearly between the samples."""
    i = np.flatnonzero(np.sign(z[:-1]) * np.sign(z[1:]) < 0)
    return t[i] - z[i] * (t[i + 1] - t[i]) / (z[i + 1] - z[i])


def test_live_parameter_changes_through_the_parameter_service(tmp_path, listener):
    """
    Refused changes leave the node as it was; an accepted frequency_hz = 2.5 shows in its output.

    No Mach arrives, so the regime is off and, without buffet, the recorded displacement is
    the free decay from z_ic = 1: its zero crossings are pi / w_d apart, w_d = 2 pi f
    sqrt(1 - zeta^2), i.e. 0.25 s at 2 Hz and 0.2 s at 2.5 Hz. The change is made after at
    least 1.5 s of node time (1500 outputs at most 1 kHz) and the run goes on as long again, so
    some five intervals fall on each side; only the one that spans the change is in between.
    Crossing times come from linear interpolation between ticks: at a zero crossing the
    curvature of the free response is 2 zeta w |z'| only, so the error is below 1e-4 s even
    with tick gaps of 20 ms; 2 ms is the tolerance, far below the 50 ms between the periods.
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from std_msgs.msg import Float64
    listener.listen(Float64, 'displacement')
    bag = tmp_path / 'change'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p',
                 'initial_displacement:=1.0', '-p', 'buffet_psd:=[0.0, 0.0, 0.0, 0.0]',
                 '-p', f'record_path:={bag}')
    try:
        client = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        assert client.wait_for_service(timeout_sec=20.0)

        def set_double(name, value):
            request = SetParameters.Request(parameters=[Parameter(
                name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                double_value=value))])
            future = client.call_async(request)
            deadline = time.monotonic() + 10
            while not future.done() and time.monotonic() < deadline:
                time.sleep(0.02)
            return future.result().results[0]

        refused = set_double('damping_ratio', 1.5)
        assert not refused.successful and 'damping_ratio' in refused.reason
        refused = set_double('mach_min', 0.99)
        assert not refused.successful and 'mach_max' in refused.reason
        refused = set_double('initial_displacement', 2.0)
        assert not refused.successful                 # read-only while running
        assert listener.wait_for('displacement', 1500, timeout=60)
        accepted = set_double('frequency_hz', 2.5)
        assert accepted.successful, accepted.reason
        n = len(listener.got('displacement'))
        assert listener.wait_for('displacement', n + 1500, timeout=60)
        assert node.poll() is None
    finally:
        out = stop(node)
    assert 'frequency_hz=2.5' in out and 'recording closed' in out, out
    run = read_run(bag)
    assert not run.regime_active.any() and np.all(run.force == 0.0)
    half = np.diff(zero_crossings(run.time_s, run.displacement))
    zeta = 0.01
    old_half, new_half = (0.5 / (f * math.sqrt(1 - zeta ** 2)) for f in (2.0, 2.5))
    is_old, is_new = np.abs(half - old_half) < 2e-3, np.abs(half - new_half) < 2e-3
    assert is_old.sum() >= 4 and is_new.sum() >= 4, half
    # first the old period, then the new one, and at most the interval of the change between
    first_new = np.flatnonzero(is_new)[0]
    assert is_old[:first_new - 1].all() and is_new[first_new:].all(), half


def test_sim_time_at_5x_gives_the_real_time_peak(tmp_path):
    """
    Run flight_replay at 1x on wall time, then at 5x driving /clock (use_sim_time).

    Each run equals the offline simulation of the inputs it recorded, at their arrival times,
    so the node follows /clock exactly. Between the runs the arrival times differ (jitter is
    scaled by 5 on sim time), and the early response is sensitive to the phase of the regime
    entry (a few ms move a 3 s pass's peak by several %) and to how far the mode rang down
    before it. So the flight holds the regime for 12 s on a 3 Hz, 3 % mode (time constant
    1/(zeta w) = 1.8 s) started at z_ic = 5, far above the unstable limit cycle: both runs
    reach the same stable limit cycle, and the amplitude at the regime exit agrees to 1 %.
    """
    flight_csv = tmp_path / 'hold.csv'
    # 12 s in the regime, then out of it before the flight ends (no stale-input exit)
    rows = [f'{t / 50:.2f},{0.9 if t <= 600 else 1.0},0.5' for t in range(611)]
    flight_csv.write_text('time_s,mach,aoa_deg\n' + '\n'.join(rows) + '\n')
    # no buffet here: the converged limit cycles are compared, and buffet's random force
    # would move them by more than the 1 % this test resolves
    mode = ['-p', 'frequency_hz:=3.0', '-p', 'damping_ratio:=0.03', '-p',
            'initial_displacement:=5.0', '-p', 'buffet_psd:=[0.0, 0.0, 0.0, 0.0]']
    params = make_parameters(dict(load_params_file(VEHICLE), frequency_hz=3.0,
                                  damping_ratio=0.03, initial_displacement=5.0,
                                  buffet_psd=[0.0, 0.0, 0.0, 0.0]))
    # the two runs side by side, each node and replay in a namespace of its own (the 1x
    # node, on wall time, takes no /clock)
    runs = {}
    for rate, sim_time in ((1.0, False), (5.0, True)):
        bag = tmp_path / f'run_{rate:g}'
        flag = str(sim_time).lower()
        ns = ['-r', f'__ns:=x{rate:g}']
        runs[rate] = [bag, start('lv_aeroelastic.ros.node', *ns, '--params-file', VEHICLE,
                                 *mode, '-p', f'record_path:={bag}', '-p',
                                 f'use_sim_time:={flag}', '-p', 'input_timeout_s:=5.0')]
    time.sleep(1.5)
    for rate, sim_time in ((1.0, False), (5.0, True)):
        flag = str(sim_time).lower()
        runs[rate].append(start('lv_aeroelastic.ros.replay', '-r', f'__ns:=x{rate:g}', '-p',
                                f'flight:={flight_csv}', '-p', f'rate:={rate}', '-p',
                                f'publish_clock:={flag}'))
    logs = {}
    try:
        for rate, (_, _, replay) in runs.items():
            replay.wait(timeout=60)
    finally:
        for rate, (_, node, replay) in runs.items():
            stop(replay)
        time.sleep(0.5)
        for rate, (_, node, replay) in runs.items():
            logs[rate] = stop(node)
    peaks = {}
    for rate, (bag, _, _) in runs.items():
        assert 'recording closed' in logs[rate], logs[rate]
        run = read_run(bag)
        offline = Simulation(params, always_active=False).run(flight=read_flight(bag),
                                                              times=run.time_s)
        assert np.max(np.abs(offline.displacement - run.displacement)) < 1e-6
        active = run.regime_active.astype(bool)
        assert sum(b - a for a, b in run.regime_intervals()) > 11.0
        peaks[rate] = run.amplitude[np.flatnonzero(active)[-1]]  # converged, at the exit
    assert peaks[5.0] == pytest.approx(peaks[1.0], rel=0.01)
    assert peaks[1.0] > 1.9                      # on the limit cycle (Eq. 30: 1.98)


def test_reset_service(tmp_path, listener):
    """
    reset: back to z_ic = 1 at its arrival, then the free decay again; recorded on faults.

    Heavy damping (zeta = 0.2, f = 2 Hz) and no Mach, so no regime and no force: before the
    reset (after 1.5 s of node time, 1500 outputs at most 1 kHz) |z| is below
    e^(-2 pi f zeta 1.5 s) / sqrt(1 - zeta^2) = 0.024; after it, every recorded sample is the
    closed-form free response from (1, 0) started at the reset's recorded time, between the
    last sample before it and the first after, to 1e-9.
    """
    from std_msgs.msg import Float64
    from std_srvs.srv import Trigger
    listener.listen(Float64, 'displacement')
    bag = tmp_path / 'reset'
    node = start('lv_aeroelastic.ros.node', '--params-file', VEHICLE, '-p', 'damping_ratio:=0.2',
                 '-p', 'initial_displacement:=1.0', '-p', 'buffet_psd:=[0.0, 0.0, 0.0, 0.0]',
                 '-p', f'record_path:={bag}')
    try:
        client = listener.node.create_client(Trigger, 'reset')
        assert client.wait_for_service(timeout_sec=20.0)
        assert listener.wait_for('displacement', 1500, timeout=60)
        future = client.call_async(Trigger.Request())
        deadline = time.monotonic() + 10
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert future.result().success
        n = len(listener.got('displacement'))
        assert listener.wait_for('displacement', n + 600, timeout=60)
    finally:
        out = stop(node)
    assert 'recording closed' in out, out
    run = read_run(bag)
    t, z = run.time_s, run.displacement
    jump = np.flatnonzero((np.abs(z[1:]) > 0.5) & (np.abs(z[:-1]) < 0.05))
    assert jump.size == 1, jump                    # one reset
    k = int(jump[0]) + 1                           # the first sample after it
    assert t[k - 1] > 1.5 and np.abs(z[(t > 1.5) & (t <= t[k - 1])]).max() < 0.024
    w, zeta = 2 * math.pi * 2.0, 0.2
    sigma, wd = zeta * w, w * math.sqrt(1 - zeta ** 2)
    resets = [t_r for t_r, c in read_changes(bag) if c.get('reset')]
    assert len(resets) == 1 and t[k - 1] <= resets[0] < t[k], (resets, t[k - 1], t[k])
    tau = t[k:] - resets[0]
    free = np.exp(-sigma * tau) * (np.cos(wd * tau) + sigma / wd * np.sin(wd * tau))
    assert tau[-1] > 0.5 and np.max(np.abs(z[k:] - free)) < 1e-9


def test_ros2_run_through_the_ament_index(tmp_path):
    """Build with colcon, find the executable as ``ros2 run`` does, run it remapped."""
    ws = tmp_path / 'ws'
    src = ws / 'src' / 'lv_aeroelastic'
    files = subprocess.run(['git', 'ls-files', '-co', '--exclude-standard'], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            (src / name).write_bytes((ROOT / name).read_bytes())
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    subprocess.run([colcon, 'build', '--event-handlers', 'console_direct-'], cwd=ws,
                   check=True, capture_output=True, timeout=300)
    # what `source install/setup.bash` does to the environment
    env_text = subprocess.run(['bash', '-c', 'source install/setup.bash && env -0'], cwd=ws,
                              capture_output=True, check=True).stdout.decode()
    env = dict(line.split('=', 1) for line in env_text.split('\0') if '=' in line)
    assert str(ws / 'install' / 'lv_aeroelastic') in env['AMENT_PREFIX_PATH']
    # ros2 run: package prefix from the ament index, then lib/<package>/<executable>
    code = ('import sys; from ament_index_python.packages import get_package_prefix;'
            'print(get_package_prefix("lv_aeroelastic"))')
    prefix = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, check=True).stdout.strip()
    assert prefix == str(ws / 'install' / 'lv_aeroelastic')
    exe = os.path.join(prefix, 'lib', 'lv_aeroelastic', 'aeroelastic_node')
    assert os.access(exe, os.X_OK) and os.access(
        os.path.join(prefix, 'lib', 'lv_aeroelastic', 'flight_replay'), os.X_OK)
    for key in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION'):
        env[key] = os.environ[key]
    node = start(None, '-r', '__ns:=/vehicle', env=env, executable=exe)
    listener = Listener('ros2_run_listener')
    try:
        from std_msgs.msg import Float64
        listener.listen(Float64, ns('vehicle/displacement'))
        assert listener.wait_for(ns('vehicle/displacement'), 50, timeout=30), stop(node)
    finally:
        listener.close()
        out = stop(node)
    assert 'Traceback' not in out
    code = ('import lv_aeroelastic, sys; print(lv_aeroelastic.__file__)')
    where = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                           text=True, check=True, cwd=tmp_path).stdout
    assert str(ws / 'install') in where               # the colcon-installed copy ran
