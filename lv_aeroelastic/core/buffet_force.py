# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The buffet force as the exact solver consumes it: linear between its samples (docs/model.md 8).

The unit samples come from :mod:`.buffet` (a seeded spectrum, in pages of BUFFET_PAGE
samples); the solver ends a segment at every sample time, so the force is linear on each.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .timegrid import grid_index, grid_time

BUFFET_PAGE = 4096


class BuffetForce:
    """
    The buffet force b(t) as the solver consumes it (docs/model.md section 8).

    Sample k is at ``t0 + k / rate``; on [t_k, t_k+1] the force is
    ``s_k (u_k + (u_k+1 - u_k)(t - t_k) rate)``: the generator's unit samples u linear between
    them, times the RMS scale s_k at the Mach received before t_k. It therefore depends on
    the seed and the inputs only, never on how the run is cut into blocks or sampled.
    """

    def __init__(self, generator, spec, t0: float, gain: float = 1.0):
        self.generator, self.spec, self.t0 = generator, spec, t0
        self.rate = spec.rate_hz
        self.gain = gain
        self.mach = math.nan
        self._page_k = -1
        self._page = np.empty(0)
        self.k = 0
        self.scale_k = spec.scale(math.nan)
        # live runs compute the next page on a thread while this one is in use, so a tick
        # never waits for a page's FFT (the generator is thread-safe; the values are the same)
        self.prefetch = False

    def _u(self, k: int) -> float:
        page = k // BUFFET_PAGE
        if page != self._page_k:
            self._page = self.generator.unit_samples(page * BUFFET_PAGE,
                                                     (page + 1) * BUFFET_PAGE + 1)
            self._page_k = page
            if self.prefetch:
                nxt = (page + 1) * BUFFET_PAGE
                threading.Thread(target=self.generator.unit_samples,
                                 args=(nxt, nxt + BUFFET_PAGE + 1), daemon=True).start()
        return float(self._page[k - page * BUFFET_PAGE])

    def warm(self) -> None:
        """Compute the current page and the next one now (before a real-time run)."""
        self._u(self.k)
        nxt = (self.k // BUFFET_PAGE + 1) * BUFFET_PAGE
        self.generator.unit_samples(nxt, nxt + BUFFET_PAGE + 1)

    def time(self, k: int) -> float:
        """Time of sample k."""
        return grid_time(self.t0, k, self.rate)

    def locate(self, t: float) -> None:
        """Put the current interval at the one that holds t (start, reset)."""
        self.k = grid_index(self.t0, self.rate, t)
        self.scale_k = self.spec.scale(self.mach)

    def step(self) -> None:
        """Move to the next interval; its scale is the one at the latest Mach."""
        self.k += 1
        self.scale_k = self.spec.scale(self.mach)

    def value_and_slope(self, t: float) -> tuple[float, float]:
        """b(t) and db/dt on the current interval (N, N/s)."""
        u0, u1 = self._u(self.k), self._u(self.k + 1)
        slope = (u1 - u0) * self.rate
        s = self.scale_k * self.gain
        return s * (u0 + slope * (t - self.time(self.k))), s * slope

    def next_time(self) -> float:
        """End of the current interval."""
        return self.time(self.k + 1)
