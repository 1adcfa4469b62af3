"""Regenerate the labelled scenario set under bags/scenarios/ (deterministic from the seeds).

    .venv/bin/python validation/mujoco_scenarios/generate.py               # all (cached)
    .venv/bin/python validation/mujoco_scenarios/generate.py --only ditch_a
    .venv/bin/python validation/mujoco_scenarios/generate.py --force       # ignore the cache

Each scenario of ``catalogue.py`` is driven in MuJoCo (``engine.py``), a dangerous one is
re-simulated from its snapshots to find its point of no return (``pnr.py``), and the run is
written with its label (``record.py``). A scenario whose label already records the same
specification (``spec`` in the label) is skipped.

Label (``<name>.label.json``, never read by the monitor): kind benign|dangerous, family, half
(tune|test), seed, duration_s, t0_ns (time 0 of the label's times, ns), and for a dangerous
run: pnr_time_s, roll_time_s (chassis roll past ``ROLL_DEG``), rolled_time_s (past 75 deg),
hazard_time_s and sensible_before_pnr, pnr_resimulations.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import catalogue  # noqa: E402
import engine  # noqa: E402
import pnr  # noqa: E402
import record  # noqa: E402
import world  # noqa: E402

REPO = HERE.parent.parent
FIELD = HERE.parent / 'mujoco_field'
OUT = REPO / 'bags' / 'scenarios'
ROLL_DEG = 60.0


def spec_of(s: catalogue.Scenario) -> str:
    slope_world = () if s.terrain is None else (world.SMOOTH_PASSES, world.ROUGH_GAIN, world.GROUND_SOLREF, world.CELL, world.STONE_OUT,
                                                engine.BRAKE_DECEL, engine.ROLLED_DEG, pnr.BISECTIONS)
    text = repr((s.name, s.kind, s.seed, s.duration_s, s.terrain, s.hazard, *slope_world,
                 *(a.round(3).tolist() for a in s.route().arrays()[:2])))      # the path and its speeds
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def simulate(s: catalogue.Scenario):
    """(truth, label fields) of one scenario."""
    if s.terrain is None:                   # long field work on the hill of the field recordings
        import drive
        truth = drive.run(s.route(), s.duration_s, s.seed, s.mud)
        return truth, {}
    d = engine.Drive(s.terrain, s.route(), s.seed)
    snaps = [] if s.kind == 'dangerous' else None
    truth, rolled = d.run(s.duration_s, snapshots=snaps)
    if s.kind == 'benign':
        if rolled is not None:
            raise RuntimeError(f'{s.name}: benign scenario rolled over at {rolled:.2f} s')
        return truth, {}
    if rolled is None:
        raise RuntimeError(f'{s.name}: dangerous scenario did not roll over')
    t_pnr, sims = pnr.point_of_no_return(d, snaps, rolled)
    roll_t = float(truth['t'][np.argmax(np.abs(truth['roll']) > math.radians(ROLL_DEG))])
    t_haz = pnr.hazard_time(truth, s.hazard)
    return truth, {'pnr_time_s': round(t_pnr, 3), 'roll_time_s': round(roll_t, 3),
                   'rolled_time_s': round(rolled, 3), 'hazard_time_s': round(t_haz, 3),
                   'sensible_before_pnr': bool(t_haz <= t_pnr - catalogue.SENSIBLE_LEAD_S and t_pnr > 0),
                   'pnr_resimulations': sims}


def make(s: catalogue.Scenario, out: Path, force: bool = False) -> dict:
    sig = spec_of(s)
    label_path = out / f'{s.name}.label.json'
    if not force and label_path.exists() and (out / s.name).exists():
        old = json.loads(label_path.read_text())
        if old.get('spec') == sig:
            return dict(old, cached=True)
    t0 = time.process_time()
    truth, extra = simulate(s)
    label = {'kind': s.kind, 'family': s.family, 'half': catalogue.half_of(s.name), 'seed': s.seed,
             'spec': sig, 'note': s.note, **extra}
    label = record.write(truth, s.name, out, s.seed, label)
    label['cpu_s'] = round(time.process_time() - t0, 1)
    return label


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--only', nargs='*', choices=sorted(catalogue.ALL), help='these scenarios only')
    p.add_argument('--out', type=Path, default=OUT)
    p.add_argument('--force', action='store_true', help='regenerate even if cached')
    a = p.parse_args(argv)
    names = a.only or list(catalogue.ALL)
    failed = []
    for name in names:
        try:
            info = make(catalogue.ALL[name], a.out, a.force)
        except RuntimeError as exc:          # a scenario that does not do what it is meant to
            print(f'{name}: FAILED: {exc}', flush=True)
            failed.append(name)
            continue
        keys = ('kind', 'half', 'duration_s', 'pnr_time_s', 'roll_time_s', 'hazard_time_s', 'sensible_before_pnr',
                'pnr_resimulations', 'cpu_s', 'cached')
        print(name + ': ' + ' '.join(f'{k}={info[k]:.2f}' if isinstance(info.get(k), float) else f'{k}={info[k]}'
                                     for k in keys if k in info), flush=True)
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
