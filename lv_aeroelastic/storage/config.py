# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Configuration files: ROS 2 params files (the same file for ``--params-file`` and the CLI).

The values are validated by :mod:`lv_aeroelastic.core.params`; this module only reads.
:func:`read_yaml` is the one YAML reader of params files, vehicle files and sweep specs: UTF-8
(a byte-order mark is accepted), a key given twice in one mapping is refused with its line, and
aliases that would expand the document by more than :data:`MAX_ALIAS_NODES` nodes (a "billion
laughs" bomb: a few KB that expands to 10^9 values) are refused before anything is built.
"""

from __future__ import annotations

from pathlib import Path
import re
from typing import Any

import yaml

from ..errors import brief, ParameterError

MAX_BYTES = 16 << 20   # far above any params file, vehicle file or sweep spec
# Aliases a document may add, in nodes, to what is written out: ``<<: *base`` merges and
# a few shared lists add hundreds; a bomb adds billions.
MAX_ALIAS_NODES = 100_000


class _UniqueKeyLoader(yaml.SafeLoader):
    """The safe loader, refusing a key given twice in one mapping and aliases that explode."""

    max_nodes: int | None = None   # values a document may hold (None: any)
    limit_hint = ''
    _nodes = 0

    def compose_node(self, parent, index):
        self._nodes += 1
        if self.max_nodes is not None and self._nodes > self.max_nodes:
            raise _TooLarge(None, None, f'more than {self.max_nodes} values: '
                            f'{self.limit_hint}', self.peek_event().start_mark)
        return super().compose_node(parent, index)

    def construct_document(self, node):
        _check_expansion(node)
        return super().construct_document(node)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen: dict[Any, int] = {}
            for key_node, _ in node.value:
                if key_node.tag == 'tag:yaml.org,2002:merge':
                    continue   # ``<<: *base`` merges; its keys may be overridden on purpose
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    continue   # an unhashable key: the base constructor says so
                if first is not None:
                    raise yaml.constructor.ConstructorError(
                        None, None, f'duplicate key {key!r} (first at line {first})',
                        key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


# YAML 1.1 (PyYAML) reads 1e-3, 2E5 and 1e9 (an exponent without a dot) as strings; YAML 1.2,
# and ROS's own params-file parser, read them as numbers, as a user writing them means. Quoted,
# they stay strings.
_UniqueKeyLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r'^[-+]?(?:\.[0-9]+|[0-9][0-9_]*(?:\.[0-9_]*)?)[eE][-+]?[0-9]+$'),
    list('-+.0123456789'))


def _check_expansion(root) -> None:
    """
    Refuse a node graph whose aliases would expand it beyond :data:`MAX_ALIAS_NODES` nodes.

    The composer makes an alias the same node object as its anchor, so the graph has as many
    nodes as the text; its expanded size (what any walk of the built value visits) is counted
    with one memo per distinct node, in time linear in the text. A node that contains itself
    (``&a [*a]``) has no finite expansion and is refused too.
    """
    expanded: dict[int, int] = {}
    open_nodes: set[int] = set()
    distinct = 0

    def size(node) -> int:
        nonlocal distinct
        key = id(node)
        if key in expanded:
            return expanded[key]
        if key in open_nodes:
            raise yaml.constructor.ConstructorError(
                None, None, 'an alias refers to a node that contains it (a recursive '
                'structure)', node.start_mark)
        distinct += 1
        total = 1
        if isinstance(node, (yaml.SequenceNode, yaml.MappingNode)):
            open_nodes.add(key)
            children = node.value if isinstance(node, yaml.SequenceNode) else \
                [n for pair in node.value for n in pair]
            for child in children:
                total += size(child)
                if total - distinct > MAX_ALIAS_NODES:
                    raise yaml.constructor.ConstructorError(
                        None, None, f'aliases expand the document by more than '
                        f'{MAX_ALIAS_NODES} values (an alias bomb?)', child.start_mark)
            open_nodes.discard(key)
        expanded[key] = total
        return total

    if root is not None:
        size(root)


def decode_text(data: bytes, path: str | Path, what: str) -> str:
    """
    Return the text of a file read as bytes: UTF-8, with or without a byte-order mark.

    Binary files, UTF-16/32 and other encodings are refused with one line naming the file:
    every configuration file and flight CSV is UTF-8 text.
    """
    return _decode(data, f'{what} {path}')


def _decode(data: bytes, name: str) -> str:
    """Decode as :func:`decode_text` does; ``name`` ("vehicle file PATH") heads the error."""
    if data.startswith((b'\xff\xfe', b'\xfe\xff')) or b'\x00' in data[:4096]:
        kind = 'UTF-16/32 text' if data.startswith((b'\xff\xfe', b'\xfe\xff')) else \
            'binary or UTF-16/32 text (it holds NUL bytes)'
        raise ParameterError(f'{name} is {kind}; expected UTF-8 text')
    try:
        return bytes(data).decode('utf-8-sig')
    except UnicodeDecodeError as err:
        raise ParameterError(f'{name} is not UTF-8 text (byte 0x{data[err.start]:02x} '
                             f'at offset {err.start}); save it as UTF-8') from None


def read_bytes(path: str | Path, what: str) -> bytes:
    """Return a configuration file's bytes; unreadable or too large: a ParameterError."""
    try:
        with open(path, 'rb') as stream:
            data = stream.read(MAX_BYTES + 1)   # /dev/zero or a 2 GB log is not a config
    except OSError as err:
        raise ParameterError(f'cannot read {what} {path}: {err.strerror}') from None
    if len(data) > MAX_BYTES:
        raise ParameterError(f'{what} {path} is larger than {MAX_BYTES >> 20} MB: not a '
                             'configuration file')
    return data


def read_yaml(path: str | Path, what: str, max_nodes: int | None = None,
              limit_hint: str = '') -> Any:
    """
    Parse a YAML file: the one reader of params files, vehicle files and sweep specs.

    A missing or unreadable file, a file that is not UTF-8 text, bad YAML and a key given twice
    in one mapping (the last would silently win) are each a ParameterError naming the file and,
    for YAML errors, the line.
    """
    return parse_yaml(read_bytes(path, what), f'{what} {path}', max_nodes, limit_hint)


def parse_yaml(data: str | bytes, what: str, max_nodes: int | None = None,
               limit_hint: str = '') -> Any:
    """
    Parse YAML text, or a file's bytes, with the rules of :func:`read_yaml`.

    ``data`` is text held inside another file (a bag's QoS profiles) or the bytes of a file
    (a vehicle file carried in a recording), decoded as :func:`decode_text` does. ``what``
    names it in the ParameterError ("vehicle file PATH", say). With ``max_nodes``, a document
    of more values (scalars, lists and mappings) is refused as the parser reaches that many,
    before the rest is read; ``limit_hint`` says why.
    """
    text = _decode(data, what) if isinstance(data, (bytes, bytearray)) else data
    if max_nodes is not None:
        _count_nodes(text, what, max_nodes, limit_hint)
    loader = None
    try:
        loader = _UniqueKeyLoader(text)   # its reader refuses control characters at once
        loader.max_nodes, loader.limit_hint = max_nodes, limit_hint
        return loader.get_single_data()
    except _TooLarge as err:
        raise ParameterError(f'{what}: {_yaml_reason(err)}') from None
    except yaml.YAMLError as err:
        raise ParameterError(f'{what} is not valid YAML: {_yaml_reason(err)}') from None
    except (ValueError, TypeError) as err:   # a tagged scalar that does not convert
        raise ParameterError(f'{what} is not valid YAML: {brief(err)}') from None
    except RecursionError:
        raise ParameterError(f'{what} is nested too deeply') from None
    finally:
        if loader is not None:
            loader.dispose()


class _TooLarge(yaml.composer.ComposerError):
    """A document beyond its ``max_nodes``."""


_NODE_EVENTS = (yaml.ScalarEvent, yaml.AliasEvent, yaml.SequenceStartEvent,
                yaml.MappingStartEvent)


def _count_nodes(text: str, what: str, max_nodes: int, limit_hint: str) -> None:
    """
    Refuse a document of more than ``max_nodes`` values quickly, with libyaml's parser.

    The pure-Python loader (whose rules are the reference) needs about ten times as long to
    reach the bound; this pass only counts, and leaves any YAML error to that loader.
    """
    if not getattr(yaml, '__with_libyaml__', False):
        return   # the loader's own count refuses it, more slowly
    count = 0
    try:
        for event in yaml.parse(text, Loader=yaml.CSafeLoader):
            if isinstance(event, _NODE_EVENTS):
                count += 1
                if count > max_nodes:
                    mark = event.start_mark
                    raise ParameterError(f'{what}: line {mark.line + 1}: more than {max_nodes} '
                                         f'values: {limit_hint}')
    except yaml.YAMLError:
        return


def _yaml_reason(err: yaml.YAMLError) -> str:
    """One line: the problem and its line, without PyYAML's multi-line context."""
    mark = getattr(err, 'problem_mark', None)
    problem = getattr(err, 'problem', None) or str(err)
    where = f'line {mark.line + 1}, column {mark.column + 1}: ' if mark is not None else ''
    return ' '.join(f'{where}{problem}'.split())


def load_params_file(path: str | Path, node_name: str = 'aeroelastic_node') -> dict[str, Any]:
    """
    Read the ``ros__parameters`` of a ROS 2 params file for ``node_name`` (or ``/**``).

    The same file serves ``--ros-args --params-file`` and the offline tool. Node-name keys may
    carry a namespace (``/ns/aeroelastic_node``); wildcard entries are applied first.
    """
    document = read_yaml(path, 'parameters file')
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
        raise ParameterError(f'parameters file {path} has no section for /** or {node_name}'
                             f'{_section_hint(document, node_name)}')
    merged.pop('use_sim_time', None)
    return merged


def _section_hint(document: dict, node_name: str) -> str:
    """Say what a params file without the node's section holds instead (the likely mix-up)."""
    import difflib
    keys = [str(k) for k in document]
    if {'fairing_station', 'modes'} & set(keys):
        return ': it is a vehicle file (give it as --vehicle, or vehicle: FILE in a params file)'
    if any(isinstance(v, dict) and 'ros__parameters' in v for v in document.values()):
        near = difflib.get_close_matches(node_name, [k.rstrip('/').split('/')[-1] for k in keys],
                                         n=1, cutoff=0.75)
        hint = f' (did you mean {node_name!r}?)' if near else ''
        return f'; its sections: {", ".join(keys)[:120]}{hint}'
    return (f'; its keys ({", ".join(keys)[:80]}) must sit under "/**: ros__parameters:" (or '
            f'"{node_name}: ros__parameters:")')


def load_vehicle_mapping(path: str | Path, data: bytes | None = None) -> dict:
    """
    Read a vehicle YAML file (or its bytes ``data``) as a mapping (see :func:`load_vehicle`).

    A file beyond the vehicle limits (:data:`~lv_aeroelastic.core.vehicle.MAX_TABLE_VALUES`
    shape and slope values, say) is refused while it is parsed, not after, whether read from
    disk or carried in a recording. A ``schedule: {file: ...}`` is read from beside ``path``
    as given: a recording carries the vehicle file, not its schedule CSV.
    """
    from .schedule_file import resolve
    return resolve(_vehicle_document(path, data), path)


def _vehicle_document(path: str | Path, data: bytes | None) -> dict:
    """Return the vehicle file's mapping as written (a schedule file not yet read)."""
    from ..core.vehicle import MAX_VEHICLE_NODES, LIMITS_TEXT
    document = read_yaml(path, 'vehicle file', MAX_VEHICLE_NODES, LIMITS_TEXT) if data is None \
        else parse_yaml(data, f'vehicle file {path}', MAX_VEHICLE_NODES, LIMITS_TEXT)
    if not isinstance(document, dict):
        raise ParameterError(f'vehicle file {path}: expected a mapping with fairing_station, '
                             'flow and modes')
    if 'fairing_station' not in document and any(
            isinstance(v, dict) and 'ros__parameters' in v for v in document.values()):
        raise ParameterError(f'vehicle file {path} is a ROS parameters file (it has '
                             'ros__parameters): give it as --params')
    return document


def load_vehicle(path: str | Path, data: bytes | None = None):
    """
    Read and validate a vehicle file, or its bytes ``data`` (docs/model.md sections 7, 11).

    A refused schedule names the line of its key or row (in the YAML, or in its CSV).
    """
    from ..core.schedule import ScheduleError
    from ..core.vehicle import vehicle_from_mapping
    from .schedule_file import resolve, with_line
    if data is None:
        data = read_bytes(path, 'vehicle file')
    document = _vehicle_document(path, data)
    try:
        return vehicle_from_mapping(resolve(document, path), source=str(path))
    except ScheduleError as err:
        raise ParameterError(with_line(err, document, decode_text(data, path, 'vehicle file'),
                                       path)) from None


def load_vehicle_file(path: str | Path) -> tuple:
    """Return (vehicle, the file's bytes): the file read once, so a recording carries them."""
    data = read_bytes(path, 'vehicle file')
    return load_vehicle(path, data), data
