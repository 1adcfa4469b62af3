"""Figures of a diagnosis: recording against the base and the fitted model, residuals per phase."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rollover_monitor.plots.simulation import PHASE_COLOURS  # noqa: E402


def _phases(ax, phases, t_ref):
    for ph, (a, b) in phases.items():
        ax.axvspan(a - t_ref, b - t_ref, color=PHASE_COLOURS.get(ph, 'white'), alpha=0.5, lw=0)
        ax.text((a + b) / 2 - t_ref, 1.0, ph, transform=ax.get_xaxis_transform(), ha='center',
                va='bottom', fontsize=8)


def plot_diagnosis(problem, base, fitted, doc, out_dir) -> list:
    """Write comparison.png and residuals.png into out_dir; return their names."""
    ev = problem.ev
    t_ref = ev.t_release
    phases = ev.phase_windows(problem.t1)
    yb, _, _ = problem.predict(base.values)
    yf, _, _ = problem.predict(fitted.values)
    tb = problem.t_bins - t_ref
    named = {e['name'] for e in doc['effects']}
    names = ' + '.join(n if n in named else f'{n} (ambiguous)' for n in doc['selection']['chosen_model']) or 'none'
    fig, axes = plt.subplots(3, 1, figsize=(11, 10), gridspec_kw={'height_ratios': [3, 3, 2]})
    for ax, (a, b) in zip(axes[:2], ((tb[0], tb[-1]), ((ev.t_c or ev.t_peak_rate) - t_ref - 0.15,
                                                         problem.t1 - t_ref))):
        _phases(ax, phases, t_ref)
        ax.plot(tb, problem.data_bins, 'k.', ms=2.5, label='recording (gyro, binned)')
        ax.plot(tb, yb, color='#cc4125', lw=1.2, label='base model (inelastic)')
        ax.plot(tb, yf, color='#3c78d8', lw=1.2, ls='--', label=f'fitted: {names}')
        ax.fill_between(tb, yf - problem.sigma_bins, yf + problem.sigma_bins, color='#3c78d8', alpha=0.15, lw=0,
                        label='tolerance (noise + model floor)')
        ax.set_xlim(a, b)
        ax.set_ylabel('roll rate (rad/s)')
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc='upper left')
    axes[0].set_title(f'{doc["verdict"]}: E_ROPS {doc["rops_energy_J"]["base"]:.0f} J (base) -> '
                      f'{doc["rops_energy_J"]["fitted"]:.0f} J (fitted)', fontsize=10, pad=14)
    axes[1].set_xlabel('time from the release (s)')
    ax = axes[2]
    n_b = int(problem.keep.sum())
    ax.plot(tb, base.residuals[:n_b], color='#cc4125', lw=0.8, label='base')
    ax.plot(tb, fitted.residuals[:n_b], color='#3c78d8', lw=0.8, label='fitted')
    ax.axhline(3, color='grey', ls=':', lw=0.8)
    ax.axhline(-3, color='grey', ls=':', lw=0.8)
    ax.set_ylabel('residual / tolerance')
    ax.set_xlabel('time from the release (s)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.subplots_adjust(left=0.08, right=0.98, top=0.95, bottom=0.06, hspace=0.35)
    fig.savefig(out_dir / 'comparison.png', dpi=100)
    plt.close(fig)

    before = doc['residual']['per_phase_before']
    after = doc['residual']['per_phase_after']
    keys = [k for k in 'ABCDEF' if k in before]
    fig, ax = plt.subplots(figsize=(7, 4))
    x = np.arange(len(keys))
    ax.bar(x - 0.2, [before[k] for k in keys], 0.4, color='#cc4125', label='base model')
    ax.bar(x + 0.2, [after.get(k, 0) for k in keys], 0.4, color='#3c78d8', label=f'fitted: {names}')
    ax.axhline(1.0, color='grey', ls=':', lw=0.8)
    ax.set_xticks(x, keys)
    ax.set_yscale('log')
    ax.set_xlabel('phase')
    ax.set_ylabel('RMS residual / tolerance')
    ax.set_title('Residual per phase (1 = at the tolerance)', fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, axis='y')
    fig.subplots_adjust(left=0.12, right=0.97, top=0.9, bottom=0.13)
    fig.savefig(out_dir / 'residuals.png', dpi=100)
    plt.close(fig)
    return ['comparison.png', 'residuals.png']
