"""The `axis3d` subcommand: the 3D tipping axes of a tractor file and planar vs 3D tipping angles."""
from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np

from rollover_monitor.commands.common import add_tractor_option, finite_float, out_dir, tractor_from
from rollover_monitor.errors import RolloverMonitorError
from rollover_monitor.physics.axis3d import SIDES, SideAxes, planar_section


def register(sub) -> None:
    p = sub.add_parser('axis3d', help='3D tipping axes of a tractor (thesis Annex 1) and planar vs 3D tipping angles',
                       description='For a tractor file with an axis3d section: the skew F1 and inclination F2 of the '
                                   'tipping axes, the static tipping angle of the planar model and of the 3D axis '
                                   '(rigid and pivoting front axle), the cab impact point and the axis after it, '
                                   'and the planar section the energy chain runs on. Writes axis3d.json and '
                                   'track_difference.png (static tipping angle against the rear-front track '
                                   'difference, same mean track).')
    add_tractor_option(p)
    p.add_argument('--max-difference', type=finite_float(0.01, 2.0), default=0.6,
                   help='largest rear-front track difference of the plot, m (default 0.6)')
    p.add_argument('--out', default='out/axis3d', help='output directory (default out/axis3d)')
    p.set_defaults(func=cmd_axis3d)


def _with_tracks(tractor, front, rear, pivot=True):
    a = replace(tractor.axis3d, front_track=front, rear_track=rear)
    if not pivot:
        a = replace(a, pivot_swing_angle=None, pivot_height=None)
    return replace(tractor, axis3d=a)


def track_difference_sweep(tractor, max_difference, steps=61) -> dict:
    """Static tipping angles (deg, to the right) with the mean track kept and the difference varied."""
    a = tractor.axis3d
    mean = 0.5 * (a.front_track + a.rear_track)
    diffs = np.linspace(0.0, max_difference, steps)
    h = a.cm[2]
    out = {'track_difference_m': diffs.tolist(), 'planar, rear track': [], 'planar, front track': [],
           '3D axis, rigid front axle': []}
    if a.has_pivot:
        out['3D axis, pivoting front axle'] = []
    for dv in diffs:
        front, rear = mean - dv / 2, mean + dv / 2
        out['planar, rear track'].append(math.degrees(math.atan2((rear + a.rear_tyre_width) / 2 + a.cm[1], h)))
        out['planar, front track'].append(math.degrees(math.atan2((front + a.front_tyre_width) / 2 + a.cm[1], h)))
        out['3D axis, rigid front axle'].append(
            math.degrees(SideAxes(_with_tracks(tractor, front, rear, pivot=False), 'right').static_tip_angle()))
        if a.has_pivot:
            out['3D axis, pivoting front axle'].append(
                math.degrees(SideAxes(_with_tracks(tractor, front, rear), 'right').static_tip_angle()))
    return out


def cmd_axis3d(args) -> int:
    from rollover_monitor.plots.axis3d import plot_track_difference
    tractor = tractor_from(args)
    if tractor.axis3d is None:
        raise RolloverMonitorError(f'{tractor.source}: no axis3d section (planar tractor file; see '
                                   'config/standard_tractor_cab.yaml)')
    rep = {'tractor': tractor.name, 'planar_static_tip_angle_deg': math.degrees(tractor.static_tip_angle), 'sides': {}}
    lines = [f'{tractor.name} ({tractor.source})',
             f'  planar model (Table 6.1 section of the file): static tipping angle '
             f'{rep["planar_static_tip_angle_deg"]:.2f} deg']
    for side in SIDES:
        sec = planar_section(tractor, side)
        ax = sec.axes
        rigid = ax.static_tip_angle() if ax.pivot_axis is None else \
            SideAxes(replace(tractor, axis3d=replace(tractor.axis3d, pivot_swing_angle=None, pivot_height=None)),
                     side).static_tip_angle()
        d = {'F1_deg': math.degrees(ax.f1), 'F2_deg': math.degrees(ax.f2),
             'static_tip_angle_deg': math.degrees(ax.static_tip_angle()),
             'static_tip_angle_rigid_axle_deg': math.degrees(rigid),
             'inertia_about_axis1_kgm2': ax.inertia_about(ax.lower),
             'first_impact': sec.impact, 'impact_angle_deg': math.degrees(sec.theta),
             'axis_after_impact': sec.after_impact.name,
             'cos_gamma_wheel': sec.cos_gamma_wheel, 'cos_gamma_rops': sec.cos_gamma_rops,
             'section': {'cm': sec.tractor.cm.tolist(), 'upper_wheel_edge': sec.tractor.upper_wheel_edge.tolist(),
                         'rops_impact': sec.tractor.rops_impact.tolist(), 'inertia_cm': sec.tractor.roll_inertia_cm}}
        rep['sides'][side] = d
        lines += [f'  roll to the {side}: F1 {d["F1_deg"]:.2f} deg (eq. 2.39), F2 {d["F2_deg"]:.2f} deg (eq. 2.40)',
                  f'    static tipping angle {d["static_tip_angle_deg"]:.2f} deg'
                  + (f' (rigid front axle {d["static_tip_angle_rigid_axle_deg"]:.2f} deg)' if ax.pivot_axis else ''),
                  f'    inertia about axis 1 {d["inertia_about_axis1_kgm2"]:.1f} kg m^2 (eq. 2.44 + 2.35)',
                  f'    first ROPS impact: {sec.impact} point, {d["impact_angle_deg"]:.2f} deg about axis 2; '
                  f'then about the {sec.after_impact.name} axis',
                  f'    eq. 2.52: cos(gamma) {sec.cos_gamma_wheel:.4f} at the wheel impact, '
                  f'{sec.cos_gamma_rops:.4f} at the ROPS impact']
    sweep = track_difference_sweep(tractor, args.max_difference)
    rep['track_difference_sweep'] = sweep
    out = out_dir(args.out)
    (out / 'axis3d.json').write_text(json.dumps(rep, indent=2))
    plot_track_difference(sweep, out / 'track_difference.png',
                          title=f'{tractor.name}: static tipping angle, roll to the right')
    print('\n'.join(lines))
    print(f'wrote {out}/axis3d.json, track_difference.png')
    return 0
