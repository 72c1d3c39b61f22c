# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``sweep.png``: histograms of a sweep's answers and the peak against the paper's f zeta t.

A vehicle sweep adds the histograms of each sensor's peak bending rate and each load station's
peak bending moment and shear with their p99.87, and for
every sweep each dispersed value is drawn against the peak (the first sensor's peak rate for a
vehicle, ``peak_in_regime`` otherwise) with the tail cases marked and the rank correlation, so
the analyst sees which dispersion drives the tail: a drawn value as a scatter, a grid's values
as a strip (its cases spread across each value's column). The title names the spec, the cases
and the seed; every axis has its unit. ``amplitude_at_exit``, within a few per cent of
``peak_in_regime`` in every case but those still growing at exit, is not drawn a second time.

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
HISTOGRAMS = ('peak_in_regime', 'peak_after_exit', 'peak_over_limit_cycle', 'time_in_regime_s',
              'envelope_at_exit')
#: z is normalized by its static value (storage/topics.py) in every sweep
Z_UNIT = 'z / z_static'
UNITS = {'time_in_regime_s': 's', 'peak_in_regime': Z_UNIT, 'amplitude_at_exit': Z_UNIT,
         'peak_after_exit': Z_UNIT, 'limit_cycle': Z_UNIT, 'envelope_at_exit': Z_UNIT,
         'peak_over_limit_cycle': '-'}
#: units of names by their ending (vehicle paths, sensor rates, loads)
SUFFIX_UNITS = (('_rate_rad_s', 'rad/s'), ('_bending_moment_nm', 'N m'), ('_shear_n', 'N'),
                ('_hz', 'Hz'), ('_s', 's'), ('_m', 'm'), ('_deg', 'deg'), ('_rad', 'rad'),
                ('_kg', 'kg'), ('_kg_m2', 'kg m^2'), ('_n', 'N'), ('_g', 'g'), ('_mps', 'm/s'))
#: half the width of a strip's column of cases (grid values are 1 apart)
STRIP_HALF_WIDTH = 0.3
FIG10_MAX_CASES = 64
DPI = 110
# points a scatter panel draws at most: past it every k-th case (a million markers draw as
# the same cloud as twenty thousand, in fifty times the time); the p99.87 tail is always whole
MAX_POINTS = 20000


def _column(table, name: str, ok: np.ndarray) -> np.ndarray:
    return numbers(table, name)[ok]


def _per_case(table, spec, name: str, ok: np.ndarray) -> np.ndarray:
    """
    Return a parameter of every ok case: its dispersed column, else the base value.

    For a vehicle the analytic answers are the dominant mode's (docs/model.md section 7), so its
    ``frequency_hz`` and ``damping_ratio`` are that mode's dispersed values where dispersed.
    """
    for column in (name, *_dominant_paths(spec, name)):
        if column in table.column_names:
            return _column(table, column, ok)
    return np.full(int(ok.sum()), float(getattr(spec.params, name)))


def _dominant_paths(spec, name: str) -> tuple[str, ...]:
    """Dispersion names of the base vehicle's dominant mode's ``name``, by name and index."""
    if spec.vehicle_data is None or name not in ('frequency_hz', 'damping_ratio'):
        return ()
    from ..core.vehicle import vehicle_from_mapping
    vehicle = vehicle_from_mapping(spec.vehicle_data, 'vehicle')
    i = vehicle.dominant_mode
    return (f'modes.{vehicle.modes[i].name}.{name}', f'modes.{i}.{name}')


def unit_of(name: str) -> str:
    """Return the unit of an answer or dispersed value (``-``: dimensionless)."""
    from ..core.case import FLIGHT_KEYS
    from ..core.params import SPEC_BY_NAME
    if name in UNITS:
        return UNITS[name]
    if name in SPEC_BY_NAME:
        return SPEC_BY_NAME[name].unit or '-'
    if name.startswith('flight.') and name[len('flight.'):] in FLIGHT_KEYS:
        return FLIGHT_KEYS[name[len('flight.'):]][3] or '-'
    if name.startswith('schedule.') and name != 'schedule.update_rate_hz':
        return '-'   # a schedule column's dispersion is its scale factor
    for suffix, unit in sorted(SUFFIX_UNITS, key=lambda x: -len(x[0])):
        if name.endswith(suffix):
            return unit
    return '-'


def label(name: str) -> str:
    """``name (unit)``: an axis label."""
    return f'{name} ({unit_of(name)})'


def title(spec, table, ok: np.ndarray) -> str:
    """Return the picture's title: the spec, the cases done, ok and failed, the seed."""
    done, good = table.num_rows, int(ok.sum())
    return (f'{spec.source or "sweep"}: {done} of {spec.cases} cases (ok {good}, failed '
            f'{done - good}), seed {spec.seed}')


def sweep_figure(spec, table):
    """Return the Figure of ``sweep.png`` (on matplotlib's Agg canvas, without pyplot)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    class _Figures:
        @staticmethod
        def subplots(*args, figsize=None, **kwargs):
            fig = Figure(figsize=figsize, dpi=DPI)
            FigureCanvasAgg(fig)
            return fig, fig.subplots(*args, **kwargs)
    ok = np.array([s == 'ok' for s in table.column('status').to_pylist()], dtype=bool)
    if spec.plot == 'fig10':
        return _fig10(_Figures, table, spec, ok)
    return _histograms(_Figures, table, spec, ok)


def plot_sweep(folder: str | Path, spec, table) -> Path:
    """
    Write ``sweep.png`` into ``folder`` (matplotlib's Agg canvas) and return its path.

    The figure is drawn once, on a Figure of its own (pyplot, its backend machinery and a
    second layout pass are not needed: the histogram grid has fixed margins), its panels
    split between this process and a forked one (:func:`_draw`), and the PNG is compressed
    at zlib level 1 (the same picture, a slightly larger file written in a third of the time).
    """
    import matplotlib.image
    path = Path(folder) / PNG
    fig = sweep_figure(spec, table)
    matplotlib.image.imsave(path, _draw(fig), format='png', dpi=DPI,
                            pil_kwargs={'compress_level': 1})
    return path


def _draw(fig) -> np.ndarray:
    """
    Return the figure's RGBA pixels, the second half of its panels drawn by a forked child.

    Drawing (ticks, text) is most of the picture's cost and each panel is independent:
    each process draws its half of the panels on the same white figure and the pixels are
    combined by their minimum, which is each pixel of the panel drawn there (the other
    process leaves it white; the title, drawn by both, is the same in both). Without fork (or
    if the child fails) one process draws all.
    """
    import os
    axes = fig.axes
    if not hasattr(os, 'fork') or len(axes) < 4 or fig.texts:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())
    child_axes = axes[len(axes) // 2:]
    visible = [ax.get_visible() for ax in axes]
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: draw the second half, send its pixels, leave at once
        try:
            for ax, shown in zip(axes, visible):
                ax.set_visible(shown and ax in child_axes)
            fig.canvas.draw()
            with os.fdopen(write, 'wb') as out:
                out.write(memoryview(fig.canvas.buffer_rgba()).cast('B'))
        finally:
            os._exit(0)
    os.close(write)
    try:
        for ax in child_axes:
            ax.set_visible(False)
        fig.canvas.draw()
        mine = np.asarray(fig.canvas.buffer_rgba())
        with os.fdopen(read, 'rb') as source:
            other = source.read()
    finally:
        os.waitpid(pid, 0)
        for ax, shown in zip(axes, visible):
            ax.set_visible(shown)
    if len(other) != mine.nbytes:
        fig.canvas.draw()
        return np.asarray(fig.canvas.buffer_rgba())
    return np.minimum(mine, np.frombuffer(other, dtype=np.uint8).reshape(mine.shape))


def _sensor_peaks(table) -> list[str]:
    return [n for n in table.column_names if n.startswith('peak_') and n.endswith('_rate_rad_s')]


def _load_peaks(table) -> list[tuple[str, str]]:
    """(answer, unit) of each station's peak bending moment and shear."""
    return [(n, ' N m' if n.endswith('_bending_moment_nm') else ' N')
            for n in table.column_names if n.startswith('peak_')
            and n.endswith(('_bending_moment_nm', '_shear_n'))]


def _numeric_dispersions(table, spec) -> list[str]:
    return [d.name for d in spec.dispersions
            if d.name in table.column_names and d.column_kind in ('float', 'int')]


def _hist(ax, values, name: str) -> None:
    values = values[np.isfinite(values)]
    unit = unit_of(name)
    if values.size:
        # one filled outline, not a bar patch per bin: the same picture, a fraction of the draw
        ax.hist(values, bins=min(60, max(5, int(math.sqrt(values.size)))), color='C0',
                histtype='stepfilled')
        p = np.percentile(values, 99.87)
        ax.axvline(p, color='C3', lw=1,
                   label=f'p99.87 = {p:.4g}' + ('' if unit == '-' else f' {unit}'))
        ax.legend(loc='upper right', fontsize=8)
    ax.set_title(name, fontsize=10)
    ax.set_xlabel(label(name), fontsize=9)
    ax.set_ylabel('cases (count)', fontsize=9)


def _ranks(x: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind='stable')
    ranks = np.empty(x.size)
    ranks[order] = np.arange(x.size)
    return ranks


def spearman(x: np.ndarray, y: np.ndarray) -> float:
    """Rank correlation of x and y (ties broken by order): which dispersion drives the peak."""
    good = np.isfinite(x) & np.isfinite(y)
    if good.sum() < 3 or np.ptp(x[good]) == 0 or np.ptp(y[good]) == 0:
        return math.nan
    return float(np.corrcoef(_ranks(x[good]), _ranks(y[good]))[0, 1])


def _thinned(x: np.ndarray, y: np.ndarray):
    """Return every k-th of the points (x, y), at most MAX_POINTS, and the label saying so."""
    k = max(1, -(-x.size // MAX_POINTS))   # none left (every case in the tail): no points
    return x[::k], y[::k], (f'every {k}th of {x.size} cases' if k > 1 else None)


def strip_positions(x: np.ndarray, values) -> np.ndarray:
    """
    Return the x of a grid's cases in a strip: value j's cases spread over j +- STRIP_HALF_WIDTH.

    The spread is each case's rank among those of its value (the same picture every time), so
    cases of one value do not hide one another as they do in a scatter over the values.
    """
    out = np.full(x.size, np.nan)
    for j, value in enumerate(values):
        mine = np.flatnonzero(x == value)
        if mine.size:
            spread = np.linspace(-STRIP_HALF_WIDTH, STRIP_HALF_WIDTH, mine.size) \
                if mine.size > 1 else np.zeros(1)
            out[mine] = j + spread
    return out


def _drivers(axes, table, spec, ok, peak_name: str) -> None:
    """Each dispersed value against the peak; the cases at or above its p99.87 in red."""
    peak = _column(table, peak_name, ok)
    finite = peak[np.isfinite(peak)]
    tail = peak >= np.percentile(finite, 99.87) if finite.size else np.zeros(peak.size, bool)
    grids = {d.name: d for d in spec.dispersions if not d.random}
    for ax, name in zip(axes, _numeric_dispersions(table, spec)):
        x = _column(table, name, ok)
        where = x
        if name in grids:   # a strip: one column per grid value, its cases side by side
            values = [float(v) for v in grids[name].args]
            where = strip_positions(x, values)
            ax.set_xticks(range(len(values)), [f'{v:g}' for v in values])
            ax.set_xlim(-0.5, len(values) - 0.5)
        # markers of one Line2D (Agg stamps one marker), not a scatter's path per point
        xs, ys, thinned = _thinned(where[~tail], peak[~tail])
        ax.plot(xs, ys, '.', ms=2, alpha=0.4, color='C0', label=thinned)
        ax.plot(where[tail], peak[tail], '.', ms=4, color='C3', label='p99.87 tail')
        ax.set_xlabel(label(name) + (' (grid)' if name in grids else ''), fontsize=9)
        ax.set_ylabel(label(peak_name), fontsize=9)
        ax.set_title(f'rank correlation {spearman(x, peak):+.2f}', fontsize=9)
        ax.legend(loc='upper right', fontsize=7)


def _histograms(plt, table, spec, ok):
    sensors = _sensor_peaks(table)
    loads = _load_peaks(table)
    drivers = _numeric_dispersions(table, spec)
    panels = len(HISTOGRAMS) + 1 + len(sensors) + len(loads) + len(drivers)
    rows = -(-panels // 4)
    fig, axes = plt.subplots(rows, 4, figsize=(16, 3.75 * rows), squeeze=False)
    # a fixed grid's margins: tight_layout would lay out every tick label twice to find them
    fig.subplots_adjust(left=0.05, right=0.985, bottom=0.55 / (3.75 * rows),
                        top=1.0 - 0.75 / (3.75 * rows), wspace=0.28, hspace=0.65 / rows * 2)
    fig.suptitle(title(spec, table, ok), fontsize=12)
    flat = list(axes.ravel())
    for ax, name in zip(flat, HISTOGRAMS):
        _hist(ax, _column(table, name, ok), name)
    ax = flat[len(HISTOGRAMS)]
    f = _per_case(table, spec, 'frequency_hz', ok)
    zeta = _per_case(table, spec, 'damping_ratio', ok)
    t = _column(table, 'time_in_regime_s', ok)
    ratio = _column(table, 'peak_over_limit_cycle', ok)
    x = f * zeta * t
    good = np.isfinite(x) & np.isfinite(ratio)
    xs, ys, thinned = _thinned(x[good], ratio[good])
    ax.plot(xs, ys, '.', ms=2, alpha=0.4,
            label='exact simulation' + (f' ({thinned})' if thinned else ''))
    if good.any():
        grid = np.linspace(0.0, max(float(x[good].max()), 1e-3), 200)
        ax.plot(grid, 1.0 - np.exp(-2.0 * math.pi * grid), 'k-', lw=1.2,
                label='Eq. 47 (z_cr = 0, from rest): 1 - exp(-2 pi f zeta t)')
    ax.set_xlabel('f zeta t_regime (-)' + (' (dominant mode)' if sensors else ''))
    ax.set_ylabel(label('peak_over_limit_cycle'))
    ax.legend(loc='upper left', fontsize=8)
    rest = flat[len(HISTOGRAMS) + 1:]
    for ax, name in zip(rest, sensors):
        _hist(ax, _column(table, name, ok), name)
    for ax, (name, _) in zip(rest[len(sensors):], loads):
        _hist(ax, _column(table, name, ok), name)
    shown = len(sensors) + len(loads)
    peak_name = sensors[0] if sensors else 'peak_in_regime'
    _drivers(rest[shown:], table, spec, ok, peak_name)
    for ax in rest[shown + len(drivers):]:
        ax.axis('off')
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
    left.set_ylabel('r / dt (1/s)')
    left.legend(loc='upper left', fontsize=7)
    fig.suptitle(title(spec, table, ok) + '\n'
                 'Fig. 10 (z_cr = 0, z_ic = 0): peak over the limit cycle at 4 s\n'
                 + '; '.join(ratios[-3:]), fontsize=9)
    fig.tight_layout()
    return fig


def rerun_title(folder, case: int, values: dict, per_line: int = 3) -> str:
    """Title of a rerun case's picture: the sweep, the case and its dispersed values."""
    items = [f'{name} = {value:.4g}' if isinstance(value, float) else f'{name} = {value}'
             for name, value in values.items()]
    lines = [', '.join(items[i:i + per_line]) for i in range(0, len(items), per_line)]
    return '\n'.join([f'sweep {Path(folder).name}, case {case}'] + lines)


def plot_rerun(path, run, folder, case: int, values: dict, vehicle=None, params=None) -> str:
    """
    Draw a rerun case (:func:`~lv_aeroelastic.core.case.simulate_case`) to ``path``.

    The run's picture (:func:`lv_aeroelastic.plotting.run_figure`: the limit cycle with
    ``params``, the flight's Mach) titled by :func:`rerun_title`.
    """
    from ..plotting import plot_run
    flight = run.flight
    inputs = ({'mach': (np.asarray(flight.time_s), np.asarray(flight.mach))}
              if flight is not None and len(flight.time_s) else None)
    return plot_run(run.output, str(path), title=rerun_title(folder, case, values),
                    vehicle=vehicle, params=params, inputs=inputs)
