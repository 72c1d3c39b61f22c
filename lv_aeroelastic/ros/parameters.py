# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
ROS parameters from the one table of :mod:`lv_aeroelastic.core.params`.

Every :class:`~lv_aeroelastic.core.params.ParamSpec` becomes a declared parameter with a
descriptor: description with unit, read-only flag, floating-point or integer range, allowed
choices in ``additional_constraints``. Both nodes declare through :func:`declare`.
"""

from __future__ import annotations

from typing import Iterable

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.params import ParamSpec


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ParameterDescriptor of one parameter."""
    text = f'{spec.doc} [{spec.unit}]' if spec.unit else spec.doc
    desc = ParameterDescriptor(name=spec.name, description=text, read_only=not spec.live)
    if spec.minimum is not None and spec.value_type in (float, tuple):
        desc.floating_point_range = [FloatingPointRange(
            from_value=float(spec.minimum), to_value=float(spec.maximum), step=0.0)]
        desc.additional_constraints = f'range {spec.range_text}'
    elif spec.minimum is not None and spec.value_type is int:
        desc.integer_range = [IntegerRange(from_value=int(spec.minimum),
                                           to_value=int(min(spec.maximum, 2 ** 63 - 1)),
                                           step=1)]
        desc.additional_constraints = f'range {spec.range_text}'
    if spec.choices:
        desc.additional_constraints = 'one of ' + ', '.join(spec.choices)
    return desc


def declare(node: Node, specs: Iterable[ParamSpec]) -> dict:
    """Declare every parameter of ``specs``; return their values (arrays as tuples)."""
    values = {}
    for spec in specs:
        default = spec.default
        if spec.value_type is tuple:
            # an empty list has no ROS type of its own: declare the type, statically
            default = list(default) if default else Parameter.Type.DOUBLE_ARRAY
        value = node.declare_parameter(spec.name, default, descriptor(spec)).value
        values[spec.name] = ros_value(value) if spec.value_type is tuple else value
    return values


def ros_value(value):
    """Return a parameter's value as the core takes it (ROS arrays: lists or arrays)."""
    if value is None:
        return ()
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return tuple(value.tolist() if hasattr(value, 'tolist') else value)
    return value
