# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The plant and the loop in the frequency domain: gimbal command in, gyro out (docs/model.md 7, 10).

The linear plant is the modal equations of docs/model.md section 7 driven by one engine's gimbal
(section 10, tail-wags-dog and reaction moment included) through its second-order actuator
without limits,

    q_i'' + 2 zeta_i w_i q_i' + w_i^2 q_i = c_i delta + k_i delta''
    delta'' = w_a^2 (delta_c - delta) - 2 zeta_a w_a delta'
    omega_s = sum_i phi_i'(x_s) q_i'

with c_i = phi_i(x_e) T / M_i and k_i = (phi_i(x_e) m l - phi_i'(x_e) I) / M_i. The flow
state is left out, or replaced (``omega``/``zeta`` of the dominant mode) by the constant
aerodynamic damping and stiffness of Eqs. (39)-(40) at an amplitude, as the solver's
linearized model does (:class:`~lv_aeroelastic.core.segment.ModalSystem`).

The loop is what the lockstep bench runs (docs/model.md 10): the flight software reads the gyro at
t_k = k T and answers with delta_c = K N(z) omega_s(t_k), held from t_k to t_{k+1}. The answer
to frame k uses the reading of frame k (no frame of delay), so the plant the controller sees
is the zero-order-hold discretization of the continuous one, exact by the matrix exponential,
and the loop, broken at the gimbal command, is L(z) = -K N(z) G_zoh(z) with z = exp(j w T):
the closed loop is 1 + L = 0, the convention the margins are stated in. Numpy only.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from ..errors import ParameterError

GRID_POINTS = 600          # the log grid of a response, before the points at each mode
PEAK_HALF_WIDTHS = 6.0     # points around a mode's peak span this many half-power widths
PEAK_POINTS = 61
LOCUS_STEPS = 64           # gain steps a closed-loop pole is followed along to name it


@dataclasses.dataclass(frozen=True)
class StateSpace:
    """x' = a x + b u, y = c x (continuous) or x[k+1] = a x[k] + b u[k] (discrete, ``dt``)."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    states: tuple[str, ...]
    dt: float = 0.0


@dataclasses.dataclass(frozen=True)
class Controller:
    """
    The example flight software's rate loop: delta_c = gain N(z) z^-m omega at ``rate_hz``.

    ``notch`` is the biquad (b0, b1, b2, a1, a2) of
    :func:`~lv_aeroelastic.core.flight_software.notch_coefficients`, or None.
    ``delay_frames`` m: the frames a reading takes to arrive (a sensor's latency_s, docs/model.md
    11: the reading sampled at t_k is delivered at the first frame at or after t_k + L, so
    frame j acts on the reading of frame j - m, m = ceil(L rate)).
    """

    gain: float
    rate_hz: float
    notch: tuple[float, float, float, float, float] | None = None
    delay_frames: int = 0

    def response(self, frequency_hz: np.ndarray) -> np.ndarray:
        """Return gain N(exp(j w T)) exp(-j w T m) at each frequency."""
        z1 = np.exp(-2j * math.pi * np.asarray(frequency_hz, float) / self.rate_hz)
        delay = z1 ** self.delay_frames
        if self.notch is None:
            return self.gain * delay
        b0, b1, b2, a1, a2 = self.notch
        return self.gain * delay * (b0 + b1 * z1 + b2 * z1 * z1) / (1.0 + a1 * z1 + a2 * z1 * z1)

    def state_space(self):
        """
        Return (a, b, c, d) of N(z) z^-m: the m delay states, then the notch's two.

        The notch in transposed direct form II (no states without one).
        """
        if self.notch is None:
            an, bn, cn, dn = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
        else:
            b0, b1, b2, a1, a2 = self.notch
            an, bn, cn, dn = (np.array([[-a1, 1.0], [-a2, 0.0]]),
                              np.array([b1 - a1 * b0, b2 - a2 * b0]), np.array([1.0, 0.0]), b0)
        m = self.delay_frames
        if m == 0:
            return an, bn, cn, dn
        # w_1[k+1] = y[k], w_i+1[k+1] = w_i[k]: the notch reads w_m = y[k - m]
        k = an.shape[0]
        a = np.zeros((m + k, m + k))
        a[1:m, :m - 1] = np.eye(m - 1)
        a[m:, m - 1] = bn
        a[m:, m:] = an
        b = np.zeros(m + k)
        b[0] = 1.0
        c = np.zeros(m + k)
        c[m - 1] = dn
        c[m:] = cn
        return a, b, c, 0.0


def delay_frames(latency_s: float, rate_hz: float) -> int:
    """Frames m a reading of latency L waits for at ``rate_hz``: ceil(L rate), as lockstep."""
    return max(0, math.ceil(latency_s * rate_hz - 1e-6))


def plant(vehicle, sensor: str, engine: int = 0, omega: Sequence[float] | None = None,
          zeta: Sequence[float] | None = None) -> StateSpace:
    """
    Return the continuous plant from engine ``engine``'s command (rad) to ``sensor``'s gyro.

    States q_i, q_i' per mode, then delta, delta'. ``omega``/``zeta`` replace the modes'
    circular frequencies and damping ratios (the linearized flow of Eqs. 39-40).
    """
    modes, eng = vehicle.modes, vehicle.engines[engine]
    n = len(modes)
    w = np.array([m.omega for m in modes] if omega is None else omega, float)
    z = np.array([m.damping_ratio for m in modes] if zeta is None else zeta, float)
    c, k = (np.array(v) for v in eng.modal_coefficients(modes))
    wa, za = eng.actuator.omega, eng.actuator.damping_ratio
    a = np.zeros((2 * n + 2, 2 * n + 2))
    b = np.zeros(2 * n + 2)
    idl, idd = 2 * n, 2 * n + 1
    a[idl, idd] = 1.0
    a[idd, idl], a[idd, idd], b[idd] = -wa * wa, -2.0 * za * wa, wa * wa
    for i in range(n):
        a[i, n + i] = 1.0
        a[n + i, i], a[n + i, n + i] = -w[i] ** 2, -2.0 * z[i] * w[i]
        # k_i delta'' with delta'' from the actuator's row
        a[n + i] += k[i] * a[idd]
        a[n + i, idl] += c[i]
        b[n + i] = k[i] * b[idd]
    out = np.zeros(2 * n + 2)
    out[n:2 * n] = [m.slope[sensor] for m in modes]
    states = tuple([f'q_{m.name}' for m in modes] + [f'qdot_{m.name}' for m in modes]
                   + [f'gimbal_{eng.name}_rad', f'gimbal_{eng.name}_rate_rad_s'])
    return StateSpace(a, b, out, states)


def response(system: StateSpace, frequency_hz: np.ndarray) -> np.ndarray:
    """Return c (s I - a)^-1 b at s = j w (continuous) or z = exp(j w dt) (discrete)."""
    f = np.asarray(frequency_hz, float)
    s = 2j * math.pi * f
    points = np.exp(s * system.dt) if system.dt else s
    eye = np.eye(system.a.shape[0])
    mats = points[:, None, None] * eye - system.a
    x = np.linalg.solve(mats, np.broadcast_to(system.b, (f.size, system.b.size))[..., None])
    return x[..., 0] @ system.c


def expm(m: np.ndarray) -> np.ndarray:
    """
    Return exp(m) by scaling and squaring with a Taylor series (numpy only).

    m is scaled by 2^-s to a norm <= 1/2, where 20 terms leave a truncation of ~1e-25 of
    the norm, then squared s times.
    """
    norm = np.linalg.norm(m, 1)
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    x = m / 2.0 ** s
    term = np.eye(m.shape[0])
    out = term.copy()
    for j in range(1, 21):
        term = term @ x / j
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def zero_order_hold(system: StateSpace, dt: float) -> StateSpace:
    """Return the exact discretization under a zero-order hold of step ``dt``."""
    n = system.a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n] = system.a * dt
    aug[:n, n] = system.b * dt
    e = expm(aug)
    return StateSpace(e[:n, :n], e[:n, n], system.c, system.states, dt)


def loop_response(discrete: StateSpace, controller: Controller, frequency_hz: np.ndarray
                  ) -> np.ndarray:
    """Return L = -K N(z) G_zoh(z) at each frequency (the closed loop is 1 + L = 0)."""
    return -controller.response(frequency_hz) * response(discrete, frequency_hz)


def closed_loop(discrete: StateSpace, controller: Controller) -> np.ndarray:
    """
    Return the closed loop's transition matrix: plant states, then the controller's.

    u[k] = K (c_n s[k] + d_n y[k]), y[k] = c x[k], s[k+1] = a_n s[k] + b_n y[k].
    """
    an, bn, cn, dn = controller.state_space()
    n, m = discrete.a.shape[0], an.shape[0]
    gain, b, c = controller.gain, discrete.b, discrete.c
    out = np.zeros((n + m, n + m))
    out[:n, :n] = discrete.a + gain * dn * np.outer(b, c)
    if m:
        out[:n, n:] = gain * np.outer(b, cn)
        out[n:, :n] = np.outer(bn, c)
        out[n:, n:] = an
    return out


@dataclasses.dataclass(frozen=True)
class Pole:
    """One closed-loop pole pair: s = ln(z) / T, its frequency, damping and growth rate."""

    s: complex
    frequency_hz: float
    damping_ratio: float
    growth_rate: float   # Re s (1/s): > 0 grows
    nearest: str         # the open-loop oscillator (mode, actuator, notch) it comes from


def oscillator_pole(frequency_hz: float, damping_ratio: float) -> complex:
    """Return the upper pole -zeta w + j w sqrt(1 - zeta^2) of an oscillator (1/s)."""
    w = 2.0 * math.pi * frequency_hz
    z = min(damping_ratio, 1.0)
    return complex(-z * w, w * math.sqrt(1.0 - z * z))


def poles(discrete: StateSpace, controller: Controller, names: Sequence[tuple[str, complex]],
          steps: int = LOCUS_STEPS) -> list[Pole]:
    """
    List the closed loop's oscillatory poles, upper half plane, lowest frequency first.

    ``names``: (label, open-loop pole s) of each oscillator (modes, actuator, notch). Each
    closed-loop pole is labelled with the open-loop pole it comes from, followed along the
    root locus as the gain rises from 0 in ``steps`` steps (nearest-neighbour matching in the
    z plane): a pole the loop moves far keeps its origin's name. Real poles have frequency 0.
    """
    dt = discrete.dt

    def upper(s: complex) -> complex:
        return complex(s.real, abs(s.imag))

    z = np.linalg.eigvals(closed_loop(discrete, dataclasses.replace(controller, gain=0.0)))
    # the delay states' poles sit at z = 0 without the loop (numerically a rounding off it)
    labels = [min(names, key=lambda item: abs(item[1] - upper(complex(np.log(zk)) / dt)))[0]
              if names and abs(zk) > 1e-9 else 'sensor latency' for zk in z]
    for g in np.linspace(0.0, controller.gain, steps + 1)[1:]:
        new = list(np.linalg.eigvals(closed_loop(discrete, dataclasses.replace(controller,
                                                                               gain=float(g)))))
        order = []
        for zk in z:
            k = int(np.argmin([abs(zk - zn) for zn in new]))
            order.append(new.pop(k))
        z = np.array(order)
    out = []
    for zk, label in zip(z, labels):
        if zk.imag < -1e-12 or abs(zk) == 0.0:
            continue
        s = complex(np.log(zk)) / dt
        out.append(Pole(s, abs(s.imag) / (2.0 * math.pi), -s.real / abs(s), s.real, label))
    return sorted(out, key=lambda p: (p.frequency_hz, p.growth_rate))


def mode_poles(discrete: StateSpace, controller: Controller, vehicle) -> list[Pole]:
    """Return, per mode in file order, the closed-loop pole nearest its open-loop pole."""
    z = np.linalg.eigvals(closed_loop(discrete, controller))
    z = z[z.imag >= 0.0]
    s = np.log(z) / discrete.dt
    out = []
    for mode in vehicle.modes:
        target = oscillator_pole(mode.frequency_hz, mode.damping_ratio)
        sk = complex(s[np.argmin(np.abs(s - target))])
        out.append(Pole(sk, abs(sk.imag) / (2.0 * math.pi), -sk.real / abs(sk), sk.real,
                        mode.name))
    return out


@dataclasses.dataclass(frozen=True)
class Crossing:
    """A loop crossing: gain crossover (phase margin) or phase crossover (gain margin)."""

    frequency_hz: float
    margin: float   # deg for a gain crossover, dB for a phase crossover


def margins(frequency_hz: np.ndarray, loop: np.ndarray) -> tuple[list, list]:
    """
    Return (gain crossovers with their phase margins, phase crossovers with gain margins).

    Crossings are located by linear interpolation between grid points, of 20 log10 |L| in
    log frequency for |L| = 1 and of the phase for -180 deg (mod 360). Phase margin
    180 + angle(L) wrapped to (-180, 180]; gain margin -20 log10 |L| (dB).
    """
    f = np.log(np.asarray(frequency_hz, float))
    mag = 20.0 * np.log10(np.abs(loop))
    phase = np.degrees(np.unwrap(np.angle(loop)))
    gain_x, phase_x = [], []
    for k in np.flatnonzero(np.sign(mag[:-1]) != np.sign(mag[1:])):
        u = mag[k] / (mag[k] - mag[k + 1])
        ph = phase[k] + u * (phase[k + 1] - phase[k])
        gain_x.append(Crossing(float(np.exp(f[k] + u * (f[k + 1] - f[k]))),
                               float((ph + 180.0 + 180.0) % 360.0 - 180.0)))
    shifted = (phase + 180.0) / 360.0   # integer at each -180 + 360 n
    cells = np.floor(shifted)
    for k in np.flatnonzero(cells[:-1] != cells[1:]):
        level = max(cells[k], cells[k + 1])
        u = (level - shifted[k]) / (shifted[k + 1] - shifted[k])
        m = mag[k] + u * (mag[k + 1] - mag[k])
        phase_x.append(Crossing(float(np.exp(f[k] + u * (f[k + 1] - f[k]))), float(-m)))
    return gain_x, phase_x


def frequency_grid(low_hz: float, high_hz: float, peaks: Sequence[tuple[float, float]],
                   points: int = GRID_POINTS) -> np.ndarray:
    """
    Return a log grid from ``low_hz`` to ``high_hz`` with points refined at each peak.

    ``peaks``: (frequency, damping ratio) of each resonance; around it PEAK_POINTS points
    span +-PEAK_HALF_WIDTHS half-power half-widths (zeta f), so the peak is resolved
    however light the damping.
    """
    if not (math.isfinite(low_hz) and math.isfinite(high_hz)) or low_hz <= 0.0 \
            or high_hz <= low_hz:
        raise ParameterError(f'frequency range {low_hz:g} .. {high_hz:g} Hz is empty or not '
                             'positive')
    parts = [np.geomspace(low_hz, high_hz, points)]
    for f, z in peaks:
        width = max(abs(z), 1e-4) * f
        parts.append(f + width * np.linspace(-PEAK_HALF_WIDTHS, PEAK_HALF_WIDTHS, PEAK_POINTS))
    grid = np.unique(np.concatenate(parts))
    return grid[(grid >= low_hz) & (grid <= high_hz)]
