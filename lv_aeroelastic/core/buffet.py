# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Transonic buffet: a seeded, stationary, zero-mean Gaussian random force (docs/model.md section 8).

The paper (Introduction, Ref. 7) names buffeting as the random excitation that is present with or
without the flow-state alternations of Eq. (1). The force b(t) at the fairing station is given by

* a one-sided power spectral density S(f) (force^2/Hz: 1/Hz in units of F0 for normalized runs,
  N^2/Hz from a vehicle file), a table interpolated linearly in log-log, zero outside it,
* an RMS scale against Mach (linear, held at the ends; 1 where there is no Mach input),
* a seed and a sample rate ``rate_hz``: samples u_k at t_k = k / rate_hz, held linear between them,
  so the total force stays piecewise linear and the event-marching solver stays exact.

How the samples are made (:class:`BuffetGenerator`): unit white Gaussian noise w_k in fixed
pages of :data:`WHITE_PAGE` samples, page q drawn from ``SeedSequence(seed, spawn_key=(q',))``
(q' the zig-zag index of q, so pages before the run start exist too and the process is
stationary from k = 0), shaped by one FIR filter h designed from the table by frequency sampling:
``u_k = sum_j h_j w_{k-j}``. Every value u_k is therefore a fixed function of (seed, k): the same
seed gives the same force offline or live, at any speed, however the run is cut into blocks.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import operator
import threading
from typing import Any, Mapping

import numpy as np

from .buffet_pages import first_pages
from .buffet_rms import oscillator_rms
from .params import check_keys, check_table, SPEC_BY_NAME
from ..errors import ParameterError

KEYS = ('seed', 'rate_hz', 'psd_frequency_hz', 'psd', 'mach', 'rms_scale')
"""Keys of a vehicle file's ``buffet:`` section; the ROS parameters add the ``buffet_`` prefix."""

WHITE_PAGE = 4096
"""Samples of white noise per seeded page (fixed: the white noise depends on (seed, k) only)."""

TAPS_PER_LOWEST_PERIOD = 32
"""Taps per (rate_hz / lowest table frequency) of the shaping FIR: see :func:`filter_length`."""

MAX_TAPS = 2 ** 21 + 1
"""Longest shaping filter accepted (a table reaching far below the sample rate is refused)."""


def filter_length(rate_hz: float, lowest_hz: float) -> int:
    """
    Taps of the shaping FIR: odd, ``>= 32 rate_hz / lowest_hz`` (and >= 65).

    The Hann window that makes the frequency-sampling design finite smooths the spectrum over
    +-2 rate_hz / taps (its main lobe), here +-lowest_hz / 16: the table is resolved down to
    its lowest frequency, and the step to zero below it is blurred over a sixteenth of it.
    Beyond twice that width from a step the filter's PSD is within about 0.4 % of the table
    (measured: 0.2 % for a realistic table, 0.4 % for a flat band with two steps). The cost
    per sample hardly depends on the length (one FFT convolution per page of >= taps samples).
    """
    taps = math.ceil(TAPS_PER_LOWEST_PERIOD * rate_hz / lowest_hz)
    return max(65, taps | 1)


def _zigzag(q: int) -> int:
    """Non-negative key of page index q (0, -1, 1, -2, ... -> 0, 1, 2, 3, ...)."""
    return 2 * q if q >= 0 else -2 * q - 1


def _log_ratio(s_b: float, s_a: float) -> float:
    """ln(s_b / s_a) of two positive values, also where their ratio over- or underflows."""
    ratio = s_b / s_a
    return math.log(ratio) if 0.0 < ratio < math.inf else math.log(s_b) - math.log(s_a)


def _segment_power(f_a: float, f_b: float, s_a: float, s_b: float) -> float:
    """
    Closed-form integral of S = s_a (f / f_a)^k over [f_a, f_b], k = ln(s_b/s_a) / ln(f_b/f_a).

    The antiderivative is ``S f / (k + 1)``; at and near k = -1 (S ~ 1/f) it is written as
    ``s_a f_a L expm1(x) / x`` with L = ln(f_b / f_a), x = (k + 1) L, which is exact at x = 0
    (``s_a f_a L``) and does not cancel. Far from it the end-value form cannot overflow.
    """
    if f_b <= f_a or s_a <= 0.0 or s_b <= 0.0:
        return 0.0
    big_l = math.log(f_b / f_a)
    x = _log_ratio(s_b, s_a) + big_l          # (k + 1) L
    if abs(x) < 1.0:
        ratio = math.expm1(x) / x if x != 0.0 else 1.0
        return s_a * f_a * big_l * ratio
    return (s_b * f_b - s_a * f_a) * big_l / x


@dataclasses.dataclass(frozen=True)
class BuffetSpec:
    """
    The buffet force's statistics (docs/model.md 8): seed, sample rate, PSD table, Mach scale.

    ``psd`` is one-sided, in force^2/Hz at ``psd_frequency_hz`` (strictly increasing, > 0).
    The table must put no power above the Nyquist frequency ``rate_hz / 2`` (samples cannot
    carry it) and must not reach absurdly low (see :func:`filter_length`, :data:`MAX_TAPS`).
    Construction validates every value and raises :class:`ParameterError`.
    """

    seed: int
    rate_hz: float
    psd_frequency_hz: tuple[float, ...]
    psd: tuple[float, ...]
    mach: tuple[float, ...] = ()
    rms_scale: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        """Convert the tables to tuples of floats and validate everything (names = fields)."""
        values = _validated({key: getattr(self, key) for key in KEYS}, lambda key: key)
        for key, value in values.items():
            object.__setattr__(self, key, value)

    # -- construction --------------------------------------------------------------------

    @classmethod
    def from_parameters(cls, params: Any) -> 'BuffetSpec | None':
        """Return the spec of a ``Parameters`` (``buffet_*`` fields); None when buffet is off."""
        values = {key: getattr(params, 'buffet_' + key) for key in KEYS}
        values = _validated(values, lambda key: 'buffet_' + key)
        spec = cls(**values)
        return spec if spec.enabled else None

    @classmethod
    def from_mapping(cls, data: Mapping | None, source: str = '') -> 'BuffetSpec':
        """
        Return the spec of a vehicle file's ``buffet:`` section (keys of :data:`KEYS`, no prefix).

        Missing keys take the defaults of the ``buffet_*`` parameters (an empty section is
        buffet off). Errors name ``<source>: buffet.<key>``, the value and the allowed range.
        """
        where = f'{source}: ' if source else ''
        if data is None:
            data = {}
        check_keys(data, f'{where}buffet', KEYS)
        values = _validated(dict(data), lambda key: f'{where}buffet.{key}')
        return cls(**values)

    def with_gain(self, gain: float) -> 'BuffetSpec':
        """
        Return the same force times ``gain`` (a unit change): PSD times gain^2, same seed.

        The white noise is the same, so the samples equal gain times the original ones to
        rounding.
        """
        gain = float(gain)
        if not (math.isfinite(gain) and gain > 0.0):
            raise ParameterError(f'buffet gain = {gain!r} must be finite and > 0')
        return dataclasses.replace(self, psd=tuple(p * gain * gain for p in self.psd))

    # -- statistics ----------------------------------------------------------------------

    @property
    def enabled(self) -> bool:
        """Buffet is on when the PSD table has a positive value."""
        return bool(self.psd) and any(p > 0.0 for p in self.psd)

    def psd_at(self, f: Any) -> np.ndarray:
        """
        One-sided PSD at frequencies ``f`` (Hz): linear in log-log between the table points.

        Zero outside the table, and zero on both intervals next to a table value of 0
        (log-log interpolation toward 0 has no meaning).
        """
        f = np.asarray(f, dtype=float)
        freq = np.asarray(self.psd_frequency_hz)
        s = np.asarray(self.psd)
        out = np.zeros(f.shape)
        if freq.size < 2:
            return out
        inside = (f >= freq[0]) & (f <= freq[-1])
        # the interval to the right and to the left of f: they differ only at a table point,
        # which then keeps its value if either neighbouring interval carries power
        for side in ('right', 'left'):
            i = np.clip(np.searchsorted(freq, f, side=side) - 1, 0, freq.size - 2)
            f0, s0, s1 = freq[i], s[i], s[i + 1]
            live = inside & (s0 > 0.0) & (s1 > 0.0)
            with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
                ratio = s1 / s0
                slope = np.log(ratio) / np.log(freq[i + 1] / f0)
                value = s0 * (f / f0) ** slope
                # adjacent values so far apart that their ratio (or a power on the way)
                # leaves the doubles: the same line in logs, which stays between them
                wide = live & ~(np.isfinite(ratio) & (ratio > 0.0) & np.isfinite(value))
                if wide.any():
                    log_s0 = np.log(np.where(live, s0, 1.0))
                    slope = np.where(wide, (np.log(np.where(live, s1, 1.0)) - log_s0)
                                     / np.log(freq[i + 1] / f0), slope)
                    value = np.where(wide, np.exp(log_s0 + slope * np.log(f / f0)), value)
            out[live] = np.maximum(out[live], value[live])
        return out

    def interpolated_psd_at(self, f: Any) -> np.ndarray:
        """
        One-sided PSD of the force as the solver sees it: the samples held linear between them.

        Linear interpolation is the samples convolved with a triangle of half-width T = 1/rate_hz,
        whose transfer function is ``T sinc^2(f T)``: the (time-averaged) PSD of the continuous
        force is the sampled PSD, periodic in the rate (the aliases: ``S`` folded back into
        [0, rate/2]), times the *power* transfer ``sinc^4(f T)``. Below about rate/20 it equals
        :meth:`psd_at` within 1 %; at rate/4 it is 34 % lower; above rate/2 the aliases remain.
        """
        f = np.abs(np.asarray(f, dtype=float))
        rate = self.rate_hz
        folded = np.abs(f - rate * np.round(f / rate))
        return np.sinc(f / rate) ** 4 * self.psd_at(folded)

    def power_between(self, f_a: float, f_b: float) -> float:
        """Integral of :meth:`psd_at` over [f_a, f_b] (force^2), in closed form per interval."""
        freq, s = self.psd_frequency_hz, self.psd
        total = 0.0
        for i in range(len(freq) - 1):
            a, b = max(freq[i], f_a), min(freq[i + 1], f_b)
            if b > a and s[i] > 0.0 and s[i + 1] > 0.0:
                sa, sb = self.psd_at(np.array([a, b]))
                total += _segment_power(a, b, float(sa), float(sb))
        return total

    @property
    def rms(self) -> float:
        """RMS of the force before the Mach scale: sqrt of the integral of the table."""
        freq, s = self.psd_frequency_hz, self.psd
        return math.sqrt(sum(_segment_power(freq[i], freq[i + 1], s[i], s[i + 1])
                             for i in range(len(freq) - 1)))

    @property
    def band(self) -> tuple[float, float]:
        """Lowest and highest frequency with power (NaN, NaN when off)."""
        return _power_band(self.psd_frequency_hz, self.psd)

    def scale(self, mach: Any) -> Any:
        """
        RMS scale at ``mach``: linear in the table, held at its ends.

        1.0 when the table is empty or Mach is NaN (no Mach input: the paper's always-active
        runs). Accepts a number (returns float) or an array (returns an array).
        """
        m = np.asarray(mach, dtype=float)
        if self.mach:
            value = np.interp(m, self.mach, self.rms_scale)
            value = np.where(np.isnan(m), 1.0, value)
        else:
            value = np.ones(m.shape)
        return float(value) if value.ndim == 0 else value


def _power_band(freq: tuple[float, ...], psd: tuple[float, ...]) -> tuple[float, float]:
    """First and last frequency of the intervals that carry power (both ends positive)."""
    live = [i for i in range(len(freq) - 1) if psd[i] > 0.0 and psd[i + 1] > 0.0]
    if not live:
        return math.nan, math.nan
    return freq[live[0]], freq[live[-1] + 1]


_ACCEPTED: collections.OrderedDict = collections.OrderedDict()
_ACCEPTED_SIZE = 256


def _frozen(values: Mapping[str, Any]):
    """Return a hashable key of the values with their types (True is not 1), or None."""
    def one(v):
        if isinstance(v, (list, tuple)):
            return tuple(one(x) for x in v)
        if isinstance(v, (bool, int, float, str)) or v is None:
            return (type(v).__name__, v)
        raise TypeError
    try:
        return tuple((key, one(values[key])) for key in KEYS if key in values) + (
            tuple(sorted(str(k) for k in values)),)
    except TypeError:
        return None


def _validated(values: Mapping[str, Any], label) -> dict[str, Any]:
    """
    Every value checked against its ``buffet_*`` ParamSpec, then the tables as a whole.

    ``label(key)`` is the name the messages use, so an error names what the user wrote.
    Accepted values are remembered (the result does not depend on the label): a sweep
    validates one buffet section per case, the same one with another seed.
    """
    rest = {k: v for k, v in values.items() if k != 'seed'}
    key = _frozen(rest)   # the seed alone is checked each time: a sweep's cases differ in it
    found = _ACCEPTED.get(key) if key is not None else None
    if found is None:
        found = _checked(values, label)
        if key is not None:
            _ACCEPTED[key] = dict(found)
            if len(_ACCEPTED) > _ACCEPTED_SIZE:
                _ACCEPTED.popitem(last=False)
    spec = dataclasses.replace(SPEC_BY_NAME['buffet_seed'], name=label('seed'))
    return {**found, 'seed': spec.check(values.get('seed', spec.default))}


def _checked(values: Mapping[str, Any], label) -> dict[str, Any]:
    """Run the checks of :func:`_validated`, raising ParameterError naming the value."""
    out: dict[str, Any] = {}
    for key in KEYS:
        spec = dataclasses.replace(SPEC_BY_NAME['buffet_' + key], name=label(key))
        out[key] = spec.check(values.get(key, spec.default))
    freq, psd = out['psd_frequency_hz'], out['psd']
    check_table(label('psd_frequency_hz'), freq, label('psd'), psd)
    check_table(label('mach'), out['mach'], label('rms_scale'), out['rms_scale'])
    if len(freq) == 1:
        raise ParameterError(f'{label("psd")} = {list(psd)}: a PSD table needs at least 2 '
                             'points (or none: buffet off)')
    if any(p > 0.0 for p in psd):
        low, high = _power_band(freq, psd)
        if math.isnan(low):
            raise ParameterError(
                f'{label("psd")} = {list(psd)} has no two adjacent positive values: the PSD is '
                'zero everywhere (log-log interpolation toward 0 is 0)')
        rate = out['rate_hz']
        if high > 0.5 * rate * (1.0 + 1e-12):
            raise ParameterError(
                f'{label("psd_frequency_hz")} has power up to {high:g} Hz, above the Nyquist '
                f'frequency {0.5 * rate:g} Hz of {label("rate_hz")} = {rate:g}: allowed '
                f'{label("rate_hz")} >= {2.0 * high:g} or a table ending at <= {0.5 * rate:g} Hz')
        taps = filter_length(rate, low)
        if taps > MAX_TAPS:
            raise ParameterError(
                f'{label("psd_frequency_hz")}: lowest frequency with power {low:g} Hz is too '
                f'low for {label("rate_hz")} = {rate:g} (a {taps}-tap shaping filter); allowed '
                f'>= {TAPS_PER_LOWEST_PERIOD * rate / (MAX_TAPS - 1):g} Hz')
    return out


class _Lru:
    """A tiny least-recently-used cache of pages."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.items: collections.OrderedDict[int, np.ndarray] = collections.OrderedDict()

    def get(self, key: int) -> np.ndarray | None:
        page = self.items.get(key)
        if page is not None:
            self.items.move_to_end(key)
        return page

    def put(self, key: int, page: np.ndarray) -> None:
        self.items[key] = page
        if len(self.items) > self.capacity:
            self.items.popitem(last=False)


_SHAPING: collections.OrderedDict = collections.OrderedDict()
_SHAPING_LOCK = threading.Lock()
SHAPING_CACHE = 32
"""Shaping filters kept: a sweep's cases share one spectrum and differ only in the seed."""


def _shaping(spec: 'BuffetSpec'):
    """
    (taps, page size, FFT size, FFT of the taps) of a spectrum, designed once per spectrum.

    The filter depends on the rate and the PSD table only, never on the seed or the Mach scale,
    so every case of a sweep (each with its own seed) reuses one design: the same arrays, hence
    bitwise the samples a fresh design gives. The arrays are shared read-only.
    """
    key = (spec.rate_hz, spec.psd_frequency_hz, spec.psd)
    with _SHAPING_LOCK:
        found = _SHAPING.get(key)
        if found is not None:
            _SHAPING.move_to_end(key)
            return found
    taps = BuffetGenerator._design(spec)
    n_taps = taps.size
    page_size = WHITE_PAGE * max(1, -(-(n_taps - 1) // WHITE_PAGE))
    fft_size = 1 << math.ceil(math.log2(page_size + n_taps - 1))
    found = (taps, page_size, fft_size, np.fft.rfft(taps, fft_size))
    for array in (found[0], found[3]):
        array.setflags(write=False)
    with _SHAPING_LOCK:
        _SHAPING[key] = found
        if len(_SHAPING) > SHAPING_CACHE:
            _SHAPING.popitem(last=False)
    return found


class BuffetGenerator:
    """
    Samples u_k of the buffet force of a :class:`BuffetSpec`, deterministic in (seed, k).

    Shaping filter (frequency sampling): the amplitude ``sqrt(S(f) rate / 2)`` on an FFT grid
    four times finer than the filter (so the grid spacing is <= lowest table frequency / 128),
    inverse-transformed to a zero-phase response, cut to :func:`filter_length` taps around its
    centre and Hann-windowed (the causal form only delays the force by (taps - 1) / 2 samples,
    which a stationary random process does not notice). The taps are then scaled so that
    ``sum h_j^2`` equals the table's integral: the variance of u_k is ``spec.rms^2`` exactly
    (the window alone loses 0.05-0.25 %, mostly at steps to zero), and the discrete PSD
    ``2 |H(f)|^2 / rate`` follows the table within about 0.4 % except within lowest frequency / 8
    of a step to zero (:func:`filter_length`).

    Output pages of P samples (P a multiple of :data:`WHITE_PAGE`, >= taps - 1) are computed by
    one FFT convolution each (overlap-save) from the white pages they need, always in the same
    way, and kept in small LRU caches: any sequence of requests, any block sizes, any order
    gives bitwise the same u_k. A request inside a cached page costs a few microseconds.
    """

    def __init__(self, spec: BuffetSpec) -> None:
        self.spec = spec
        self._lock = threading.Lock()
        self._enabled = spec.enabled
        if not self._enabled:
            self._taps = np.zeros(1)
            self.page_size = WHITE_PAGE
            return
        self._taps, self.page_size, self._fft_size, self._taps_fft = _shaping(spec)
        n_taps = self._taps.size
        pages = max(2, min(8, 2 ** 21 // self.page_size))
        self._out = _Lru(pages)
        self._white = _Lru(2 * (self.page_size + n_taps) // WHITE_PAGE + 2)

    @staticmethod
    def _design(spec: BuffetSpec) -> np.ndarray:
        """Return the shaping FIR (see the class): frequency sampling, Hann window, exact power."""
        rate = spec.rate_hz
        n_taps = filter_length(rate, spec.band[0])
        n_grid = 1 << math.ceil(math.log2(4 * n_taps))
        grid = np.arange(n_grid // 2 + 1) * (rate / n_grid)
        psd = spec.psd_at(grid)
        while not psd.any() and n_grid < 1 << 24:
            # a band narrower than the grid's spacing: a finer grid (the same bits otherwise)
            n_grid *= 2
            grid = np.arange(n_grid // 2 + 1) * (rate / n_grid)
            psd = spec.psd_at(grid)
        ideal = np.fft.irfft(np.sqrt(psd * (0.5 * rate)), n_grid)
        half = (n_taps - 1) // 2
        taps = np.concatenate((ideal[-half:], ideal[:half + 1]))
        taps *= np.hanning(n_taps + 2)[1:-1]
        return taps * (spec.rms / math.sqrt(float(np.dot(taps, taps))))

    @property
    def taps(self) -> np.ndarray:
        """Return a copy of the shaping filter h (u_k = sum_j h_j w_{k-j})."""
        return self._taps.copy()

    def realized_psd(self, n_fft: int = 2 ** 20) -> tuple[np.ndarray, np.ndarray]:
        """Return frequencies and the exact one-sided PSD ``2 |H(f)|^2 / rate`` of the samples."""
        rate = self.spec.rate_hz
        n_fft = max(n_fft, 1 << math.ceil(math.log2(4 * self._taps.size)))
        response = np.fft.rfft(self._taps, n_fft)
        return (np.fft.rfftfreq(n_fft, 1.0 / rate),
                (2.0 / rate) * (response.real ** 2 + response.imag ** 2))

    def unit_samples(self, k0: int, k1: int) -> np.ndarray:
        """
        Return u_k for k0 <= k < k1 (at t = k / rate_hz from the run start), before the Mach scale.

        Deterministic in (seed, k) alone; negative k are the same stationary process before
        the start. Zeros when the spec is off.
        """
        k0, k1 = operator.index(k0), operator.index(k1)
        if k1 < k0:
            raise ValueError(f'unit_samples: k1 = {k1} is below k0 = {k0}')
        if not self._enabled:
            return np.zeros(k1 - k0)
        size = self.page_size
        p0, p1 = k0 // size, (k1 - 1) // size
        with self._lock:
            if p0 == p1:          # the live node's case: a slice of one (cached) page
                start = k0 - p0 * size
                return self._page(p0)[start:start + k1 - k0].copy()
            out = np.empty(k1 - k0)
            for p in range(p0, p1 + 1):
                a, b = max(k0, p * size), min(k1, (p + 1) * size)
                out[a - k0:b - k0] = self._page(p)[a - p * size:b - p * size]
            return out

    def _page(self, p: int) -> np.ndarray:
        """Output page p: u_k for p P <= k < (p + 1) P, one overlap-save FFT convolution."""
        page = self._out.get(p)
        if page is None:
            page = self._convolve(self._segment(p)[None, :])[0]
            self._out.put(p, page)
        return page

    def _segment(self, p: int) -> np.ndarray:
        """Return the white samples page p is filtered from: its own and the taps - 1 before."""
        size, history = self.page_size, self._taps.size - 1
        first = p * size - history                       # first white sample needed
        q0, q1 = first // WHITE_PAGE, ((p + 1) * size - 1) // WHITE_PAGE
        white = np.concatenate([self._white_page(q) for q in range(q0, q1 + 1)])
        return white[first - q0 * WHITE_PAGE:(p + 1) * size - q0 * WHITE_PAGE]

    def _convolve(self, segments: np.ndarray) -> np.ndarray:
        """Overlap-save: each row of white samples filtered, the page's samples kept."""
        size, history = self.page_size, self._taps.size - 1
        full = np.fft.irfft(np.fft.rfft(segments, self._fft_size, axis=1) * self._taps_fft,
                            self._fft_size, axis=1)
        return full[:, history:history + size].copy()

    def _white_page(self, q: int) -> np.ndarray:
        """White page q: ``SeedSequence(seed).spawn`` child number zigzag(q), standard normal."""
        page = self._white.get(q)
        if page is None:
            sequence = np.random.SeedSequence(self.spec.seed, spawn_key=(_zigzag(q),))
            page = np.random.default_rng(sequence).standard_normal(WHITE_PAGE)
            self._white.put(q, page)
        return page


__all__ = ['BuffetGenerator', 'BuffetSpec', 'filter_length', 'first_pages', 'KEYS',
           'oscillator_rms']
