# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
numpy's ``SeedSequence`` on arrays: the generator states of many seeds or spawn keys at once.

A sweep draws case k from ``SeedSequence(seed, spawn_key=(k, 0))`` and a case's buffet page
from ``SeedSequence(buffet_seed, spawn_key=(q,))`` (docs/model.md section 9); building one
SeedSequence per case costs more than the case's kernel. :func:`states` runs SeedSequence's
own algorithm (numpy/random/bit_generator.pyx: the entropy hashed into a pool of four 32-bit
words and mixed, the spawn key's words mixed in, the output hash) in uint32 arithmetic on
arrays, so every row is bitwise the state numpy gives (tested against numpy).
"""

from __future__ import annotations

import numpy as np

# SeedSequence's hash constants and its pool size
_INIT_A, _MULT_A, _INIT_B, _MULT_B = 0x43b0d7e5, 0x931e8875, 0x8b51f9dd, 0x58f38ded
_MIX_L, _MIX_R, _MASK = 0xca01f9dd, 0x4973f715, 0xFFFFFFFF
POOL_SIZE = 4


def int_words(value: int) -> list[int]:
    """Return a non-negative int's 32-bit words, least significant first (at least one)."""
    words = []
    while True:
        words.append(value & _MASK)
        value >>= 32
        if not value:
            return words


def states(entropy: list, spawn_key: list, words: int) -> np.ndarray:
    """
    ``SeedSequence(entropy, spawn_key=spawn_key).generate_state(words, uint64)`` per row.

    ``entropy`` and ``spawn_key`` are lists of 32-bit words, each a scalar or an array (all
    arrays of one length n; the entropy's words as :func:`int_words` gives them). With a spawn
    key the entropy is padded with zero words to the pool size, as SeedSequence pads it.
    Returns an (n, words) uint64 array.
    """
    n = max([np.size(w) for w in (*entropy, *spawn_key)] + [1])

    def column(word):
        return np.broadcast_to(np.asarray(word, dtype=np.uint64).astype(np.uint32), (n,))
    entropy = [column(w) for w in entropy]
    if spawn_key:
        entropy += [column(0)] * (POOL_SIZE - len(entropy))
    assembled = entropy + [column(w) for w in spawn_key]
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
        pool = [hashmix(assembled[i] if i < len(assembled) else column(0))
                for i in range(POOL_SIZE)]
        for src in range(POOL_SIZE):
            for dst in range(POOL_SIZE):
                if src != dst:
                    pool[dst] = mix(pool[dst], hashmix(pool[src]))
        for src in range(POOL_SIZE, len(assembled)):
            for dst in range(POOL_SIZE):
                pool[dst] = mix(pool[dst], hashmix(assembled[src]))
        out = np.empty((n, 2 * words), dtype=np.uint32)
        h = _INIT_B
        for i in range(2 * words):
            value = pool[i % POOL_SIZE] ^ np.uint32(h)
            h = (h * _MULT_B) & _MASK
            value = value * np.uint32(h)
            out[:, i] = value ^ (value >> np.uint32(16))
    return np.ascontiguousarray(out.astype('<u4')).view('<u8').astype(np.uint64)


class State(np.random.bit_generator.ISeedSequence):
    """A seed sequence whose state is already computed (PCG64 asks it for 4 words)."""

    __slots__ = ('state',)

    def __init__(self, state):
        self.state = state

    def generate_state(self, n_words, dtype=np.uint32):
        """Return the precomputed words (PCG64 asks for exactly these: 4 uint64)."""
        return self.state
