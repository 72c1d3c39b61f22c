# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The topics lv_aeroelastic reads and writes: names, message types and QoS.

Names are relative (the node resolves them in its namespace, remappable with
``--ros-args -r``); units follow REP 103 (radians, SI, normalized z). The node, the offline
``simulate --out`` and the recorder use this one table, so live and offline bags match.
"""

from __future__ import annotations

FLOAT64 = 'std_msgs/msg/Float64'
STRING = 'std_msgs/msg/String'
JOINT_STATE = 'sensor_msgs/msg/JointState'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
CLOCK = 'rosgraph_msgs/msg/Clock'

# the inputs are a table of their own: storage/inputs.py
OUTPUTS = {
    'displacement': FLOAT64,   # z, normalized by its static value
    'force': FLOAT64,          # xi, normalized force variation (Eq. 1)
    'envelope': FLOAT64,       # multiple-scales r(t), Eq. (25), restarted at regime entry
    'amplitude': FLOAT64,      # simulated peak envelope |z| at the latest peak
    'bending_mode': JOINT_STATE,  # position z, velocity dz/dt (1/s), effort xi
    'flow_state': STRING,      # on change: regime and side states
}
# what a vehicle run (vehicle file) or a buffet run adds
FAIRING_DEFLECTION = 'fairing_deflection'   # y_f (m)
BUFFET_FORCE = 'buffet_force'               # b: N for a vehicle file, units of F0 otherwise
FAULTS = 'faults'                           # latched text of the injected faults, on change
GIMBAL_STATE = 'gimbal_state'               # per engine: delta (rad), delta' (rad/s), T delta (N)
IMU = 'sensor_msgs/msg/Imu'
WRENCH_STAMPED = 'geometry_msgs/msg/WrenchStamped'   # loads/<station>: bending moment, shear
DIAGNOSTICS = '/diagnostics'
JOINT_NAME = 'bending_mode'


def imu_topic(sensor: str) -> str:
    """Relative topic of a sensor station's IMU: ``imu/<sensor>``."""
    return f'imu/{sensor}'


def rigid_topic(sensor: str) -> str:
    """Rigid-body IMU input the node adds the bending contribution to."""
    return f'imu/{sensor}/rigid'


def loads_topic(station: str) -> str:
    """Relative topic of a load station's bending moment and shear: ``loads/<station>``."""
    return f'loads/{station}'


def wrench_axes(plane: str) -> tuple[int, int]:
    """
    Return where a load station's (bending moment, shear) sit in (force xyz, torque xyz).

    REP 103 body axes, x forward: the pitch plane's moment is about y (torque.y) and its
    shear along z (force.z); the yaw plane's about z (torque.z) and along y (force.y).
    """
    return (4, 2) if plane == 'pitch' else (5, 1)


def run_outputs(vehicle_file: bool, sensors=(), buffet: bool = False,
                engines: bool = False, loads=()) -> dict:
    """
    Every output topic of a run and its type: the node publishes, bags record these.

    A vehicle file adds ``fairing_deflection`` and an ``imu/<sensor>`` per sensor; buffet
    adds ``buffet_force``; engines (docs/model.md section 10) ``gimbal_state``; each load station
    a ``loads/<station>`` WrenchStamped.
    """
    out = dict(OUTPUTS)
    if vehicle_file:
        out[FAIRING_DEFLECTION] = FLOAT64
    if buffet:
        out[BUFFET_FORCE] = FLOAT64
    if engines:
        out[GIMBAL_STATE] = JOINT_STATE
    for name in sensors:
        out[imu_topic(name)] = IMU
    for station in loads:
        out[loads_topic(station)] = WRENCH_STAMPED
    return out


_INFINITE = {'sec': 9223372036, 'nsec': 854775807}


def qos_profile(reliable: bool, depth: int, transient_local: bool = False) -> dict:
    """Return a QoS profile in the shape rosbag2 Jazzy writes to ``offered_qos_profiles``."""
    return {
        'history': 'keep_last', 'depth': depth,
        'reliability': 'reliable' if reliable else 'best_effort',
        'durability': 'transient_local' if transient_local else 'volatile',
        'deadline': dict(_INFINITE), 'lifespan': dict(_INFINITE),
        'liveliness': 'automatic', 'liveliness_lease_duration': dict(_INFINITE),
        'avoid_ros_namespace_conventions': False,
    }


OUTPUT_QOS = qos_profile(True, 10)
STATE_QOS = qos_profile(True, 1, transient_local=True)  # flow_state: late joiners get it
SENSOR_QOS = qos_profile(False, 5)
