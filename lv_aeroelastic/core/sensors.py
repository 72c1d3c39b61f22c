# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What a rate gyro and an accelerometer at a sensor station read (docs/model.md section 7).

The bending contribution at station s is exact: ``omega_s = sum phi_i'(x_s) q_i'`` (rad/s)
and ``a_s = sum phi_i(x_s) q_i''`` (m/s^2), q'' from the modal equation. On top, each
instrument has the usual three error terms, from the sensor's own seed: white noise of
density N (discrete standard deviation ``N sqrt(rate)``), a bias random walk of density K
(increments of standard deviation ``K / sqrt(rate)``) and a turn-on bias drawn once. The
samples are drawn in order, so the same seed gives the same noise offline and live.
:meth:`ImuModel.instrument` saturates and quantizes the readings (docs/model.md 11) and
:func:`apply_fault` adds the injected sensor faults on top.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .vehicle import Sensor, Vehicle
from ..errors import brief, ParameterError

FAULT_KINDS = ('none', 'off', 'stuck', 'bias', 'noise')
DRAWS_AHEAD = 256
"""Live samples whose noise draws are drawn at once (the same draws, in the same order)."""


def station_matrices(vehicle: Vehicle, sensor: Sensor) -> tuple[np.ndarray, np.ndarray]:
    """(phi'(x_s), phi(x_s)) of every mode: rows of the rate and acceleration maps."""
    return (np.array([m.slope[sensor.name] for m in vehicle.modes]),
            np.array([m.shape[sensor.name] for m in vehicle.modes]))


def axes(sensor: Sensor) -> tuple[int, int]:
    """
    Return the body axes of the gyro and accelerometer signals (REP 103: x fwd, z up).

    Pitch plane: angular_velocity.y and linear_acceleration.z; yaw plane: z and y.
    """
    return (1, 2) if sensor.plane == 'pitch' else (2, 1)


def _scales(density: float, walk: float, rate: float) -> tuple[float, float | None]:
    """Scales of a sample's white-noise draw and bias-walk draw (None without a walk)."""
    return density * math.sqrt(rate), (walk / math.sqrt(rate) if walk > 0.0 else None)


class ImuModel:
    """
    One IMU's samples: bending signals into the readings of its two signal axes.

    A reading is the gyro's value on :attr:`gyro_axis` and the accelerometer's on
    :attr:`accel_axis`; the other axes are zero whatever the errors and faults, so the
    readings are computed on those two signals and :meth:`vectors` makes the (n, 3) arrays
    at the end. :meth:`measure` takes consecutive samples (the sensor's own rate).
    """

    def __init__(self, vehicle: Vehicle, sensor: Sensor):
        self.sensor = sensor
        self.slope, self.shape = station_matrices(vehicle, sensor)
        self.gyro_axis, self.accel_axis = axes(sensor)
        self.rng = np.random.default_rng(np.random.SeedSequence(sensor.seed))
        self.gyro_bias = self.rng.normal(0.0, 1.0) * sensor.gyro_turn_on_bias_sigma
        self.accel_bias = self.rng.normal(0.0, 1.0) * sensor.accel_turn_on_bias_sigma
        self.rate = sensor.rate_hz
        # draws the live samples take from, DRAWS_AHEAD samples' at a time (one numpy call
        # costs as much as a few hundred draws); the stream of draws is the same, in order
        self._ahead: list[float] = []
        self._taken = 0
        # the draws' scales: white noise N sqrt(rate), the walk's steps K / sqrt(rate) (None:
        # no walk, the bias stays as drawn)
        self._gyro_scales = _scales(sensor.gyro_noise_density, sensor.gyro_bias_random_walk,
                                    self.rate)
        self._accel_scales = _scales(sensor.accel_noise_density,
                                     sensor.accel_bias_random_walk, self.rate)

    @property
    def gyro_variance(self) -> float:
        """Variance of one gyro sample's white noise, (N sqrt(rate))^2."""
        return self.sensor.gyro_noise_density ** 2 * self.rate

    @property
    def accel_variance(self) -> float:
        """Variance of one accelerometer sample's white noise."""
        return self.sensor.accel_noise_density ** 2 * self.rate

    def bending(self, qdot: np.ndarray, qddot: np.ndarray, stations=None
                ) -> tuple[np.ndarray, np.ndarray]:
        """
        Bending rate (rad/s) and acceleration (m/s^2) at the station, before errors.

        ``stations``: (slope, shape) per sample, (n, N) each, where a schedule changes them
        (docs/model.md 11); else the station's constants.
        """
        if stations is not None:
            slope, shape = stations
            return np.einsum('ij,ij->i', qdot, slope), np.einsum('ij,ij->i', qddot, shape)
        return qdot @ self.slope, qddot @ self.shape

    def restation(self, slope: np.ndarray, shape: np.ndarray) -> None:
        """Take the station's phi' and phi of every mode (a schedule's values now)."""
        self.slope, self.shape = slope, shape

    def bending_now(self, qdot: np.ndarray, qddot: np.ndarray) -> tuple[float, float]:
        """
        :meth:`bending` of one state (q' and q'' of every mode) as floats (the live path).

        Two vectors' dot is numpy's vector dot, as a (1, N) block's product is; a block of
        several rows goes through the matrix product and may differ in the last bit.
        """
        return float(qdot.dot(self.slope)), float(qddot.dot(self.shape))

    def _errors(self, normal: np.ndarray, scales: tuple, bias: float):
        """White noise plus bias (turn-on and random walk) from two columns of N(0, 1) draws."""
        white_scale, walk_scale = scales
        white = normal[:, 0] * white_scale
        if walk_scale is not None and normal.shape[0]:
            # summed from the carried bias, in order: the same bits however the run is cut
            path = np.cumsum(np.concatenate(([bias], normal[:, 1] * walk_scale)))[1:]
            return white + path, float(path[-1])
        return white + bias, bias

    def _draws(self, n: int) -> np.ndarray:
        """Return the next n samples' N(0, 1) draws, (n, 4): any drawn ahead first."""
        ahead, i = self._ahead, self._taken
        k = min(n, (len(ahead) - i) // 4)
        if not k:
            return self.rng.standard_normal((n, 4))
        self._taken = i + 4 * k
        first = np.array(ahead[i:i + 4 * k]).reshape(k, 4)
        return first if k == n else np.vstack([first, self.rng.standard_normal((n - k, 4))])

    def measure(self, rate, accel):
        """
        Return the gyro and accelerometer readings of samples from their bending signals.

        ``rate`` and ``accel`` are (n,) arrays of consecutive samples, or floats: one sample
        (the live node's case: the same draws and arithmetic as a block of one, in floats).
        Four draws a sample, in sample order: the noise is the same however the run is cut.
        """
        if isinstance(rate, float):
            ahead, i = self._ahead, self._taken
            if i == len(ahead):
                ahead[:] = self.rng.standard_normal(4 * DRAWS_AHEAD).tolist()
                i = 0
            g_white, g_walk, a_white, a_walk = ahead[i:i + 4]
            self._taken = i + 4
            (gw, gk), (aw, ak) = self._gyro_scales, self._accel_scales
            if gk is not None:
                self.gyro_bias = self.gyro_bias + g_walk * gk
            if ak is not None:
                self.accel_bias = self.accel_bias + a_walk * ak
            return (rate + (g_white * gw + self.gyro_bias),
                    accel + (a_white * aw + self.accel_bias))
        normal = self._draws(rate.size)
        gyro_err, self.gyro_bias = self._errors(normal[:, :2], self._gyro_scales,
                                                self.gyro_bias)
        accel_err, self.accel_bias = self._errors(normal[:, 2:], self._accel_scales,
                                                  self.accel_bias)
        return rate + gyro_err, accel + accel_err

    @property
    def has_effects(self) -> bool:
        """Whether the instrument saturates or quantizes either signal."""
        s = self.sensor
        return bool(s.gyro_range_rad_s or s.gyro_resolution_rad_s or s.accel_range_m_s2
                    or s.accel_resolution_m_s2)

    def instrument(self, w, a):
        """
        Return readings as the instrument publishes them: clamped to +-range, then rounded.

        docs/model.md 11: after noise and bias, each signal is clamped to its range, then
        rounded to the nearest multiple of its resolution (0: none; ties to even). Floats
        (the live path) and arrays (offline) give the same bits.
        """
        s = self.sensor
        return (_effect(w, s.gyro_range_rad_s, s.gyro_resolution_rad_s),
                _effect(a, s.accel_range_m_s2, s.accel_resolution_m_s2))

    def vectors(self, gyro, accel) -> tuple[np.ndarray, np.ndarray]:
        """(n, 3) angular velocity and linear acceleration of n readings of the two signals."""
        w = np.zeros((len(gyro), 3))
        a = np.zeros((len(accel), 3))
        w[:, self.gyro_axis] = gyro
        a[:, self.accel_axis] = accel
        return w, a

    def row(self, gyro: float, accel: float) -> list[float]:
        """One reading's angular velocity and linear acceleration: six floats (x, y, z twice)."""
        row = [0.0] * 6
        row[self.gyro_axis] = gyro
        row[3 + self.accel_axis] = accel
        return row


def _effect(x, span: float, step: float):
    """Clamp x to +-span (0: no range), then round it to a multiple of step (0: none)."""
    if isinstance(x, float):
        if span > 0.0:
            x = min(max(x, -span), span)
        return float(round(x / step)) * step if step > 0.0 else x
    if span > 0.0:
        x = np.clip(x, -span, span)
    return np.round(x / step) * step if step > 0.0 else x


# the largest |bias| (rad/s and m/s^2) and noise factor a fault takes: far beyond any sensor
FAULT_LIMIT = 1e6


@dataclasses.dataclass(frozen=True)
class SensorFault:
    """An injected IMU fault: none, off, stuck, bias:<value> or noise:<factor>."""

    kind: str = 'none'
    value: float = 0.0

    @classmethod
    def parse(cls, text: str, name: str = 'fault') -> 'SensorFault':
        """Parse the parameter text; refuse anything else with the reason."""
        kind, _, arg = str(text).strip().partition(':')
        if kind not in FAULT_KINDS:
            raise ParameterError(f'{name} = {brief(text)}: expected none, off, stuck, '
                                 'bias:<value> or noise:<factor>')
        if kind in ('bias', 'noise'):
            try:
                value = float(arg)
            except ValueError:
                raise ParameterError(f'{name} = {brief(text)}: {kind} needs a number, e.g. '
                                     f'{kind}:0.01') from None
            low = 0.0 if kind == 'noise' else -FAULT_LIMIT
            if not low <= value <= FAULT_LIMIT:   # NaN too
                # a reading of 1e308 times the noise is inf: no flight computer input
                raise ParameterError(f'{name} = {brief(text)}: {kind} must be within '
                                     f'[{low:.0f}, {FAULT_LIMIT:.0f}]')
            return cls(kind, value)
        if arg:
            raise ParameterError(f'{name} = {brief(text)}: {kind} takes no value')
        return cls(kind)


def apply_fault(fault: SensorFault, w, a, clean_w, clean_a, last: tuple | None):
    """
    Return the readings under a fault, or None for ``off`` (no message).

    ``w``, ``a`` are the two signals' readings (floats or (n,) arrays, see
    :meth:`ImuModel.measure`), ``clean_w``, ``clean_a`` their bending signals. ``bias`` adds
    the value to both signals where the bending signal is not zero; ``noise`` scales the error
    (reading minus clean signal) by the factor; ``stuck`` repeats ``last`` (the last reading
    before the fault). The other axes stay zero under every fault.
    """
    if fault.kind == 'off':
        return None
    if fault.kind == 'stuck' and last is not None:
        if isinstance(w, float):
            return last
        return np.full(w.shape, last[0]), np.full(a.shape, last[1])
    if fault.kind == 'bias':
        return w + fault.value * (clean_w != 0.0), a + fault.value * (clean_a != 0.0)
    if fault.kind == 'noise':
        return clean_w + (w - clean_w) * fault.value, clean_a + (a - clean_a) * fault.value
    return w, a
