# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Independent closed form of the gimbal-to-gyro transfer function (docs/model.md sections 7, 10).

Shares no code with lv_aeroelastic: a plain mapping in the vehicle file's key names goes in.
Laplace-transforming the modal equation and the actuator law of docs/model.md section 10 by hand,

    (s^2 + 2 zeta_i w_i s + w_i^2) Q_i = [phi_i(x_e) T + (phi_i(x_e) m l - phi_i'(x_e) I) s^2]
                                         Delta / M_i
    (s^2 + 2 zeta_a w_a s + w_a^2) Delta = w_a^2 Delta_c,      Omega_s = s sum_i phi_i'(x_s) Q_i

so G(s) = Omega_s / Delta_c is the sum over modes of one rational function each.
"""

import math

import numpy as np


def gyro_over_command(mapping: dict, sensor: str, engine: int, frequency_hz) -> np.ndarray:
    """G(j 2 pi f) from engine ``engine``'s gimbal command (rad) to ``sensor``'s gyro (rad/s)."""
    s = 2j * math.pi * np.asarray(frequency_hz, float)
    e = mapping['engines'][engine]
    act = e['actuator']
    wa, za = 2 * math.pi * act['frequency_hz'], act['damping_ratio']
    actuator = wa ** 2 / (s ** 2 + 2 * za * wa * s + wa ** 2)
    station = e['station']
    ml = e.get('mass_kg', 0.0) * e.get('cg_offset_m', 0.0)
    inertia = e.get('inertia_kg_m2', 0.0)
    total = np.zeros_like(s)
    for m in mapping['modes']:
        w, z = 2 * math.pi * m['frequency_hz'], m['damping_ratio']
        mass = m.get('generalized_mass_kg', 1.0)
        force = (m['shape'][station] * e['thrust_n']
                 + (m['shape'][station] * ml - m['slope'][station] * inertia) * s ** 2) / mass
        total = total + m['slope'][sensor] * s * force / (s ** 2 + 2 * z * w * s + w ** 2)
    return total * actuator
