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
import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter

from ..core.params import ParamSpec
from ..errors import bounded, did_you_mean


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


def override_names(name: str) -> tuple[str, set[str]]:
    """
    Return node ``name``'s name as remapped and the names of every parameter given to it.

    Read by a short-lived probe of the same name that declares whatever it is given, so the
    node's remapped name and namespace, wildcards and every source (params files, ``-p``)
    count as for the node.
    """
    probe = rclpy.create_node(name, start_parameter_services=False, enable_rosout=False,
                              allow_undeclared_parameters=True,
                              automatically_declare_parameters_from_overrides=True)
    try:
        return probe.get_name(), set(probe.get_parameters_by_prefix(''))
    finally:
        probe.destroy_node()


def warn_unknown(node: Node, given: set[str]) -> list[str]:
    """
    Warn of each given parameter the node does not have; return their names.

    ROS ignores such a value without a word, so ``-p lockstpe:=true`` would run free-running.
    A warning, not a refusal: a params file with a ``/**`` section feeds other nodes too. A
    near miss of one of the node's names (a typo) gets a line of its own; the others one line.
    """
    declared = set(node.get_parameters_by_prefix(''))
    unknown = sorted(given - declared)
    others = []
    for name in unknown:
        hint = did_you_mean(name, declared)
        if hint:
            node.get_logger().warning(
                f'parameter {bounded(name)!r} is not a parameter of {node.get_name()} and is '
                f'ignored; {hint.strip()}')
        else:
            others.append(name)
    if others:
        shown = ', '.join(bounded(n) for n in others[:8]) + (
            f' and {len(others) - 8} more' if len(others) > 8 else '')
        node.get_logger().warning(
            f'{len(others)} given parameter(s) are not parameters of {node.get_name()} and are '
            f'ignored: {shown}')
    return unknown


def ros_value(value):
    """Return a parameter's value as the core takes it (ROS arrays: lists or arrays)."""
    if value is None:
        return ()
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return tuple(value.tolist() if hasattr(value, 'tolist') else value)
    return value
