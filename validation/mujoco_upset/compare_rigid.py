"""How far the engine is from the project's rigid model, on the null and the thesis case.

    .venv/bin/python validation/mujoco_upset/compare_rigid.py

Runs the null case in MuJoCo and `simulate(RolloverModel.preset(tractor, 'inelastic'), ...)`
from the same release state (MuJoCo's roll angle and roll rate at the release) and writes
`null_vs_rigid.png` (roll rate and kinetic energy against time from the release) and
`null_vs_rigid.json` (impact times, roll-rate jumps, energies); the same for the thesis case
against the rigid mixed model calibrated to 890 J / 1095 J (`thesis_vs_rigid.*`). Prints the
tables of the README.
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

import generate  # noqa: E402
from cases import by_name  # noqa: E402
from engine import energy_labels, simulate_upset  # noqa: E402

HERE = Path(__file__).resolve().parent
AFTER_S = 0.005      # roll rates "after" an impact are read this long after its start


def mujoco_figures(run, labels, physics):
    """Impact times (from the release), roll rate before/after C and E, energies."""
    s = physics.s
    omega = -s * run.gyro[:, 0]             # planar roll rate, positive rolling downhill
    after = run.t >= run.release_time
    i_c = int(np.argmax(after & (run.in_contact['P2'] | run.in_contact['SW'])))
    i_e = int(np.argmax(after & run.in_contact['P3']))
    k = int(round(AFTER_S / (run.t[1] - run.t[0])))
    j_c, j_e = i_c + k, i_e + k
    return {
        't_C_s': float(run.t[i_c] - run.release_time), 't_E_s': float(run.t[i_e] - run.release_time),
        'omega_before_C': float(omega[i_c - 1]), 'omega_after_C': float(omega[j_c]),
        'omega_before_E': float(omega[i_e - 1]), 'omega_after_E': float(omega[j_e]),
        'ke_before_C_J': labels['ke_before_wheel_impact_J'], 'tyre_loss_J': labels['tyre_loss_J'],
        'ke_before_E_J': labels['ke_before_rops_impact_J'], 'e_rops_J': labels['e_rops_J'],
        'rops_sliding_J': labels['rops_sliding_J'],
    }


def rigid_figures(traj):
    c, e = traj.events[0], traj.events[1]
    i_c = int(np.argmax(traj.phase == 'C'))
    i_e = int(np.argmax(traj.phase == 'E'))

    def after(i, t):   # roll rate AFTER_S after the impact row i (same phase, no other impact)
        return float(np.interp(t + AFTER_S, traj.t[i:i + 40], traj.omega[i:i + 40]))
    return {
        't_C_s': c['t'], 't_E_s': e['t'],
        'omega_before_C': float(traj.omega[i_c - 1]), 'omega_after_C': after(i_c, c['t']),
        'omega_before_E': float(traj.omega[i_e - 1]), 'omega_after_E': after(i_e, e['t']),
        'ke_before_C_J': c['ke_before'], 'tyre_loss_J': c['losses']['tyres'],
        'ke_before_E_J': e['ke_before'], 'e_rops_J': traj.e_rops,
        'rops_sliding_J': float(traj.losses['sliding'][-1]),
    }


def compare(tractor, case_name, model, label, stem):
    """Run `case_name` in MuJoCo and `model` from its release state; write <stem>.png/.json."""
    from rollover_monitor.physics.simulate import simulate

    p = by_name(case_name).physics
    run = simulate_upset(tractor, p, generate.imu_site(tractor, p), hold_s=generate.HOLD_S,
                         after_rops_s=generate.AFTER_ROPS_S)
    labels = energy_labels(run)
    i_r = int(np.argmax(run.t >= run.release_time))
    phi0, omega0 = float(run.phi[i_r]), float(-p.s * run.gyro[i_r, 0])
    traj = simulate(model, math.radians(p.slope_deg), phi0=phi0, omega0=max(omega0, 0.0), dt=0.0005)
    mj, rg = mujoco_figures(run, labels, p), rigid_figures(traj)
    rows = {k: {'mujoco': round(mj[k], 4), 'rigid': round(rg[k], 4), 'difference': round(mj[k] - rg[k], 4),
                'relative': round((mj[k] - rg[k]) / rg[k], 4) if rg[k] else None} for k in mj}
    out = {'case': case_name, 'rigid_model': label, 'release_roll_deg': round(math.degrees(phi0), 4),
           'release_roll_rate_rad_s': round(omega0, 6), 'figures': rows, 'rigid_outcome': traj.outcome}
    (HERE / f'{stem}.json').write_text(json.dumps(out, indent=2) + '\n')

    fig, ax = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    t_mj = run.t - run.release_time
    sel = (t_mj > -0.2) & (t_mj < 2.6)
    ax[0].plot(t_mj[sel], -p.s * run.gyro[sel, 0], label=f'MuJoCo {case_name} case (noise-free, 4 kHz)')
    ax[0].plot(traj.t, traj.omega, '--', label=label)
    ax[0].set_ylabel('roll rate towards downhill (rad/s)')
    ax[0].legend()
    ax[0].set_title(f'{case_name} case vs {label}, same release state '
                    f'({math.degrees(phi0):.2f} deg, {omega0:.3f} rad/s)', fontsize=10)
    ax[1].plot(t_mj[sel], run.kinetic[sel], label='MuJoCo kinetic energy')
    ax[1].plot(traj.t, traj.ke, '--', label='rigid kinetic energy')
    ax[1].set_ylabel('kinetic energy (J)')
    ax[1].set_xlabel('time from release (s)')
    ax[1].legend()
    for a in ax:
        a.grid(alpha=0.3)
        a.set_xlim(1.4, 2.6)
    fig.tight_layout()
    fig.savefig(HERE / f'{stem}.png', dpi=90)
    plt.close(fig)

    print(f'{case_name} vs {label}: release roll {math.degrees(phi0):.3f} deg, roll rate {omega0:.4f} rad/s')
    print('| quantity | MuJoCo | rigid | difference |')
    print('|---|---|---|---|')
    for k, r in rows.items():
        rel = f' ({100 * r["relative"]:+.1f} %)' if r['relative'] is not None else ''
        print(f'| {k} | {r["mujoco"]:.4g} | {r["rigid"]:.4g} | {r["difference"]:+.4g}{rel} |')
    print()


def main() -> int:
    sys.path.insert(0, str(generate.ROOT))
    from rollover_monitor.physics.calibrate import calibrate
    from rollover_monitor.physics.impacts import ElasticTyreImpact, SlidingRopsImpact
    from rollover_monitor.physics.model import RolloverModel

    tractor = generate.load_tractor()
    compare(tractor, 'null', RolloverModel.preset(tractor, 'inelastic'), 'rigid inelastic model',
            'null_vs_rigid')
    mixed = RolloverModel.preset(tractor, 'mixed')
    cal = calibrate(mixed, math.radians(12.0), 890.0, 1095.0)
    fitted = mixed.with_laws(ElasticTyreImpact(ke=cal.tyre_elasticity),
                             SlidingRopsImpact(mu=cal.rops_friction,
                                               ground_absorption=tractor.impact.ground_absorption))
    compare(tractor, 'thesis', fitted,
            f'rigid model calibrated to 890/1095 J (ke {cal.tyre_elasticity:.3f}, mu {cal.rops_friction:.3f})',
            'thesis_vs_rigid')
    return 0


if __name__ == '__main__':
    sys.exit(main())
