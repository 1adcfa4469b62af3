"""One picture of the whole set: roll rate of every recording, impacts marked from the truth files.

    .venv/bin/python validation/mujoco_upset/plot_cases.py     # -> validation/mujoco_upset/cases.png
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from cases import cases  # noqa: E402

SET = HERE.parent.parent / 'bags' / 'concealed'


def main() -> int:
    names = [c.name for c in cases()]
    fig, axes = plt.subplots(len(names), 1, figsize=(9, 1.6 * len(names)), sharex=True)
    for ax, name in zip(axes, names):
        tr = json.loads((SET / f'{name}.truth.json').read_text())
        d = np.loadtxt(SET / f'{name}.csv', delimiter=',', skiprows=1)
        t = d[:, 0] - tr['release_time_s']
        sign = -1 if tr['roll_side'] == 'left' else 1
        ax.plot(t, sign * d[:, 1], lw=0.8)
        for key, colour in (('t_wheel_impact_s', 'C1'), ('t_rops_impact_s', 'C3')):
            ax.axvline(tr[key] - tr['release_time_s'], color=colour, lw=0.6, ls='--')
        ax.set_ylabel('rad/s', fontsize=7)
        ax.set_title(f'{name}: {", ".join(tr["effects"]) or "no effect"} ({tr["rate_hz"]} Hz, rolls {tr["roll_side"]}; '
                     f'tyres {tr["tyre_loss_J"]:.0f} J, ROPS {tr["e_rops_J"]:.0f} J)', fontsize=8, loc='left')
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel('time from release (s); gyro_x signed so that rolling downhill is positive; '
                        'dashed: wheel-face and ROPS impacts', fontsize=8)
    axes[-1].set_xlim(-0.5, 4.5)
    fig.tight_layout()
    fig.savefig(HERE / 'cases.png', dpi=80)
    return 0


if __name__ == '__main__':
    sys.exit(main())
