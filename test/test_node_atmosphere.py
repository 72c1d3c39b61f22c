# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Altitude and dynamic pressure into a live node (docs/model.md 11), over DDS.

Good values are held (``/diagnostics`` gives qbar and the force scale against the vehicle's
reference) and recorded on their topics; values outside the atmosphere or a negative qbar are
dropped and counted, never logged one by one (a summary at most once a second, as
every input's refusals), and said once at the end.
"""

import time

from lv_aeroelastic.storage.config import load_vehicle_mapping
from lv_aeroelastic.storage.flights import read_flight
import pytest
from ros_helpers import Listener, ROOT, start, stop
import yaml

pytestmark = pytest.mark.ros
VEHICLE = ROOT / 'config' / 'vehicles' / 'hil_example.yaml'


def latest(listener, key):
    for _, array in reversed(listener.got('/diagnostics')):
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if key in values:
                return values
    return None


def test_altitude_and_qbar_inputs_are_held_counted_and_recorded(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    data = load_vehicle_mapping(VEHICLE)
    data['flow']['reference_dynamic_pressure_pa'] = 20000.0
    vehicle = tmp_path / 'v.yaml'
    vehicle.write_text(yaml.safe_dump(data))
    bag = tmp_path / 'run'
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={vehicle}', '-p', 'rate_hz:=100.0',
                 '-p', f'record_path:={bag}', '-p', 'flight_time_offset_s:=30.0')
    listener = Listener('atmosphere_listener')
    try:
        listener.listen(DiagnosticArray, '/diagnostics')
        mach = listener.node.create_publisher(Float64, 'mach', 10)
        altitude = listener.node.create_publisher(Float64, 'altitude', 10)
        qbar = listener.node.create_publisher(Float64, 'dynamic_pressure', 10)
        deadline = time.monotonic() + 60
        while altitude.get_subscription_count() == 0 or qbar.get_subscription_count() == 0:
            assert time.monotonic() < deadline, 'the node never subscribed'
            time.sleep(0.05)
        time.sleep(1.5)
        values = latest(listener, 'force_scale')
        assert values is not None and values['force_scale'] in ('1', '1.0')
        assert 'no altitude or dynamic pressure input yet' in values['dynamic_pressure']
        for _ in range(5):
            mach.publish(Float64(data=1.0))
            altitude.publish(Float64(data=10000.0))
            time.sleep(0.05)
        for bad in (90000.0, -6000.0, float('nan')):
            altitude.publish(Float64(data=bad))
        qbar.publish(Float64(data=-5.0))
        time.sleep(1.5)
        values = latest(listener, 'force_scale')
        assert float(values['dynamic_pressure_pa']) == pytest.approx(0.7 * 26500.0, rel=1e-3)
        assert float(values['force_scale']) == pytest.approx(0.7 * 26500.0 / 20000.0, rel=1e-3)
        assert float(values['flight_time_s']) > 30.0
        assert values['dropped_atmosphere_inputs'] == '4'
        qbar.publish(Float64(data=30000.0))   # given: wins over the altitude's
        time.sleep(0.2)
        mach.publish(Float64(data=1.0))   # a bag flight reads qbar held at its Mach samples
        time.sleep(1.3)
        assert float(latest(listener, 'force_scale')['force_scale']) == 1.5
    finally:
        listener.close()
        out = stop(node)
    assert 'dropped 4 altitude or dynamic_pressure inputs' in out
    # counted, not logged per message (a once-a-second summary names at most the last)
    assert out.count('altitude 90000') <= 1
    flight = read_flight(bag)
    assert flight.altitude_m is not None and 10000.0 in flight.altitude_m.tolist()
    assert 30000.0 in flight.dynamic_pressure_pa.tolist()
