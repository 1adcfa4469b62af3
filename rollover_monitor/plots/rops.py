"""Force-deflection plot of a ROPS (or beam) test: the record, the elastic fit and the energy area."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_force_deflection(deflection, force, analysis, path, title='') -> None:
    """Force against deflection (mm, kN): loading branch with its strain energy shaded, unloading
    branch, the elastic fit F = k_F delta over the elastic range and the residual deflection."""
    d = np.asarray(deflection, float) - float(deflection[0])
    f = np.asarray(force, float)
    imax = int(np.argmax(d))
    fig, ax = plt.subplots(figsize=(8, 5.5))
    ax.fill_between(d[:imax + 1] * 1e3, f[:imax + 1] / 1e3, color='tab:orange', alpha=0.25,
                    label=f'strain energy U = {analysis.loading_energy:.1f} J (eq. 3.2)')
    ax.plot(d[:imax + 1] * 1e3, f[:imax + 1] / 1e3, color='tab:blue', lw=1.5, label='loading')
    if analysis.unloaded:
        ax.plot(d[imax:] * 1e3, f[imax:] / 1e3, color='tab:green', lw=1.5,
                label=f'unloading: {analysis.elastic_energy:.1f} J given back')
    lim = analysis.elastic_limit
    x = np.linspace(0.0, min(lim * 1.15, analysis.max_deflection), 50)
    ax.plot(x * 1e3, analysis.k_force * x / 1e3, 'k--', lw=1.2,
            label=f'elastic fit k_F = {analysis.k_force / 1e3:.2f} N/mm (to {lim * 1e3:.1f} mm)')
    if analysis.residual_deflection is not None:
        how = 'measured' if analysis.residual_measured else 'extrapolated'
        ax.plot([analysis.residual_deflection * 1e3], [0.0], 'rv', ms=9,
                label=f'residual deflection {analysis.residual_deflection * 1e3:.1f} mm ({how})')
    ax.set_xlabel('deflection (mm)')
    ax.set_ylabel('force (kN)')
    ax.set_xlim(left=0)
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    ax.set_title(title or 'force-deflection', fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
