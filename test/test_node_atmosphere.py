# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Altitude and dynamic pressure into a live node (docs/model.md 11), over DDS.

Good values are held (``/diagnostics`` gives qbar and the force scale against the vehicle's
reference) and recorded on their topics; values outside the atmosphere or a negative qbar are
dropped and counted, never logged one by one (a summary at most once a second, as
every input's refusals), and said once at the end.
"""

import dataclasses
import time

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.storage.config import load_vehicle, load_vehicle_mapping
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.runfiles import read_run
import numpy as np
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


def scaled_vehicle(tmp_path):
    """Write the HIL vehicle with a reference dynamic pressure of 20 kPa; return its path."""
    data = load_vehicle_mapping(VEHICLE)
    data['flow']['reference_dynamic_pressure_pa'] = 20000.0
    vehicle = tmp_path / 'v.yaml'
    vehicle.write_text(yaml.safe_dump(data))
    return vehicle


def test_altitude_and_qbar_inputs_are_held_counted_and_recorded(tmp_path):
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    vehicle = scaled_vehicle(tmp_path)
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


def test_a_climb_in_the_regime_scales_the_force_live_as_its_replay_does(tmp_path):
    """
    Altitude steps while in the regime: the node's run is the offline replay of its bag.

    Each altitude acts from its arrival, live as in the replay (a row of the bag's flight at
    its log time), so the two agree as test_node's ramp does (1e-6 of z: the float time base);
    without the altitudes the same flight gives another run (the scale acted).
    """
    from std_msgs.msg import Float64
    vehicle = scaled_vehicle(tmp_path)
    bag = tmp_path / 'climb'
    node = start('lv_aeroelastic.ros.node', '-p', f'vehicle:={vehicle}', '-p', 'rate_hz:=200.0',
                 '-p', f'record_path:={bag}', '-p', 'input_timeout_s:=5.0')
    listener = Listener('climb_listener')
    try:
        mach = listener.node.create_publisher(Float64, 'mach', 10)
        alpha = listener.node.create_publisher(Float64, 'angle_of_attack', 10)
        altitude = listener.node.create_publisher(Float64, 'altitude', 10)
        deadline = time.monotonic() + 60
        while min(p.get_subscription_count() for p in (mach, alpha, altitude)) == 0:
            assert time.monotonic() < deadline, 'the node never subscribed'
            time.sleep(0.05)
        for k in range(300):   # 3 s at 100 Hz; a step of 1 km every 0.5 s
            mach.publish(Float64(data=0.9))
            alpha.publish(Float64(data=0.0))
            if k % 50 == 0:
                altitude.publish(Float64(data=6000.0 + 1000.0 * (k // 50)))
            time.sleep(0.01)
    finally:
        listener.close()
        out = stop(node)
    assert 'recording closed' in out and 'Traceback' not in out, out
    run = read_run(bag)
    flight = read_flight(bag)
    assert np.isfinite(flight.altitude_m).sum() >= 6 and run.regime_active.any()
    params = make_parameters({'rate_hz': 200.0, 'input_timeout_s': 5.0})
    v = load_vehicle(vehicle)
    offline = Simulation(params, always_active=False, vehicle=v).run(flight=flight,
                                                                     times=run.time_s)
    assert np.max(np.abs(offline.displacement - run.displacement)) < 1e-6
    assert np.max(np.abs(offline.force - run.force)) < 1e-6
    assert np.abs(run.force).max() > 1.05   # qbar above the reference: the force above F0
    still = Simulation(params, always_active=False, vehicle=v).run(
        flight=dataclasses.replace(flight, altitude_m=None), times=run.time_s)
    assert np.max(np.abs(still.displacement - run.displacement)) > 1e-3
