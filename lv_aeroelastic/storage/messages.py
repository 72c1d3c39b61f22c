# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
CDR payloads of the lv_aeroelastic topics without rclpy (offline bags).

Messages are plain dicts encoded by the ``mcap_ros2`` dynamic encoders generated from the
same ``ros2msg`` definitions that go into the bag's schemas, so offline and live bags hold the
same bytes (up to CDR padding) for the same values.
"""

from __future__ import annotations

import functools

from mcap_ros2._dynamic import serialize_dynamic

from . import msgdefs, topics as interface


@functools.lru_cache(maxsize=None)
def encoder(type_name: str):
    """CDR encoder for ``pkg/msg/Type``: dict -> bytes."""
    name = msgdefs.normalize(type_name)
    return serialize_dynamic(name, msgdefs.definition(name))[name]


def stamp(t_ns: int) -> dict:
    """builtin_interfaces/Time from nanoseconds."""
    return {'sec': t_ns // 1_000_000_000, 'nanosec': t_ns % 1_000_000_000}


def float64(value: float) -> bytes:
    """std_msgs/Float64."""
    return encoder(interface.FLOAT64)({'data': float(value)})


def string(text: str) -> bytes:
    """std_msgs/String."""
    return encoder(interface.STRING)({'data': text})


def joint_state(t_ns: int, frame_id: str, z: float, v: float, xi: float) -> bytes:
    """sensor_msgs/JointState of the bending mode: position z, velocity z', effort xi."""
    return encoder(interface.JOINT_STATE)({
        'header': {'stamp': stamp(t_ns), 'frame_id': frame_id},
        'name': [interface.JOINT_NAME], 'position': [float(z)], 'velocity': [float(v)],
        'effort': [float(xi)]})


def diagnostic_array(t_ns: int, level: int, name: str, message: str, values: dict) -> bytes:
    """diagnostic_msgs/DiagnosticArray with one status."""
    return encoder(interface.DIAGNOSTIC_ARRAY)({
        'header': {'stamp': stamp(t_ns), 'frame_id': ''},
        'status': [{'level': level, 'name': name, 'message': message,
                    'hardware_id': 'lv_aeroelastic',
                    'values': [{'key': k, 'value': v} for k, v in values.items()]}]})


def flow_state_text(active: bool, sides: str) -> str:
    """Return the ``flow_state`` topic's text, e.g. ``regime:active A:changed B:nominal``."""
    return f'regime:{"active" if active else "inactive"} {sides}'
