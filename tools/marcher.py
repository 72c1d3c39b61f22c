# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Plain-Python exact marcher of Eq. (1): the baseline of ``make bench``'s whole-process figures.

The paper example (f = 2 Hz, zeta = 1 %, dt = 10 ms, z_cr = 0.5, z_ic = 1) with the two-sided
lagged flow force of docs/model.md sec. 2, marched as sec. 4 says: closed form between events,
threshold crossings by bisection on the closed form, ramp ends, sub-steps of 1/32 period. It
samples z at 1 kHz for 120 s with the math module only (no numpy, no lv_aeroelastic) and writes
nothing but one summary line: the work a whole ``simulate`` process is compared against.
Unlike the package's solver it does not look for peaks, so a double crossing inside one
sub-step (a peak grazing a threshold) would be missed; the paper example never grazes: its z
agrees with ``lv_aeroelastic`` to 6e-9 over the 120 s (peak 4.07 at the end, docs/model.md sec. 6).
"""

from math import copysign, cos, exp, pi, sin, sqrt
import sys


def march(f=2.0, zeta=0.01, lag=0.01, z_cr=0.5, z=1.0, v=0.0, t_end=120.0, rate=1000.0):
    """Return z at ``k / rate`` for k = 0 .. t_end * rate (sides start developed, section 2)."""
    w = 2.0 * pi * f
    sig, wd = zeta * w, w * sqrt(1.0 - zeta * zeta)
    step = 2.0 * pi / wd / 32.0
    ca, cb = z >= z_cr, z < -z_cr                 # side A / B changed (z = 0 counts as A)
    fa, fb = -1.0 if ca else 0.0, 1.0 if cb else 0.0
    n = int(t_end * rate + 1e-9) + 1
    out, k, t = [0.0] * n, 0, 0.0
    while k < n:
        ta, tb = -1.0 if ca else 0.0, 1.0 if cb else 0.0
        sa = 0.0 if fa == ta else copysign(1.0 / lag, ta - fa)
        sb = 0.0 if fb == tb else copysign(1.0 / lag, tb - fb)
        a, b = fa + fb, sa + sb                   # xi = a + b tau until the next event
        p0 = a - 2.0 * zeta * b / w               # particular solution a + b tau - 2 zeta b / w
        y0, yv = z - p0, v - b
        c2, d2 = (yv + sig * y0) / wd, -(sig * yv + w * w * y0) / wd

        def zf(tau):
            return p0 + b * tau + exp(-sig * tau) * (y0 * cos(wd * tau) + c2 * sin(wd * tau))
        h = step
        if sa:
            h = min(h, abs(ta - fa) * lag)
        if sb:
            h = min(h, abs(tb - fb) * lag)
        zh, hit = zf(h), None
        for side, level, changed in ((0, z_cr, ca), (1, -z_cr, cb)):
            want = zh >= level if side == 0 else zh < level
            if want != changed:                   # a toggle in (0, h]: bisect the closed form
                lo, hi = 0.0, h
                while hi - lo > 1e-13:
                    mid = 0.5 * (lo + hi)
                    now = zf(mid) >= level if side == 0 else zf(mid) < level
                    lo, hi = (lo, mid) if now != changed else (mid, hi)
                if hit is None or hi < hit[0]:
                    hit = (hi, side)
        h = hit[0] if hit else h
        while k < n and k / rate < t + h:         # samples inside the segment
            out[k] = zf(k / rate - t)
            k += 1
        e, wt = exp(-sig * h), wd * h
        z, v = zf(h), b + e * (yv * cos(wt) + d2 * sin(wt))
        fa = ta if sa and abs(fa + sa * h - ta) < 1e-12 else fa + sa * h
        fb = tb if sb and abs(fb + sb * h - tb) < 1e-12 else fb + sb * h
        if hit:
            ca, cb = (not ca, cb) if hit[1] == 0 else (ca, not cb)
        t += h
    return out


if __name__ == '__main__':
    samples = march()
    print(f'{len(samples)} samples, peak |z| over the last 10 s: '
          f'{max(abs(x) for x in samples[-10001:]):.4f}')
    sys.exit(0)
