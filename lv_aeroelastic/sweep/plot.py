# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``sweep.png``: histograms of a sweep's answers and the peak against the paper's f zeta t.

Eq. (47) (z_cr = 0, from rest) gives ``r / r_lc = 1 - exp(-2 pi f zeta t)``: the fraction of the
limit cycle reached after t in the regime depends on the product ``f zeta t`` alone, so the
peak over the limit cycle is plotted against ``f zeta t_regime`` with that curve for reference.
For a ``plot: fig10`` spec the figure is the paper's Fig. 10 instead: the multiple-scales
curves of Eq. (47), ``r / dt`` over 0-4 s for the spec's f and zeta, beside the exact
simulation's peaks (the cases rerun through the scalar path).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .results import numbers
from ..core import analytic
from ..core.case import simulate_case

PNG = 'sweep.png'
HISTOGRAMS = ('peak_in_regime', 'peak_over_limit_cycle', 'amplitude_at_exit',
              'peak_after_exit', 'time_in_regime_s', 'envelope_at_exit')
FIG10_MAX_CASES = 64


def _column(table, name: str, ok: np.ndarray) -> np.ndarray:
    return numbers(table, name)[ok]


def _per_case(table, spec, name: str, ok: np.ndarray) -> np.ndarray:
    """Return a parameter of every ok case: its dispersed column, else the base value."""
    if name in table.column_names:
        return _column(table, name, ok)
    return np.full(int(ok.sum()), float(getattr(spec.params, name)))


def plot_sweep(folder: str | Path, spec, table) -> Path:
    """Write ``sweep.png`` into ``folder`` (matplotlib, Agg) and return its path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    path = Path(folder) / PNG
    ok = np.array([s == 'ok' for s in table.column('status').to_pylist()], dtype=bool)
    if spec.plot == 'fig10':
        fig = _fig10(plt, table, spec, ok)
    else:
        fig = _histograms(plt, table, spec, ok)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _histograms(plt, table, spec, ok):
    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5))
    flat = axes.ravel()
    for ax, name in zip(flat, HISTOGRAMS):
        values = _column(table, name, ok)
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(values, bins=min(60, max(5, int(math.sqrt(values.size)))), color='C0')
            ax.axvline(np.percentile(values, 99.87), color='C3', lw=1, label='p99.87')
            ax.legend(fontsize=8)
        ax.set_title(name, fontsize=10)
        ax.set_ylabel('cases')
    ax = flat[len(HISTOGRAMS)]
    f = _per_case(table, spec, 'frequency_hz', ok)
    zeta = _per_case(table, spec, 'damping_ratio', ok)
    t = _column(table, 'time_in_regime_s', ok)
    ratio = _column(table, 'peak_over_limit_cycle', ok)
    x = f * zeta * t
    good = np.isfinite(x) & np.isfinite(ratio)
    ax.scatter(x[good], ratio[good], s=4, alpha=0.4, label='exact simulation')
    if good.any():
        grid = np.linspace(0.0, max(float(x[good].max()), 1e-3), 200)
        ax.plot(grid, 1.0 - np.exp(-2.0 * math.pi * grid), 'k-', lw=1.2,
                label='Eq. 47 (z_cr = 0, from rest): 1 - exp(-2 pi f zeta t)')
    ax.set_xlabel('f zeta t_regime')
    ax.set_ylabel('peak_over_limit_cycle')
    ax.legend(fontsize=8)
    ax = flat[-1]
    ax.axis('off')
    done, good_cases = table.num_rows, int(ok.sum())
    ax.text(0.0, 0.9, f'{spec.source or "sweep"}\ncases {done} of {spec.cases}\n'
            f'ok {good_cases}, failed {done - good_cases}\nseed {spec.seed}',
            va='top', fontsize=10, family='monospace')
    fig.tight_layout()
    return fig


def _fig10(plt, table, spec, ok):
    """Fig. 10: Eq. (47) curves beside the exact simulation's peaks, r / dt against t."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 5.5), sharey=True)
    cases = [int(c) for c, good in zip(table.column('case').to_pylist(), ok) if good]
    t = np.linspace(0.0, 4.0, 401)
    ratios = []
    for n, k in enumerate(cases[:FIG10_MAX_CASES]):
        case = spec.case(k)
        p = case.params
        f, zeta, dt = p.frequency_hz, p.damping_ratio, p.flow_lag_s
        label = f'f={f:g} Hz, zeta={100 * zeta:g} %'
        color = f'C{n % 10}'
        left.plot(t, analytic.initial_growth(t, f, zeta, dt) / dt, color=color, label=label)
        run = simulate_case(p, case.flight, case.after_exit_s)
        peaks = np.array(run.simulation.solver.peaks, dtype=float).reshape(-1, 2)
        right.plot(peaks[:, 0] - (run.t_in or 0.0), np.abs(peaks[:, 1]) / dt, '.-', ms=3,
                   lw=0.6, color=color, label=label)
        ratio = run.answers['peak_over_limit_cycle']
        if ratio is not None:
            ratios.append(f'{label}: {ratio:.3f} (Eq. 47: '
                          f'{1 - math.exp(-2 * math.pi * f * zeta * 4.0):.3f})')
    left.set_title('multiple scales, Eq. 47')
    right.set_title("exact simulation: peaks |z| at z' = 0")
    for ax in (left, right):
        ax.set_xlabel('time in the regime (s)')
        ax.set_xlim(0.0, 4.0)
        ax.grid(alpha=0.3)
    left.set_ylabel('r / dt')
    left.legend(fontsize=7)
    fig.suptitle('Fig. 10 (z_cr = 0, z_ic = 0): peak over the limit cycle at 4 s\n'
                 + '; '.join(ratios[-3:]), fontsize=9)
    fig.tight_layout()
    return fig
