# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Buffet in the exact solver (docs/model.md 8): linear random response, triggered coupling."""

import math

from lv_aeroelastic.core import analytic
from lv_aeroelastic.core.buffet import BuffetSpec, oscillator_rms
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.resources import config_dir
from lv_aeroelastic.storage.config import load_params_file
import numpy as np
import pytest
from reference_modal import reference_modal


def buffet_params(**extra):
    values = dict(load_params_file(config_dir() / 'buffet_example.yaml'))
    values.update(extra)
    return make_parameters(values)


def test_regime_off_response_is_the_linear_random_response():
    """
    Outside the regime the mode is a linear oscillator driven by b(t): its RMS is closed form.

    sqrt(integral |H|^2 S df) with the spectrum of the samples as the solver applies them
    (linear between samples, ``interpolated=True``). The RMS estimate of a narrow-band
    response over T has a relative standard deviation of about 1 / sqrt(4 T zeta w) (the
    variance estimate's is 1 / sqrt(T zeta w)): 2.2 % for 4 Hz, 5 %, 400 s. 4 sigma: 9 %.
    """
    p = buffet_params(frequency_hz=4.0, damping_ratio=0.05, initial_displacement=0.0,
                      buffet_rate_hz=100.0)
    w = 2.0 * math.pi * 4.0
    out = Simulation(p, always_active=False).run(420.0, 50.0)
    z = out.displacement[out.time_s > 20.0]      # after the start transient (5 time constants)
    spec = BuffetSpec.from_parameters(p)
    expected = oscillator_rms(spec, 4.0, 0.05, gain=w * w, interpolated=True)
    assert np.sqrt(np.mean(z * z)) == pytest.approx(expected, rel=0.09)
    assert np.all(out.force == 0.0)              # no flow-state force outside the regime
    b = out.extra['buffet_force']
    assert np.std(b) == pytest.approx(spec.rms, rel=0.05)   # scale 1 without a Mach input


def test_buffet_alone_starts_alternations_below_the_unstable_limit_cycle():
    """
    From rest with z_cr = 0.5 (r_u = 0.50, Eq. 31) the idealized model stays at rest forever.

    With buffet the total deflection reaches z_cr, the flow alternates, and the response
    grows to the stable limit cycle (Eq. 30: 3.97; exact: 4.07): buffet starts what the
    ring-down could not. Without the coupling the same buffet gives an RMS of about 0.3.
    """
    quiet = make_parameters({'critical_deflection': 0.5, 'initial_displacement': 0.0})
    out = Simulation(quiet).run(60.0, 100.0)
    assert np.all(out.displacement == 0.0)
    p = buffet_params(critical_deflection=0.5, initial_displacement=0.0)
    out = Simulation(p).run(120.0, 100.0)
    late = np.abs(out.displacement[out.time_s > 100.0]).max()
    r_lc = analytic.limit_cycle_amplitude(2.0, 0.01, 0.01, 0.5)
    assert late > 0.9 * r_lc
    assert len(out.flow_changes) > 100


def test_buffet_run_matches_the_independent_reference():
    """
    The solver's buffet force against the reference integrating the same samples.

    reference_modal takes the force samples (rate, values) and restarts at every sample; the
    trajectories agree to the reference's own error (1e-6 of y_s leaves margin).
    """
    p = buffet_params(critical_deflection=0.3)
    sim = Simulation(p)
    rate = p.buffet_rate_hz
    gen, spec, gain = sim.solver._buffet_source
    times = np.arange(0.0, 6.0, 1e-3)
    out = sim.run(times=times)
    w2 = (2.0 * math.pi * 2.0) ** 2
    values = gen.unit_samples(0, int(6.0 * rate) + 2) * gain   # scale 1: no Mach input
    vehicle = {'fairing_station': 'fairing',
               'flow': {'force_n': w2, 'critical_deflection_m': 0.3, 'flow_lag_s': 0.01},
               'modes': [{'name': 'm', 'frequency_hz': 2.0, 'damping_ratio': 0.01,
                          'shape': {'fairing': 1.0}, 'slope': {'fairing': 0.0},
                          'initial_displacement': 1.0}]}
    ref = reference_modal(vehicle, 6.0, times, buffet=(rate, values))
    assert np.max(np.abs(out.displacement - ref['fairing_deflection_m'])) < 1e-6
    assert np.max(np.abs(out.extra['buffet_force'] * w2 - ref['external_force_n'])) < 1e-9 * w2


def test_same_seed_same_force_whatever_the_blocks_and_rate():
    p = buffet_params()
    a = Simulation(p).run(20.0, 1000.0)
    parts = list(Simulation(p).blocks(20.0, 1000.0, block_samples=333))
    joined = np.concatenate([x.extra['buffet_force'] for x in parts])
    assert np.array_equal(joined, a.extra['buffet_force'])
    slow = Simulation(p).run(20.0, 100.0)
    assert np.max(np.abs(slow.displacement - a.displacement[::10])) < 1e-12
    other = Simulation(buffet_params(buffet_seed=7)).run(20.0, 1000.0)
    assert not np.allclose(other.extra['buffet_force'], a.extra['buffet_force'])
