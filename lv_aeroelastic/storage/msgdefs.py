# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
ROS 2 message definitions as rosbag2 stores them in MCAP schemas (``ros2msg``).

The text is what rosbag2_cpp's ``LocalMessageDefinitionSource::get_full_text`` writes, byte
for byte: the installed ``share/<pkg>/msg/<Type>.msg`` of the top-level type, verbatim, then
each dependency not written yet, depth first, the dependencies of one definition in sorted
order, each as a newline, a line of 80 ``=``, a line ``MSG: <name>`` and that ``.msg`` verbatim.
``<name>`` is the dependency exactly as the field writes it (``std_msgs/Header``), an
unqualified same-package field (``KeyValue`` inside ``diagnostic_msgs``) being qualified
with the package (``diagnostic_msgs/KeyValue``). rosbag2's own design document shows
``MSG: pkg/msg/Type``, but its code and Foxglove's decoders use ``MSG: pkg/Type``: Foxglove
(``@foxglove/rosmsg`` with ``ros2: true``) looks a qualified field type up by the end of the
``MSG:`` names, so ``std_msgs/Header`` does not find ``std_msgs/msg/Header``.

The RIHS01 type hash for ``metadata.yaml`` comes from the ``.json`` type description beside
the ``.msg``.
"""

from __future__ import annotations

import functools
import json
import os
from pathlib import Path
import re
import sys

# rosidl's primitive field types; a field of any other type is a message to be appended.
# (rosbag2_cpp's list lacks wstring, which makes it fall back to IDL for such types; no
# type recorded here has one.)
PRIMITIVES = frozenset({'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8',
                        'int16', 'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string',
                        'wstring'})
SEPARATOR = '=' * 80
# rosbag2_cpp's MSG_FIELD_TYPE_REGEX: the first word of a line, less an array suffix;
# comment lines start with '#' and do not match, constants match with a primitive type
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_NAME = re.compile(r'^([a-zA-Z][a-zA-Z0-9_]*)/(?:(msg)/)?([a-zA-Z][a-zA-Z0-9_]*)$')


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
    match = _NAME.match(type_name)
    if match is None:
        raise ValueError(f'not a message type name: {type_name!r} '
                         '(expected pkg/Type or pkg/msg/Type)')
    return f'{match[1]}/msg/{match[3]}'


def dependencies(package: str, text: str) -> list[str]:
    """
    Message types the fields of a ``.msg`` text of ``package`` use, as rosbag2 names them.

    Sorted (rosbag2 keeps them in a ``std::set``); a qualified type as written, an
    unqualified one prefixed with ``package``.
    """
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        base = match[1]
        if base not in PRIMITIVES:
            found.add(base if '/' in base else f'{package}/{base}')
    return sorted(found)


@functools.lru_cache(maxsize=None)
def text(type_name: str) -> str:
    """Return the installed ``.msg`` text of ``type_name``, verbatim."""
    return _interface_file(type_name, '.msg').read_text()


@functools.lru_cache(maxsize=None)
def definition(type_name: str) -> str:
    """Return the complete ``ros2msg`` definition of ``type_name`` with its dependent types."""
    seen = set()

    def append(name: str) -> list[str]:
        own = text(name)
        parts = [own]
        for dep in dependencies(normalize(name).split('/')[0], own):
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{SEPARATOR}\nMSG: {dep}\n')
                parts.extend(append(dep))
        return parts

    return ''.join(append(type_name))


def sections(full_text: str) -> dict[str, str]:
    """
    Split a ``ros2msg`` definition into ``{'': top-level text, 'pkg/Type': text, ...}``.

    Keys are the ``MSG:`` names as written; texts are without the delimiter lines.
    """
    out = {}
    name = ''
    for index, part in enumerate(full_text.split(f'\n{SEPARATOR}\n')):
        if index:
            header, _, part = part.partition('\n')
            if not header.startswith('MSG: '):
                raise ValueError(f'a ros2msg section starts with {header!r}, not "MSG: "')
            name = header[5:].strip()
        out[name] = part
    return out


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
