# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Dynamic pressure from the US Standard Atmosphere 1976 (docs/model.md 11), as an input."""

import math

from lv_aeroelastic.core import diagnostics
from lv_aeroelastic.core.atmosphere import dynamic_pressure_pa, DynamicPressure, pressure_pa
from lv_aeroelastic.core.params import make_parameters, SPEC_BY_NAME
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.vehicle import run_column_sources
from lv_aeroelastic.errors import FlightError, InputError, ParameterError
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage import inputs
from lv_aeroelastic.storage.config import load_vehicle
from lv_aeroelastic.storage.flights import read_flight
from lv_aeroelastic.storage.run_bag import BagRunWriter
import numpy as np
import pytest

# the 1976 standard's published pressures at geometric altitude (REFERENCES.md), Pa
PUBLISHED = {0: 101325.0, 5000: 54048.0, 10000: 26500.0, 11000: 22700.0, 20000: 5529.0,
             30000: 1197.0, 40000: 287.1, 50000: 79.8, 70000: 5.22}
VEHICLE = config_dir() / 'vehicles' / 'hil_example.yaml'


@pytest.mark.parametrize('altitude,published', sorted(PUBLISHED.items()))
def test_pressure_is_the_published_standard(altitude, published):
    # the table's figures carry 4 significant digits
    assert pressure_pa(float(altitude)) == pytest.approx(published, rel=1e-3)


def test_dynamic_pressure_is_gamma_over_two_p_m_squared():
    assert dynamic_pressure_pa(1.0, 10000.0) == pytest.approx(0.7 * 26500.0, rel=1e-3)
    np.testing.assert_allclose(dynamic_pressure_pa(np.array([0.5, 2.0]), [0.0, 20000.0]),
                               [0.7 * 101325.0 * 0.25, 0.7 * 5529.0 * 4.0], rtol=1e-3)


@pytest.mark.parametrize('bad', [-5005.0, 81021.0, math.nan, math.inf])
def test_an_altitude_outside_the_atmosphere_is_refused(bad):
    with pytest.raises(InputError, match='outside the standard atmosphere'):
        inputs.ALTITUDE.check(bad)
    with pytest.raises(InputError):
        pressure_pa(np.array([0.0, bad]))


def test_a_negative_dynamic_pressure_is_refused():
    for bad in (-1.0, math.nan, math.inf):
        with pytest.raises(InputError):
            inputs.DYNAMIC_PRESSURE.check(bad)
    assert inputs.DYNAMIC_PRESSURE.check(0.0) == 0.0


def test_the_scale_is_one_before_any_input_and_says_so():
    dp = DynamicPressure(reference_pa=20000.0)
    assert dp.force_scale == 1.0 and math.isnan(dp.qbar_pa)
    assert 'no altitude or dynamic pressure input yet: force scale 1' in dp.describe()
    dp.set_mach(1.0)
    dp.set_altitude(10000.0)
    assert dp.force_scale == pytest.approx(0.7 * 26500.0 / 20000.0, rel=1e-3)
    dp.set_dynamic_pressure(30000.0)   # given: wins over the altitude's
    dp.set_altitude(0.0)
    assert dp.qbar_pa == 30000.0 and dp.force_scale == 1.5
    plain = DynamicPressure()
    plain.set_dynamic_pressure(30000.0)
    assert plain.force_scale == 1.0 and 'no flow.reference_dynamic_pressure_pa' in \
        plain.describe()


def test_the_flight_time_offset_is_one_parameter():
    spec = SPEC_BY_NAME['flight_time_offset_s']
    assert spec.default == 0.0 and spec.unit == 's'
    params = make_parameters({'flight_time_offset_s': 40.0})
    sim = Simulation(params, vehicle=load_vehicle(VEHICLE))
    sim.advance(1.5)
    _, _, values = diagnostics.simulation_status(sim)
    assert float(values['flight_time_s']) == 41.5
    assert values['force_scale'] in ('1', '1.0', 1.0)
    assert 'force scale 1' in values['dynamic_pressure']
    with pytest.raises(ParameterError):
        make_parameters({'flight_time_offset_s': math.nan})


def test_the_ascent_flight_peaks_between_30_and_45_kpa_and_reaches_the_run_files():
    flight = read_flight(config_dir() / 'flights' / 'ascent.csv')
    assert flight.altitude_m is not None and flight.dynamic_pressure_pa is None
    qbar = flight.dynamic_pressure
    peak = int(np.argmax(qbar))
    assert 30e3 < qbar[peak] < 45e3 and 60.0 <= flight.time_s[peak] <= 80.0
    assert f'peak {qbar[peak] / 1000:.1f} kPa at {flight.time_s[peak]:g} s' in \
        (config_dir() / 'flights' / 'ascent.csv').read_text()   # its comment says so
    sim = Simulation(make_parameters(), vehicle=load_vehicle(VEHICLE), always_active=False)
    out = sim.run(140.0, 2.0, flight=flight)
    column = out.extra['dynamic_pressure_pa']
    np.testing.assert_array_equal(column, np.interp(out.time_s, flight.time_s, qbar))  # rows
    assert sim.dynamic_pressure.known
    # a named run column: in the column-collision check with the vehicle's own
    assert 'dynamic_pressure_pa' in run_column_sources(sim.vehicle)


def test_a_dynamic_pressure_column_wins_and_a_bad_row_is_refused(tmp_path):
    path = tmp_path / 'f.csv'
    path.write_text('time_s,mach,aoa_deg,altitude_m,dynamic_pressure_pa\n'
                    '0,0.5,0,1000,1234\n1,0.9,0,6000,2345\n')
    flight = read_flight(path)
    np.testing.assert_array_equal(flight.dynamic_pressure, [1234.0, 2345.0])
    path.write_text('time_s,mach,aoa_deg,altitude_m\n0,0.5,0,1000\n1,0.9,0,90000\n')
    with pytest.raises(FlightError, match=r'sample 2 \(t=1 s\): altitude_m: altitude 90000'):
        read_flight(path)
    path.write_text('time_s,mach,aoa_deg,dynamic_pressure_pa\n0,0.5,0,-3\n')
    with pytest.raises(FlightError, match=r'sample 1 .*dynamic_pressure_pa: dynamic pressure'):
        read_flight(path)


def test_an_offline_bag_records_altitude_and_replays_it(tmp_path):
    flight = read_flight(config_dir() / 'flights' / 'ascent.csv')
    sim = Simulation(make_parameters(), vehicle=load_vehicle(VEHICLE), always_active=False)
    writer = BagRunWriter.for_simulation(tmp_path / 'run', sim, flight=flight)
    for block in sim.blocks(20.0, 50.0, flight=flight):
        writer.write(block)
    writer.close()
    again = read_flight(writer.folder)
    n = again.time_s.size
    np.testing.assert_array_equal(again.altitude_m, flight.altitude_m[:n])
    np.testing.assert_allclose(again.dynamic_pressure, flight.dynamic_pressure[:n], rtol=1e-15)
