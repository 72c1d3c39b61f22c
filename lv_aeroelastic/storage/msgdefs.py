# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 message definitions as rosbag2 stores them in MCAP schemas (``ros2msg``).

The text comes from the installed interface packages (``share/<pkg>/msg/<Type>.msg`` in any
ament prefix), with every dependent type appended after a line of 80 ``=`` and
``MSG: <pkg>/msg/<Type>``, as rosbag2's message-definition encoding specifies. The RIHS01
type hash for ``metadata.yaml`` comes from the ``.json`` type description beside it.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
import re
import sys

PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
SEPARATOR = '=' * 80


class DefinitionNotFound(LookupError):
    """No installed interface package defines the type."""


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return paths + [Path(sys.prefix)]


def _interface_file(type_name: str, suffix: str) -> Path:
    package, _, name = normalize(type_name).partition('/msg/')
    for prefix in _prefixes():
        candidate = prefix / 'share' / package / 'msg' / f'{name}{suffix}'
        if candidate.is_file():
            return candidate
    raise DefinitionNotFound(f'no {name}{suffix} of package {package} in any ament prefix')


def normalize(type_name: str) -> str:
    """``std_msgs/Float64`` or ``std_msgs/msg/Float64`` -> ``std_msgs/msg/Float64``."""
    parts = type_name.split('/')
    if len(parts) == 2:
        return f'{parts[0]}/msg/{parts[1]}'
    if len(parts) == 3 and parts[1] == 'msg':
        return type_name
    raise ValueError(f'not a message type name: {type_name!r}')


def _dependencies(package: str, text: str) -> list[str]:
    found = []
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        # strip array and bound suffixes: float64[3], string<=10, int32[<=5]
        base = re.sub(r'\[.*\]$', '', line.split()[0])
        base = re.sub(r'<=\d+$', '', base)
        if base in PRIMITIVES:  # constants are primitives too
            continue
        found.append(normalize(base if '/' in base else f'{package}/{base}'))
    return found


@functools.lru_cache(maxsize=None)
def definition(type_name: str) -> str:
    """Return the complete ``ros2msg`` definition of ``type_name`` with its dependent types."""
    main = normalize(type_name)
    order, texts = [], {}

    def visit(name):
        if name in texts:
            return
        texts[name] = _interface_file(name, '.msg').read_text()
        order.append(name)
        for dep in _dependencies(name.split('/')[0], texts[name]):
            visit(dep)

    visit(main)
    parts = [texts[main].rstrip('\n')]
    for name in order[1:]:
        parts.append(f'{SEPARATOR}\nMSG: {name}\n{texts[name].rstrip(chr(10))}')
    return '\n'.join(parts) + '\n'


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """Return the RIHS01 type hash of ``type_name`` (empty if the type description is missing)."""
    name = normalize(type_name)
    try:
        described = json.loads(_interface_file(name, '.json').read_text())
    except (DefinitionNotFound, ValueError):
        return ''
    for entry in described.get('type_hashes', []):
        if entry.get('type_name') == name:
            return entry.get('hash_string', '')
    return ''
