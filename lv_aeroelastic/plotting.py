# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""The picture an engineer checks first: response, envelopes and force, regime shaded."""

from __future__ import annotations

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt  # noqa: E402


def plot_run(output, path: str, title: str = '') -> str:
    """Write a PNG: z with the analytic and simulated envelopes (top), xi (bottom)."""
    t = output.time_s
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(11, 6.5),
                                      gridspec_kw={'height_ratios': [3, 1.3]})
    for axis in (top, bottom):
        for start, end in output.regime_intervals():
            axis.axvspan(start, end, color='tab:orange', alpha=0.12, lw=0)
        axis.grid(alpha=0.3)
    top.plot(t, output.displacement, lw=0.7, color='tab:blue', label='displacement z')
    top.plot(t, output.amplitude, lw=1.4, color='black', label='simulated amplitude (peaks)')
    top.plot(t, -output.amplitude, lw=1.4, color='black')
    top.plot(t, output.envelope, '--', lw=1.4, color='tab:red',
             label='multiple-scales envelope r(t), Eq. 25')
    top.plot(t, -output.envelope, '--', lw=1.4, color='tab:red')
    top.set_ylabel('z (normalized)')
    top.legend(loc='upper left', fontsize=8)
    top.set_title(title + ('  (shaded: flow-alternation regime)'
                           if output.regime_intervals() else ''))
    bottom.plot(t, output.force, lw=0.8, color='tab:green')
    bottom.set_ylabel('force xi')
    bottom.set_xlabel('time (s)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
