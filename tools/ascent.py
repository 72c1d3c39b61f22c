# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make ascent``: the whole first-stage ascent in lockstep, with the notch fixed and scheduled.

``aeroelastic_node`` flies ``config/vehicles/ascent_example.yaml`` through
``config/flights/ascent.csv`` (lift-off to 140 s: modes stiffening, thrust with a bucket, qbar
through max-q, an IMU with range, resolution and a 20 ms latency; docs/model.md 11) in lockstep
with ``flight_software_example`` twice: its notch fixed at the max-q frequency, and scheduled
over flight time. Both runs are recorded; ``out/ascent.png`` shows the mode frequencies against
the notch's, qbar, the gyro, the gimbal angle and the notched mode's growth rate per window,
recorded and predicted; what happened in each run is printed.

The controller is designed, not tuned to an outcome, by two rules a designer applies at max-q
(the frozen plant of :func:`lv_aeroelastic.core.schedule.frozen` there, the sampled loop of
:mod:`lv_aeroelastic.core.frequency_response` with the sensor's latency as frames of delay):

* the notch goes on the mode the bare rate loop destabilizes first as its gain rises (the one
  whose phase the loop cannot be trusted with, to be gain-stabilized);
* the gain is half the largest gain for which the notched loop is stable at max-q (a 6 dB
  gain margin).

The scheduled notch follows that mode's frequency at the schedule's rows. Whatever the runs
then do is the physics' answer; the growth rates recorded in each window are printed beside
those the frozen-time loop predicts there.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'tools'))
sys.path.insert(0, str(ROOT))
from hil import lockstep_timing, ros_env, run_lockstep  # noqa: E402, I100 (tools/hil.py)

VEHICLE = ROOT / 'config' / 'vehicles' / 'ascent_example.yaml'
FLIGHT = ROOT / 'config' / 'flights' / 'ascent.csv'
SENSOR = 'imu'
FRAME_HZ = 400.0             # the IMU's rate: one reading per frame
NOTCH = {'depth': 0.02, 'width': 0.5}
WINDOW_S = 10.0              # the windows the growth rate is fitted over


@dataclasses.dataclass(frozen=True)
class Design:
    """The controller the two rules give (see the module docstring)."""

    max_q_time_s: float
    max_q_pa: float
    mode: int                 # the notched mode's index
    bare_gain_limit: float    # the bare loop's largest stable gain at max-q
    notched_gain_limit: float
    gain: float
    notch_hz: float           # the notched mode's frequency at max-q
    schedule: tuple           # (flight times, notch frequencies): the scheduled notch
    delay_frames: int


def frozen_loop(vehicle, tau: float, gain: float, notch_hz: float | None, delay: int):
    """Return (sampled plant, controller) of the loop at flight time tau."""
    from lv_aeroelastic.core import frequency_response as fr
    from lv_aeroelastic.core.flight_software import notch_coefficients
    from lv_aeroelastic.core.schedule import frozen
    plant = fr.zero_order_hold(fr.plant(frozen(vehicle, tau), SENSOR), 1.0 / FRAME_HZ)
    notch = None if notch_hz is None else notch_coefficients(
        notch_hz, NOTCH['depth'], NOTCH['width'], FRAME_HZ)
    return plant, fr.Controller(gain, FRAME_HZ, notch, delay)


def stable(vehicle, tau: float, gain: float, notch_hz: float | None, delay: int) -> bool:
    """Whether every closed-loop pole lies inside the unit circle."""
    from lv_aeroelastic.core import frequency_response as fr
    plant, law = frozen_loop(vehicle, tau, gain, notch_hz, delay)
    return bool(np.abs(np.linalg.eigvals(fr.closed_loop(plant, law))).max() < 1.0)


def gain_limit(vehicle, tau: float, notch_hz: float | None, delay: int) -> float:
    """Return the largest stable gain at tau (bisection between 0 and 10 rad/(rad/s))."""
    low, high = 0.0, 10.0
    if stable(vehicle, tau, high, notch_hz, delay):
        return high
    for _ in range(50):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(vehicle, tau, mid, notch_hz, delay) else (low, mid)
    return low


def mode_growth(vehicle, tau: float, gain: float, notch_hz: float | None, delay: int
                ) -> list[float]:
    """Each mode's closed-loop growth rate (1/s) in the frozen loop at tau."""
    from lv_aeroelastic.core import frequency_response as fr
    from lv_aeroelastic.core.schedule import frozen
    plant, law = frozen_loop(vehicle, tau, gain, notch_hz, delay)
    return [p.growth_rate for p in fr.mode_poles(plant, law, frozen(vehicle, tau))]


def design(vehicle, flight) -> Design:
    """Apply the two rules at the flight's max-q."""
    from lv_aeroelastic.core import frequency_response as fr
    from lv_aeroelastic.core.schedule import frozen
    qbar = flight.dynamic_pressure
    k = int(np.argmax(qbar))
    tau = float(flight.time_s[k])
    sensor = next(s for s in vehicle.sensors if s.name == SENSOR)
    delay = fr.delay_frames(sensor.latency_s, FRAME_HZ)
    bare = gain_limit(vehicle, tau, None, delay)
    # the mode on the unit circle at the bare loop's limit: the first to go unstable
    growth = mode_growth(vehicle, tau, bare * 1.001, None, delay)
    mode = int(np.argmax(growth))
    f_q = frozen(vehicle, tau).modes[mode].frequency_hz
    notched = gain_limit(vehicle, tau, f_q, delay)
    rows = vehicle.schedule.time_s
    freqs = tuple(float(frozen(vehicle, float(r)).modes[mode].frequency_hz) for r in rows)
    return Design(tau, float(qbar[k]), mode, bare, notched, 0.5 * notched, float(f_q),
                  (tuple(float(r) for r in rows), freqs), delay)


def node_args(bag: Path, duration: float) -> list[str]:
    """Return the lockstep node's parameters."""
    return ['-p', f'vehicle:={VEHICLE}', '-p', f'flight:={FLIGHT}', '-p', 'lockstep:=true',
            '-p', f'lockstep_rate_hz:={FRAME_HZ}', '-p', f'rate_hz:={FRAME_HZ}',
            '-p', f'duration_s:={duration}', '-p', f'record_path:={bag}']


def fsw_args(d: Design, vehicle, scheduled: bool) -> list[str]:
    """Return the example flight software's parameters: the design, fixed or scheduled."""
    sensor = next(s for s in vehicle.sensors if s.name == SENSOR)
    args = ['-p', f'imu:={SENSOR}', '-p', 'engine:=main', '-p', f'gain:={d.gain!r}',
            '-p', f'imu_rate_hz:={FRAME_HZ}', '-p', f'imu_latency_s:={sensor.latency_s!r}',
            '-p', 'notch:=true', '-p', f'notch_frequency_hz:={d.notch_hz!r}',
            '-p', f'notch_depth:={NOTCH["depth"]}', '-p', f'notch_width:={NOTCH["width"]}']
    if scheduled:
        times, freqs = d.schedule
        args += ['-p', f'notch_schedule_time_s:=[{",".join(map(repr, times))}]',
                 '-p', f'notch_schedule_frequency_hz:=[{",".join(map(repr, freqs))}]']
    return args


def notch_at(d: Design, scheduled: bool, tau) -> np.ndarray:
    """Return the notch frequency at flight times tau (linear between rows, held at ends)."""
    tau = np.asarray(tau, dtype=float)
    return np.interp(tau, *d.schedule) if scheduled else np.full(tau.shape, d.notch_hz)


def mode_amplitude(run, vehicle, index: int) -> np.ndarray:
    """sqrt(q^2 + (q' / w)^2) of one mode with its frequency in force (m)."""
    name = vehicle.modes[index].name
    w = 2.0 * math.pi * run.extra[f'frequency_{name}_hz']
    return np.hypot(run.extra[f'q_{name}'], run.extra[f'qdot_{name}'] / w)


def window_growth(t: np.ndarray, amplitude: np.ndarray, window_s: float = WINDOW_S):
    """Return (window centres, least-squares slope of ln amplitude in each) (1/s)."""
    edges = np.arange(0.0, t[-1] + 1e-9, window_s)
    centres, rates = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        keep = (t >= lo) & (t < hi) & (amplitude > 0.0)
        if keep.sum() > 10:
            centres.append(0.5 * (lo + hi))
            rates.append(float(np.polyfit(t[keep], np.log(amplitude[keep]), 1)[0]))
    return np.array(centres), np.array(rates)


def summary(label: str, run, vehicle, d: Design, scheduled: bool) -> tuple[list[str], dict]:
    """Return the lines printed for one run and its numbers (windows, rates, saturation)."""
    rates, predicted = [], []
    for index in range(len(vehicle.modes)):
        centres, recorded = window_growth(run.time_s, mode_amplitude(run, vehicle, index))
        rates.append(recorded)
    predicted = np.array([mode_growth(vehicle, c, d.gain, float(notch_at(d, scheduled, c)),
                                      d.delay_frames) for c in centres]).T
    names = [m.name for m in vehicle.modes]
    lines = [f'[ascent] {label}: growth rate of each mode per {WINDOW_S:g} s window, '
             'recorded (frozen-time loop):',
             '[ascent]   flight time  ' + '  '.join(f'{n:>19s}' for n in names)]
    for k, c in enumerate(centres):
        cells = '  '.join(f'{rates[i][k]:+7.3f} ({predicted[i][k]:+7.3f})    '
                          for i in range(len(names)))
        lines.append(f'[ascent]   {c - WINDOW_S / 2:4.0f}-{c + WINDOW_S / 2:3.0f} s   {cells}')
    act = vehicle.engines[0].actuator
    limit = np.abs(run.extra['gimbal_main_rate_rad_s']) >= math.radians(
        act.rate_limit_deg_s) * (1 - 1e-9)
    sensor = next(s for s in vehicle.sensors if s.name == SENSOR)
    gyro = run.imu[SENSOR]
    clamped = np.abs(gyro.angular_velocity[:, 1]) >= sensor.gyro_range_rad_s
    gimbal = np.degrees(np.abs(run.extra['gimbal_main_rad']))
    lines.append(f'[ascent]   gimbal: largest {gimbal.max():.3f} deg at '
                 f'{run.time_s[np.argmax(gimbal)]:.1f} s; ' + _stretch(
                     run.time_s, limit, f'at its rate limit ({act.rate_limit_deg_s:g} deg/s)'))
    largest = np.abs(gyro.angular_velocity[:, 1]).max()
    lines.append(f'[ascent]   {SENSOR} gyro: largest {largest:.4f} rad/s; ' + _stretch(
        gyro.time_s, clamped, f'at its range (+-{sensor.gyro_range_rad_s:g} rad/s)'))
    return lines, {'centres': centres, 'rates': np.array(rates), 'predicted': predicted,
                   'rate_limited_s': limit.sum() / FRAME_HZ,
                   'gyro_clamped_s': clamped.sum() / sensor.rate_hz}


def _stretch(t: np.ndarray, flag: np.ndarray, what: str) -> str:
    """Say when ``flag`` first holds and for how long in all (samples on the grid of t)."""
    if not flag.any():
        return f'never {what}'
    rate = (t.size - 1) / (t[-1] - t[0]) if t.size > 1 else 1.0
    return f'{what} from {t[np.argmax(flag)]:.1f} s, {flag.sum() / rate:.1f} s in all'


def figure(runs: dict, vehicle, d: Design, flight):
    """Return the picture: frequencies, qbar, gyro, gimbal, the notched mode's amplitude."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(6, 1, figsize=(11, 16), sharex=True)
    freq, qbar, gyro, gimbal, amplitude, growth = axes
    first = next(iter(runs.values()))[0]
    notched = vehicle.modes[d.mode].name
    for mode in vehicle.modes:
        freq.plot(first.time_s, first.extra[f'frequency_{mode.name}_hz'], lw=1.2,
                  label=mode.name)
    colours = {'fixed notch': 'tab:red', 'scheduled notch': 'tab:green'}
    for label, (run, scheduled, numbers) in runs.items():
        c = colours[label]
        freq.plot(run.time_s, notch_at(d, scheduled, run.time_s), ls='--', color=c,
                  label=f'notch, {label}')
        gyro.plot(run.imu[SENSOR].time_s, run.imu[SENSOR].angular_velocity[:, 1], lw=0.5,
                  color=c, label=label, alpha=0.8)
        gimbal.plot(run.time_s, np.degrees(run.extra['gimbal_main_rad']), lw=0.5, color=c,
                    label=label, alpha=0.8)
        amplitude.semilogy(run.time_s, mode_amplitude(run, vehicle, d.mode) * 1e3, lw=0.8,
                           color=c, label=label)
        growth.plot(numbers['centres'], numbers['rates'][d.mode], 'o', color=c,
                    label=f'{label}: recorded')
        growth.plot(numbers['centres'], numbers['predicted'][d.mode], '-', color=c, lw=1,
                    label=f'{label}: frozen-time loop')
    qbar.plot(flight.time_s, flight.dynamic_pressure / 1e3, color='black', label='qbar')
    qbar.axvline(d.max_q_time_s, color='0.5', ls=':', label='max-q')
    growth.axhline(0.0, color='0.5', lw=0.8)
    freq.set_ylabel('frequency (Hz)')
    qbar.set_ylabel('qbar (kPa)')
    gyro.set_ylabel(f'{SENSOR} gyro (rad/s)')
    gimbal.set_ylabel('gimbal main (deg)')
    amplitude.set_ylabel(f"{notched} hypot(q, q'/w) (mm)")
    growth.set_ylabel(f'{notched} growth per {WINDOW_S:g} s (1/s)')
    growth.set_xlabel('flight time (s)')
    for ax in axes:
        ax.grid(alpha=0.3, which='both')
        ax.legend(loc='upper left', fontsize=8)
    freq.set_title(f'{VEHICLE.name}: gain {d.gain:.3f} rad/(rad/s), notch on {notched}, '
                   f'{d.delay_frames} frames of latency')
    fig.tight_layout()
    return fig


def main() -> int:
    """Design, run both loops, print what happened, draw them."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out')
    parser.add_argument('--duration', type=float, default=140.0, help='simulated seconds')
    args = parser.parse_args()
    from lv_aeroelastic.storage.bags import unique_bag_path
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.flights import read_flight
    from lv_aeroelastic.storage.runfiles import read_run
    vehicle, flight = load_vehicle(VEHICLE), read_flight(FLIGHT)
    d = design(vehicle, flight)
    mode = vehicle.modes[d.mode]
    print(f'[ascent] max-q {d.max_q_pa / 1e3:.1f} kPa at {d.max_q_time_s:g} s; the bare rate '
          f'loop is stable there up to gain {d.bare_gain_limit:.4f}, where {mode.name} goes '
          f'first: the notch goes on it ({d.notch_hz:.3f} Hz at max-q); notched, stable up to '
          f'{d.notched_gain_limit:.4f}: gain {d.gain:.4f} rad/(rad/s) (6 dB); '
          f'{d.delay_frames} frames of sensor latency', flush=True)
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = ros_env()
    runs = {}
    for label, scheduled in (('fixed notch', False), ('scheduled notch', True)):
        bag = unique_bag_path(out / f'ascent_{"scheduled" if scheduled else "fixed"}_bag')
        print(f'[ascent] {label}: lockstep at {FRAME_HZ:g} Hz for {args.duration:g} s, '
              f'recording to {bag}', flush=True)
        start = time.monotonic()
        text, _ = run_lockstep(bag, node_args(bag, args.duration),
                               fsw_args(d, vehicle, scheduled), env, timeout=1800.0)
        wall = time.monotonic() - start
        run = read_run(bag)
        lines, numbers = summary(label, run, vehicle, d, scheduled)
        runs[label] = (run, scheduled, numbers)
        print('\n'.join(lines), flush=True)
        timing = lockstep_timing(text)
        if timing is not None:
            simulated, since_first, factor = timing
            print(f'[ascent]   {simulated:g} s simulated in {since_first:.1f} s wall from frame '
                  f'0: {factor:.3g} times real time; {wall:.1f} s in all', flush=True)
    png = out / 'ascent.png'
    import matplotlib.pyplot as plt
    fig = figure(runs, vehicle, d, flight)
    fig.savefig(png, dpi=100)
    plt.close(fig)
    print(f'[ascent] {png}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
