# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Closing the loop (docs/model.md section 10) with real nodes in real processes.

aeroelastic_node in lockstep with flight_software_example over DDS: the same flight software
gives the same recorded bits whatever the load; the recording replays offline (``simulate
--flight BAG``) to 1e-9; the bare rate loop drives the first bending mode unstable and the
notch keeps it stable (tools/hil.py explains why); a lockstep node without a flight is refused;
bad commands are dropped and counted; free-running commands apply from their arrival and
replay offline too; a live parameter change or a reset applies at the next frame time.
"""

import math
from pathlib import Path
import subprocess
import sys
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.bags import read_bag
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.run_bag_read import read_changes
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
import pytest
from ros_helpers import call, Listener, ROOT, run_cli, start, stop

sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100  (tools/hil.py: the bench's own functions)

pytestmark = pytest.mark.ros
VEHICLE = load_vehicle(hil.VEHICLE)
DURATION = 4.0
FRAMES = int(DURATION * hil.FRAME_HZ) + 1
# outputs of the node (what must be the same bits); /diagnostics holds wall-clock numbers
OUTPUTS = ('/displacement', '/force', '/envelope', '/amplitude', '/bending_mode',
           '/fairing_deflection', '/flow_state', '/imu/imu_fwd', '/imu/imu_aft',
           '/gimbal_state', '/gimbal_command', '/mach', '/angle_of_attack', '/faults')
# the replay does the same arithmetic on the same doubles (command times are the frames'
# integer nanoseconds), only evaluated at other points of the same closed forms (IMU grid
# and output grid merged offline, one at a time live): round-off, far below 1e-9
TOL = 1e-9


NODE_OUTPUT = {}   # each run's node output, by name


def lockstep(tmp: Path, name: str, notch: bool, busy: bool = False) -> Path:
    bag = tmp / name
    NODE_OUTPUT[name], _ = hil.run_lockstep(
        bag, hil.node_args(hil.VEHICLE, hil.FLIGHT, DURATION, bag),
        hil.fsw_args(hil.GAIN, VEHICLE.modes[0].frequency_hz if notch else None),
        timeout=300, busy=busy)
    return bag


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('lockstep')
    return {'plain': lockstep(tmp, 'plain', False),
            'plain_busy': lockstep(tmp, 'plain_busy', False, busy=True),
            'notch': lockstep(tmp, 'notch', True)}


def messages(bag: Path) -> list:
    contents = read_bag(bag)
    assert contents.complete
    return [(topic, log_ns, data) for topic, log_ns, _, data in contents.messages
            if topic in OUTPUTS]


def test_same_flight_software_same_bits_whatever_the_load(runs):
    a, b = messages(runs['plain']), messages(runs['plain_busy'])
    assert a == b
    counts = {}
    for topic, _, _ in a:
        counts[topic] = counts.get(topic, 0) + 1
    # every frame's outputs and answer are there: none lost, none twice
    assert counts['/displacement'] == FRAMES
    assert counts['/imu/imu_fwd'] == FRAMES
    assert counts['/gimbal_command'] == FRAMES - 1
    assert counts['/gimbal_state'] == FRAMES


def test_bare_loop_drives_the_first_mode_and_the_notch_stabilizes_it(runs):
    rates = {}
    for name in ('plain', 'notch'):
        run = read_run(runs[name])
        rates[name] = hil.growth_rate(run.time_s, hil.mode_amplitude(run, VEHICLE))
    # the linearized closed loop (an eigenvalue problem, no solver code) agrees in sign
    predicted = {name: hil.predicted_growth(VEHICLE, hil.GAIN, notch)[0]
                 for name, notch in (('plain', None), ('notch', VEHICLE.modes[0].frequency_hz))}
    assert rates['plain'] > 0.1 and predicted['plain'] > 0.1, (rates, predicted)
    assert rates['notch'] < -0.05 and predicted['notch'] < -0.05, (rates, predicted)
    # and in size, within the sampling, the frame hold and the fit (amplitude from peaks)
    for name in rates:
        assert abs(rates[name] - predicted[name]) < 0.1, (rates, predicted)
    # the sampled closed loop of `bode` (the frames as they run, no frame of delay) agrees
    # closer: what is left is the fit's, the ripple of sqrt(q^2 + (q'/w)^2) at a closed-loop
    # frequency that is not w (8e-4 1/s on the same frames stepped offline)
    for name, notch in (('plain', None), ('notch', VEHICLE.modes[0].frequency_hz)):
        sampled = hil.bode_growth(VEHICLE, hil.GAIN, notch)[0]
        assert abs(rates[name] - sampled) < 3e-3, (name, rates[name], sampled)
    # without the notch the gimbal is moving: the loop is closed, not idle
    run = read_run(runs['plain'])
    assert np.abs(run.extra['gimbal_main_rad']).max() > 1e-3


def test_node_reports_simulated_time_wall_time_and_their_ratio(runs):
    """The closing line's real-time factor is its simulated time over its wall time."""
    for name in runs:
        simulated, wall, factor = hil.lockstep_timing(NODE_OUTPUT[name])
        assert simulated == pytest.approx(DURATION)
        assert factor == pytest.approx(simulated / wall, rel=1.5e-3)  # 4 digits each


def test_a_lockstep_recording_replays_offline(runs, tmp_path):
    bag = runs['plain']
    live = read_run(bag)
    csv = tmp_path / 'replay.csv'
    run_cli('simulate', '--vehicle', str(hil.VEHICLE), '--flight', str(bag),
            '--duration', str(DURATION), '--rate', str(hil.FRAME_HZ), '--csv', str(csv))
    offline = read_run(csv)
    assert offline.time_s.size == live.time_s.size == FRAMES
    np.testing.assert_allclose(offline.time_s, live.time_s, rtol=0, atol=1e-9)
    for column in ('fairing_deflection_m', 'q_bending_1', 'q_bending_2', 'gimbal_main_rad',
                   'gimbal_main_rate_rad_s'):
        scale = max(float(np.abs(live.extra[column]).max()), 1e-12)
        np.testing.assert_allclose(offline.extra[column], live.extra[column], rtol=0,
                                   atol=TOL * scale, err_msg=column)
    # the IMU readings the flight software saw, on their grid
    sim = Simulation(make_parameters(), vehicle=VEHICLE, always_active=False)
    out = sim.run(DURATION, hil.FRAME_HZ, flight=read_flight(bag))
    for name in ('imu_fwd', 'imu_aft'):
        np.testing.assert_allclose(out.imu[name].angular_velocity,
                                   live.imu[name].angular_velocity, rtol=0, atol=TOL)
        # a frame's command lands on the reading it answers: the reading saw the state
        # before it, offline too (q'' jumps with the actuator's delta'' at a command)
        np.testing.assert_allclose(out.imu[name].linear_acceleration,
                                   live.imu[name].linear_acceleration, rtol=0, atol=TOL)


def test_lockstep_without_a_flight_is_refused():
    proc = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                           '-p', 'lockstep:=true'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    lines = [line for line in proc.stderr.splitlines() if 'lockstep' in line]
    assert len(lines) == 1 and 'needs flight' in lines[0] and 'stamps' in lines[0], proc.stderr


def diagnostics_values(listener, key, timeout=20.0, until=None):
    """Return the last diagnostics values with ``key`` (and for which ``until`` holds)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for _, array in reversed(listener.got('/diagnostics')):
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if key in values:
                    if until is None or until(values):
                        return values
                    break
            else:
                continue
            break
        time.sleep(0.1)
    return None


def test_free_running_commands_apply_from_arrival_and_replay(tmp_path):
    """Bad commands dropped and counted; good ones applied at arrival, replayed to 1e-9."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    bag = tmp_path / 'free'
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={hil.VEHICLE}',
                 '-p', f'flight:={hil.FLIGHT}', '-p', 'rate_hz:=200.0',
                 '-p', f'record_path:={bag}')
    listener = Listener('command_listener')
    try:
        listener.listen(DiagnosticArray, '/diagnostics')
        listener.listen(JointState, 'gimbal_state')
        pub = listener.node.create_publisher(JointState, 'gimbal_command', 100)   # all kept
        deadline = time.monotonic() + 60  # a loaded machine starts a node slowly
        while pub.get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'the node never subscribed'
            time.sleep(0.05)
        # ticking (t0 set): a command before the first tick would wait for it
        assert listener.wait_for('gimbal_state', timeout=60), 'the node never ticked'
        bad = [(['vernier'], [0.01]), (['main'], [math.nan]), (['main'], [0.01, 0.02])]
        commands = [JointState(name=names, position=positions) for names, positions in bad]
        commands.append(JointState())  # empty: valid, changes nothing (must not break a tick)
        commands += [JointState(name=['main'], position=[0.02 * math.sin(k / 3.0)])
                     for k in range(40)]
        for command in commands:   # spread over the run: each 5 of the node's ticks later
            ticks = len(listener.got('gimbal_state'))
            pub.publish(command)
            assert listener.wait_for('gimbal_state', ticks + 5, timeout=30)
        # the node's count of them (diagnostics once a second): all 41 valid ones applied
        values = diagnostics_values(listener, 'commands', timeout=60.0,
                                    until=lambda v: int(v['commands']) == 41)
        assert values is not None, diagnostics_values(listener, 'commands')
        assert values['dropped_commands'] == '3'
        applied = int(values['commands'])
        assert 'gimbal_main_saturation' in values and 'command_age_s' in values
    finally:
        listener.close()
        stop(node)
    live = read_run(bag)
    assert np.abs(live.extra['gimbal_main_rad']).max() > 1e-3
    flight = read_flight(bag)
    # every applied command is recorded
    assert flight.commands['main'].size == applied
    sim = Simulation(make_parameters(), vehicle=VEHICLE, always_active=False)
    out = sim.run(times=live.time_s, flight=flight)
    for column in ('fairing_deflection_m', 'gimbal_main_rad'):
        scale = float(np.abs(live.extra[column]).max())
        np.testing.assert_allclose(out.extra[column], live.extra[column], rtol=0,
                                   atol=TOL * scale, err_msg=column)


def clock_ns(listener) -> list[int]:
    """Return the times of every /clock heard (ns)."""
    return [m.clock.sec * 1_000_000_000 + m.clock.nanosec for _, m in listener.got('/clock')]


def test_a_late_answer_is_reported_and_waited_for(tmp_path):
    """
    Past lockstep_timeout_s: a warning and a diagnostics entry; the frame still waits.

    Its /clock is offered again at each timeout (for a flight software started meanwhile),
    with the same time: no frame goes by until the answer comes.
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={hil.VEHICLE}',
                 '-p', f'flight:={hil.FLIGHT}', '-p', 'lockstep:=true',
                 '-p', 'lockstep_timeout_s:=0.3')
    listener = Listener('late_listener')
    try:
        listener.listen(DiagnosticArray, '/diagnostics')
        listener.listen(Clock, '/clock')
        pub = listener.node.create_publisher(JointState, 'gimbal_command', 10)
        assert listener.wait_for('/clock', 1, timeout=30), 'frame 0 never came'
        values = diagnostics_values(listener, 'lockstep_timeouts')
        assert values is not None and values['lockstep_timeouts'] == '1'
        assert values['lockstep_frame'] == '0'
        levels = [s.level for _, a in listener.got('/diagnostics') for s in a.status]
        assert bytes([1]) in levels  # WARN
        time.sleep(0.5)
        assert set(clock_ns(listener)) == {0}  # still waiting: no frame went by
        assert len(clock_ns(listener)) >= 2    # offered again
        answer = JointState(name=['main'], position=[0.0])  # stamped 0: frame 0's answer
        pub.publish(answer)
        deadline = time.monotonic() + 10
        while clock_ns(listener)[-1] == 0:
            assert time.monotonic() < deadline, 'the answer did not release frame 0'
            time.sleep(0.02)
        assert clock_ns(listener)[-1] == 2_500_000  # t_1 at 400 Hz
    finally:
        listener.close()
        out = stop(node)
    assert 'still waiting' in out


def test_a_live_change_and_a_reset_apply_at_the_next_frame_and_replay(tmp_path):
    """
    A parameter change and a reset mid-run apply at the next frame time, and replay.

    The test is the flight software here: it answers each frame itself, changes a parameter
    while the node waits on frame 100 and calls ``reset`` while it waits on frame 200, so each
    must come at exactly the next frame's time (the node's own, not its wall clock); both are
    recorded and the recording replays offline with them, the reset's jump included.
    """
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    bag = tmp_path / 'changed'
    duration, change_frame, reset_frame = 1.0, 100, 200
    frames = int(duration * hil.FRAME_HZ)
    node = start('lv_aeroelastic.ros.node', *hil.node_args(hil.VEHICLE, hil.FLIGHT, duration, bag))
    listener = Listener('change_listener')
    try:
        listener.listen(Clock, '/clock', qos=frames + 10)
        pub = listener.node.create_publisher(JointState, 'gimbal_command', frames + 10)
        client = listener.node.create_client(SetParameters, 'aeroelastic_node/set_parameters')
        reset = listener.node.create_client(Trigger, 'reset')
        value = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.05)
        for j in range(frames):
            assert listener.wait_for('/clock', j + 1, timeout=60), f'no frame {j}'
            if j == change_frame:
                answer = call(client, SetParameters.Request(parameters=[
                    Parameter(name='fault_frequency_scale', value=value)]))
                assert answer.results[0].successful, answer.results[0].reason
            if j == reset_frame:
                assert call(reset, Trigger.Request()).success
            msg = JointState(name=['main'], position=[0.002 * math.sin(j / 7.0)])
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(
                round(j * 1e9 / hil.FRAME_HZ), 1_000_000_000)
            pub.publish(msg)
        node.wait(timeout=60)
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    changes = read_changes(bag)
    changed = [t for t, c in changes if 'fault_frequency_scale' in c]
    assert changed == [pytest.approx((change_frame + 1) / hil.FRAME_HZ, abs=1e-12)]
    assert [t for t, c in changes if c.get('reset')] == [
        pytest.approx((reset_frame + 1) / hil.FRAME_HZ, abs=1e-12)]
    live = read_run(bag)
    assert live.time_s.size == frames + 1
    # replayed at the recorded sample times (the frames' nanoseconds as seconds): the reset
    # lands on a sample time and, as live, that sample is its left limit (the state just
    # before it); the jump shows at the next sample
    sim = Simulation(make_parameters(), vehicle=VEHICLE, always_active=False)
    offline = sim.run(times=live.time_s, flight=read_flight(bag), changes=changes)
    y = live.extra['fairing_deflection_m']
    step = abs(y[reset_frame + 1] - y[reset_frame])
    assert abs(y[reset_frame + 2] - y[reset_frame + 1]) > 4e-4 > step   # the reset's jump
    for column in ('fairing_deflection_m', 'gimbal_main_rad'):
        scale = max(float(np.abs(live.extra[column]).max()), 1e-12)
        np.testing.assert_allclose(offline.extra[column], live.extra[column], rtol=0,
                                   atol=TOL * scale, err_msg=column)
