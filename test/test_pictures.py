# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The pictures make their point: checked by what the figures hold, not by their files.

demo.png's limit cycle (Eq. 30) is a level at the analytic value, the envelope starts at the
regime entry, the larger response after the exit is marked, Mach has a panel; panels with
nothing in them are left out; hil.png's rows share their y axis and its log-scale amplitude
carries the fitted rate; a rerun picture is titled with its case and dispersed values; the
demo's summary says the unit and meaning of every key, and a second demo run replaces nothing
of the first.
"""

import math
from pathlib import Path
import subprocess
import sys

from lv_aeroelastic.core import analytic
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.report import after_exit, FIELDS, summarize
from lv_aeroelastic.core.simulation import ImuSamples, Output
from lv_aeroelastic.core.vehicle import dominant_parameters
from lv_aeroelastic.plotting import run_figure
from lv_aeroelastic.storage.config import load_vehicle
import matplotlib.pyplot as plt
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'tools'))
import demo  # noqa: E402, I100  (tools/demo.py)
import hil  # noqa: E402, I100  (tools/hil.py)
import pictures  # noqa: E402, I100  (tools/pictures.py)

PARAMS = make_parameters({'frequency_hz': 2.0, 'damping_ratio': 0.01, 'flow_lag_s': 0.01,
                          'critical_deflection': 0.25})


def _paper_run(after_peak: float = 1.9) -> Output:
    """Return a run in the regime from 2 s to 5 s (peak near 1.5), ``after_peak`` after."""
    t = np.arange(0.0, 8.0, 1e-3)
    active = (t >= 2.0) & (t < 5.0)
    z = np.sin(2 * np.pi * 2.0 * t) * np.where(t < 5.0, 1.5 * np.clip(t / 5.0, 0, 1),
                                               after_peak)
    envelope = np.where(active | (t >= 5.0), 0.3 + 0.2 * t, 0.0)
    return Output(t, z, np.gradient(z, t), np.where(active, np.sign(z), 0.0), envelope,
                  np.abs(z), active.astype(float))


def _texts(axis) -> str:
    return '\n'.join(child.get_text() for child in axis.texts)


def test_paper_picture_limit_cycle_envelope_after_exit_and_mach():
    run = _paper_run()
    mach = (np.linspace(0.0, 8.0, 81), np.linspace(0.78, 1.04, 81))
    fig, panels = run_figure(run, 'demo', params=PARAMS, inputs={'mach': mach})
    assert list(panels) == ['displacement', 'force', 'flight']
    top = panels['displacement']
    r_lc = analytic.limit_cycle_amplitude(2.0, 0.01, 0.01, 0.25)
    levels = sorted(line.get_ydata()[0] for line in top.get_lines()
                    if line.get_linestyle() == '-.')
    assert levels == pytest.approx([-r_lc, r_lc], rel=1e-12)
    assert any('Eq. 30' in line.get_label() for line in top.get_lines())
    # no envelope before the regime is entered (2 s)
    (envelope,) = [line for line in top.get_lines() if 'Eq. 25' in line.get_label()]
    x, y = np.asarray(envelope.get_xdata()), np.asarray(envelope.get_ydata(), dtype=float)
    assert np.isnan(y[x < 2.0]).all() and np.isfinite(y[x >= 2.0]).all()
    # both peaks marked; the larger one after the exit explained
    text = _texts(top)
    peak_in = np.abs(run.displacement[run.regime_active.astype(bool)]).max()
    assert f'peak in the regime {peak_in:.3g} = {100 * peak_in / r_lc:.0f} % of the limit ' \
        'cycle' in text
    assert 'largest 1.9' in text and 'after the exit' in text and 'Ref. 3' in text
    (flight,) = panels['flight'].get_lines()[:1]
    np.testing.assert_array_equal(flight.get_ydata(), mach[1][mach[0] <= run.time_s[-1]])
    edges = sorted(line.get_ydata()[0] for line in panels['flight'].get_lines()[1:]
                   if len(line.get_ydata()))
    assert edges == [PARAMS.mach_min, PARAMS.mach_max]
    plt.close(fig)


def test_no_after_exit_note_when_the_regime_peak_is_the_largest():
    fig, panels = run_figure(_paper_run(after_peak=1.0), 'demo', params=PARAMS)
    assert 'largest' not in _texts(panels['displacement'])
    assert 'flight' not in panels   # no Mach given
    plt.close(fig)


def test_after_exit_answers():
    run = _paper_run()
    got = after_exit(run, PARAMS)
    assert got['regime_exit_time_s'] == pytest.approx(5.0)
    assert got['peak_response_after_exit'] == pytest.approx(1.9, rel=1e-4)
    assert got['peak_response_after_exit'] == np.abs(run.displacement[run.time_s >= 5.0]).max()
    k = np.searchsorted(run.time_s, got['regime_exit_time_s'])
    w = 2 * math.pi * PARAMS.frequency_hz
    assert got['free_amplitude_at_exit'] == pytest.approx(
        math.hypot(run.displacement[k], run.velocity[k] / w))
    never = Output(*[np.zeros(10) for _ in range(6)], np.zeros(10))
    assert after_exit(never, PARAMS)['peak_response_after_exit'] is None


def test_every_demo_summary_key_has_a_unit_and_meaning():
    run = _paper_run()
    keys = set(summarize(run, PARAMS)) | set(after_exit(run, PARAMS)) | {
        'vehicle', 'buffet', 'bag', 'plot', 'eq48_time_in_regime_s',
        'eq25_envelope_at_exit_from_z_ic', 'effective_damping_at_entry',
        'unstable_limit_cycle'}
    assert keys <= set(FIELDS), keys - set(FIELDS)
    assert all(meaning for _, meaning in FIELDS.values())


def _vehicle_run(gimbal: float, force: float) -> Output:
    t = np.arange(0.0, 2.0, 1e-3)
    wave = np.sin(2 * np.pi * 1.8 * t)
    active = ((t > 0.5) & (t < 1.5)).astype(float)
    extra = {'fairing_deflection_m': 1e-3 * wave, 'q_bending_1': 1e-3 * wave,
             'qdot_bending_1': 1e-2 * wave, 'imu_fwd_rate_rad_s': 0.0 * wave,
             'imu_fwd_accel_m_s2': 0.1 * wave, 'gimbal_main_rad': gimbal * wave,
             'gimbal_main_rate_rad_s': gimbal * wave}
    return Output(t, wave, wave, force * wave, wave, wave, active, extra=extra)


def test_empty_panels_are_left_out():
    fig, panels = run_figure(_vehicle_run(gimbal=0.0, force=0.0), 'never gimballed')
    assert 'gimbal' not in panels and 'forces' not in panels
    assert 'imu_fwd_rate' not in panels and 'imu_fwd_accel' in panels
    assert len(fig.axes) == len(panels)
    plt.close(fig)
    fig, panels = run_figure(_vehicle_run(gimbal=1e-3, force=1.0), 'gimballed')
    assert 'gimbal' in panels and 'forces' in panels
    plt.close(fig)


def test_docs_vehicle_picture_has_no_empty_gimbal_panel(tmp_path):
    """The documented run: its engine is never commanded, so no gimbal panel; Mach is there."""
    from lv_aeroelastic.storage.runfiles import read_inputs, read_run
    bag = tmp_path / 'bag'
    simulate, plot = pictures.commands(bag, tmp_path / 'run.png')
    subprocess.run([sys.executable, '-m', 'lv_aeroelastic', *simulate], cwd=ROOT, check=True,
                   capture_output=True)
    vehicle = load_vehicle(ROOT / pictures.VEHICLE)
    assert vehicle.engines   # it has an engine: the panel is left out for being empty
    run = read_run(bag)
    params = dominant_parameters(make_parameters({}), vehicle)
    fig, panels = run_figure(run, 'docs', vehicle=vehicle, params=params,
                             inputs=read_inputs(bag))
    assert 'gimbal' not in panels and 'flight' in panels
    r_lc = analytic.limit_cycle_amplitude(params.frequency_hz, params.damping_ratio,
                                          params.flow_lag_s, params.critical_deflection)
    levels = sorted(line.get_ydata()[0] for line in panels['fairing_deflection'].get_lines()
                    if line.get_linestyle() == '-.')
    assert levels == pytest.approx([-1e3 * r_lc * vehicle.static_deflection_m,
                                    1e3 * r_lc * vehicle.static_deflection_m])
    plt.close(fig)
    # the plot command draws it the same way (its --vehicle brings the default parameters)
    subprocess.run([sys.executable, '-m', 'lv_aeroelastic', *plot], cwd=ROOT, check=True,
                   capture_output=True)
    assert (tmp_path / 'run.png').stat().st_size > 0


def _hil_run(rate: float, vehicle) -> Output:
    t = np.arange(0.0, 6.0, 1.0 / 400.0)
    w = 2 * np.pi * vehicle.modes[0].frequency_hz
    amplitude = 4e-3 * np.exp(rate * t)
    q, qd = amplitude * np.cos(w * t), -amplitude * w * np.sin(w * t)
    extra = {'fairing_deflection_m': q, f'q_{vehicle.modes[0].name}': q,
             f'qdot_{vehicle.modes[0].name}': qd,
             f'gimbal_{vehicle.engines[0].name}_rad': 0.01 * qd}
    for mode in vehicle.modes[1:]:
        extra[f'q_{mode.name}'] = extra[f'qdot_{mode.name}'] = 0.0 * t
    gyro = np.zeros((t.size, 3))
    gyro[:, 1] = qd
    return Output(t, q, qd, 0 * t, 0 * t, 0 * t, 0 * t, extra=extra,
                  imu={'imu_fwd': ImuSamples(t, gyro, np.zeros((t.size, 3)))})


def test_hil_picture_shares_rows_and_shows_the_fitted_rates():
    vehicle = load_vehicle(hil.VEHICLE)
    runs = {'rate loop': (_hil_run(0.4, vehicle), 0.4, 0.41),
            'rate loop + notch': (_hil_run(-0.1, vehicle), -0.1, -0.1)}
    fig = hil.hil_figure(runs, vehicle)
    axes = np.array(fig.axes).reshape(4, 2)
    for left, right in axes:
        assert left.get_shared_y_axes().joined(left, right)
    for col, sigma in ((0, 0.4), (1, -0.1)):
        envelope = axes[3, col]
        assert envelope.get_yscale() == 'log'
        (fit,) = [line for line in envelope.get_lines() if line.get_label().startswith('fit')]
        x, y = fit.get_xdata(), np.log(fit.get_ydata())
        assert x[0] >= hil.SETTLE_S
        assert np.polyfit(x, y, 1)[0] == pytest.approx(sigma, abs=1e-6)
        assert f'{sigma:+.3f} 1/s' in fit.get_label()
    assert 'start-up' in _texts(axes[2, 1])
    assert axes[0, 0].get_title().startswith('rate loop: first mode grows +0.400')
    plt.close(fig)


def test_lockstep_timing_is_the_ratio():
    text = ('aeroelastic_node: done: lockstep: 2400 frames, real-time factor 0.325 '
            '(6 s simulated in 18.46 s wall since frame 0)')
    simulated, wall, factor = hil.lockstep_timing(text)
    assert (simulated, wall) == (6.0, 18.46)
    assert factor == pytest.approx(simulated / wall, rel=2e-3)
    assert hil.lockstep_timing('no such line') is None


def test_rerun_title_names_the_case_and_its_values():
    from lv_aeroelastic.sweep.plot import rerun_title
    title = rerun_title('/x/sweep_out', 17, {'frequency_hz': 1.8312345,
                                             'critical_deflection': 0.25, 'seed_note': 'a'})
    assert title.splitlines()[0] == 'sweep sweep_out, case 17'
    assert 'frequency_hz = 1.831' in title and 'critical_deflection = 0.25' in title


def test_second_demo_run_keeps_the_first(tmp_path):
    first = demo.run_folder(tmp_path)
    (first / 'demo.png').write_bytes(b'first')
    second = demo.run_folder(tmp_path)
    assert first != second and first.parent == second.parent == tmp_path / 'demo'
    assert (first / 'demo.png').read_bytes() == b'first'
    assert (tmp_path / 'demo' / 'latest').resolve() == second.resolve()
    assert not second.exists() or not any(second.iterdir())


def test_demo_builds_without_the_run_time_settings(monkeypatch):
    monkeypatch.setenv('PYTHONDONTWRITEBYTECODE', '1')
    monkeypatch.setenv('AMENT_PREFIX_PATH', '/nowhere')
    env = demo.build_environment()
    assert 'PYTHONDONTWRITEBYTECODE' not in env and 'AMENT_PREFIX_PATH' not in env
