# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The pictures an engineer checks first, drawn from a run's own data (never a re-simulation).

A paper-mode run (normalized, Eq. 1) gets z with the analytic and simulated envelopes and the
force xi. A vehicle run (docs/model.md sec. 7) is shown in the vehicle's own terms, what a HIL or
loads engineer reads on the bench: the fairing deflection in mm with the regime shaded (and the
thresholds +-y_cr when the vehicle is known), each mode's coordinate (which mode carries the
response), each IMU's rate and acceleration (the bending contribution and the published
reading with its noise, where the run holds them), the forces at the fairing in N (flow state
F0 xi and buffet), the gimbal angles of the engines that moved (docs/model.md section 10), and the
flight's Mach where the caller has it. With the run's parameters the stable limit cycle of
Eq. (30) is drawn as a level, and the largest response after the regime exit is marked with
why it can exceed the regime's peak (docs/model.md section 3).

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


def plot_run(output, path: str, title: str = '', vehicle=None, params=None,
             inputs=None) -> str:
    """Write the run's PNG to ``path`` and return the path (see :func:`run_figure`)."""
    fig, _ = run_figure(output, title, vehicle, params, inputs)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def run_figure(output, title: str = '', vehicle=None, params=None, inputs=None):
    """
    Return (figure, {panel name: axes}) for a run: the paper's panels or the vehicle's.

    ``vehicle`` (optional, the :class:`~lv_aeroelastic.core.vehicle.Vehicle` the run was made
    with) adds what the run's files do not carry: the thresholds +-y_cr, the forces in N
    (F0 xi) and, for a bag, each IMU's bending contribution from the recorded modal
    coordinates. Without it the flow-state force is drawn in units of F0. ``params`` (the
    run's single-mode parameters, :func:`~lv_aeroelastic.core.vehicle.dominant_parameters`)
    adds the stable limit cycle of Eq. (30) as a level. ``inputs`` ({name: (time_s, values)}
    on the run's time base, e.g. a bag's Mach: :func:`~lv_aeroelastic.storage.runfiles.
    read_inputs`) adds the flight panel. A panel with nothing to show (an engine never
    gimballed, a quantity zero throughout) is left out.
    """
    end = output.time_s[-1] if output.time_s.size else 0.0
    inputs = {k: (np.asarray(t)[np.asarray(t) <= end], np.asarray(v)[np.asarray(t) <= end])
              for k, (t, v) in (inputs or {}).items()}   # drawn over the run's time only
    inputs = {k: v for k, v in inputs.items() if _has_signal(v[1])}
    if 'fairing_deflection_m' in output.extra:
        return _vehicle_figure(output, title, vehicle, params, inputs)
    return _paper_figure(output, title, params, inputs)


def _has_signal(y) -> bool:
    """Whether a series holds anything to draw: a finite value other than zero."""
    y = np.asarray(y, dtype=float)
    return bool(y.size and np.any(np.isfinite(y) & (y != 0.0)))


def limit_cycle(params) -> float:
    """Eq. (30)'s stable limit cycle of the run's mode (NaN where there is none)."""
    from .core import analytic
    return analytic.limit_cycle_amplitude(params.frequency_hz, params.damping_ratio,
                                          params.flow_lag_s, params.critical_deflection)


def _entered(output, y: np.ndarray) -> np.ndarray:
    """
    ``y`` with NaN before the regime is first entered: the envelope starts there.

    A bag's envelope may still read 0 at the first sample in the regime (the envelope message
    of that tick follows the flow state's); those zeros are not drawn either.
    """
    active = output.regime_active.astype(bool)
    y = np.array(y, dtype=float)
    if not active.any():
        y[:] = np.nan
        return y
    entry = int(np.argmax(active))
    started = np.flatnonzero(y[entry:] != 0.0)
    y[:entry + (int(started[0]) if started.size else y.size)] = np.nan
    return y


def _levels(axis, level: float, label: str, unit_scale: float = 1.0) -> None:
    """Draw +-level as dashed horizontal lines, labelled once."""
    if not math.isfinite(level):
        return
    for sign in (1.0, -1.0):
        axis.axhline(sign * level * unit_scale, color='tab:purple', ls='-.', lw=1.1,
                     label=label if sign > 0 else None)


def _annotate_after_exit(axis, output, values, scale: float, unit: str, r_lc: float) -> None:
    """Mark the peak in the regime and the larger one after the exit, with why."""
    from .core.report import after_exit_peak
    active = output.regime_active.astype(bool)
    after = after_exit_peak(output, values)
    if after is None:
        return
    z = np.abs(values)
    k_in = int(np.flatnonzero(active)[np.argmax(z[active])])
    t_in, peak_in = float(output.time_s[k_in]), float(z[k_in])
    t_after, peak_after, _ = after
    share = f' = {100 * peak_in / r_lc:.0f} % of the limit cycle' if math.isfinite(
        r_lc) and r_lc > 0 else ''
    arrow = {'arrowstyle': '->', 'color': '0.35', 'lw': 0.8}
    axis.plot([t_in], [scale * values[k_in]], 'o', color='tab:orange', ms=6, zorder=5)
    axis.annotate(f'peak in the regime {scale * peak_in:.3g}{unit}{share}',
                  (t_in, scale * values[k_in]), xytext=(0.36, 0.84),
                  textcoords='axes fraction', fontsize=8, arrowprops=arrow)
    if peak_after <= peak_in:
        return
    k = int(np.searchsorted(output.time_s, t_after))
    axis.plot([t_after], [scale * values[k]], 'o', color='tab:red', ms=6, zorder=5)
    buffet = ', buffet forcing it on' if _has_signal(output.extra.get('buffet_force', ())) else ''
    axis.annotate(f'largest {scale * peak_after:.3g}{unit}, {t_after - after[2]:.2g} s after '
                  'the exit: the flow force (which held the swing off\ncentre) ramps out and '
                  f'the mode swings freely about 0 with its amplitude at exit{buffet}\n'
                  "(docs/model.md section 3, Ref. 3: it can exceed the regime's peak)",
                  (t_after, scale * values[k]), xytext=(0.40, 0.04),
                  textcoords='axes fraction', fontsize=7.5, arrowprops=arrow,
                  bbox={'boxstyle': 'round', 'fc': 'white', 'ec': '0.7', 'alpha': 0.9})


def _flight_panel(axis, inputs: dict, params=None) -> None:
    """
    Mach (and any other flight input) against time; a second quantity on its own axis.

    With the run's parameters, Mach's regime edges (``mach_min``, ``mach_max``) are drawn.
    """
    names = list(inputs)
    axis.set_ylabel(names[0].replace('_', ' '))
    t, y = inputs[names[0]]
    _line(axis, t, y, lw=1.0, color='tab:gray', label=names[0])
    if names[0] == 'mach' and params is not None:
        for level in (params.mach_min, params.mach_max):
            axis.axhline(level, color=REGIME_COLOR, ls='--', lw=0.9)
        axis.plot([], [], color=REGIME_COLOR, ls='--', lw=0.9,
                  label=f'regime Mach {params.mach_min:g}-{params.mach_max:g}')
        axis.legend(loc='upper left', fontsize=7)
    for i, name in enumerate(names[1:]):
        twin = axis.twinx()
        _line(twin, *inputs[name], lw=1.0, color=f'C{i + 4}', label=name)
        twin.set_ylabel(name.replace('_', ' '), color=f'C{i + 4}')


def _paper_figure(output, title: str, params, inputs: dict):
    t = output.time_s
    intervals = output.regime_intervals()
    names = ['displacement', 'force'] + (['flight'] if inputs else [])
    ratios = {'displacement': 3, 'force': 1.3, 'flight': 1.1}
    fig, axes = plt.subplots(len(names), 1, sharex=True,
                             figsize=(11, 6.5 + (1.6 if inputs else 0)),
                             gridspec_kw={'height_ratios': [ratios[n] for n in names]})
    panels = dict(zip(names, axes))
    top, bottom = panels['displacement'], panels['force']
    for axis in axes:
        _shade(axis, intervals)
    _line(top, t, output.displacement, lw=0.7, color='tab:blue', label='displacement z')
    _line(top, t, output.amplitude, lw=1.4, color='black', label='simulated amplitude (peaks)')
    _line(top, t, -output.amplitude, lw=1.4, color='black')
    envelope = _entered(output, output.envelope)
    _line(top, t, envelope, ls='--', lw=1.4, color='tab:red',
          label='multiple-scales envelope r(t), Eq. 25')
    _line(top, t, -envelope, ls='--', lw=1.4, color='tab:red')
    r_lc = limit_cycle(params) if params is not None else math.nan
    _levels(top, r_lc, f'stable limit cycle r_lc = {r_lc:.3g}, Eq. 30')
    _annotate_after_exit(top, output, output.displacement, 1.0, '', r_lc)
    top.set_ylabel('z (normalized)')
    top.legend(loc='upper left', fontsize=8)
    top.set_title(title + ('  (shaded: flow-alternation regime)' if intervals else ''))
    _line(bottom, t, output.force, lw=0.8, color='tab:green')
    bottom.set_ylabel('force xi')
    if inputs:
        _flight_panel(panels['flight'], inputs, params)
    axes[-1].set_xlabel('time (s)')
    fig.tight_layout()
    return fig, panels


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


def _load_stations(output) -> list[str]:
    suffix = '_bending_moment_nm'
    return [name[:-len(suffix)] for name in output.extra if name.endswith(suffix)
            and f'{name[:-len(suffix)]}_shear_n' in output.extra]


def _vehicle_figure(output, title: str, vehicle, params, inputs: dict):
    sensors = _sensors(output)
    gimbals = [g for g in _gimbals(output) if _has_signal(output.extra[f'gimbal_{g}_rad'])]
    stations = [s for s in _load_stations(output)
                if _has_signal(output.extra[f'{s}_bending_moment_nm'])
                or _has_signal(output.extra[f'{s}_shear_n'])]
    bending = _bag_bending(output, vehicle, sensors)
    imu = [f'{s}_{kind}' for s in sensors for kind in ('rate', 'accel')
           if _imu_has_signal(output, s, kind, bending.get(s))]
    forces = _has_signal(output.force) or _has_signal(output.extra.get('buffet_force', ()))
    ascent = bool(_frequencies(output)) or 'dynamic_pressure_pa' in output.extra
    names = (['fairing_deflection', 'modes'] + imu + (['forces'] if forces else [])
             + (['gimbal'] if gimbals else [])
             + (['bending_moment', 'shear'] if stations else [])
             + (['ascent'] if ascent else [])
             + (['flight'] if inputs else []))
    fig, axes = plt.subplots(len(names), 1, sharex=True, figsize=(12, 1.9 * len(names) + 2.2),
                             gridspec_kw={'height_ratios': [1.8] + [1] * (len(names) - 1)})
    axes = np.atleast_1d(axes)
    panels = dict(zip(names, axes))
    intervals = output.regime_intervals()
    for axis in axes:
        _shade(axis, intervals)
    t = output.time_s
    _deflection(panels['fairing_deflection'], output, vehicle, params)
    panels['fairing_deflection'].set_title(
        title + ('  (shaded: flow-alternation regime)' if intervals else ''))
    axis = panels['modes']
    for i, mode in enumerate(_modes(output)):
        _line(axis, t, 1e3 * output.extra[f'q_{mode}'], lw=0.7, color=f'C{i}', label=mode)
    axis.set_ylabel('q_i (mm)')
    axis.legend(loc='upper left', fontsize=7, title='modal coordinates', title_fontsize=7)
    for sensor in sensors:
        _imu_panels(panels.get(f'{sensor}_rate'), panels.get(f'{sensor}_accel'), output,
                    sensor, vehicle, bending.get(sensor))
    if forces:
        _forces(panels['forces'], output, vehicle)
    if gimbals:
        axis = panels['gimbal']
        for i, engine in enumerate(gimbals):
            _line(axis, t, np.degrees(output.extra[f'gimbal_{engine}_rad']), lw=0.8,
                  color=f'C{i}', label=engine)
        axis.set_ylabel('gimbal (deg)')
        axis.legend(loc='upper left', fontsize=7)
    if stations:
        for panel, column, label in (
                ('bending_moment', '_bending_moment_nm', 'bending moment (N m)'),
                ('shear', '_shear_n', 'shear (N)')):
            axis = panels[panel]
            for i, station in enumerate(stations):
                _line(axis, t, output.extra[station + column], lw=0.8, color=f'C{i}',
                      label=station)
            axis.set_ylabel(label)
            axis.legend(loc='upper left', fontsize=7, title='load stations', title_fontsize=7)
    if ascent:
        _ascent_panel(panels['ascent'], output)
    if inputs:
        _flight_panel(panels['flight'], inputs, params)
    axes[-1].set_xlabel('time (s)')
    fig.tight_layout()
    return fig, panels


def _frequencies(output) -> list[str]:
    """Return the modes whose frequency in force the run has (a scheduled vehicle's)."""
    return [m for m in _modes(output) if f'frequency_{m}_hz' in output.extra]


def _ascent_panel(axis, output) -> None:
    """Draw the frequencies in force (docs/model.md 11) and, on its own axis, qbar."""
    t = output.time_s
    for i, mode in enumerate(_frequencies(output)):
        _line(axis, t, output.extra[f'frequency_{mode}_hz'], lw=1.0, color=f'C{i}',
              label=mode)
    axis.set_ylabel('frequency (Hz)')
    if _frequencies(output):
        axis.legend(loc='upper left', fontsize=7, title='modes in force', title_fontsize=7)
    qbar = output.extra.get('dynamic_pressure_pa')
    if qbar is not None:
        twin = axis.twinx() if _frequencies(output) else axis
        _line(twin, t, np.asarray(qbar) / 1e3, lw=1.0, color='black', label='qbar')
        twin.set_ylabel('qbar (kPa)')


def _deflection(axis, output, vehicle, params) -> None:
    t = output.time_s
    y = output.extra['fairing_deflection_m']
    _line(axis, t, 1e3 * y, lw=0.7, color='tab:blue', label='fairing deflection y_f')
    if vehicle is not None:
        y_cr = 1e3 * vehicle.critical_deflection_m
        for level in (y_cr, -y_cr):
            axis.axhline(level, color='tab:red', ls=':', lw=0.9)
        axis.plot([], [], color='tab:red', ls=':', lw=0.9, label='+-y_cr (flow changes)')
        if params is not None:
            # the dominant mode's normalized z is y_f / y_s (docs/model.md section 7)
            scale = 1e3 * vehicle.static_deflection_m
            r_lc = limit_cycle(params)
            _levels(axis, r_lc, f'limit cycle {scale * r_lc:.3g} mm (Eq. 30, dominant mode)',
                    scale)
            _annotate_after_exit(axis, output, y / vehicle.static_deflection_m, scale,
                                 ' mm', r_lc)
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
    Each IMU's bending rate and acceleration from a bag's modal coordinates (docs/model.md sec. 7).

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


def _imu_has_signal(output, sensor, kind, bending) -> bool:
    """Whether an IMU's rate or acceleration panel would show anything."""
    column = output.extra.get(f'{sensor}_{"rate_rad_s" if kind == "rate" else "accel_m_s2"}')
    samples = output.imu.get(sensor)
    reading = None if samples is None else (
        samples.angular_velocity if kind == 'rate' else samples.linear_acceleration)
    derived = None if bending is None else bending[0 if kind == 'rate' else 1]
    return any(v is not None and _has_signal(v) for v in (column, reading, derived))


def _imu_panels(rate_axis, accel_axis, output, sensor, vehicle, bending) -> None:
    t = output.time_s
    gyro_axis, accel_axis_index = _signal_axes(output, sensor, vehicle)
    samples = output.imu.get(sensor)
    for axis, key, column, index, unit, name in (
            (rate_axis, 'angular_velocity', f'{sensor}_rate_rad_s', gyro_axis, 'rad/s', 'rate'),
            (accel_axis, 'linear_acceleration', f'{sensor}_accel_m_s2', accel_axis_index,
             'm/s^2', 'accel')):
        if axis is None:
            continue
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
