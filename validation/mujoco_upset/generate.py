"""Write the concealed upset set: one IMU CSV and one truth file per case.

    .venv/bin/python validation/mujoco_upset/generate.py            # every case -> bags/concealed/
    .venv/bin/python validation/mujoco_upset/generate.py --case null --out /tmp/x

Deterministic: the engine is deterministic and the noise comes from a seeded generator, so a
rerun writes the same files byte for byte. The truth files sit beside the CSVs and are never
an input of the diagnosis.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import mujoco
import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(HERE))

from cases import SEED, cases  # noqa: E402
from engine import energy_labels, simulate_upset  # noqa: E402
from imu import ACC_FULL_SCALE, GYRO_FULL_SCALE, ImuSpec, sample  # noqa: E402
from upset_model import TIMESTEP, body_point, hold_angle, tip_angle  # noqa: E402

TRACTOR = 'config/thesis_tractor.yaml'
HEADER = 't,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z'
HOLD_S = 2.5          # s held still before the release
SETTLE_S = 0.5        # s at the start of the hold left out of the recording (contacts settling)
AFTER_ROPS_S = 2.5    # s recorded after the first ROPS contact (every case is at rest by then)
# IMU on the rear axle centre line: cm_to_rear_axle behind the cm, at the axle height.
IMU_REAR_AXLE = (-0.538, 0.430)          # (x forward from the cm, height above ground), m


def load_tractor():
    sys.path.insert(0, str(ROOT))
    from rollover_monitor.tractor import load_tractor as load
    return load(ROOT / TRACTOR)


def imu_site(tractor, physics):
    """Body-frame IMU position (origin P1) on the rear axle centre line."""
    x = -tractor.cm_to_rear_axle
    centre = body_point(physics, (tractor.cm[0], IMU_REAR_AXLE[1]))
    return (x, centre[1], centre[2])


def outcome(run, labels, physics, tractor) -> str:
    """The rigid model's wording: after the ROPS impact, did the cm pass over the ROPS point?"""
    if labels['t_rops_impact_s'] is None:
        return 'stopped on the wheel face' if labels['t_wheel_impact_s'] is not None else 'no tip'
    d = np.asarray(physics.cm, float) - tractor.rops_impact
    rolled_over = bool(np.any(run.phi > math.atan2(d[0], d[1])))
    return 'continuous rolling' if rolled_over else 'non-continuous rolling'


def rests_on(run) -> str:
    """Which contacts carry the tractor at the end of the recording."""
    loaded = [c for c in ('P1', 'P2', 'SW', 'P3') if run.in_contact[c][-400:].any()]
    names = {'P1': 'lower wheel edge', 'P2': 'upper wheel edge', 'SW': 'tyre sidewall', 'P3': 'ROPS'}
    return ' + '.join(names[c] for c in loaded)


def run_case(case, tractor, index: int):
    """Simulate one case; return (csv text, truth dict)."""
    site = imu_site(tractor, case.physics)
    run = simulate_upset(tractor, case.physics, site, hold_s=HOLD_S, after_rops_s=AFTER_ROPS_S)
    labels = energy_labels(run)
    seed = SEED + index
    rng = np.random.default_rng(seed)
    spec = ImuSpec(rate_hz=case.rate_hz, gyro_bias=case.gyro_bias)
    ts, g, a = sample(run.t, run.gyro, run.acc, spec, rng)
    keep = ts > SETTLE_S + 1e-9
    ts, g, a = ts[keep] + case.time_offset, g[keep], a[keep]
    clipped = {'gyro': int(np.sum(np.abs(g) >= GYRO_FULL_SCALE)), 'acc': int(np.sum(np.abs(a) >= ACC_FULL_SCALE))}
    lines = [HEADER]
    for i in range(len(ts)):
        lines.append(f'{ts[i]:.6f},{g[i, 0]:.6f},{g[i, 1]:.6f},{g[i, 2]:.6f},'
                     f'{a[i, 0]:.4f},{a[i, 1]:.4f},{a[i, 2]:.4f}')
    p = case.physics
    cm_rel = (site[0], site[1] - body_point(p, p.cm)[1], site[2] - body_point(p, p.cm)[2])
    off = case.time_offset

    def shifted(x):
        return None if x is None else round(x + off, 6)

    truth = {
        'case': case.name,
        'effects': list(case.effects),
        'slope_deg_nominal': 12.0,
        'slope_deg_true': p.slope_deg,
        'tractor': TRACTOR,
        'release_time_s': round(run.release_time + off, 6),
        'rate_hz': case.rate_hz,
        'roll_side': p.side,
        'imu_site': [round(v, 6) for v in cm_rel],
        'imu_site_frame': 'm, REP-103 body axes (x forward, y left, z up) from the centre of mass; '
                          'rear axle centre line, axle height',
        'params': case.params,
        'e_rops_J': _r(labels['e_rops_J']),
        'tyre_loss_J': _r(labels['tyre_loss_J']),
        'ke_before_wheel_impact_J': _r(labels['ke_before_wheel_impact_J']),
        'outcome': outcome(run, labels, p, tractor),
        'rests_on': rests_on(run),
        'mujoco_version': mujoco.__version__,
        'seed': seed,
        'note': case.note,
        'release_roll_rate_rad_s': p.release_roll_rate,
        'held_roll_deg': round(math.degrees(hold_angle(p)), 6),
        'static_tip_roll_deg': round(math.degrees(tip_angle(p.cm)), 6),
        'cm_true': list(p.cm),
        't_wheel_impact_s': shifted(labels['t_wheel_impact_s']),
        't_rops_impact_s': shifted(labels['t_rops_impact_s']),
        'ke_before_rops_impact_J': _r(labels.get('ke_before_rops_impact_J')),
        'ke_after_rops_impact_J': _r(labels.get('ke_after_rops_impact_J')),
        'rops_impact_duration_s': _r(labels.get('rops_impact_duration_s'), 5),
        'e_rops_normal_J': _r(labels.get('e_rops_normal_J')),
        'e_rops_peak_J': _r(labels.get('e_rops_peak_J')),
        'rops_sliding_J': _r(labels.get('rops_sliding_J')),
        'rops_after_impact_J': _r(labels.get('rops_after_impact_J')),
        'ground_J': _r(labels.get('soil_J')),
        'soil_max_sink_m': _r(labels.get('soil_max_sink_m'), 5),
        'ledger_J': {k: _r(v) for k, v in labels['ledger_J'].items()},
        'ledger_residual_J': _r(labels['ledger_residual_J']),
        'final_roll_deg': round(math.degrees(float(run.phi[-1])), 3),
        'cm_travel_downhill_m': _r(labels['cm_travel_downhill_m'], 4),
        'imu': {'gyro_noise_rad_s': spec.gyro_noise, 'acc_noise_m_s2': spec.acc_noise,
                'gyro_bias_rad_s': list(spec.gyro_bias), 'acc_bias_m_s2': list(spec.acc_bias),
                'gyro_full_scale_rad_s': round(GYRO_FULL_SCALE, 6),
                'acc_full_scale_m_s2': round(ACC_FULL_SCALE, 6),
                'clipped_samples': clipped, 'simulation_timestep_s': TIMESTEP},
        'time_offset_s': off,
    }
    return '\n'.join(lines) + '\n', truth, run


def _r(x, nd=3):
    return None if x is None else round(float(x), nd)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=str(ROOT / 'bags' / 'concealed'), help='output folder')
    ap.add_argument('--case', action='append', help='only this case (repeatable)')
    args = ap.parse_args(argv)
    tractor = load_tractor()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    all_cases = cases()
    names = [c.name for c in all_cases]
    for want in args.case or []:
        if want not in names:
            print(f'unknown case {want!r}; choose from {", ".join(names)}', file=sys.stderr)
            return 2
    for index, case in enumerate(all_cases):
        if args.case and case.name not in args.case:
            continue
        text, truth, run = run_case(case, tractor, index)
        (out / f'{case.name}.csv').write_text(text)
        (out / f'{case.name}.truth.json').write_text(json.dumps(truth, indent=2) + '\n')
        if case.name == 'null' and not args.case:
            (HERE / 'upset.xml').write_text(run.xml)
        print(f'{case.name:18s} {case.rate_hz:5d} Hz  tyres {truth["tyre_loss_J"]:8.1f} J  '
              f'E_ROPS {truth["e_rops_J"]:8.1f} J  KE before C {truth["ke_before_wheel_impact_J"]:7.1f} J  '
              f'sliding {truth["rops_sliding_J"]:7.1f} J  ground {truth["ground_J"]:7.1f} J  '
              f'clipped acc {truth["imu"]["clipped_samples"]["acc"]}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
