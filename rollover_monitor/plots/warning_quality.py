"""Lead time before the point of no return against false alarms per benign hour, one curve per method."""
from __future__ import annotations

import math

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402


def plot_curves(result, path, half='test') -> None:
    fig, ax = plt.subplots(figsize=(8, 5))
    for name, e in result['methods'].items():
        pts = sorted({(s['false_alarms_per_hour'], s['lead_pnr_median_s']) for _, s in e[f'curve_{half}']
                      if not math.isnan(s['lead_pnr_median_s'])})
        if not pts:
            continue
        # the best lead reachable at each false-alarm rate
        xs, ys, best = [], [], -math.inf
        for x, y in pts:
            best = max(best, y)
            xs.append(x)
            ys.append(best)
        line, = ax.step(xs, ys, where='post', label=name)
        if 'test' in e:
            t = e['test']
            ax.plot([t['false_alarms_per_hour']], [t['lead_pnr_median_s']], 'o', color=line.get_color())
    ax.axvline(result['max_false_alarms_per_hour'], color='grey', ls=':', lw=1)
    ax.axhline(0.0, color='k', lw=0.6)
    ax.set_xscale('symlog', linthresh=1.0)
    ax.set_xlim(left=0.0)
    ax.set_xlabel('false alarms per benign hour')
    ax.set_ylabel('median lead before the point of no return (s)')
    ax.set_title(f'{half} half: best median lead at each false-alarm rate (dots: operating points)', fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
