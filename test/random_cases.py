# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Seeded random vehicles, flights and sweep specs for the property tests.

Values are drawn so that time arithmetic is stressed: sample rates and durations whose
products are not exact in floating point (300 Hz, 0.7 s, 7.88 + 1.0), sensors and buffet on
grids of their own, 1-4 modes of very different frequency, flights that start inside, cross
or never reach the regime.
"""

import numpy as np

SENSOR_RATES = (100.0, 200.0, 250.0, 300.0, 333.0, 400.0, 500.0, 1000.0)
BUFFET_RATES = (120.0, 150.0, 200.0, 300.0, 400.0)
AFTER_EXIT = (0.0, 0.1, 0.2, 0.3, 0.35, 0.7, 1.0, 1.1)


def random_vehicle(rng: np.random.Generator, buffet: bool | None = None,
                   sensors: int | None = None) -> dict:
    """Return a vehicle file's mapping: 1-4 modes, 0-2 IMUs, buffet on or off."""
    n_modes = int(rng.integers(1, 5))
    n_sensors = int(rng.integers(0, 3)) if sensors is None else sensors
    names = [f'imu_{k}' for k in range(n_sensors)]
    stations = ['fairing', *names]
    modes = []
    for i in range(n_modes):
        f = float(rng.uniform(0.8, 3.0) * (1.0 + 1.7 * i))
        mode = {
            'name': f'mode_{i}',
            'frequency_hz': round(f, 3),
            'damping_ratio': float(np.exp(rng.uniform(np.log(0.004), np.log(0.04)))),
            'generalized_mass_kg': float(rng.uniform(2000.0, 9000.0)),
            'shape': {s: float(rng.uniform(0.3, 1.0) if s == 'fairing' else
                               rng.uniform(-1.0, 1.0)) for s in stations},
            'slope': {s: float(rng.uniform(-0.3, 0.3)) for s in stations},
        }
        if i == 0:
            mode['initial_displacement'] = float(rng.uniform(-0.006, 0.006))
            mode['initial_velocity'] = float(rng.uniform(-0.02, 0.02))
        modes.append(mode)
    data = {
        'fairing_station': 'fairing',
        'flow': {'force_n': float(rng.uniform(2000.0, 6000.0)),
                 'critical_deflection_m': float(rng.uniform(0.0, 0.004)),
                 'flow_lag_s': float(rng.choice([0.005, 0.01, 0.02])),
                 'hysteresis_m': float(rng.choice([0.0, 0.0, 0.0002]))},
        'modes': modes,
        'sensors': [{'name': s, 'rate_hz': float(rng.choice(SENSOR_RATES)),
                     'gyro_noise_density': 0.0003, 'accel_noise_density': 0.002,
                     'gyro_bias_random_walk': 1e-5, 'seed': k + 1}
                    for k, s in enumerate(names)],
    }
    if buffet is None:
        buffet = bool(rng.integers(0, 2))
    if buffet:
        rate = float(rng.choice(BUFFET_RATES))
        top = min(50.0, 0.5 * rate)
        level = float(rng.uniform(500.0, 5000.0))
        data['buffet'] = {'seed': int(rng.integers(0, 1000)), 'rate_hz': rate,
                          'psd_frequency_hz': [1.0, 10.0, top],
                          'psd': [level, level, level / 25.0],
                          'mach': [0.7, 0.85, 0.9, 0.95, 1.1],
                          'rms_scale': [0.2, 0.8, 1.0, 0.8, 0.3]}
    return data


def random_flight(rng: np.random.Generator) -> dict:
    """Return a case's flight keys: a pass through (or past) the regime, or a held Mach."""
    if rng.uniform() < 0.15:
        return {'mach_start': float(rng.uniform(0.8, 0.93)), 'acceleration_g': 0.0,
                'duration_s': round(float(rng.uniform(0.5, 3.0)), 2),
                'aoa_deg': float(rng.uniform(-1.0, 1.0))}
    return {'mach_start': round(float(rng.uniform(0.80, 0.92)), 3),
            'mach_end': round(float(rng.uniform(0.96, 1.02)), 3),
            'acceleration_g': float(rng.uniform(1.0, 3.5)),
            'speed_of_sound_mps': float(rng.choice([304.8, 295.1, 340.3])),
            'aoa_deg': float(rng.uniform(-1.0, 1.0))}


def random_after_exit(rng: np.random.Generator) -> float:
    """Return seconds after the regime exit (decimal values whose sums round)."""
    return float(rng.choice(AFTER_EXIT))
