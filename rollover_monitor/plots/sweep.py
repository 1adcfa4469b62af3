"""Figures of a slope x tyre-elasticity sweep (thesis Fig. 6.1 and 6.5)."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_sweep(res, path, slope_limit_deg, ke_reference=None, title='') -> None:
    """Left: E_ROPS surface with the test-energy plane and the 1:1.5 slope plane (Fig. 6.5).
    Right: E_ROPS and maximum kinetic energy against slope for a few elasticities (Fig. 6.1)."""
    fig = plt.figure(figsize=(14, 6))
    ax = fig.add_subplot(1, 2, 1, projection='3d')
    S, K = np.meshgrid(res.slopes_deg, res.elasticities, indexing='ij')
    ax.plot_surface(S, K, res.e_rops, cmap='viridis', alpha=0.85, lw=0)
    ax.plot_surface(S, K, np.full_like(S, res.test_energy), color='grey', alpha=0.35)
    zmax = max(float(res.e_rops.max()), res.test_energy) * 1.05
    kk, zz = np.meshgrid(res.elasticities, np.linspace(0, zmax, 2))
    ax.plot_surface(np.full_like(kk, slope_limit_deg), kk, zz, color='grey', alpha=0.25)
    over = res.e_rops > res.test_energy
    if over.any():
        ax.scatter(S[over], K[over], res.e_rops[over], color='red', s=4, label='E_ROPS > test energy')
        ax.legend(loc='upper left', fontsize=8)
    ax.set_xlabel('slope (deg)')
    ax.set_ylabel('tyre elasticity ke')
    ax.set_zlabel('E_ROPS (J)')
    ax.set_title(f'E_ROPS; plane: test energy {res.test_energy:.0f} J; wall: 1:1.5 slope ({slope_limit_deg:.1f} deg)',
                 fontsize=9)
    ax2 = fig.add_subplot(1, 2, 2)
    picks = sorted(set([0, len(res.elasticities) // 2, len(res.elasticities) - 1]
                       + ([int(np.argmin(np.abs(res.elasticities - ke_reference)))] if ke_reference is not None else [])))
    for j in picks:
        ke = res.elasticities[j]
        line, = ax2.plot(res.slopes_deg, res.e_rops[:, j], label=f'E_ROPS, ke = {ke:.2f}')
        ax2.plot(res.slopes_deg, res.ke_max[:, j], ls='--', color=line.get_color(), label=f'max KE, ke = {ke:.2f}')
    ax2.axhline(res.test_energy, color='grey', lw=2, label='OECD Code 6 side energy')
    ax2.axvline(slope_limit_deg, color='grey', ls=':', lw=2, label='1:1.5 slope')
    ax2.set_xlabel('slope (deg)')
    ax2.set_ylabel('energy (J)')
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
