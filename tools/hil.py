# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make hil``: the flight software closes the loop on the bending modes, in lockstep.

Runs ``aeroelastic_node`` in lockstep (docs/model.md section 10) with ``flight_software_example``
twice on ``config/vehicles/hil_example.yaml`` (two_mode_example.yaml's modes and engine, its
IMUs noiseless so the bench is deterministic) through a subsonic hold (Mach 0.6: outside the
flow-alternation regime, so the loop alone decides whether a bending mode grows): once with
the bare rate loop, once with the second-order notch at the first bending frequency. Both
runs are recorded; ``out/hil.png`` shows them side by side (gyro, fairing deflection, gimbal
angle, and the first mode's amplitude on a log scale with its fitted rate), and the first
mode's growth rate is printed, measured from the recording and predicted by the linearized
closed loop (:func:`predicted_growth`, an eigenvalue problem that shares no code with the
solver), with each run's simulated time, its wall time from frame 0 and their ratio, the
real-time factor.

Why the gain makes the outcome physical. The loop commands delta_c = K omega with omega the
forward IMU's gyro, sum_i phi_i'(x_s) q_i'. Mode i then feels the force
phi_i(x_e) T delta + (phi_i(x_e) m l - phi_i'(x_e) I) delta'' per unit generalized mass, so,
with the actuator fast against the mode, the loop adds a damping term

    2 zeta_i w_i  ->  2 zeta_i w_i - K phi_i'(x_s) (phi_i(x_e) T - (phi_i(x_e) m l
                                                   - phi_i'(x_e) I) w_i^2) / M_i.

K > 0 is rigid-body rate damping (docs/model.md 10 convention). For the first mode of this vehicle
the forward gyro's slope (0.07 1/m) and the aft end's deflection (0.9) have the same sign and
the mode (1.8 Hz) lies below the tail-wags-dog zero (4.0 Hz), so the loop removes damping: with
K = 0.3 rad/(rad/s) it removes about 1.1 1/s against the structure's 2 zeta w = 0.23 1/s, and
the mode grows at about +0.4 1/s (until the actuator's rate limit caps it). The second mode
(5.2 Hz) lies above the zero, where the engine's inertial reaction outweighs the thrust, so the
same loop damps it. The notch (zeros at zeta_z = 0.02, poles at zeta_p = 0.5) cuts the loop gain
at 1.8 Hz to zeta_z / zeta_p = 4 %: the first mode keeps nearly all of its own damping and
decays, while near 5.2 Hz the notch passes the loop (gain 0.93, 21 deg of lead) and the
second mode stays damped. That is the classic reason for bending filters: phase-stabilize
what can be, gain-stabilize the mode whose sign is wrong.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import re
import signal
import subprocess
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
from ros_domain import allocate_domain  # noqa: E402, I100 (test/ros_domain.py, as bench.py)

VEHICLE = ROOT / 'config' / 'vehicles' / 'hil_example.yaml'
FLIGHT = ROOT / 'config' / 'flights' / 'subsonic_hold.csv'
GAIN = 0.3            # rad/(rad/s), see the module docstring
FRAME_HZ = 400.0      # the IMUs' rate: one reading per frame
NOTCH = {'depth': 0.02, 'width': 0.5}
SETTLE_S = 1.0        # s: the growth rates are fitted after the loop's start-up transient


def ros_env() -> dict:
    """Return the environment of the two processes: own domain (unless set), loopback only."""
    if 'ROS_DOMAIN_ID' not in os.environ:
        # a domain no other run on the host holds (its lock lives as long as this process),
        # taken once: every run of this process shares it
        os.environ['ROS_DOMAIN_ID'] = str(allocate_domain())
    env = os.environ.copy()
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get(
        'PYTHONPATH', '').split(os.pathsep) if p])
    return env


def node_args(vehicle: Path, flight: Path, duration: float, bag: Path) -> list[str]:
    """Return the lockstep node's parameters."""
    return ['-p', f'vehicle:={vehicle}', '-p', f'flight:={flight}', '-p', 'lockstep:=true',
            '-p', f'lockstep_rate_hz:={FRAME_HZ}', '-p', f'rate_hz:={FRAME_HZ}',
            '-p', f'duration_s:={duration}', '-p', f'record_path:={bag}']


def fsw_args(gain: float, notch_hz: float | None, imu: str = 'imu_fwd',
             engine: str = 'main') -> list[str]:
    """Return the example flight software's parameters."""
    args = ['-p', f'imu:={imu}', '-p', f'engine:={engine}', '-p', f'gain:={gain}',
            '-p', f'imu_rate_hz:={FRAME_HZ}']
    if notch_hz is not None:
        args += ['-p', 'notch:=true', '-p', f'notch_frequency_hz:={notch_hz}',
                 '-p', f'notch_depth:={NOTCH["depth"]}', '-p', f'notch_width:={NOTCH["width"]}']
    return args


def run_lockstep(bag: Path, node: list[str], fsw: list[str], env: dict | None = None,
                 timeout: float = 600.0, busy: bool = False) -> tuple[str, str]:
    """
    Run the node in lockstep with the example flight software until the node ends.

    Both are real processes over DDS; ``busy`` keeps a core busy meanwhile (a load that must
    change nothing). Returns both outputs; raises RuntimeError if the node failed.
    """
    env = env or ros_env()
    py = sys.executable
    hog = subprocess.Popen([py, '-c', 'while True: pass']) if busy else None
    fs = subprocess.Popen([py, '-m', 'lv_aeroelastic.ros.flight_software_example',
                           '--ros-args', *fsw], env=env, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        proc = subprocess.run([py, '-m', 'lv_aeroelastic.ros.node', '--ros-args', *node],
                              env=env, capture_output=True, text=True, timeout=timeout)
    finally:
        os.killpg(fs.pid, signal.SIGINT)
        fs_out = fs.communicate(timeout=30)[0]
        if hog is not None:
            hog.kill()
            hog.wait()
    out = proc.stdout + proc.stderr
    if proc.returncode != 0 or not bag.exists():
        raise RuntimeError(f'aeroelastic_node failed ({proc.returncode}):\n{out}\n{fs_out}')
    return out, fs_out


def mode_amplitude(run, vehicle, index: int = 0) -> np.ndarray:
    """sqrt(q^2 + (q' / w)^2) of one mode from a recorded run (m)."""
    mode = vehicle.modes[index]
    w = 2.0 * math.pi * mode.frequency_hz
    q, qd = run.extra[f'q_{mode.name}'], run.extra[f'qdot_{mode.name}']
    return np.hypot(q, qd / w)


def growth_fit(t: np.ndarray, amplitude: np.ndarray,
               settle_s: float = SETTLE_S) -> tuple[float, float]:
    """Least-squares (slope, intercept) of ln(amplitude) after ``settle_s`` (1/s; > 0 grows)."""
    keep = (t >= settle_s) & (amplitude > 0.0)
    slope, intercept = np.polyfit(t[keep], np.log(amplitude[keep]), 1)
    return float(slope), float(intercept)


def growth_rate(t: np.ndarray, amplitude: np.ndarray, settle_s: float = SETTLE_S) -> float:
    """Least-squares slope of ln(amplitude) after ``settle_s`` (1/s; > 0 grows)."""
    return growth_fit(t, amplitude, settle_s)[0]


def lockstep_timing(node_output: str) -> tuple[float, float, float] | None:
    """Return (simulated s, wall s since frame 0, real-time factor) of the node's last line."""
    match = re.search(r'real-time factor ([0-9.e+-]+|nan) \(([0-9.e+-]+) s simulated in '
                      r'([0-9.e+-]+|nan) s wall since frame 0\)', node_output)
    if match is None:
        return None
    return float(match.group(2)), float(match.group(3)), float(match.group(1))


def predicted_growth(vehicle, gain: float, notch_hz: float | None, sensor: str = 'imu_fwd',
                     engine: int = 0) -> list[float]:
    """
    Real parts of the closed-loop poles nearest each mode (1/s), linearized, continuous time.

    States: q_i, q_i', delta, delta', and the notch's two. The actuator law and the modal
    equations of docs/model.md 10 without limits, the notch as N(s); no flow force (subsonic).
    """
    modes, eng = vehicle.modes, vehicle.engines[engine]
    act = eng.actuator
    n = len(modes)
    w = np.array([2 * math.pi * m.frequency_hz for m in modes])
    z = np.array([m.damping_ratio for m in modes])
    mass = np.array([m.generalized_mass_kg for m in modes])
    phi_e = np.array([m.shape[eng.station] for m in modes])
    slope_e = np.array([m.slope[eng.station] for m in modes])
    slope_s = np.array([m.slope[sensor] for m in modes])
    c = phi_e * eng.thrust_n / mass
    k = (phi_e * eng.mass_kg * eng.cg_offset_m - slope_e * eng.inertia_kg_m2) / mass
    wa, za = act.omega, act.damping_ratio
    size = 2 * n + 4
    a = np.zeros((size, size))
    iq, iv, idl, idd, ix = 0, n, 2 * n, 2 * n + 1, 2 * n + 2
    # the notch in controllable form: x'' + 2 zp wn x' + wn^2 x = omega, N omega = the zeros'
    # polynomial applied to x: y = x'' + 2 zz wn x' + wn^2 x = omega + 2 (zz - zp) wn x'
    if notch_hz is not None:
        wn = 2 * math.pi * notch_hz
        zz, zp = NOTCH['depth'], NOTCH['width']
        a[ix, ix + 1] = 1.0
        a[ix + 1, ix], a[ix + 1, ix + 1] = -wn * wn, -2 * zp * wn
        a[ix + 1, iv:iv + n] = slope_s
        out = np.zeros(size)
        out[iv:iv + n] = slope_s
        out[ix + 1] = 2 * (zz - zp) * wn
    else:
        out = np.zeros(size)
        out[iv:iv + n] = slope_s
    # delta'' = wa^2 (K y - delta) - 2 za wa delta'
    dd = wa * wa * gain * out
    dd[idl] -= wa * wa
    dd[idd] -= 2 * za * wa
    a[idl, idd] = 1.0
    a[idd] = dd
    for i in range(n):
        a[iq + i, iv + i] = 1.0
        a[iv + i, iq + i] = -w[i] ** 2
        a[iv + i, iv + i] = -2 * z[i] * w[i]
        a[iv + i, idl] += c[i]
        a[iv + i] += k[i] * dd
    poles = np.linalg.eigvals(a)
    return [float(poles[np.argmin(np.abs(poles - 1j * w[i]))].real) for i in range(n)]


def bode_growth(vehicle, gain: float, notch_hz: float | None, sensor: str = 'imu_fwd'
                ) -> list[float]:
    """
    Growth rate of each mode's closed-loop pole as the bench runs it (1/s), as ``bode`` says.

    The frames' loop: the plant discretized exactly under the zero-order hold at FRAME_HZ,
    joined with the example flight software's discrete filter
    (:mod:`lv_aeroelastic.core.frequency_response`).
    """
    from lv_aeroelastic.core import frequency_response as fr
    from lv_aeroelastic.core.flight_software import controller, fsw_values
    values = {'gain': gain, 'imu_rate_hz': FRAME_HZ, 'imu': sensor}
    if notch_hz is not None:
        values.update(notch=True, notch_frequency_hz=notch_hz, notch_depth=NOTCH['depth'],
                      notch_width=NOTCH['width'])
    law = controller(fsw_values(values))
    discrete = fr.zero_order_hold(fr.plant(vehicle, sensor), 1.0 / FRAME_HZ)
    return [p.growth_rate for p in fr.mode_poles(discrete, law, vehicle)]


def hil_figure(runs: dict, vehicle):
    """
    Return the figure of the runs side by side, one row per quantity on a shared y axis.

    ``runs`` maps a title to (run, growth rate fitted, linearized rate). Rows: the forward
    gyro, the fairing deflection, the gimbal angle, and the first mode's amplitude
    ``hypot(q, q'/w)`` on a log scale with its fitted exponential (a straight line there), so
    growth and decay read at a glance. The first second is the loop's start-up (annotated).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(4, len(runs), figsize=(6.5 * len(runs), 10.5), sharex=True,
                             sharey='row', squeeze=False)
    engine = vehicle.engines[0].name
    first = vehicle.modes[0]
    for col, (title, (run, sigma, predicted)) in enumerate(runs.items()):
        gyro, deflection, gimbal, envelope = axes[:, col]
        imu = run.imu['imu_fwd']
        gyro.plot(imu.time_s, imu.angular_velocity[:, 1], lw=0.7)
        gyro.set_title(f'{title}: first mode {"grows" if sigma > 0 else "decays"} '
                       f'{sigma:+.3f} 1/s')
        deflection.plot(run.time_s, run.extra['fairing_deflection_m'] * 1e3, lw=0.7)
        gimbal.plot(run.time_s, np.degrees(run.extra[f'gimbal_{engine}_rad']), lw=0.7)
        amplitude = mode_amplitude(run, vehicle)
        slope, intercept = growth_fit(run.time_s, amplitude)
        envelope.semilogy(run.time_s, amplitude * 1e3, lw=1.0, color='black',
                          label=f"{first.name} amplitude hypot(q, q'/w)")
        fit = run.time_s >= SETTLE_S
        envelope.semilogy(run.time_s[fit], 1e3 * np.exp(intercept + slope * run.time_s[fit]),
                          ls='--', lw=1.6, color='tab:red',
                          label=f'fit after {SETTLE_S:g} s: {slope:+.3f} 1/s '
                                f'(linearized loop {predicted:+.3f} 1/s)')
        envelope.legend(loc='upper left', fontsize=8)
        envelope.set_xlabel('time (s)')
        for ax in axes[:, col]:
            ax.grid(alpha=0.3, which='both')
            ax.axvspan(0.0, SETTLE_S, color='0.85', alpha=0.5, lw=0)
        if col == len(runs) - 1:
            _explain_start(gimbal, run, engine, first)
    axes[0, 0].set_ylabel('imu_fwd gyro (rad/s)')
    axes[1, 0].set_ylabel('fairing deflection (mm)')
    axes[2, 0].set_ylabel(f'gimbal {engine} (deg)')
    axes[3, 0].set_ylabel(f'{first.name} amplitude (mm, log)')
    from matplotlib.ticker import FuncFormatter
    axes[3, 0].yaxis.set_major_formatter(FuncFormatter(lambda y, _: f'{y:g}'))
    axes[3, 0].yaxis.set_minor_formatter(FuncFormatter(
        lambda y, _: f'{y:g}' if f'{y:.0e}'[0] in '235' else ''))
    fig.tight_layout()
    return fig


def _explain_start(axis, run, engine: str, mode) -> None:
    """Annotate the start-up transient of a run's gimbal (the grey first second)."""
    t = run.time_s
    angle = np.degrees(run.extra[f'gimbal_{engine}_rad'])
    early, late = angle[t < SETTLE_S], angle[t >= SETTLE_S]
    k = int(np.argmax(np.abs(early)))
    tau = 1.0 / (NOTCH['width'] * 2.0 * math.pi * mode.frequency_hz)
    axis.annotate(
        f"grey, the loop's start-up: the gimbal swings to {early[k]:+.3f} deg, then holds\n"
        f'within {np.abs(late).max():.3f} deg. The first mode is released from its initial\n'
        f'deflection at t = 0, and the notch, starting from rest, passes the\n'
        f"onset of its {mode.frequency_hz:g} Hz until its poles' transient decays "
        f'(1/(zeta_p w_n)\n= {tau:.2f} s); then it cuts that frequency to '
        f'{100 * NOTCH["depth"] / NOTCH["width"]:.0f} %. Rates are fitted after {SETTLE_S:g} s.',
        (t[k], early[k]), xytext=(0.22, 0.60), textcoords='axes fraction', fontsize=8,
        arrowprops={'arrowstyle': '->', 'color': '0.35', 'lw': 0.8},
        bbox={'boxstyle': 'round', 'fc': 'white', 'ec': '0.7', 'alpha': 0.9})


def plot(runs: dict, vehicle, path: Path) -> None:
    """Write :func:`hil_figure` to ``path``."""
    import matplotlib.pyplot as plt
    fig = hil_figure(runs, vehicle)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    """Run both loops, plot, print the first mode's growth or decay."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out')
    parser.add_argument('--vehicle', default=str(VEHICLE))
    parser.add_argument('--duration', type=float, default=6.0,
                        help='simulated seconds (6: the unstable loop stays below the rate limit)')
    parser.add_argument('--gain', type=float, default=GAIN, help='rate gain rad/(rad/s)')
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    from lv_aeroelastic.storage.bags import unique_bag_path
    from lv_aeroelastic.storage.config import load_vehicle
    from lv_aeroelastic.storage.runfiles import read_run
    vehicle = load_vehicle(args.vehicle)
    first = vehicle.modes[0]
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    env = ros_env()
    runs = {}
    for label, notch in (('rate loop', None), ('rate loop + notch', first.frequency_hz)):
        bag = unique_bag_path(out / ('hil_notch_bag' if notch else 'hil_plain_bag'))
        print(f'[hil] {label}: lockstep at {FRAME_HZ:g} Hz, gain {args.gain:g}, '
              f'recording to {bag}', flush=True)
        start = time.monotonic()
        text, _ = run_lockstep(bag, node_args(Path(args.vehicle).resolve(), FLIGHT,
                                              args.duration, bag),
                               fsw_args(args.gain, notch), env)
        total = time.monotonic() - start
        run = read_run(bag)
        sigma = growth_rate(run.time_s, mode_amplitude(run, vehicle))
        predicted = predicted_growth(vehicle, args.gain, notch)[0]
        sampled = bode_growth(vehicle, args.gain, notch)[0]
        runs[label] = (run, sigma, predicted)
        verdict = 'GROWS (unstable)' if sigma > 0 else 'decays (stable)'
        print(f'[hil] {label}: first mode {first.name} ({first.frequency_hz:g} Hz) {verdict}: '
              f'{sigma:+.3f} 1/s recorded (ln of its amplitude fitted after {SETTLE_S:g} s), '
              f'{predicted:+.3f} 1/s linearized, {sampled:+.3f} 1/s sampled (bode)', flush=True)
        timing = lockstep_timing(text)
        if timing is not None:
            simulated, wall, factor = timing
            print(f'[hil]   {simulated:g} s simulated in {wall:.2f} s wall from frame 0 to the '
                  f'last: real-time factor {factor:.3g} (= {simulated:g} / {wall:.2f}); '
                  f"{total:.1f} s wall in all, with the processes' start, discovery and "
                  'closing the bag', flush=True)
    png = out / 'hil.png'
    plot(runs, vehicle, png)
    print(f'[hil] {png}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
