"""Static tipping angle against the front-rear track difference: planar model vs the 3D tipping axis."""
from __future__ import annotations

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_track_difference(sweep: dict, path, title='') -> None:
    """`sweep`: track_difference_m and the tipping angles (deg) by curve name."""
    x = np.asarray(sweep['track_difference_m']) * 1e3
    fig, ax = plt.subplots(figsize=(8, 5.2))
    styles = {'planar, rear track': ('tab:blue', '--'), 'planar, front track': ('tab:cyan', '--'),
              '3D axis, rigid front axle': ('tab:red', '-'), '3D axis, pivoting front axle': ('tab:purple', '-')}
    for name, (color, ls) in styles.items():
        if name in sweep:
            ax.plot(x, sweep[name], color=color, ls=ls, lw=2, label=name)
    ax.axhline(38.0, color='grey', ls=':', lw=1.5, label='OECD Code 6 lateral stability limit (38 deg)')
    ax.set_xlabel('rear track - front track (mm), same mean track')
    ax.set_ylabel('static tipping angle (deg)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
