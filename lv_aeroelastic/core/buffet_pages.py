# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The first buffet page of many generators at once (a sweep's cases, a seed each).

Re-exported by :mod:`lv_aeroelastic.core.buffet`; see :class:`~.buffet.BuffetGenerator`.
"""

import numpy as np

from . import seed_sequence

FIRST_PAGES_ROWS = 8
"""Pages convolved per two-dimensional FFT call by :func:`first_pages` (bounds its memory)."""


def first_pages(generators: list) -> list[np.ndarray]:
    """
    Return page 0 (u_0 .. u_P-1) of many generators at once: a sweep's cases, a seed each.

    Generators that share a shaping filter (:func:`_shaping`: one spectrum) are convolved
    together, :data:`FIRST_PAGES_ROWS` per FFT call; numpy's FFT transforms each row of a
    two-dimensional array as it transforms that row alone, so every page is bitwise the one
    :meth:`BuffetGenerator.unit_samples` gives (test_batch_vehicle.py checks it). Each page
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


def seed_states(seeds: np.ndarray, key: int, words: int = 4) -> np.ndarray:
    """
    ``SeedSequence(seed, spawn_key=(key,)).generate_state(words, uint64)`` of every seed.

    Seeds 0 <= seed < 2^64 as their two 32-bit words (:func:`.seed_sequence.states`); shape
    (seeds, words).
    """
    seeds = np.asarray(seeds, dtype=np.uint64)
    return seed_sequence.states([seeds & np.uint64(0xFFFFFFFF), seeds >> np.uint64(32)],
                                [key], words)


def first_pages_of_seeds(spec, seeds) -> np.ndarray:
    """
    Page 0 of ``BuffetGenerator(replace(spec, seed=s))`` for every seed s: shape (seeds, P).

    The generators' own arithmetic without a generator per case: every white page's
    ``SeedSequence(seed, spawn_key=(zigzag(q),))`` state for all seeds at once
    (:func:`seed_states`), its standard normals from ``Generator(PCG64(state))`` as
    ``default_rng`` draws them, and the overlap-save convolution of
    ``BuffetGenerator._convolve`` on :data:`FIRST_PAGES_ROWS` rows per FFT call, so each page
    is bitwise the generator's (test_batch_vehicle.py).
    """
    from .buffet import _shaping, _zigzag, WHITE_PAGE
    seeds = np.asarray(seeds, dtype=np.uint64)
    taps, size, fft_size, taps_fft = _shaping(spec)
    history = taps.size - 1
    q0, q1 = (-history) // WHITE_PAGE, (size - 1) // WHITE_PAGE
    states = [seed_states(seeds, _zigzag(q)) for q in range(q0, q1 + 1)]
    first = -history - q0 * WHITE_PAGE
    out = np.empty((seeds.size, size))
    white = np.empty((FIRST_PAGES_ROWS, len(states) * WHITE_PAGE))
    for a in range(0, seeds.size, FIRST_PAGES_ROWS):
        rows = min(FIRST_PAGES_ROWS, seeds.size - a)
        for j, state in enumerate(states):
            for i in range(rows):
                bits = np.random.PCG64(seed_sequence.State(state[a + i]))
                np.random.Generator(bits).standard_normal(
                    out=white[i, j * WHITE_PAGE:(j + 1) * WHITE_PAGE])
        segments = white[:rows, first:first + history + size]
        full = np.fft.irfft(np.fft.rfft(segments, fft_size, axis=1) * taps_fft, fft_size,
                            axis=1)
        out[a:a + rows] = full[:, history:history + size]
    return out
