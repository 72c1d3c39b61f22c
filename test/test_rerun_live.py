# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A node's recording carries its parameters and vehicle: ``rerun`` needs no file of the run."""

import json
import shutil
import subprocess
import sys

from lv_aeroelastic.storage import provenance
import pytest
from ros_helpers import CONFIG, run_cli

pytestmark = pytest.mark.ros

HIL = CONFIG / 'vehicles' / 'hil_example.yaml'


def test_rerun_of_a_node_recording_is_simulate_flight_bag(tmp_path):
    vehicle = tmp_path / 'my_vehicle.yaml'
    shutil.copy(HIL, vehicle)
    bag = tmp_path / 'live'
    node = subprocess.run([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                           '-p', f'vehicle:={vehicle}', '-p', 'flight:=default',
                           '-p', 'duration_s:=1.0', '-p', 'thrust_scale:=0.9',
                           '-p', 'fault_frequency_scale:=1.05', '-p', 'rate_hz:=500.0',
                           '-p', f'record_path:={bag}'],
                          capture_output=True, text=True, timeout=120)
    assert node.returncode == 0, node.stderr
    vehicle.unlink()   # nothing of the original run is left but the bag
    carried = provenance.read(bag)
    assert carried.kind == 'live' and carried.vehicle_data == HIL.read_bytes()
    assert carried.flight_source == 'default' and carried.params.thrust_scale == 0.9
    # what simulate --flight BAG gives today, with the node's vehicle file and parameters
    run_cli('simulate', '--flight', str(bag), '--vehicle', str(HIL), '--set',
            'thrust_scale=0.9', '--set', 'fault_frequency_scale=1.05', '--set',
            'rate_hz=500', '--set', 'duration_s=1.0', '--csv', str(tmp_path / 'today.csv'))
    again = run_cli('rerun', str(bag), '--csv', str(tmp_path / 'rerun.csv'),
                    '--out', str(tmp_path / 'again'))
    assert json.loads(again.stdout)['samples'] == 501
    assert (tmp_path / 'rerun.csv').read_bytes() == (tmp_path / 'today.csv').read_bytes()
    info = json.loads(run_cli('info', str(bag)).stdout)['carries']
    assert info['kind'] == 'live' and info['flight'] == {'source': 'default'}
    assert [e['name'] for e in info['vehicle']['engines']] == ['main']
    assert {'thrust_scale', 'fault_frequency_scale', 'rate_hz', 'duration_s', 'flight',
            'vehicle', 'record_path'} == set(info['parameters_not_default'])
    # the rerun's bag is an offline recording of that flight: its rerun is the same run
    run_cli('rerun', str(tmp_path / 'again'), '--csv', str(tmp_path / 'third.csv'))
    assert (tmp_path / 'third.csv').read_bytes() == (tmp_path / 'today.csv').read_bytes()
