"""The `rops-energy` subcommand: strain energy and stiffness from a force-deflection CSV (chapter 3)."""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from rollover_monitor.commands.common import finite_float, out_dir
from rollover_monitor.standards.rops_deflection import DeflectionDataError, analyse, cantilever_stiffness, drop_impact

COLUMNS = ('deflection_m', 'force_N')


def register(sub) -> None:
    p = sub.add_parser('rops-energy', help='strain energy and stiffness of a ROPS from force-deflection data',
                       description='Strain energy (eq. 3.2), stiffness from the elastic fit (k_F), from the energy '
                                   '(k_U) and over the elasto-plastic loading (k_eq), energy given back and residual '
                                   'deflection, from a CSV of sampled deflection (m) and force (N). Optional: the '
                                   'theoretical cantilever stiffness and the drop-impact relations of chapter 3.3. '
                                   'Writes rops_energy.json and rops_energy.png.')
    p.add_argument('csv', type=Path, metavar='FILE.csv',
                   help='columns deflection_m,force_N (header optional; lines starting with # are comments; '
                        'other named columns are ignored)')
    p.add_argument('--elastic-limit', type=finite_float(1e-9, 100), default=None, metavar='M',
                   help='end of the elastic range, m of deflection (default: found from the data)')
    p.add_argument('--elastic-tolerance', type=finite_float(1e-4, 0.5), default=0.02,
                   help='relative shortfall of the force below k_F * deflection that ends the elastic range (0.02)')
    p.add_argument('--cantilever', type=finite_float(1e-12, 1e15), nargs=3, metavar=('E_PA', 'I_M4', 'L_M'),
                   default=None, help='report the theoretical stiffness 3EI/l^3 of a cantilever (eq. 3.3)')
    p.add_argument('--mass', type=finite_float(1e-6, 1e6), default=None, metavar='KG',
                   help='drop test: mass of the impactor (with --drop-height)')
    p.add_argument('--drop-height', type=finite_float(1e-6, 100), default=None, metavar='M',
                   help='drop test: fall height of the impactor (with --mass)')
    p.add_argument('--impact-velocity', type=finite_float(1e-6, 1e3), default=None, metavar='M_S',
                   help='drop test: measured impact velocity (gives the loss factor Psi, eq. 3.8)')
    p.add_argument('--json', action='store_true', help='print JSON instead of the text report')
    p.add_argument('--out', default='out/rops_energy', help='output directory (default out/rops_energy)')
    p.set_defaults(func=cmd_rops_energy)


def read_force_deflection(path) -> tuple[np.ndarray, np.ndarray]:
    """Deflection (m) and force (N) columns of a CSV; a bad file raises DeflectionDataError naming the line."""
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except UnicodeDecodeError as exc:
        raise DeflectionDataError(f'{path}: not a UTF-8 text (CSV) file: {exc.reason} at byte {exc.start}') from None
    rows = [(i + 1, r) for i, r in enumerate(csv.reader(text.splitlines()))
            if r and any(c.strip() for c in r) and not r[0].lstrip().startswith('#')]
    if not rows:
        raise DeflectionDataError(f'{path}: no data rows')
    cols = (0, 1)
    first = [c.strip() for c in rows[0][1]]
    if not _numeric(first):
        names = [c.lower() for c in first]
        missing = [c for c in COLUMNS if c.lower() not in names]
        if missing:
            raise DeflectionDataError(f'{path}: line {rows[0][0]}: header lacks column {missing[0]!r} '
                                      f'(expected {",".join(COLUMNS)})')
        cols = tuple(names.index(c.lower()) for c in COLUMNS)
        rows = rows[1:]
    d, f = [], []
    for line, r in rows:
        try:
            vals = [float(r[c]) for c in cols]
        except (IndexError, ValueError):
            raise DeflectionDataError(f'{path}: line {line}: expected numbers in the columns '
                                      f'{",".join(COLUMNS)}, got {",".join(r)!r}') from None
        if not all(math.isfinite(v) for v in vals):
            raise DeflectionDataError(f'{path}: line {line}: not a finite number: {",".join(r)!r}')
        d.append(vals[0])
        f.append(vals[1])
    if len(d) < 4:
        raise DeflectionDataError(f'{path}: {len(d)} data rows, at least 4 are needed')
    return np.array(d), np.array(f)


def _numeric(cells) -> bool:
    try:
        [float(c) for c in cells[:2]]
    except ValueError:
        return False
    return len(cells) >= 2


def report(path, args):
    """(report dict, deflection, force, analysis) of one CSV."""
    d, f = read_force_deflection(path)
    try:
        a = analyse(d, f, elastic_tolerance=args.elastic_tolerance, elastic_limit=args.elastic_limit)
    except DeflectionDataError as exc:
        raise DeflectionDataError(f'{path}: {exc}') from None
    out = {'file': str(path), 'analysis': a.as_dict()}
    if args.cantilever is not None:
        E, inertia, length = args.cantilever
        out['cantilever_stiffness_N_m'] = float(cantilever_stiffness(E, inertia, length))
    if (args.mass is None) != (args.drop_height is None):
        raise DeflectionDataError('a drop test needs both --mass and --drop-height')
    if args.mass is not None:
        k = out.get('cantilever_stiffness_N_m', a.k_force)
        imp = drop_impact(args.mass, args.drop_height, k, args.impact_velocity)
        out['drop_impact'] = dict(imp.__dict__)
        out['drop_impact']['stiffness_source'] = 'cantilever 3EI/l^3' if args.cantilever else 'k_F of the record'
    return out, d, f, a


def as_text(rep) -> str:
    a = rep['analysis']
    res = a['residual_deflection']
    lines = [f'{rep["file"]}: {a["samples"]} samples, max deflection {a["max_deflection"] * 1e3:.1f} mm, '
             f'max force {a["max_force"]:.0f} N',
             f'  strain energy U (eq. 3.2)           {a["loading_energy"]:10.1f} J  '
             f'(trapezoidal rule {a["loading_energy_trapezoid"]:.1f} J)',
             f'  energy given back on unloading      {a["elastic_energy"]:10.1f} J',
             f'  energy absorbed (plastic)           {a["absorbed_energy"]:10.1f} J',
             f'  elastic range                       {a["elastic_limit"] * 1e3:10.1f} mm',
             f'  k_F  (F = k delta, elastic range)   {a["k_force"] / 1e3:10.2f} N/mm',
             f'  k_U  (U = k delta^2/2, elastic)     {a["k_energy"] / 1e3:10.2f} N/mm',
             f'  k_eq (2 U / delta_max^2, eq. 3.5)   {a["k_equivalent"] / 1e3:10.2f} N/mm',
             '  residual deflection                 ' + (
                 'n/a (no unloading data)' if res is None else
                 f'{res * 1e3:10.1f} mm ({"measured" if a["residual_measured"] else "extrapolated"}); '
                 f'elastic part {a["elastic_part"] * 1e3:.1f} mm')]
    if 'cantilever_stiffness_N_m' in rep:
        k = rep['cantilever_stiffness_N_m']
        lines.append(f'  cantilever 3EI/l^3 (eq. 3.3)        {k / 1e3:10.2f} N/mm (k_F / theory = {a["k_force"] / k:.3f})')
    if 'drop_impact' in rep:
        i = rep['drop_impact']
        lines += [f'drop test: {i["mass"]:g} kg from {i["height"]:g} m',
                  f'  potential energy m g h              {i["potential_energy"]:10.1f} J',
                  f'  impact velocity sqrt(2 g h)         {i["velocity_theoretical"]:10.3f} m/s (eq. 3.7)']
        if i['velocity_actual'] is not None:
            lines += [f'  measured velocity                   {i["velocity_actual"]:10.3f} m/s: 1 - Psi = '
                      f'{(1 - i["psi"]) * 100:.1f} % (eq. 3.8)',
                      f'  kinetic energy at impact            {i["kinetic_actual"]:10.1f} J (eq. 3.10; theoretical '
                      f'{i["kinetic_theoretical"]:.1f} J)']
        lines.append(f'  max deflection v sqrt(m/k)          {i["max_deflection"]:10.4f} m (eq. 3.35, k from '
                     f'{i["stiffness_source"]})')
    return '\n'.join(lines)


def cmd_rops_energy(args) -> int:
    from rollover_monitor.plots.rops import plot_force_deflection
    rep, d, f, analysis = report(args.csv, args)
    out = out_dir(args.out)
    (out / 'rops_energy.json').write_text(json.dumps(rep, indent=2))
    plot_force_deflection(d, f, analysis, out / 'rops_energy.png', title=f'{args.csv.name}: force-deflection')
    if args.json:
        print(json.dumps(rep, indent=2))
    else:
        print(as_text(rep))
        print(f'wrote {out}/rops_energy.json, rops_energy.png')
    return 0
