# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Dynamic pressure from Mach and altitude (docs/model.md 11), and the force scale it gives.

qbar = (gamma / 2) p(h) M^2 with gamma = 1.4 and p(h) the US Standard Atmosphere 1976 pressure
at geometric altitude h (identical to ICAO below 32 km), from the ``ambiance`` package (ICAO
1993, -5004 to 81020 m), not a hand-written table. With a vehicle's reference dynamic
pressure qbar_ref the flow-state force F0 and the buffet RMS scale with qbar / qbar_ref;
before any altitude or dynamic-pressure input the scale is 1 (:class:`DynamicPressure`).
"""

from __future__ import annotations

import dataclasses
import math

from ..errors import InputError

GAMMA = 1.4
ALTITUDE_MIN_M = -5004.0   # the range ambiance implements (ICAO 1993, geometric altitude)
ALTITUDE_MAX_M = 81020.0
QBAR_MAX_PA = 1e7          # far above any flight (about 100 times max-q)


def check_altitude(h: float) -> float:
    """Return h (m) as a float if the atmosphere covers it, else InputError (NaN too)."""
    if isinstance(h, bool):
        raise InputError(f'altitude {h!r} is not a number')
    h = float(h)
    if not ALTITUDE_MIN_M <= h <= ALTITUDE_MAX_M:
        raise InputError(f'altitude {h!r} m is outside the standard atmosphere '
                         f'[{ALTITUDE_MIN_M:g}, {ALTITUDE_MAX_M:g}] m')
    return h


def check_dynamic_pressure(qbar: float) -> float:
    """Return qbar (Pa) as a float if finite and >= 0, else InputError."""
    if isinstance(qbar, bool):
        raise InputError(f'dynamic pressure {qbar!r} is not a number')
    qbar = float(qbar)
    if not 0.0 <= qbar <= QBAR_MAX_PA:
        raise InputError(f'dynamic pressure {qbar!r} Pa is outside [0, {QBAR_MAX_PA:g}] Pa')
    return qbar


def pressure_pa(altitude_m):
    """US Standard Atmosphere 1976 static pressure (Pa) at geometric altitude(s) (m)."""
    import numpy as np
    from ambiance import Atmosphere
    h = np.asarray(altitude_m, dtype=float)
    bad = ~((h >= ALTITUDE_MIN_M) & (h <= ALTITUDE_MAX_M))
    if np.any(bad):
        check_altitude(float(h[bad].flat[0]))
    p = Atmosphere(h.ravel()).pressure.reshape(h.shape)
    return float(p) if p.ndim == 0 else p


def dynamic_pressure_pa(mach, altitude_m):
    """Return qbar = (gamma / 2) p(h) M^2 (Pa), for floats or arrays."""
    p = pressure_pa(altitude_m)
    if isinstance(p, float):
        return 0.5 * GAMMA * p * float(mach) ** 2
    import numpy as np  # only arrays get here; the command line's import stays light
    return 0.5 * GAMMA * p * np.asarray(mach, dtype=float) ** 2


@dataclasses.dataclass
class DynamicPressure:
    """
    The dynamic pressure an input stream gives, held from each input (docs/model.md 11).

    A ``dynamic_pressure`` input wins over one computed from Mach and altitude: once given,
    later altitudes do not replace it. ``known`` is False before any altitude or dynamic
    pressure: then the force scale is 1 whatever qbar_ref is.
    """

    reference_pa: float = 0.0
    mach: float = math.nan
    altitude_m: float = math.nan
    given_pa: float = math.nan
    # p(altitude_m), computed once per altitude: the scale follows every Mach input
    static_pressure_pa: float = dataclasses.field(default=math.nan, init=False, repr=False)

    def set_mach(self, mach: float) -> None:
        """Hold a Mach number (the qbar of an altitude input follows it)."""
        self.mach = float(mach)

    def set_altitude(self, altitude_m: float) -> None:
        """Hold a checked altitude (InputError outside the atmosphere)."""
        altitude_m = check_altitude(altitude_m)
        if altitude_m != self.altitude_m:
            self.static_pressure_pa = pressure_pa(altitude_m)
        self.altitude_m = altitude_m

    def set_dynamic_pressure(self, qbar_pa: float) -> None:
        """Hold a checked dynamic pressure given directly (InputError if negative)."""
        self.given_pa = check_dynamic_pressure(qbar_pa)

    @property
    def known(self) -> bool:
        """Whether an altitude or a dynamic pressure has been given."""
        return not (math.isnan(self.given_pa) and math.isnan(self.altitude_m))

    @property
    def qbar_pa(self) -> float:
        """Return the dynamic pressure now (NaN before any altitude or qbar input)."""
        if not math.isnan(self.given_pa):
            return self.given_pa
        if math.isnan(self.altitude_m):
            return math.nan
        mach = 0.0 if math.isnan(self.mach) else self.mach
        return 0.5 * GAMMA * self.static_pressure_pa * mach ** 2   # as dynamic_pressure_pa

    @property
    def force_scale(self) -> float:
        """Return qbar / qbar_ref: 1 without a reference or before any altitude or qbar input."""
        if self.reference_pa <= 0.0 or not self.known:
            return 1.0
        return self.qbar_pa / self.reference_pa

    def describe(self) -> str:
        """One line for diagnostics and summaries: qbar and the scale, or why it is 1."""
        if not self.known:
            return 'no altitude or dynamic pressure input yet: force scale 1'
        scale = (f'force scale {self.force_scale:.4g}' if self.reference_pa > 0.0 else
                 'force scale 1 (no flow.reference_dynamic_pressure_pa)')
        return f'qbar {self.qbar_pa:.6g} Pa, {scale}'


def dynamic_pressure_column(mach, altitude_m, given_pa):
    """
    Return a flight's qbar per sample: the given column, else from Mach and altitude, else None.

    ``dynamic_pressure_pa`` wins over ``altitude_m`` where both are given; NaN marks a sample
    before any value of its column (a bag whose altitude starts after its Mach), and a
    sample with neither is NaN (no qbar yet).
    """
    if given_pa is None and altitude_m is None:
        return None
    import numpy as np
    mach = np.asarray(mach, dtype=float)
    out = np.full(mach.shape, np.nan)
    if altitude_m is not None:
        h = np.asarray(altitude_m, dtype=float)
        known = np.isfinite(h)
        out[known] = dynamic_pressure_pa(mach[known], h[known])
    if given_pa is not None:
        given = np.asarray(given_pa, dtype=float)
        out = np.where(np.isfinite(given), given, out)
    return out
