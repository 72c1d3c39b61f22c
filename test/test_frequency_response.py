# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``lv_aeroelastic bode`` and its core (docs/model.md sections 7, 10).

The plant against a closed form computed by hand (``reference_bode``); the discrete loop
against the closed loop the solver runs: the example flight software's law stepped in lockstep
offline on the exact solver (the frame's reading answered at the frame, held one frame, as
``make hil`` runs it), whose gyro samples must follow the predicted closed-loop recursion and
whose envelope must grow or decay at the predicted rates; bad input refused in one line.
"""

import copy
import dataclasses
import math
from pathlib import Path
import re

from lv_aeroelastic.core import frequency_response as fr
from lv_aeroelastic.core.flight_software import controller, fsw_values, notch_coefficients
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_vehicle_mapping
import numpy as np
import pytest
import reference_bode
from ros_helpers import run_cli
import yaml

HIL = config_dir() / 'vehicles' / 'hil_example.yaml'
FSW = config_dir() / 'flight_software_example.yaml'
RATE = 400.0
GAIN = 0.3


def hil_mapping():
    return load_vehicle_mapping(HIL)


def one_mode(mapping):
    out = copy.deepcopy(mapping)
    out['modes'] = out['modes'][:1]
    return out


@pytest.mark.parametrize('keep', ['one mode', 'two modes'])
def test_plant_matches_the_closed_form(keep):
    mapping = one_mode(hil_mapping()) if keep == 'one mode' else hil_mapping()
    vehicle = vehicle_from_mapping(mapping)
    f = np.geomspace(0.05, 150.0, 2000)
    for sensor in ('imu_fwd', 'imu_aft'):
        got = fr.response(fr.plant(vehicle, sensor), f)
        want = reference_bode.gyro_over_command(mapping, sensor, 0, f)
        # one solve of a 6x6 system per frequency against a hand-reduced rational function:
        # round-off only, relative to |G| (the closed form has no cancellation near the zero)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=0)


def test_the_grid_resolves_every_peak():
    vehicle = vehicle_from_mapping(hil_mapping())
    for mode in vehicle.modes:
        grid = fr.frequency_grid(0.1, 50.0, [(m.frequency_hz, m.damping_ratio)
                                             for m in vehicle.modes])
        near = grid[np.abs(grid - mode.frequency_hz) < mode.damping_ratio * mode.frequency_hz]
        assert near.size >= 10   # ten points within the half-power band


def test_zero_order_hold_is_exact():
    """The discretization against the continuous response to a held step (Euler-free check)."""
    vehicle = vehicle_from_mapping(hil_mapping())
    plant = fr.plant(vehicle, 'imu_fwd')
    d = fr.zero_order_hold(plant, 1.0 / RATE)
    # one step of a unit held input from rest: x(T) = int_0^T exp(A s) ds B, by eigenvectors
    lam, vec = np.linalg.eig(plant.a)
    integral = vec @ np.diag((np.exp(lam / RATE) - 1.0) / lam) @ np.linalg.inv(vec)
    np.testing.assert_allclose(d.b, (integral @ plant.b).real, rtol=1e-9, atol=1e-15)
    transition = vec @ np.diag(np.exp(lam / RATE)) @ np.linalg.inv(vec)
    np.testing.assert_allclose(d.a, transition.real, rtol=1e-9, atol=1e-12)


def notch_law(notch: bool):
    values = fsw_values({'gain': GAIN, 'notch': notch, 'notch_frequency_hz': 1.8,
                         'imu_rate_hz': RATE})
    return controller(values)


def offline_lockstep(vehicle, law, duration: float):
    """
    Run the lockstep loop of docs/model.md 10 without DDS.

    At frame t_j: the IMU reading delivered by t_j (stamped t_j, or t_j - L with the sensor's
    latency L), the example flight software's Biquad and gain, the command held from t_j (as
    the node applies it); a frame before the first delivery holds the command at 0. Returns
    the frames' times, the gyro readings delivered at them (0 before the first) and the
    modal state at each.
    """
    from lv_aeroelastic.ros.flight_software_example import Biquad
    sim = Simulation(make_parameters(), vehicle=vehicle, always_active=False)
    filt = Biquad((law.notch[0], law.notch[1], law.notch[2]), (law.notch[3], law.notch[4])) \
        if law.notch else None
    t, gyro, states = [], [], []
    command, omega = 0.0, 0.0
    for j in range(int(duration * RATE) + 1):
        tj = j / RATE
        rows = sim.take_imu_rows(tj).get('imu_fwd')
        if rows:
            omega = rows[-1][1][1]
            command = law.gain * (filt.step(omega) if filt else omega)
        t.append(tj)
        gyro.append(omega if rows else 0.0)
        states.append(np.concatenate((sim.solver.q, sim.solver.qd)))
        sim.command(tj, {'main': command})
    return np.array(t), np.array(gyro), np.array(states)


def growth_from_peaks(t, signal, settle_s):
    """Least-squares slope of ln |peak| over the local maxima of |signal| after settle_s."""
    a = np.abs(signal)
    k = np.flatnonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:])) + 1
    k = k[t[k] >= settle_s]
    return float(np.polyfit(t[k], np.log(a[k]), 1)[0])


@pytest.mark.parametrize('notch, delay', [(False, 0), (True, 0), (True, 5)])
def test_closed_loop_matches_the_solver_in_lockstep(notch, delay):
    """
    The sampled loop's recursion is the loop the solver runs; its pole, the growth fitted.

    With ``delay`` frames of sensor latency (docs/model.md 11) the controller acts on the
    reading of frame j - m: the recursion's delay states start at 0, as the frames before the
    first delivery hold the command at 0.
    """
    mapping = hil_mapping()
    if delay:
        mapping['sensors'][0]['latency_s'] = delay / RATE
    vehicle = vehicle_from_mapping(mapping)
    law = dataclasses.replace(notch_law(notch), delay_frames=fr.delay_frames(
        vehicle.sensors[0].latency_s, RATE))
    assert law.delay_frames == delay
    d = fr.zero_order_hold(fr.plant(vehicle, 'imu_fwd'), 1.0 / RATE)
    t, gyro, states = offline_lockstep(vehicle, law, 6.0)
    # the recursion x[k+1] = A_cl x[k] from the solver's own state at frame 0 (gimbal, delay
    # line and notch at rest) gives every later reading: the model is the loop that runs, to
    # round-off
    n = len(vehicle.modes)
    a_cl = fr.closed_loop(d, law)
    x = np.zeros(a_cl.shape[0])
    x[:2 * n] = states[0]
    predicted = []
    for _ in t:
        predicted.append(d.c @ x[:d.a.shape[0]])
        x = a_cl @ x
    delivered = np.concatenate((np.zeros(delay), predicted[:len(t) - delay]))
    scale = np.abs(gyro).max()
    np.testing.assert_allclose(delivered, gyro, rtol=0, atol=1e-9 * scale)
    # and the first mode's growth rate fitted to the gyro envelope. After 2 s the second mode
    # (decaying at >= 3.3 1/s) and the notch and actuator transients (>= 4 1/s) are below
    # e^-6.6 of their start, so the envelope is the first mode's; its peaks are sampled at
    # 400 Hz (a peak found to within T / 2, an amplitude error < (w T / 2)^2 / 2 = 1.0e-4,
    # scattered) over 4 s: a fit error ~1e-4 / 4 s, tolerance 5e-3 1/s with margin
    poles = fr.mode_poles(d, law, vehicle)
    sigma = poles[0].growth_rate
    fitted = growth_from_peaks(t, gyro, 2.0)
    assert abs(fitted - sigma) < 5e-3, (fitted, sigma)
    assert (sigma > 0.3) if not notch else (sigma < -0.05)
    if delay:   # the latency's phase lag moves the poles: the delay is in the model
        undelayed = fr.mode_poles(d, dataclasses.replace(law, delay_frames=0), vehicle)
        assert max(abs(p.s - q.s) for p, q in zip(poles, undelayed)) > 0.05


def test_fsw_notch_is_the_nodes():
    from lv_aeroelastic.ros.flight_software_example import Biquad
    filt = Biquad.notch(1.8, 0.02, 0.5, RATE)
    assert (*filt.b, *filt.a) == notch_coefficients(1.8, 0.02, 0.5, RATE)


def test_bode_command_writes_csv_and_png(tmp_path):
    csv, png = tmp_path / 'bode.csv', tmp_path / 'bode.png'
    proc = run_cli('bode', '--vehicle', str(HIL), '--controller', str(FSW), '--csv', str(csv),
                   '--out', str(png))
    assert 'closed loop: stable' in proc.stdout
    assert 'gain margin' in proc.stdout and 'phase margin' in proc.stdout
    header = csv.read_text().splitlines()[0]
    assert header == ('frequency_hz,plant_magnitude_db,plant_phase_deg,loop_magnitude_db,'
                      'loop_phase_deg')
    data = np.loadtxt(csv, delimiter=',', skiprows=1)
    assert data.shape[0] > 300 and np.all(np.diff(data[:, 0]) > 0)
    assert data[:, 0].max() < RATE / 2
    assert png.stat().st_size > 10000
    plain = run_cli('bode', '--vehicle', str(HIL), '--csv', str(tmp_path / 'plant.csv'))
    assert (tmp_path / 'plant.csv').read_text().splitlines()[0] == \
        'frequency_hz,plant_magnitude_db,plant_phase_deg'
    assert 'loop' not in plain.stdout


def test_linearized_flow_moves_the_dominant_mode(tmp_path):
    out = run_cli('bode', '--vehicle', str(HIL), '--model', 'linearized', '--amplitude', '2',
                  '--csv', str(tmp_path / 'lin.csv')).stdout
    base = run_cli('bode', '--vehicle', str(HIL)).stdout
    assert out != base   # Eq. 40 stiffens the dominant mode: its peak moves up


def _write(path: Path, data) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('args, message', [
    (['--sensor', 'imu_mid'], "no sensor 'imu_mid'"),
    (['--engine', 'vernier'], "no engine 'vernier'"),
    (['--from-hz', '10', '--to-hz', '5'], 'is empty'),
    (['--from-hz', '0'], 'must be a positive frequency'),
    (['--to-hz', '-3'], 'must be a positive frequency'),
    (['--from-hz', 'nan'], 'must be a positive frequency'),
    (['--controller', 'PARAMS'], 'no section for /** or flight_software_example'),
    (['--controller', str(HIL)], 'it is a vehicle file'),
    (['--controller', 'BADKEY'], "unknown key 'gian'"),
    (['--controller', str(FSW), '--sensor', 'imu_aft'], "not the controller's sensor"),
    (['--controller', str(FSW), '--to-hz', '300'], 'Nyquist'),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, message):
    params = _write(tmp_path / 'node.yaml', {'aeroelastic_node': {'ros__parameters': {
        'rate_hz': 100.0}}})
    badkey = _write(tmp_path / 'fsw.yaml', {'flight_software_example': {'ros__parameters': {
        'gian': 0.3}}})
    args = [{'PARAMS': str(params), 'BADKEY': str(badkey)}.get(a, a) for a in args]
    csv, png = tmp_path / 'out.csv', tmp_path / 'out.png'
    proc = run_cli('bode', '--vehicle', str(HIL), *args, '--csv', str(csv), '--out', str(png),
                   check=False)
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not csv.exists() and not png.exists()


def test_a_vehicle_without_engines_is_refused(tmp_path):
    mapping = hil_mapping()
    del mapping['engines']
    path = _write(tmp_path / 'v.yaml', mapping)
    proc = run_cli('bode', '--vehicle', str(path), check=False)
    assert proc.returncode == 2 and 'has no engines' in proc.stderr


def test_closed_loop_poles_are_those_of_the_sampled_system():
    """Cross-check the pole extraction: |z| of the closed loop against the mode's sigma."""
    vehicle = vehicle_from_mapping(hil_mapping())
    law = notch_law(False)
    d = fr.zero_order_hold(fr.plant(vehicle, 'imu_fwd'), 1.0 / RATE)
    z = np.linalg.eigvals(fr.closed_loop(d, law))
    sigma = fr.mode_poles(d, law, vehicle)[0].growth_rate
    assert np.isclose(np.abs(z), math.exp(sigma / RATE), rtol=1e-12).any()


def test_the_commands_default_grid_is_the_cores():
    from lv_aeroelastic import bode
    assert bode.GRID_POINTS == fr.GRID_POINTS


def test_each_closed_loop_pole_is_named_for_its_origin():
    vehicle = vehicle_from_mapping(hil_mapping())
    law = notch_law(True)
    d = fr.zero_order_hold(fr.plant(vehicle, 'imu_fwd'), 1.0 / RATE)
    act = vehicle.engines[0].actuator
    names = [(m.name, fr.oscillator_pole(m.frequency_hz, m.damping_ratio))
             for m in vehicle.modes]
    names += [('actuator', fr.oscillator_pole(act.frequency_hz, act.damping_ratio)),
              ('notch', fr.oscillator_pole(1.8, 0.5))]
    found = fr.poles(d, law, names)
    assert sorted(p.nearest for p in found) == sorted(n for n, _ in names)
    by_name = {p.nearest: p for p in found}
    # the loop moves the actuator's pair from zeta 0.7 to a light damping near 15 Hz, and
    # leaves the modes near their frequencies (the mode poles agree with mode_poles)
    assert by_name['actuator'].damping_ratio < 0.1
    for mode, pole in zip(vehicle.modes, fr.mode_poles(d, law, vehicle)):
        assert by_name[mode.name].s == pytest.approx(pole.s, rel=1e-12)   # another eigvals call


ASCENT = config_dir() / 'vehicles' / 'ascent_example.yaml'


def _interp(tau, times, values):
    """Linear between rows, held at the ends (written here, not the schedule's own)."""
    values = [float(v) for v in values]   # PyYAML reads 6.0e5 as a string (YAML 1.1)
    if tau <= times[0]:
        return values[0]
    if tau >= times[-1]:
        return values[-1]
    k = max(i for i in range(len(times)) if times[i] <= tau)
    return values[k] + (tau - times[k]) / (times[k + 1] - times[k]) * (values[k + 1] - values[k])


@pytest.mark.parametrize('tau', [0.0, 47.5, 72.0, 139.0, 200.0])
def test_a_scheduled_vehicle_is_frozen_at_the_flight_time(tmp_path, tau):
    """The ascent vehicle's plant at flight time T is that of its values at T written out."""
    mapping = yaml.safe_load(ASCENT.read_text())
    schedule = mapping.pop('schedule')
    times = schedule['time_s']
    for mode in mapping['modes']:
        for key, column in schedule['modes'].get(mode['name'], {}).items():
            if isinstance(column, dict):
                for station, values in column.items():
                    mode[key][station] = _interp(tau, times, values)
            else:
                mode[key] = _interp(tau, times, column)
    for engine in mapping['engines']:
        for key, column in schedule['engines'].get(engine['name'], {}).items():
            engine[key] = _interp(tau, times, column)
    constant = _write(tmp_path / 'frozen.yaml', mapping)
    scheduled = run_cli('bode', '--vehicle', str(ASCENT), '--flight-time', str(tau),
                        '--csv', str(tmp_path / 'a.csv')).stdout
    run_cli('bode', '--vehicle', str(constant), '--csv', str(tmp_path / 'b.csv'))
    assert f'frozen at flight time {tau:g} s' in scheduled
    a = np.loadtxt(tmp_path / 'a.csv', delimiter=',', skiprows=1)
    b = np.loadtxt(tmp_path / 'b.csv', delimiter=',', skiprows=1)
    assert a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-9)
    first = mapping['modes'][0]['frequency_hz']
    peak = re.search(r'bending_1: peak .* at ([0-9.]+) Hz', scheduled)
    assert peak and abs(float(peak.group(1)) - first) < 0.02 * first


def test_a_scheduled_notch_is_taken_at_the_flight_time(tmp_path):
    """The controller's notch at flight time T is the notch written at its value there."""
    base = yaml.safe_load(FSW.read_text())['flight_software_example']['ros__parameters']
    rows = {'notch_schedule_time_s': [0.0, 100.0],
            'notch_schedule_frequency_hz': [1.6, 2.6], 'flight_time_offset_s': 10.0}
    sched = _write(tmp_path / 'sched.yaml', {'flight_software_example': {
        'ros__parameters': {**base, **rows}}})
    fixed = _write(tmp_path / 'fixed.yaml', {'flight_software_example': {
        'ros__parameters': {**base, 'notch_frequency_hz': 2.1}}})
    out = [run_cli('bode', '--vehicle', str(HIL), '--controller', str(path), *extra,
                   '--csv', str(tmp_path / f'{k}.csv')).stdout
           for k, (path, extra) in enumerate([(sched, ['--flight-time', '50']), (fixed, [])])]
    assert 'notch 2.1 Hz' in out[0]
    a, b = (np.loadtxt(tmp_path / f'{k}.csv', delimiter=',', skiprows=1) for k in range(2))
    assert np.array_equal(a, b)


def test_a_flight_time_that_is_not_finite_is_refused(tmp_path):
    proc = run_cli('bode', '--vehicle', str(ASCENT), '--flight-time', 'nan', '--csv',
                   str(tmp_path / 'x.csv'), check=False)
    assert proc.returncode == 2 and '--flight-time' in proc.stderr
    assert not (tmp_path / 'x.csv').exists()
