# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The pictures an engineer checks first, drawn from a run's own data (never a re-simulation).

A paper-mode run (normalized, Eq. 1) gets z with the analytic and simulated envelopes and the
force xi. A vehicle run (MODEL.md section 7) is shown in the vehicle's own terms, what a HIL or
loads engineer reads on the bench: the fairing deflection in mm with the regime shaded (and the
thresholds +-y_cr when the vehicle is known), each mode's coordinate (which mode carries the
response), each IMU's rate and acceleration (the bending contribution and the published
reading with its noise, where the run holds them), the forces at the fairing in N (flow state
F0 xi and buffet), and the gimbal angles where engines are present (MODEL.md section 10).

Long runs are decimated for drawing only (:func:`decimate`: the minimum and the maximum of each
of a few thousand buckets, so every peak stays visible); every number a caller reports comes
from the full arrays.
"""

from __future__ import annotations

import math
import re

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

BUCKETS = 4000   # per line: 8000 points, more than a 1600-pixel-wide panel can show
REGIME_COLOR = 'tab:orange'
_GIMBAL = re.compile(r'^gimbal_(.+)_rad$')


def decimate(t: np.ndarray, y: np.ndarray, buckets: int = BUCKETS):
    """
    Return (t, y) thinned for drawing: each bucket's minimum and maximum, in time order.

    Every returned point is a sample of the input (its own time and value), and the extremes of
    each bucket, hence the global ones, are kept. Inputs of at most ``2 * buckets`` samples are
    returned as they are.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    n = y.size
    if n <= 2 * buckets:
        return t, y
    size = -(-n // buckets)
    count = -(-n // size)
    padded = np.concatenate([y, np.full(count * size - n, y[-1])]).reshape(count, size)
    finite = np.isfinite(padded)
    lo = np.argmin(np.where(finite, padded, np.inf), axis=1)
    hi = np.argmax(np.where(finite, padded, -np.inf), axis=1)
    base = np.arange(count) * size
    index = np.minimum(np.sort(np.stack([base + lo, base + hi], axis=1), axis=1).ravel(), n - 1)
    return t[index], y[index]


def _shade(axis, intervals) -> None:
    for start, end in intervals:
        axis.axvspan(start, end, color=REGIME_COLOR, alpha=0.12, lw=0)
    axis.grid(alpha=0.3)


def _line(axis, t, y, **style):
    td, yd = decimate(t, y)
    return axis.plot(td, yd, **style)[0]


def plot_run(output, path: str, title: str = '', vehicle=None) -> str:
    """Write the run's PNG to ``path`` and return the path (see :func:`run_figure`)."""
    fig, _ = run_figure(output, title, vehicle)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_figure(output, title: str = '', vehicle=None):
    """
    Return (figure, {panel name: axes}) for a run: the paper's panels or the vehicle's.

    ``vehicle`` (optional, the :class:`~lv_aeroelastic.core.vehicle.Vehicle` the run was made
    with) adds what the run's files do not carry: the thresholds +-y_cr, the forces in N
    (F0 xi) and, for a bag, each IMU's bending contribution from the recorded modal
    coordinates. Without it the flow-state force is drawn in units of F0.
    """
    if 'fairing_deflection_m' in output.extra:
        return _vehicle_figure(output, title, vehicle)
    return _paper_figure(output, title)


def _paper_figure(output, title: str):
    t = output.time_s
    intervals = output.regime_intervals()
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(11, 6.5),
                                      gridspec_kw={'height_ratios': [3, 1.3]})
    for axis in (top, bottom):
        _shade(axis, intervals)
    _line(top, t, output.displacement, lw=0.7, color='tab:blue', label='displacement z')
    _line(top, t, output.amplitude, lw=1.4, color='black', label='simulated amplitude (peaks)')
    _line(top, t, -output.amplitude, lw=1.4, color='black')
    _line(top, t, output.envelope, ls='--', lw=1.4, color='tab:red',
          label='multiple-scales envelope r(t), Eq. 25')
    _line(top, t, -output.envelope, ls='--', lw=1.4, color='tab:red')
    top.set_ylabel('z (normalized)')
    top.legend(loc='upper left', fontsize=8)
    top.set_title(title + ('  (shaded: flow-alternation regime)' if intervals else ''))
    _line(bottom, t, output.force, lw=0.8, color='tab:green')
    bottom.set_ylabel('force xi')
    bottom.set_xlabel('time (s)')
    fig.tight_layout()
    return fig, {'displacement': top, 'force': bottom}


def _modes(output) -> list[str]:
    return [name[2:] for name in output.extra if name.startswith('q_')]


def _sensors(output) -> list[str]:
    # a sensor has both columns (a gimbal's rate column has no acceleration beside it)
    names = [name[:-len('_rate_rad_s')] for name in output.extra
             if name.endswith('_rate_rad_s')
             and f'{name[:-len("_rate_rad_s")]}_accel_m_s2' in output.extra]
    return names + [s for s in output.imu if s not in names]   # the vehicle's order


def _gimbals(output) -> list[str]:
    return [m.group(1) for m in map(_GIMBAL.match, output.extra) if m]


def _vehicle_figure(output, title: str, vehicle):
    sensors = _sensors(output)
    gimbals = _gimbals(output)
    names = (['fairing_deflection', 'modes']
             + [f'{s}_{kind}' for s in sensors for kind in ('rate', 'accel')]
             + ['forces'] + (['gimbal'] if gimbals else []))
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(12, 1.9 * len(names) + 1.2))
    axes = np.atleast_1d(axes)
    panels = dict(zip(names, axes))
    intervals = output.regime_intervals()
    for axis in axes:
        _shade(axis, intervals)
    t = output.time_s
    _deflection(panels['fairing_deflection'], output, vehicle)
    panels['fairing_deflection'].set_title(
        title + ('  (shaded: flow-alternation regime)' if intervals else ''))
    axis = panels['modes']
    for i, mode in enumerate(_modes(output)):
        _line(axis, t, 1e3 * output.extra[f'q_{mode}'], lw=0.7, color=f'C{i}', label=mode)
    axis.set_ylabel('q_i (mm)')
    axis.legend(loc='upper left', fontsize=7, title='modal coordinates', title_fontsize=7)
    bending = _bag_bending(output, vehicle, sensors)
    for sensor in sensors:
        _imu_panels(panels[f'{sensor}_rate'], panels[f'{sensor}_accel'], output, sensor,
                    vehicle, bending.get(sensor))
    _forces(panels['forces'], output, vehicle)
    if gimbals:
        axis = panels['gimbal']
        for i, engine in enumerate(gimbals):
            _line(axis, t, np.degrees(output.extra[f'gimbal_{engine}_rad']), lw=0.8,
                  color=f'C{i}', label=engine)
        axis.set_ylabel('gimbal (deg)')
        axis.legend(loc='upper left', fontsize=7)
    axes[-1].set_xlabel('time (s)')
    fig.tight_layout()
    return fig, panels


def _deflection(axis, output, vehicle) -> None:
    t = output.time_s
    _line(axis, t, 1e3 * output.extra['fairing_deflection_m'], lw=0.7, color='tab:blue',
          label='fairing deflection y_f')
    if vehicle is not None:
        y_cr = 1e3 * vehicle.critical_deflection_m
        for level in (y_cr, -y_cr):
            axis.axhline(level, color='tab:red', ls=':', lw=0.9)
        axis.plot([], [], color='tab:red', ls=':', lw=0.9, label='+-y_cr (flow changes)')
    axis.set_ylabel('y_f (mm)')
    axis.legend(loc='upper left', fontsize=7)


def _signal_axes(output, sensor, vehicle) -> tuple[int, int]:
    """Body axes of the gyro and accelerometer signals (REP 103), from the vehicle or the data."""
    if vehicle is not None:
        from .core.sensors import axes
        match = [s for s in vehicle.sensors if s.name == sensor]
        if match:
            return axes(match[0])
    samples = output.imu.get(sensor)
    if samples is None or not samples.time_s.size:
        return 1, 2
    return (int(np.argmax(np.sum(samples.angular_velocity ** 2, axis=0))),
            int(np.argmax(np.sum(samples.linear_acceleration ** 2, axis=0))))


def _bag_bending(output, vehicle, sensors) -> dict:
    """
    Each IMU's bending rate and acceleration from a bag's modal coordinates (MODEL.md sec. 7).

    A bag carries q_i, q_i' and the modal forces (the joints' effort) but not the bending
    contribution alone; with the vehicle, omega_s = sum phi_i'(x_s) q_i' and
    a_s = sum phi_i(x_s) q_i'' with q_i'' from the modal equation, exactly as the run had them.
    """
    if vehicle is None or output.effort is None:
        return {}
    modes = {m.name: m for m in vehicle.modes}
    names = _modes(output)
    if set(names) != set(modes):
        return {}
    q = np.column_stack([output.extra[f'q_{n}'] for n in names])
    qd = np.column_stack([output.extra[f'qdot_{n}'] for n in names])
    mass = np.array([modes[n].generalized_mass_kg for n in names])
    w = np.array([modes[n].omega for n in names])
    zeta = np.array([modes[n].damping_ratio for n in names])
    qdd = output.effort / mass - 2.0 * zeta * w * qd - w * w * q
    out = {}
    for sensor in sensors:
        if f'{sensor}_rate_rad_s' in output.extra:
            continue
        slope = np.array([modes[n].slope.get(sensor, math.nan) for n in names])
        shape = np.array([modes[n].shape.get(sensor, math.nan) for n in names])
        if np.isfinite(slope).all() and np.isfinite(shape).all():
            out[sensor] = (qd @ slope, qdd @ shape)
    return out


def _imu_panels(rate_axis, accel_axis, output, sensor, vehicle, bending) -> None:
    t = output.time_s
    gyro_axis, accel_axis_index = _signal_axes(output, sensor, vehicle)
    samples = output.imu.get(sensor)
    for axis, key, column, index, unit, name in (
            (rate_axis, 'angular_velocity', f'{sensor}_rate_rad_s', gyro_axis, 'rad/s', 'rate'),
            (accel_axis, 'linear_acceleration', f'{sensor}_accel_m_s2', accel_axis_index,
             'm/s^2', 'accel')):
        if samples is not None and samples.time_s.size:
            _line(axis, samples.time_s, getattr(samples, key)[:, index], lw=0.5,
                  color='0.55', label=f'published reading ({"xyz"[index]}, with noise)')
        if column in output.extra:
            _line(axis, t, output.extra[column], lw=0.9, color='tab:blue',
                  label='bending contribution')
        elif bending is not None:
            _line(axis, t, bending[0 if name == 'rate' else 1], lw=0.9, color='tab:blue',
                  label='bending contribution (from the recorded modes)')
        axis.set_ylabel(f'{sensor}\n{name} ({unit})')
        axis.legend(loc='upper left', fontsize=7)


def _forces(axis, output, vehicle) -> None:
    t = output.time_s
    if vehicle is not None:
        _line(axis, t, vehicle.force_n * output.force, lw=0.8, color='tab:green',
              label='flow state F0 xi')
    else:
        twin = axis.twinx()
        _line(twin, t, output.force, lw=0.8, color='tab:green', label='flow state xi')
        twin.set_ylabel('xi (units of F0)', color='tab:green')
        twin.legend(loc='upper right', fontsize=7)
    if 'buffet_force' in output.extra:
        _line(axis, t, output.extra['buffet_force'], lw=0.5, color='tab:purple',
              label='buffet b')
    axis.set_ylabel('force at the\nfairing (N)')
    if axis.get_lines():
        axis.legend(loc='upper left', fontsize=7)
