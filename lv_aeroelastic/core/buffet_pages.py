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


# numpy.random.SeedSequence's hash constants (numpy/random/bit_generator.pyx)
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43b0d7e5, 0x931e8875, 0x8b51f9dd, 0x58f38ded
_MIX_L, _MIX_R, _MASK = 0xca01f9dd, 0x4973f715, 0xFFFFFFFF


def seed_states(seeds: np.ndarray, key: int, words: int = 4) -> np.ndarray:
    """
    ``SeedSequence(seed, spawn_key=(key,)).generate_state(words, uint64)`` of every seed.

    SeedSequence's algorithm on an array of seeds (0 <= seed < 2^64, 0 <= key < 2^32): the
    entropy words (the seed's two 32-bit halves, padded with zeros to the pool size of 4, as
    a spawned sequence pads them), hashed into the pool and mixed, then the key word mixed
    into each pool word, then the output hash; uint32 arithmetic, wrapping. Shape
    (seeds, words); equal to numpy's (test_batch_vehicle.py).
    """
    seeds = np.asarray(seeds, dtype=np.uint64)
    n = seeds.size
    entropy = [(seeds & np.uint64(_MASK)).astype(np.uint32),
               (seeds >> np.uint64(32)).astype(np.uint32)]
    entropy += [np.zeros(n, dtype=np.uint32)] * 2 + [np.full(n, key, dtype=np.uint32)]
    h = _INIT_A

    def hashmix(value):
        nonlocal h
        value = value ^ np.uint32(h)
        h = (h * _MULT_A) & _MASK
        value = value * np.uint32(h)
        return value ^ (value >> np.uint32(16))

    def mix(x, y):
        out = np.uint32(_MIX_L) * x - np.uint32(_MIX_R) * y
        return out ^ (out >> np.uint32(16))
    with np.errstate(over='ignore'):
        pool = [hashmix(entropy[i]) for i in range(4)]
        for src in range(4):
            for dst in range(4):
                if src != dst:
                    pool[dst] = mix(pool[dst], hashmix(pool[src]))
        for dst in range(4):
            pool[dst] = mix(pool[dst], hashmix(entropy[4]))
        out = np.empty((n, 2 * words), dtype=np.uint32)
        h = _INIT_B
        for i in range(2 * words):
            value = pool[i % 4] ^ np.uint32(h)
            h = (h * _MULT_B) & _MASK
            value = value * np.uint32(h)
            out[:, i] = value ^ (value >> np.uint32(16))
    return np.ascontiguousarray(out.astype('<u4')).view('<u8').astype(np.uint64)


class _State(np.random.bit_generator.ISeedSequence):
    """A seed sequence whose state is already computed (PCG64 asks it for 4 words)."""

    __slots__ = ('state',)

    def __init__(self, state):
        self.state = state

    def generate_state(self, n_words, dtype=np.uint32):
        """Return the precomputed words (PCG64 asks for exactly these: 4 uint64)."""
        return self.state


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
                np.random.Generator(np.random.PCG64(_State(state[a + i]))).standard_normal(
                    out=white[i, j * WHITE_PAGE:(j + 1) * WHITE_PAGE])
        segments = white[:rows, first:first + history + size]
        full = np.fft.irfft(np.fft.rfft(segments, fft_size, axis=1) * taps_fft, fft_size,
                            axis=1)
        out[a:a + rows] = full[:, history:history + size]
    return out
