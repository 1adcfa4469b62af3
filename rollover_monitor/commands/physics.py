"""Physics subcommands: simulate, sweep, oecd, calibrate."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from rollover_monitor.commands.common import add_tractor_option, finite_float, out_dir, tractor_from
from rollover_monitor.physics.model import CASES, RolloverModel


def _int_range(lo, hi):
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'{text!r} is not an integer') from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f'{v} is outside [{lo}, {hi}]')
        return v
    return parse


def register(sub) -> None:
    p = sub.add_parser('simulate', help='simulate one lateral rollover (phases A-F): CSV time series + PNG plot',
                       description='Simulate one lateral rollover on a slope with the planar model (phases A-F). '
                                   'Writes simulation.csv (one row per sample: time, phase, roll angle, roll rate, '
                                   'kinetic and potential energy, cumulative losses) and simulation.png.')
    add_tractor_option(p)
    p.add_argument('--slope', type=finite_float(0, 59), default=12.0, help='ground slope in degrees (default 12)')
    p.add_argument('--model', choices=sorted(CASES), default='mixed',
                   help='impact laws: ' + '; '.join(f'{k}: {v}' for k, v in CASES.items()) + ' (default mixed)')
    p.add_argument('--tyre-elasticity', type=finite_float(0, 1), default=None,
                   help='override the tyre elasticity ke of the tractor file (mixed model)')
    p.add_argument('--rops-friction', type=finite_float(0, 10), default=None,
                   help='override the ROPS-ground friction coefficient (mixed model)')
    p.add_argument('--omega0', type=finite_float(0, 10), default=0.01,
                   help='initial roll rate at the tipping point, rad/s (default 0.01)')
    p.add_argument('--dt', type=finite_float(1e-5, 0.1), default=0.002, help='sample interval of the output, s')
    p.add_argument('--out', default='out/simulate', help='output directory (default out/simulate)')
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser('sweep', help='E_ROPS and maximum kinetic energy over slope x tyre elasticity (Fig. 6.1, 6.5)',
                       description='Vectorised sweep of the energy chain over slope 0..35 deg x tyre elasticity 0..1. '
                                   'Writes sweep.csv, sweep.png (with the OECD Code 6 energy plane and the 1:1.5 slope '
                                   'plane) and exceedances.txt (where E_ROPS exceeds the test energy).')
    add_tractor_option(p)
    p.add_argument('--slope-max', type=finite_float(1, 59), default=35.0, help='largest slope, degrees (default 35)')
    p.add_argument('--slope-step', type=finite_float(0.01, 10), default=0.5, help='slope step, degrees (default 0.5)')
    p.add_argument('--ke-steps', type=_int_range(2, 10001), default=51,
                   help='number of tyre-elasticity values in [0, 1], 2..10001 (default 51)')
    p.add_argument('--out', default='out/sweep', help='output directory (default out/sweep)')
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser('oecd', help='OECD Code 6 energies, forces, pendulum heights and checks for a tractor',
                       description='OECD Code 6 table (eq. 1.1-1.7) and checks: narrow-track classification, mass '
                                   'ratio, lateral stability (>= 38 deg), non-continuous rolling on a 1:1.5 slope '
                                   '(computed with the model for each impact-law case).')
    add_tractor_option(p)
    p.add_argument('--json', action='store_true', help='print JSON instead of a table')
    p.set_defaults(func=cmd_oecd)

    p = sub.add_parser('calibrate', help='fit tyre elasticity and ROPS friction to measured energies',
                       description='Fit the tyre elasticity to a measured tyre loss and the ROPS friction to a measured '
                                   'ROPS energy (defaults: the thesis upset test, 890 J and 1095 J on 12 deg).')
    add_tractor_option(p)
    p.add_argument('--slope', type=finite_float(0, 59), default=12.0, help='slope of the test, degrees (default 12)')
    p.add_argument('--tyre-loss', type=finite_float(0, 1e7), default=890.0, help='measured tyre loss, J (default 890)')
    p.add_argument('--e-rops', type=finite_float(0, 1e7), default=1095.0, help='measured ROPS energy, J (default 1095)')
    p.set_defaults(func=cmd_calibrate)


def _model(args, tractor):
    overrides = {}
    if getattr(args, 'tyre_elasticity', None) is not None:
        overrides['tyre_elasticity'] = args.tyre_elasticity
    if getattr(args, 'rops_friction', None) is not None:
        overrides['rops_friction'] = args.rops_friction
    if overrides:
        tractor = tractor.with_impact(**overrides)
    return RolloverModel.preset(tractor, args.model)


def cmd_simulate(args) -> int:
    from rollover_monitor.physics.simulate import simulate
    from rollover_monitor.plots.simulation import plot_simulation
    tractor = tractor_from(args)
    model = _model(args, tractor)
    slope = math.radians(args.slope)
    if tractor.axis3d is not None:
        from rollover_monitor.physics.axis3d import section_on_slope
        model, slope, sec = section_on_slope(model, slope)
        tractor = sec.tractor
        print(f'3D tipping axis: planar section normal to the {sec.side} axis 1, slope seen by it '
              f'{math.degrees(slope):.2f} deg (eq. 2.53), first ROPS impact: {sec.impact} point')
    traj = simulate(model, slope, omega0=args.omega0, dt=args.dt)
    out = out_dir(args.out)
    traj.write_csv(out / 'simulation.csv')
    plot_simulation(traj, out / 'simulation.png')
    summary = {'tractor': tractor.name, 'slope_deg': args.slope, 'model': args.model, 'laws': model.law_names,
               'static_tip_angle_deg': math.degrees(tractor.static_tip_angle),
               'static_margin_on_slope_deg': math.degrees(tractor.static_tip_angle) - args.slope,
               'outcome': traj.outcome, 'e_rops_J': traj.e_rops, 'ke_max_J': traj.ke_max,
               'losses_J': {k: float(v[-1]) for k, v in traj.losses.items()},
               'max_ledger_residual': float(traj.ledger_residual().max()), 'events': traj.events}
    (out / 'summary.json').write_text(json.dumps(summary, indent=2))
    tip = math.degrees(tractor.static_tip_angle)
    print(f'{tractor.name}, slope {args.slope:g} deg, {args.model} model: {traj.outcome}')
    print(f'  static tipping angle {tip:.1f} deg from level: {tip - args.slope:.1f} deg of tilt left on this slope')
    for ev in traj.events:
        print(f'  {ev["phase"]} at t = {ev["t"]:.3f} s ({ev["law"]}): KE {ev["ke_before"]:.0f} J -> {ev["ke_after"]:.0f} J')
    print(f'  E_ROPS = {traj.e_rops:.0f} J, max KE = {traj.ke_max:.0f} J; wrote {out}/simulation.csv, simulation.png')
    return 0


def cmd_sweep(args) -> int:
    from rollover_monitor.physics.sweep import sweep
    from rollover_monitor.plots.sweep import plot_sweep
    from rollover_monitor.standards.oecd_code6 import NON_CONTINUOUS_SLOPE, rops_rating
    tractor = tractor_from(args)
    model = RolloverModel.preset(tractor, 'mixed')
    slopes = np.arange(0.0, args.slope_max + 1e-9, args.slope_step)
    kes = np.linspace(0.0, 1.0, args.ke_steps)
    test_energy = rops_rating(tractor)
    res = sweep(model, slopes, kes, test_energy)
    out = out_dir(args.out)
    res.write_csv(out / 'sweep.csv')
    limit = math.degrees(NON_CONTINUOUS_SLOPE)
    plot_sweep(res, out / 'sweep.png', limit, tractor.impact.tyre_elasticity,
               title=f'{tractor.name}: mixed model, ROPS friction {tractor.impact.rops_friction:g}')
    lines = [f'E_ROPS above the test energy {test_energy:.0f} J ({len(res.exceedances())} of {res.e_rops.size} '
             f'grid points); 1:1.5 slope = {limit:.1f} deg', 'tyre_elasticity  lowest_slope_exceeding_deg  max_E_ROPS_J']
    for ke, onset, emax in res.onset_table():
        lines.append(f'{ke:15.2f}  {"-" if onset is None else f"{onset:.1f}":>26}  {emax:12.0f}')
    (out / 'exceedances.txt').write_text('\n'.join(lines) + '\n')
    print('\n'.join(lines[:2] + [ln for ln in lines[2:] if '-' not in ln.split()[1]][:12]))
    print(f'wrote {out}/sweep.csv, sweep.png, exceedances.txt')
    return 0


def cmd_oecd(args) -> int:
    from rollover_monitor.physics.chain import energy_chain
    from rollover_monitor.standards.oecd_code6 import NON_CONTINUOUS_SLOPE, code6_report
    tractor = tractor_from(args)
    from rollover_monitor.physics.axis3d import model_on_slope
    rolling = {case: energy_chain(*model_on_slope(tractor, case, NON_CONTINUOUS_SLOPE)) for case in CASES}
    rep = code6_report(tractor, rolling)
    if args.json:
        print(json.dumps({'tractor': tractor.name,
                          'rows': [dict(zip(('quantity', 'value', 'unit', 'source'), r)) for r in rep.rows],
                          'checks': [dict(zip(('check', 'passed', 'detail'), c)) for c in rep.checks]}, indent=2))
    else:
        print(f'OECD Code 6: {tractor.name} ({tractor.source})')
        print(rep.as_text())
    return 0


def cmd_calibrate(args) -> int:
    from rollover_monitor.physics.calibrate import calibrate
    tractor = tractor_from(args)
    cal = calibrate(RolloverModel.preset(tractor, 'mixed'), math.radians(args.slope), args.tyre_loss, args.e_rops)
    print(f'tyre_elasticity: {cal.tyre_elasticity:.4f}   (model tyre loss {cal.tyre_loss:.1f} J, measured {args.tyre_loss:g} J)')
    print(f'rops_friction:   {cal.rops_friction:.4f}   (model E_ROPS {cal.e_rops:.1f} J, measured {args.e_rops:g} J)')
    return 0
