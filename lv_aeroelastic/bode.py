# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``lv_aeroelastic bode``: the gimbal-to-gyro plant and the flight software's loop, in frequency.

The plant (:func:`~lv_aeroelastic.core.frequency_response.plant`) is evaluated on a log grid
refined at every mode's peak; with ``--controller`` (the example flight software's params
file) the loop L = -K N(z) G_zoh(z) as the lockstep bench runs it, its margins and the closed
loop's poles (eigenvalues of the exactly discretized plant joined with the discrete filter)
are printed, and the picture holds a Bode and a Nichols chart. Everything is checked before
anything is written.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from pathlib import Path

from .errors import ParameterError

GRID_POINTS = 600   # core.frequency_response.GRID_POINTS (numpy is not imported for --help)


def _pick(vehicle, kind: str, given: str | None, wanted: str | None):
    """Return the index of the sensor or engine named (given wins over the controller's)."""
    items = vehicle.sensors if kind == 'sensor' else vehicle.engines
    names = [item.name for item in items]
    if not names:
        raise ParameterError(f'vehicle {vehicle.source} has no {kind}s: bode needs one '
                             f'{kind} (the {"gyro" if kind == "sensor" else "gimbal"})')
    if given is not None and wanted is not None and given != wanted:
        raise ParameterError(f"--{kind} {given} is not the controller's {kind} {wanted}")
    name = given or wanted or names[0]
    if name not in names:
        raise ParameterError(f'vehicle {vehicle.source} has no {kind} {name!r}; '
                             f'{kind}s: {", ".join(names)}')
    return names.index(name)


def load_controller(path: str, flight_time_s: float):
    """
    Read the example flight software's params file: (checked values, Controller).

    A notch scheduled over flight time is taken at ``flight_time_s`` (its own
    flight_time_offset_s is the run's; here the flight time is given directly).
    """
    from .core.flight_software import controller, fsw_values, NODE_NAME, NotchSchedule
    from .storage.config import load_params_file
    values = fsw_values(load_params_file(path, NODE_NAME), f'controller {path}')
    schedule = NotchSchedule.from_values(values)
    if schedule is not None:
        values = dict(values, notch_frequency_hz=schedule.frequency_hz(
            flight_time_s - schedule.offset_s))
    return values, controller(values)


def modal_constants(vehicle, amplitude: float | None):
    """
    (omega, zeta) of the modes with the flow linearized at ``amplitude`` (Eqs. 39-40).

    None: the structure's own (the flow left out). 0: at the limit cycle of Eq. (30), as
    the solver's linearized model takes it (an error where there is none).
    """
    if amplitude is None:
        return None, None
    from .core import analytic
    from .core.segment import ModalSystem
    dom = vehicle.modes[vehicle.dominant_mode]
    r = amplitude or analytic.limit_cycle_amplitude(dom.frequency_hz, dom.damping_ratio,
                                                    vehicle.flow_lag_s,
                                                    vehicle.critical_deflection)
    if not r > 0.0 or math.isnan(r):
        raise ParameterError('linearized model: no limit cycle (z_cr > f dt / zeta); give '
                             '--amplitude')
    system = ModalSystem(vehicle, 1.0, float(r))
    return system.lin_omega, system.lin_zeta


def analyse(vehicle, sensor: int, engine: int, control, low_hz: float | None,
            high_hz: float | None, points: int, omega=None, zeta=None,
            notch: tuple[float, float] | None = None) -> dict:
    """Return the grid, plant, loop, margins and closed-loop poles as one mapping."""
    import numpy as np
    from .core import frequency_response as fr
    eng = vehicle.engines[engine]
    plant = fr.plant(vehicle, vehicle.sensors[sensor].name, engine, omega, zeta)
    w = [m.omega for m in vehicle.modes] if omega is None else list(omega)
    z = [m.damping_ratio for m in vehicle.modes] if zeta is None else list(zeta)
    peaks = [(wi / (2.0 * math.pi), zi) for wi, zi in zip(w, z)]
    f_max = max([f for f, _ in peaks] + [eng.actuator.frequency_hz])
    low = low_hz if low_hz is not None else min(f for f, _ in peaks) / 10.0
    high = high_hz if high_hz is not None else 3.0 * f_max
    if control is not None:
        nyquist = control.rate_hz / 2.0
        if high_hz is None:
            high = min(high, nyquist * 0.999)
        elif high_hz >= nyquist:
            raise ParameterError(f"--to-hz {high_hz:g} is not below the controller's Nyquist "
                                 f'frequency {nyquist:g} Hz')
        if low_hz is None:
            low = min(low, high / 10.0)
    grid = fr.frequency_grid(low, high, peaks, points)
    out = {'frequency_hz': grid, 'plant': fr.response(plant, grid)}
    if control is not None:
        discrete = fr.zero_order_hold(plant, 1.0 / control.rate_hz)
        loop = fr.loop_response(discrete, control, grid)
        names = [(m.name, fr.oscillator_pole(f, z)) for m, (f, z) in zip(vehicle.modes, peaks)]
        names.append((f'actuator {eng.name}', fr.oscillator_pole(
            eng.actuator.frequency_hz, eng.actuator.damping_ratio)))
        if control.notch is not None and notch is not None:
            names.append(('notch poles', fr.oscillator_pole(*notch)))
        out.update(loop=loop, margins=fr.margins(grid, loop), discrete=discrete,
                   delay_frames=control.delay_frames,
                   poles=fr.poles(discrete, control, names),
                   unstable=int(np.sum(np.abs(np.linalg.eigvals(
                       fr.closed_loop(discrete, control))) > 1.0)))
    return out


def db(x):
    """20 log10 |x|."""
    import numpy as np
    return 20.0 * np.log10(np.abs(x))


def phase_deg(x):
    """Unwrapped phase (deg), the first point within (-180, 180]."""
    import numpy as np
    return np.degrees(np.unwrap(np.angle(x)))


def write_csv(result: dict, path: Path) -> None:
    """frequency_hz, plant_magnitude_db, plant_phase_deg[, loop_magnitude_db, loop_phase_deg]."""
    header = ['frequency_hz', 'plant_magnitude_db', 'plant_phase_deg']
    cols = [result['frequency_hz'], db(result['plant']), phase_deg(result['plant'])]
    if 'loop' in result:
        header += ['loop_magnitude_db', 'loop_phase_deg']
        cols += [db(result['loop']), phase_deg(result['loop'])]
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'w', newline='', encoding='utf-8') as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for row in zip(*cols):
            writer.writerow([f'{v:.10g}' for v in row])
    tmp.replace(path)


def report(result: dict, vehicle, sensor: int, engine: int, values: dict | None) -> str:
    """Return the text printed on stdout: what was analysed, margins, closed-loop poles."""
    import numpy as np
    sensor_name, eng = vehicle.sensors[sensor].name, vehicle.engines[engine]
    lines = [f'plant: gimbal {eng.name} command (rad) -> {sensor_name} gyro (rad/s); '
             f'{len(vehicle.modes)} modes, actuator {eng.actuator.frequency_hz:g} Hz '
             f'(zeta {eng.actuator.damping_ratio:g}), tail-wags-dog zero '
             f'{eng.zero_frequency_hz:.3g} Hz; {result["frequency_hz"].size} frequencies']
    for mode in vehicle.modes:
        f = result['frequency_hz']
        near = np.abs(f - mode.frequency_hz) <= 3 * mode.damping_ratio * mode.frequency_hz
        if near.any():
            k = np.flatnonzero(near)[np.argmax(np.abs(result['plant'][near]))]
            lines.append(f'  {mode.name}: peak {db(result["plant"][k]):.1f} dB at '
                         f'{f[k]:.4g} Hz')
    if 'loop' not in result:
        return '\n'.join(lines)
    notch = (f'notch {values["notch_frequency_hz"]:g} Hz (depth {values["notch_depth"]:g}, '
             f'width {values["notch_width"]:g})') if values['notch'] else 'no notch'
    lines.append(f'loop: L = -K N(z) G_zoh(z), K = {values["gain"]:g} rad/(rad/s), {notch}, '
                 f'at {values["imu_rate_hz"]:g} Hz ({_delay_text(result["delay_frames"])}, '
                 'held one frame); closed loop 1 + L = 0')
    gain_x, phase_x = result['margins']
    for c in gain_x:
        lines.append(f'  gain crossover {c.frequency_hz:.4g} Hz: phase margin {c.margin:+.1f} deg')
    for c in phase_x:
        lines.append(f'  phase crossover {c.frequency_hz:.4g} Hz: gain margin {c.margin:+.2f} dB')
    if not gain_x:
        lines.append('  no gain crossover: |L| < 1 (or > 1) on the whole grid')
    state = 'UNSTABLE' if result['unstable'] else 'stable'
    lines.append(f'closed loop: {state} ({result["unstable"]} poles outside the unit circle); '
                 'oscillatory poles s = ln(z) / T:')
    for p in result['poles']:
        if p.frequency_hz <= 0.0:
            continue
        lines.append(f'  {p.frequency_hz:8.4f} Hz  damping {p.damping_ratio:+.4f}  '
                     f'growth {p.growth_rate:+.4f} 1/s  (from {p.nearest})')
    return '\n'.join(lines)


def _delay_text(frames: int) -> str:
    if frames == 0:
        return 'each frame answers its own reading'
    return f"each frame answers the reading of {frames} frames before (the sensor's latency)"


def cmd_bode(args) -> int:
    """Check every input, then compute, print, and write the CSV and the picture."""
    from .storage.config import load_vehicle
    from .storage.outputs import check_outputs
    for option, value in (('--from-hz', args.from_hz), ('--to-hz', args.to_hz)):
        if value is not None and not (math.isfinite(value) and value > 0.0):
            raise ParameterError(f'{option} must be a positive frequency, got {value:g}')
    if args.from_hz is not None and args.to_hz is not None and args.to_hz <= args.from_hz:
        raise ParameterError(f'frequency range {args.from_hz:g} .. {args.to_hz:g} Hz is empty')
    if not 10 <= args.points <= 100000:
        raise ParameterError(f'--points must be within 10 .. 100000, got {args.points}')
    if args.flight_time is not None and not math.isfinite(args.flight_time):
        raise ParameterError(f'--flight-time must be a finite time (s), got {args.flight_time}')
    flight_time = args.flight_time or 0.0
    vehicle = load_vehicle(args.vehicle)
    scheduled = vehicle.schedule is not None
    if scheduled:
        from .core.schedule import frozen
        vehicle = frozen(vehicle, flight_time)
    values, control = load_controller(args.controller, flight_time) if args.controller else \
        (None, None)
    if values is not None and not values['engine']:
        raise ParameterError(f"controller {args.controller}: engine is '' (it commands no "
                             'engine): no loop to analyse')
    sensor = _pick(vehicle, 'sensor', args.sensor, values and values['imu'])
    engine = _pick(vehicle, 'engine', args.engine, values and values['engine'])
    if values is not None:
        plane = vehicle.sensors[sensor].plane
        axis = 'y' if plane == 'pitch' else 'z'
        if values['axis'] != axis:
            raise ParameterError(f'controller {args.controller}: axis {values["axis"]} is not '
                                 f'the {plane}-plane gyro axis {axis} of sensor '
                                 f'{vehicle.sensors[sensor].name}')
    if control is not None:
        from .core import frequency_response as fr
        # the sensor's latency: frame j acts on the reading of frame j - m (docs/model.md 11)
        latency = vehicle.sensors[sensor].latency_s
        control = dataclasses.replace(control, delay_frames=fr.delay_frames(latency,
                                                                            control.rate_hz))
    if not (math.isfinite(args.amplitude) and args.amplitude >= 0.0):
        raise ParameterError(f'--amplitude must be >= 0, got {args.amplitude:g}')
    omega, zeta = modal_constants(vehicle, args.amplitude if args.model == 'linearized'
                                  else None)
    check_outputs({'--csv': args.csv, '--out': args.out},
                  [args.vehicle, args.controller])
    result = analyse(vehicle, sensor, engine, control, args.from_hz, args.to_hz, args.points,
                     omega, zeta, values and (values['notch_frequency_hz'],
                                              values['notch_width']))
    if scheduled or args.flight_time is not None or (values and values['notch_schedule_time_s']):
        print(f"frozen at flight time {flight_time:g} s (the schedules' values there)")
    print(report(result, vehicle, sensor, engine, values))
    if args.csv:
        write_csv(result, Path(args.csv))
        print(f'csv: {args.csv}')
    if args.out:
        plot(result, vehicle, Path(args.out),
             title=f'{Path(args.vehicle).name}: {vehicle.engines[engine].name} -> '
                   f'{vehicle.sensors[sensor].name}')
        print(f'plot: {args.out}')
    return 0


def add_parser(sub) -> None:
    """Add ``bode`` to the command line's subparsers (argparse only)."""
    p = sub.add_parser('bode', help='the gimbal-to-gyro plant (and loop) in frequency')
    p.add_argument('--vehicle', required=True, help='vehicle file with a sensor and an engine')
    p.add_argument('--sensor', help="the gyro's sensor (default: the controller's, else the "
                   'first)')
    p.add_argument('--engine', help="the gimbal's engine (default: the controller's, else the "
                   'first)')
    p.add_argument('--controller', help="the example flight software's params file "
                   '(gain, notch, rate): adds the loop, margins and closed-loop poles')
    p.add_argument('--csv', help='write the response as CSV')
    p.add_argument('--out', help='write a Bode (and Nichols) chart as PNG')
    p.add_argument('--from-hz', type=float, help='lowest frequency (default: lowest mode / 10)')
    p.add_argument('--to-hz', type=float, help='highest frequency (default: 3 x the highest '
                   "mode or actuator, below the controller's Nyquist frequency)")
    p.add_argument('--points', type=int, default=GRID_POINTS,
                   help='points of the log grid, before those refined at each mode')
    p.add_argument('--model', choices=('structure', 'linearized'), default='structure',
                   help='structure: the flow state left out; linearized: as the damping and '
                        'stiffness of Eqs. 39-40 at --amplitude on the dominant mode')
    p.add_argument('--flight-time', type=float,
                   help="flight time (s) of a scheduled vehicle's frozen plant and of the "
                        "controller's scheduled notch (default 0)")
    p.add_argument('--amplitude', type=float, default=0.0,
                   help='amplitude r of Eqs. 39-40 (0: the limit cycle, Eq. 30)')
    p.set_defaults(func=cmd_bode)


def plot(result: dict, vehicle, path: Path, title: str) -> None:
    """Bode chart of the plant (and loop); with a loop, its Nichols chart beside it."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    loop = 'loop' in result
    fig = plt.figure(figsize=(13 if loop else 8, 7))
    grid = fig.add_gridspec(2, 2 if loop else 1, width_ratios=[3, 2] if loop else [1])
    mag, ph = fig.add_subplot(grid[0, 0]), None
    ph = fig.add_subplot(grid[1, 0], sharex=mag)
    f = result['frequency_hz']
    curves = [('plant G(s)', result['plant'])]
    if loop:
        curves.append(('loop L(z)', result['loop']))
    for label, h in curves:
        mag.semilogx(f, db(h), lw=1.0, label=label)
        ph.semilogx(f, phase_deg(h), lw=1.0, label=label)
    for mode in vehicle.modes:
        for ax in (mag, ph):
            ax.axvline(mode.frequency_hz, color='0.6', lw=0.6, ls=':')
    if loop:
        mag.axhline(0.0, color='k', lw=0.6)
    mag.set_ylabel('magnitude (dB; plant: rad/s per rad)')
    ph.set_ylabel('phase (deg)')
    ph.set_xlabel('frequency (Hz)')
    mag.set_title(title)
    mag.legend(loc='best')
    for ax in (mag, ph):
        ax.grid(alpha=0.3, which='both')
    if loop:
        nichols = fig.add_subplot(grid[:, 1])
        h = result['loop']
        wrapped = (phase_deg(h) % 360.0) - 360.0
        jumps = np.abs(np.diff(wrapped)) > 180.0   # a wrap, not a change: break the line
        line = np.where(np.concatenate(([False], jumps)), np.nan, db(h))
        nichols.plot(wrapped, line, lw=1.0)
        nichols.plot([-180.0], [0.0], 'r+', ms=14, mew=2, label='critical point (-180 deg, 0 dB)')
        for mode in vehicle.modes:
            k = int(np.argmin(np.abs(f - mode.frequency_hz)))
            nichols.annotate(mode.name, (wrapped[k], db(h)[k]), fontsize=8)
        nichols.set_xlabel('loop phase (deg, in -360 .. 0)')
        nichols.set_ylabel('loop magnitude (dB)')
        nichols.set_title('Nichols chart of L')
        nichols.legend(loc='best', fontsize=8)
        nichols.grid(alpha=0.3)
    fig.tight_layout()
    tmp = path.with_name(path.stem + '.tmp.png')
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
