"""The diagnosis loop: compare, locate, name, model, show (docs/diagnosis.md).

events -> base fit -> every single candidate -> every pair -> selection -> report. The fits
run in a pool of worker processes (one per core, at most `workers`); each worker holds one
copy of the problem and its simulation cache.
"""
from __future__ import annotations

import itertools
import os

import numpy as np
from concurrent.futures import ProcessPoolExecutor

from rollover_monitor.diagnosis.candidates import BY_NAME, CANDIDATES
from rollover_monitor.diagnosis.events import find_events
from rollover_monitor.diagnosis.fit import NUISANCE, Problem, chi2_at, fit, scan_start
from rollover_monitor.diagnosis.selection import select

PAIR_SCREEN_NFEV = 8     # every pair: a short fit from its singles' optima
PAIR_NFEV = 30           # the most promising pairs: fitted to convergence
PAIR_REFINE = 6
BASE_RESTARTS = 3
BASE_LN_DELTA = tuple(np.log([1e-3, 5e-3, 2e-2]))   # starts of the base fit: rad past the tipping point
PAIR_MIN_GAIN = 0.0      # a candidate takes part in pairs when its single lowers the base BIC by more
_PROBLEM = None


def _init(problem):
    global _PROBLEM
    _PROBLEM = problem


def _fit_single(args):
    name, base_values = args
    start = scan_start(_PROBLEM, (name,), base_values)
    return fit(_PROBLEM, (name,), start=start)


def _fit_pair(args):
    names, start, nfev = args[:3]
    if len(args) > 3 and args[3]:
        start = _pair_scan(names, start)
    return fit(_PROBLEM, names, start=start, max_nfev=nfev)


def _pair_scan(names, start):
    """Best start of a pair of model effects: its singles' optima or a coarse joint grid."""
    axes = []
    for n in names:
        for p in BY_NAME[n].params:
            k = f'{n}.{p.name}'
            if BY_NAME[n].kind != 'sensor' and not p.cheap:
                r = p.upper - p.lower
                axes.append((k, sorted({start.get(k, p.start), p.lower + 0.25 * r, p.lower + 0.5 * r,
                                        p.lower + 0.75 * r})))
    best = chi2_at(_PROBLEM, names, start)
    for combo in itertools.product(*[g for _, g in axes]):
        v = dict(start)
        v.update({k: float(x) for (k, _), x in zip(axes, combo)})
        c2 = chi2_at(_PROBLEM, names, v)
        if c2[0] < best[0]:
            best = c2
    return best[1]


def _pad(names, values, base_values):
    """Values of a sub-model as a starting point of a bigger one (missing effects at base)."""
    v = dict(values)
    for c in CANDIDATES:
        if c.name in names:
            for p in c.params:
                v.setdefault(f'{c.name}.{p.name}', p.base if c.kind != 'physics' or p.base == p.lower
                             or p.base == p.upper else p.start)
    return v


def diagnose(rec, tractor, slope_deg, workers=None):
    """Run the whole diagnosis; returns (problem, base fit, fits by names, selection)."""
    events = find_events(rec)
    problem = Problem(rec, events, tractor, slope_deg)
    # the angle past the tipping point at the release is not known when the tractor file is off
    # (a higher cm tips earlier): the base fit starts from the tilt at rest and from a few angles
    base = fit(problem, ())
    for ln_delta in BASE_LN_DELTA:
        b2 = fit(problem, (), start={'ln_delta': ln_delta})
        if b2.chi2 < base.chi2:
            base = b2
    names = [c.name for c in CANDIDATES]
    workers = workers or min(2, os.cpu_count() or 1)
    fits = {}
    nuis = {p.name: base.values[p.name] for p in NUISANCE}
    if workers > 1:
        pool = ProcessPoolExecutor(max_workers=workers, initializer=_init, initargs=(problem,))
        mapper = pool.map
    else:
        _init(problem)
        pool, mapper = None, map
    try:
        for n, r in zip(names, mapper(_fit_single, [(n, nuis) for n in names])):
            fits[(n,)] = r
        # The base is nested in every single: if a single found better nuisance values (its
        # effect near its base value), refit the base from there, so that no effect gets credit
        # for a better-aligned release.
        for n in sorted(fits, key=lambda n: fits[n].chi2)[:BASE_RESTARTS]:
            start = {p.name: fits[n].values[p.name] for p in NUISANCE if p.name in fits[n].values}
            b2 = fit(problem, (), start=start)
            if b2.chi2 < base.chi2:
                base = b2
        nuis = {p.name: base.values[p.name] for p in NUISANCE}
        for n in names:
            if fits[(n,)].chi2 > base.chi2:
                fits[(n,)] = _padded(problem, (n,), base)
        # pairs among the candidates that improved the base on their own (lowered its BIC at all):
        # a pair of effects of which one explains nothing alone is not fitted
        improved = [n for n in names if fits[(n,)].bic < base.bic - PAIR_MIN_GAIN]
        skipped = [p for p in itertools.combinations(names, 2) if not set(p) <= set(improved)]
        jobs = []
        for a, b in itertools.combinations(improved, 2):
            fa, fb = fits[(a,)], fits[(b,)]
            first, second = (fa, fb) if fa.chi2 <= fb.chi2 else (fb, fa)
            s1 = _pad((a, b), {**first.values, **{k: v for k, v in second.values.items() if '.' in k}}, nuis)
            joint = BY_NAME[a].kind != 'sensor' and BY_NAME[b].kind != 'sensor'
            jobs.append(((a, b), s1, PAIR_SCREEN_NFEV, joint))
        for (pair, *_), r in zip(jobs, mapper(_fit_pair, jobs)):
            fits[pair] = r
        # refine the pairs that could matter: the best by the screening BIC
        top = sorted((j for j in jobs), key=lambda j: fits[j[0]].bic)[:PAIR_REFINE]
        refine = [(j[0], fits[j[0]].values, PAIR_NFEV) for j in top]
        for (pair, _, _), r in zip(refine, mapper(_fit_pair, refine)):
            if r.chi2 <= fits[pair].chi2:
                fits[pair] = r
        # a single can be stuck where a pair found its own effect (the partner at its base
        # value): refit such singles from there
        again = []
        for n in names:
            starts = [f for pn, f in fits.items() if len(pn) == 2 and n in pn and f.chi2 < fits[(n,)].chi2 - 1e-6]
            if starts:
                best = min(starts, key=lambda f: f.chi2)
                v = {k: x for k, x in best.values.items() if '.' not in k or k.startswith(n + '.')}
                again.append(((n,), v, PAIR_NFEV))
        for (single, _, _), r in zip(again, mapper(_fit_pair, again)):
            if r.chi2 < fits[single].chi2:
                fits[single] = r
    finally:
        if pool is not None:
            pool.shutdown()
    # a nested model can never fit worse than its parts: keep the better of a pair and its singles
    for pair in [n for n in fits if len(n) == 2]:
        for s in pair:
            if fits[(s,)].chi2 < fits[pair].chi2 - 1e-9:
                fits[pair] = _padded(problem, pair, fits[(s,)])
    sel = select(base, fits)
    sel.skipped_pairs = len(skipped)
    return problem, base, fits, sel


def _padded(problem, pair, single):
    """A bigger model evaluated at a sub-model's optimum (the other effects at their base values)."""
    from rollover_monitor.diagnosis.fit import FitResult, param_specs
    import numpy as np
    specs = param_specs(pair)
    v = dict(single.values)
    for k, p in specs:
        v.setdefault(k, p.base)
    k = len(specs)
    keys = [kk for kk, _ in specs]
    unc = {kk: single.uncertainties.get(kk, np.inf) for kk in keys}
    corr = np.eye(k)
    for kk in keys:
        if kk not in single.uncertainties:
            unc[kk] = np.inf
    return FitResult(names=pair, values=v, uncertainties=unc, correlation=corr, keys=keys,
                     chi2=single.chi2, n=single.n, k=k, bic=single.chi2 + k * np.log(single.n),
                     residuals=single.residuals, success=single.success, nfev=0)
