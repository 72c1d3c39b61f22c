# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The linear random response of one mode to the buffet PSD (docs/model.md section 8).

Re-exported by :mod:`lv_aeroelastic.core.buffet`: the regime-off check of the solver with buffet.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ParameterError

_ALIASES = 16
"""Alias bands kept on each side by :func:`oscillator_rms` (their weight falls like m^-8)."""


def oscillator_rms(spec, f_hz: float, zeta: float, gain: float = 1.0,
                   interpolated: bool = False) -> float:
    """
    RMS of q for ``q'' + 2 zeta w q' + w^2 q = gain b(t)``, w = 2 pi f_hz, under the buffet PSD.

    ``sqrt( integral |H(f)|^2 S(f) df )``, ``|H|^2 = gain^2 / ((w^2 - W^2)^2 + (2 zeta w W)^2)``,
    W = 2 pi f: the linear random response, the regime-off check of the Eq. (1) solver with
    buffet (for the normalized mode, gain = w^2: Eq. (1) with xi replaced by b). The Mach scale
    is not applied (put it in ``gain``).

    ``interpolated=False`` integrates the table S (what an analyst computes by hand);
    ``interpolated=True`` the spectrum of the linearly interpolated samples that the solver
    integrates (:meth:`BuffetSpec.interpolated_psd_at`), written as
    ``integral over [0, rate/2] of S(g) sum_m K(g + m rate)``, K = |H|^2 sinc^4, m = -16..16.
    Quadrature: ``scipy.integrate.quad`` on each table interval, split further at the
    resonance and at +-zeta f_hz times powers of 2 around it, so the narrow peak (half-power
    width zeta f_hz) is resolved whatever zeta; relative accuracy about 1e-9.
    """
    from scipy.integrate import quad

    f_hz, zeta, gain = float(f_hz), float(zeta), float(gain)
    if not (math.isfinite(f_hz) and f_hz > 0.0):
        raise ParameterError(f'oscillator_rms: f_hz = {f_hz!r} must be finite and > 0')
    if not (math.isfinite(zeta) and zeta > 0.0):
        raise ParameterError(f'oscillator_rms: zeta = {zeta!r} must be finite and > 0')
    if not math.isfinite(gain):
        raise ParameterError(f'oscillator_rms: gain = {gain!r} must be finite')
    if not spec.enabled or gain == 0.0:
        return 0.0
    w = 2.0 * math.pi * f_hz
    rate = spec.rate_hz
    m = np.arange(-_ALIASES, _ALIASES + 1) * rate

    def response(f):
        big_w = 2.0 * math.pi * f
        return gain * gain / ((w * w - big_w * big_w) ** 2 + (2.0 * zeta * w * big_w) ** 2)

    if interpolated:
        def kernel(g):
            f = g + m
            return float(np.sum(response(f) * np.sinc(f / rate) ** 4))
        peak = abs(f_hz - rate * round(f_hz / rate))     # the resonance folded into [0, rate/2]
    else:
        kernel = response
        peak = f_hz
    width = zeta * f_hz
    cuts = {peak} | {peak + s * width * 2.0 ** e for s in (-1.0, 1.0) for e in range(-3, 40)}
    freq, s = spec.psd_frequency_hz, spec.psd
    total = 0.0
    for i in range(len(freq) - 1):
        f0, f1 = freq[i], freq[i + 1]
        if s[i] <= 0.0 or s[i + 1] <= 0.0:
            continue
        slope = math.log(s[i + 1] / s[i]) / math.log(f1 / f0)
        s0 = s[i]

        def integrand(g, f0=f0, s0=s0, slope=slope):
            return s0 * (g / f0) ** slope * kernel(g)

        edges = sorted({f0, f1} | {c for c in cuts if f0 < c < f1})
        for a, b in zip(edges, edges[1:]):
            total += quad(integrand, a, b, epsabs=0.0, epsrel=1e-10, limit=200)[0]
    return math.sqrt(total)
