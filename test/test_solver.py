# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The exact solver: paper reproduction, an independent integration, rate independence."""

import math

from lv_aeroelastic.core import analytic
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.solver import ExactSolver
import numpy as np
import pytest
from reference_solution import reference_trajectory


def params(f=2.0, zeta=0.01, dt=0.01, z_cr=0.5, z0=1.0, v0=0.0, h=0.0):
    return make_parameters({'frequency_hz': f, 'damping_ratio': zeta, 'flow_lag_s': dt,
                            'critical_deflection': z_cr, 'initial_displacement': z0,
                            'initial_velocity': v0, 'hysteresis': h})


def run_peaks(p, duration):
    solver = ExactSolver(p, record=True)
    solver.advance(duration)
    peaks = np.array(solver.peaks)
    return peaks[:, 0], np.abs(peaks[:, 1])


@pytest.fixture(scope='module')
def paper_run():
    return run_peaks(params(), 120.0)


def test_paper_envelope_against_eq32_and_eq25(paper_run):
    """
    Fig. 8: within 5 % of Eq. 32 for all t; above Eq. 25 by at most 6 %.

    Differences are taken relative to the simulated peak, (peak - analytic) / peak, the
    reading under which docs/model.md's independent figures (2.8 %, 5.7 % near t = 5 s, settling
    at 2.5 %) come out; the exact solution reproduces them to 0.1 %.
    """
    t, peaks = paper_run
    eq32 = analytic.envelope_hopf(t, 1.0, 2.0, 0.01, 0.01)
    eq25 = analytic.Envelope(1.0, 2.0, 0.01, 0.01, 0.5)(t)
    off32 = (peaks - eq32) / peaks
    assert np.max(np.abs(off32)) < 0.05
    assert np.max(np.abs(off32)) == pytest.approx(0.028, abs=0.001)
    excess = (peaks - eq25) / peaks
    assert excess.max() < 0.06
    assert excess.max() == pytest.approx(0.057, abs=0.001)
    assert 4.0 < t[excess.argmax()] < 7.0
    assert excess[t > 60].min() > 0.0  # Eq. 25 underestimates: harmonic approximation
    assert excess[-1] == pytest.approx(0.025, abs=0.001)


def test_paper_converged_amplitude_and_frequency(paper_run):
    t, peaks = paper_run
    assert np.mean(peaks[t > 100]) == pytest.approx(4.07, rel=0.005)
    assert np.ptp(peaks[t > 100]) < 1e-3  # converged: a limit cycle
    solver = ExactSolver(params())
    times = np.arange(100.0, 120.0, 1e-4)
    z = solver.sample(times)['displacement']
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))
    crossings = times[up] - z[up] * 1e-4 / (z[up + 1] - z[up])
    ratio = 1.0 / np.mean(np.diff(crossings)) / 2.0
    assert ratio == pytest.approx(1.14, abs=0.005)                  # Eq. 29 and Ref. 3


def test_decays_to_rest_below_the_unstable_limit_cycle():
    t, peaks = run_peaks(params(z0=0.49), 60.0)  # z_ic < r_u = 0.504
    assert peaks[-1] < 0.49 * math.exp(-0.01 * 2 * math.pi * 2.0 * 55.0)
    t, peaks = run_peaks(params(z0=0.52), 60.0)  # just above r_u: grows
    assert peaks[-1] > 3.0


def test_hopf_case_z_cr_zero():
    """
    z_cr = 0 has no unstable limit cycle (Eq. 31 gives 0): a vanishing perturbation grows.

    Any perturbation, here 1e-4 1/s, grows to the limit cycle, which the fine-step simulation
    of docs/model.md puts at 4.15.
    """
    t, peaks = run_peaks(params(z_cr=0.0, z0=0.0, v0=1e-4), 120.0)
    assert peaks[t < 1].max() < 2.2
    assert np.mean(peaks[t > 100]) == pytest.approx(4.15, rel=0.005)


def test_hopf_case_from_exact_rest_grows_to_the_same_limit_cycle():
    """
    Exact rest at z_cr = 0 (Fig. 10's start) leaves rest and reaches the same limit cycle.

    docs/model.md section 2: rest is unstable (Eq. 46a) and "the response tends to 2 f dt/zeta
    even for initial response values equal to zero"; z < 0 with side A changed is never allowed.
    The degenerate start is resolved by the tie-break side starting fully developed (docs/model.md
    section 2).
    The converged amplitude must not depend on that choice: it equals the perturbed start's
    to 0.1 % (both are the same attractor; the limit cycle repeats to 1e-3 over 20 s).
    """
    solver = ExactSolver(params(z_cr=0.0, z0=0.0), record=True)
    out = solver.sample(np.arange(0.0, 2.0, 1e-4))
    z, xi = out['displacement'], out['force']
    assert np.all(~((z < 0.0) & (xi < -1.0 + 1e-9)))   # never A fully changed below zero
    assert np.abs(z[-5000:]).max() > 1.0                 # left rest in the first 2 s
    t, peaks = run_peaks(params(z_cr=0.0, z0=0.0), 120.0)
    t2, peaks2 = run_peaks(params(z_cr=0.0, z0=0.0, v0=1e-4), 120.0)
    assert np.mean(peaks[t > 100]) == pytest.approx(np.mean(peaks2[t2 > 100]), rel=1e-3)
    assert np.mean(peaks[t > 100]) == pytest.approx(4.15, rel=0.005)


CASES = [
    {},                                        # the paper's example
    {'z_cr': 0.0, 'z0': 0.0, 'v0': 1e-4},               # Hopf case from (almost) rest
    {'z_cr': 0.0, 'z0': 0.0},                        # exact rest: the degenerate start
    {'f': 3.0, 'zeta': 0.03, 'z_cr': 0.3, 'z0': 0.8, 'h': 0.1},   # hysteresis
    {'f': 1.0, 'zeta': 0.02, 'dt': 0.02, 'z_cr': 0.2, 'z0': -0.7, 'v0': 2.0},
    {'z0': 0.45},                                 # below z_cr: free decay
]


@pytest.mark.parametrize('case', CASES)
def test_matches_independent_integration(case):
    """
    Match scipy DOP853 (rtol 1e-11) with located events.

    The closed form is exact, so the difference is the reference's own error; 1e-6 is 50x
    what it shows here (~2e-8).
    """
    p = params(**case)
    t, z_ref = reference_trajectory(p.frequency_hz, p.damping_ratio, p.flow_lag_s,
                                    p.critical_deflection, p.initial_displacement,
                                    p.initial_velocity, p.hysteresis, t_end=20.0)
    z = ExactSolver(p).sample(t)['displacement']
    assert np.max(np.abs(z - z_ref)) < 1e-6


def test_rate_independence():
    p = params()
    slow = np.arange(3000) / 100
    fast = np.arange(150000) / 5000
    a = ExactSolver(p).sample(slow)
    b = ExactSolver(p).sample(fast)
    common = np.arange(0, 150000, 50)
    assert np.array_equal(slow, fast[common])
    for key in ('displacement', 'velocity', 'force', 'amplitude'):
        scale = max(1.0, np.abs(a[key]).max())
        assert np.max(np.abs(a[key] - b[key][common])) <= 1e-13 * scale


def test_advance_in_irregular_steps_matches_sampling():
    """The node advances by whatever wall-clock interval passed: same trajectory."""
    p = params(z_cr=0.2, h=0.05)
    rng = np.random.default_rng(1)
    times = np.cumsum(rng.uniform(0.0001, 0.004, 5000))
    solver = ExactSolver(p)
    z = []
    for t in times:
        solver.advance(t)
        z.append(solver.z)
    ref = ExactSolver(p).sample(times)['displacement']
    assert np.max(np.abs(np.array(z) - ref)) < 1e-12


def test_regime_exit_ramps_force_out_and_rings_down():
    """
    After the exit the force is gone within dt and z rings down freely: e^(-zeta w 19 s).

    The largest |z| of the first second after the exit (t = 10-11 s) and of the second
    second 19 s later (29-30 s) both sit at a peak of the free decay within the first half
    period of their window, so their ratio is e^(-zeta w (19 + d)) with |d| < T_d / 2 = 0.25 s:
    e^-2.388 = 0.092 within a factor e^(+-zeta w T_d / 2) = 1.032. A decay at another rate (a
    force left on, a wrong damping) misses that band; "< 1" would not see it.
    """
    p = params()
    solver = ExactSolver(p)
    solver.advance(10.0)
    solver.set_inputs(False, 0.0)
    out = solver.sample(np.arange(10.0, 30.0 + 1e-9, 1e-3))
    assert np.all(np.abs(out['force'][20:]) == 0.0)  # gone within dt = 10 ms
    z = out['displacement']
    sigma = 0.01 * 2 * math.pi * 2.0
    half_period = 0.5 / (2.0 * math.sqrt(1 - 0.01 ** 2))
    ratio = np.abs(z[-1001:]).max() / np.abs(z[:1001]).max()
    assert math.exp(-sigma * (19 + half_period)) < ratio < math.exp(-sigma * (19 - half_period))
    assert ratio == pytest.approx(math.exp(-2.4), rel=0.04)


def test_force_is_continuous_and_bounded():
    out = ExactSolver(params(z_cr=0.1)).sample(np.arange(0, 20, 1e-4))
    xi = out['force']
    assert np.all(np.abs(xi) <= 1.0 + 1e-12)
    assert np.max(np.abs(np.diff(xi))) <= 2 * 1e-4 / 0.01 + 1e-9  # slope <= 2/dt


def test_reconfigure_keeps_the_state_and_takes_the_new_values():
    """
    Reconfigure at t = 5 s to f = 2.5 Hz, z_cr = 0.3: the same state, then the new model.

    Threshold: in the regime every flow-state change now starts where |z| crosses 0.3 (the
    force leaves its level there), not 0.5; sampled every 10 us, |z| moves at most
    |z'| 1e-5 <= w r 1e-5 < 1e-3 between the crossing and the sample (r < 6 here).
    Frequency: after the regime exit at 8 s (force gone within dt = 10 ms) the free decay
    crosses zero every
    1 / (2 f sqrt(1 - zeta^2)) = 0.2000 s, to the 1e-6 s of interpolating between 10 us
    samples, where 2 Hz would give 0.25 s.
    """
    solver = ExactSolver(params())
    solver.advance(5.0)
    z, v, xi = solver.z, solver.v, solver.force
    solver.reconfigure(params(f=2.5, z_cr=0.3))
    assert (solver.z, solver.v, solver.force) == (z, v, xi)
    out = solver.sample(np.arange(5.0, 8.0, 1e-5))
    force, zs = out['force'], out['displacement']
    moving = np.abs(np.diff(force)) > 0
    starts = np.flatnonzero(moving[1:] & ~moving[:-1]) + 1   # the force leaves a level
    assert starts.size >= 10
    assert np.max(np.abs(np.abs(zs[starts]) - 0.3)) < 1e-3
    solver.set_inputs(False, 0.0)
    free = solver.sample(np.arange(8.05, 12.0, 1e-5))
    t, zf = np.arange(8.05, 12.0, 1e-5), free['displacement']
    i = np.flatnonzero(np.sign(zf[:-1]) * np.sign(zf[1:]) < 0)
    crossings = t[i] - zf[i] * (t[i + 1] - t[i]) / (zf[i + 1] - zf[i])
    half = np.diff(crossings)
    assert half.size >= 15
    assert np.max(np.abs(half - 0.5 / (2.5 * math.sqrt(1 - 0.01 ** 2)))) < 1e-6


def test_force_between_events_matches_sampling():
    solver = ExactSolver(params())
    times = np.arange(0.0, 3.0, 0.0007)
    ref = ExactSolver(params()).sample(times)['force']
    forces = []
    for t in times:
        solver.advance(t)
        forces.append(solver.force)
    assert np.max(np.abs(np.array(forces) - ref)) < 1e-12


def test_angle_of_attack_bias_gives_smaller_one_sided_response():
    """
    docs/model.md section 3: a bias far beyond z_cr leaves one-sided alternations, smaller ones.

    With k = 1 deg per unit z, 3 deg of angle of attack moves both thresholds by -3: side A
    stays changed near the static deflection and only it alternates. A bias smaller than the
    response amplitude only offsets the two-sided limit cycle.
    """
    from lv_aeroelastic.core.flight import Flight
    from lv_aeroelastic.core.simulation import Simulation
    p = make_parameters({'aoa_per_unit_z_deg': 1.0, 'initial_displacement': 1.5})
    swing = {}
    for aoa_deg in (0.0, 1.0, 3.0):
        flight = Flight([0.0], [0.9], [math.radians(aoa_deg)])
        z = Simulation(p, always_active=False).run(60.0, 200.0, flight).displacement[-4000:]
        swing[aoa_deg] = (z.max() - z.min()) / 2.0
    assert swing[0.0] == pytest.approx(4.07, rel=0.01)
    assert swing[1.0] > 3.0                      # still two-sided, offset
    assert swing[3.0] < 0.1 * swing[0.0]         # one-sided: far smaller
