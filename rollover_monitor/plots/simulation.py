"""Figure of one simulated rollover: roll angle, roll rate and the energy ledger by phase."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

PHASE_COLOURS = {'A': '#dddddd', 'B': '#cfe2f3', 'C': '#f4cccc', 'D': '#d9ead3', 'E': '#f4cccc', 'F': '#fff2cc'}


def _shade_phases(ax, traj):
    ph = traj.phase
    start = 0
    for i in range(1, len(ph) + 1):
        if i == len(ph) or ph[i] != ph[start]:
            t0, t1 = traj.t[start], traj.t[min(i, len(ph) - 1)]
            if t1 > t0:
                ax.axvspan(t0, t1, color=PHASE_COLOURS.get(ph[start], 'white'), alpha=0.6, lw=0)
                ax.text((t0 + t1) / 2, 1.0, ph[start], transform=ax.get_xaxis_transform(),
                        ha='center', va='bottom', fontsize=8)
            start = i
    for ev in traj.events:
        ax.axvline(ev['t'], color='#cc0000', lw=0.8, ls='--')


def plot_simulation(traj, path, title='') -> None:
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    axes[0].plot(traj.t, np.degrees(traj.phi), 'k')
    axes[0].set_ylabel('roll angle (deg)')
    axes[1].plot(traj.t, traj.omega, 'b')
    axes[1].set_ylabel('roll rate (rad/s)')
    ax = axes[2]
    ax.plot(traj.t, traj.ke, label='kinetic')
    ax.plot(traj.t, traj.pe, label='potential (from start)')
    for name, series in traj.losses.items():
        if np.any(series):
            ax.plot(traj.t, series, label=f'loss: {name}')
    ax.set_ylabel('energy (J)')
    ax.set_xlabel('time (s)')
    ax.legend(fontsize=8, loc='best')
    for a in axes:
        _shade_phases(a, traj)
        a.grid(alpha=0.3)
    fig.suptitle(title or f'Lateral rollover on {np.degrees(traj.slope):.1f} deg: {traj.outcome}, '
                 f'E_ROPS = {traj.e_rops:.0f} J')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
