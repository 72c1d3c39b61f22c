# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Configuration files: ROS 2 params files (the same file for ``--params-file`` and the CLI).

The values are validated by :mod:`lv_aeroelastic.core.params`; this module only reads.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ..errors import ParameterError


def _read_yaml(path: str | Path, what: str) -> Any:
    """Parse a YAML file; a missing file or bad YAML is a ParameterError naming it."""
    try:
        return yaml.safe_load(Path(path).read_text())
    except OSError as err:
        raise ParameterError(f'cannot read {what} {path}: {err.strerror}') from None
    except yaml.YAMLError as err:
        raise ParameterError(f'{what} {path} is not valid YAML: {err}') from None


def load_params_file(path: str | Path, node_name: str = 'aeroelastic_node') -> dict[str, Any]:
    """
    Read the ``ros__parameters`` of a ROS 2 params file for ``node_name`` (or ``/**``).

    The same file serves ``--ros-args --params-file`` and the offline tool. Node-name keys may
    carry a namespace (``/ns/aeroelastic_node``); wildcard entries are applied first.
    """
    document = _read_yaml(path, 'parameters file')
    if not isinstance(document, dict):
        raise ParameterError(f'parameters file {path}: expected "<node>: ros__parameters: ..."')
    merged: dict[str, Any] = {}
    wildcard = [k for k in document if k in ('/**', '**')]
    named = [k for k in document if str(k).rstrip('/').split('/')[-1] == node_name]
    for key in wildcard + named:
        section = document[key]
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
            raise ParameterError(f'parameters file {path}: {key!r} has no ros__parameters map')
        merged.update(section['ros__parameters'])
    if not wildcard and not named:
        raise ParameterError(
            f'parameters file {path} has no section for /** or {node_name}')
    merged.pop('use_sim_time', None)
    return merged


def load_vehicle_mapping(path: str | Path) -> dict:
    """Read a vehicle YAML file as a mapping (validated by :func:`load_vehicle`)."""
    document = _read_yaml(path, 'vehicle file')
    if not isinstance(document, dict):
        raise ParameterError(f'vehicle file {path}: expected a mapping with fairing_station, '
                             'flow and modes')
    return document


def load_vehicle(path: str | Path):
    """Read and validate a vehicle file (MODEL.md section 7, issue 8's key names)."""
    from ..core.vehicle import vehicle_from_mapping
    return vehicle_from_mapping(load_vehicle_mapping(path), source=str(path))
