# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The first buffet page of many generators at once (issue 15.2: a sweep's cases, a seed each).

Re-exported by :mod:`lv_aeroelastic.core.buffet`; see :class:`~.buffet.BuffetGenerator`.
"""

import numpy as np

FIRST_PAGES_ROWS = 8
"""Pages convolved per two-dimensional FFT call by :func:`first_pages` (bounds its memory)."""


def first_pages(generators: list) -> list[np.ndarray]:
    """
    Return page 0 (u_0 .. u_P-1) of many generators at once: a sweep's cases, a seed each.

    Generators that share a shaping filter (:func:`_shaping`: one spectrum) are convolved
    together, :data:`FIRST_PAGES_ROWS` per FFT call; numpy's FFT transforms each row of a
    two-dimensional array as it transforms that row alone, so every page is bitwise the one
    :meth:`BuffetGenerator.unit_samples` gives (test_buffet_batch.py checks it). Each page
    also goes into its generator's cache. Generators that are off give zeros.
    """
    out: list = [None] * len(generators)
    groups: dict[int, list[int]] = {}
    for i, g in enumerate(generators):
        if not g._enabled:
            out[i] = np.zeros(g.page_size)
        else:
            groups.setdefault(id(g._taps_fft), []).append(i)
    for index in groups.values():
        for a in range(0, len(index), FIRST_PAGES_ROWS):
            rows = index[a:a + FIRST_PAGES_ROWS]
            segments = []
            for i in rows:
                with generators[i]._lock:
                    segments.append(generators[i]._segment(0))
            pages = generators[rows[0]]._convolve(np.stack(segments))  # shared, read-only taps
            for i, page in zip(rows, pages):
                with generators[i]._lock:
                    generators[i]._out.put(0, page)
                out[i] = page
    return out
