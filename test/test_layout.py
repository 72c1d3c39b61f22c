# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""config/foxglove_layout.json: every plotted message path exists in a two_mode_example bag."""

import json
import re

from mcap.reader import make_reader
import pytest
from ros_helpers import CONFIG, run_cli
import yaml

PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
              'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}


def definitions(schema_text: str, top: str) -> dict[str, dict[str, str]]:
    """Field name -> type of every type in a ros2msg schema (the top one under ``top``)."""
    sections = re.split(r'^=+\nMSG: (\S+)\n', schema_text, flags=re.M)
    names = [top] + sections[1::2]
    out = {}
    for name, text in zip(names, sections[0::2]):
        fields = {}
        for line in text.splitlines():
            line = line.split('#', 1)[0].strip()
            parts = line.split()
            if len(parts) >= 2 and '=' not in parts[1]:
                fields[parts[1]] = parts[0]
        out[name] = fields
    return out


def resolve(types: dict, type_name: str, path: list[str]) -> str:
    """Return the type reached by a message path, or raise KeyError."""
    for part in path:
        match = re.fullmatch(r'(\w+)(\[\d+\])?', part)
        field, index = match.group(1), match.group(2)
        field_type = types[type_name][field]
        base = re.sub(r'\[.*\]$', '', field_type)
        if index and base == field_type:
            raise KeyError(f'{field} is not an array')
        if base in PRIMITIVES:
            type_name = base
        else:
            package = type_name.split('/')[0]
            type_name = base if '/' in base else f'{package}/{base}'
    return type_name


@pytest.fixture(scope='module')
def vehicle_bag(tmp_path_factory):
    base = tmp_path_factory.mktemp('layout')
    folder = base / 'bag'
    vehicle = base / 'two_mode_buffet.yaml'   # the example with a buffet section (N^2/Hz)
    data = yaml.safe_load((CONFIG / 'vehicles' / 'two_mode_example.yaml').read_text())
    data['buffet'] = {'seed': 3, 'rate_hz': 200, 'psd_frequency_hz': [1.0, 10.0, 50.0],
                      'psd': [3000.0, 3000.0, 120.0]}
    # and the load stations of loads_example.yaml (the layout's loads panel)
    loads = yaml.safe_load((CONFIG / 'vehicles' / 'loads_example.yaml').read_text())
    for mode, with_loads in zip(data['modes'], loads['modes']):
        for key in ('moment', 'shear'):
            mode[key] = with_loads[key]
        mode['shape'].update({s: with_loads['shape'][s] for s in with_loads['moment']})
    vehicle.write_text(yaml.safe_dump(data))
    # through the ascent's first seconds: its altitude (the layout's flight panel)
    run_cli('simulate', '--vehicle', str(vehicle), '--flight',
            str(CONFIG / 'flights' / 'ascent.csv'), '--duration', '2', '--rate', '200',
            '--out', str(folder))
    with open(next(folder.glob('*.mcap')), 'rb') as stream:
        summary = make_reader(stream).get_summary()
    schemas = summary.schemas
    counts = summary.statistics.channel_message_counts
    # topics that hold messages only: a declared channel with none would plot nothing
    return {c.topic: (schemas[c.schema_id].name, schemas[c.schema_id].data.decode())
            for c in summary.channels.values() if counts.get(c.id, 0) > 0}


def test_every_plot_path_resolves_to_a_number(vehicle_bag):
    layout = json.loads((CONFIG / 'foxglove_layout.json').read_text())
    paths = [p['value'] for cfg in layout['configById'].values() for p in cfg.get('paths', [])]
    assert len(paths) >= 10
    short = {}
    for topic, (schema, text) in vehicle_bag.items():
        short[topic] = (schema.replace('/msg/', '/'), definitions(text, schema.replace(
            '/msg/', '/')))
    for path in paths:
        topic = next(t for t in sorted(short, key=len, reverse=True)
                     if path.startswith(t + '.'))
        type_name, types = short[topic]
        leaf = resolve(types, type_name, path[len(topic) + 1:].split('.'))
        assert leaf in ('float64', 'float32'), (path, leaf)


def placed_panels(node) -> list[str]:
    """Panel ids at the leaves of a Foxglove layout tree (a string or first/second splits)."""
    if isinstance(node, str):
        return [node]
    return placed_panels(node['first']) + placed_panels(node['second'])


def test_every_panel_is_placed_and_shows_a_recorded_topic(vehicle_bag):
    """
    Each configured panel sits in the layout tree, and each of its topics is in the bag.

    A plot's topics are its paths' topics (the longest bag topic the path starts with; a path
    that starts with none fails); the raw-messages panel's is its topicPath. Every topic
    must hold messages in the two_mode_example bag, so no panel opens empty.
    """
    layout = json.loads((CONFIG / 'foxglove_layout.json').read_text())
    placed = placed_panels(layout['layout'])
    assert sorted(placed) == sorted(layout['configById'])     # each once, nothing unknown
    topics = sorted(vehicle_bag, key=len, reverse=True)
    for panel, config in layout['configById'].items():
        shown = set()
        for path in config.get('paths', []):
            match = [t for t in topics if path['value'].startswith(t + '.')]
            assert match, (panel, path['value'], topics)
            shown.add(match[0])
        if 'topicPath' in config:
            shown.add(config['topicPath'])
        assert shown, f'{panel} shows no topic'
        assert shown <= set(vehicle_bag), (panel, shown - set(vehicle_bag))
