"""Which effects to name: an information criterion with a stated threshold, then identifiability.

Criterion: BIC = chi^2 + k ln N on the whitened residuals (noise + model-discrepancy floor,
fit.py), k = all fitted parameters (nuisance included), N = residuals. Rules:

1. a single effect is a candidate when it lowers the BIC of the base model by at least
   DELTA_BIC (10: "very strong" evidence on the Kass-Raftery scale);
2. a pair is chosen over the best single only when it lowers that single's BIC by DELTA_BIC too;
3. another model within DELTA_BIC of the chosen one that names different effects makes
   those effects ambiguous: they are reported as such, not named;
4. identifiability: parameters of the two effects of a chosen pair correlated beyond
   MAX_CORRELATION trade off. Effects at different impacts (C and E) are both named if each
   pays for itself with the other free (drop-one test: the pair lowers the BIC of either single
   by DELTA_BIC); effects of the same impact, or of the whole motion, are not identifiable apart.
   A pair that fails gives way to the single that passed rule 1 (its partner is ambiguous), or,
   without one, both are ambiguous;
5. relevance: a model takes part in rules 1-3 only if each of its effects differs from the
   base value by at least Z_MIN standard errors and by at least the effect's stated relevant
   size (candidates.py, e.g. 0.05 rad/s of release rate, 1 deg of slope): a statistically
   clear but physically negligible parameter is no finding.

   mass and roll_inertia are never named: the motion depends on I_cm / m only;
6. goodness of fit: a chosen model that still misses the recording by more than GOF_MAX times
   the tolerance (RMS of the whitened residual) explains nothing: the recording does not fit the
   library (or is not an upset of the contract); its effects are reported as ambiguous.

No model passing rule 1: the verdict is "no significant mismatch".
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollover_monitor.diagnosis.candidates import BY_NAME

DELTA_BIC = 10.0
MAX_CORRELATION = 0.95
Z_MIN = 3.0
GOF_MAX = 3.0
INERTIA_PAIR = ('mass', 'roll_inertia')


@dataclass
class Selection:
    chosen: tuple                      # model chosen (names), () = base
    named: list                        # effects named
    ambiguous: list                    # effects that cannot be told apart from another explanation
    reasons: list = field(default_factory=list)
    delta_bic: float = 0.0             # base BIC - chosen BIC
    alternatives: list = field(default_factory=list)   # models within DELTA_BIC naming other effects
    skipped_pairs: int = 0             # pairs not fitted: one of their effects did not improve the base alone


def _effect_keys(fit, name):
    return [k for k in fit.keys if k.startswith(name + '.')]


def irrelevant(fit):
    """Effects of a fit that fail rule 5 (no parameter both significant and relevant), with the reason."""
    out = []
    for e in fit.names:
        why = []
        for p in BY_NAME[e].params:
            k = f'{e}.{p.name}'
            d = abs(fit.values[k] - p.base)
            sd = fit.uncertainties.get(k, np.nan)
            z = d / sd if sd and np.isfinite(sd) and sd > 0 else (np.inf if d > 0 else 0.0)
            if z < Z_MIN:
                why.append(f'{k} = {fit.values[k]:.4g} is within {Z_MIN:g} standard errors of its base')
            elif d < p.relevant:
                why.append(f'{k} = {fit.values[k]:.4g} differs from its base {p.base:g} by less than '
                           f'the relevant size {p.relevant:g}')
        if len(why) == len(BY_NAME[e].params):
            out.append((e, why[0]))
    return out


def select(base, fits: dict) -> Selection:
    """fits: names tuple -> FitResult for every single and pair."""
    reasons = []
    valid = {}
    all_fits = fits
    for n, f in fits.items():
        bad = irrelevant(f)
        if bad:
            if len(n) == 1 and base.bic - f.bic >= DELTA_BIC:
                reasons.append(f'{n[0]} lowers the BIC by {base.bic - f.bic:.1f}, but {bad[0][1]}')
            continue
        valid[n] = f
    fits = valid
    singles = {n: f for n, f in fits.items() if len(n) == 1}
    pairs = {n: f for n, f in fits.items() if len(n) == 2}
    chosen, ref = (), base
    if singles:
        best_s = min(singles, key=lambda n: singles[n].bic)
        gain_s = base.bic - singles[best_s].bic
        if gain_s >= DELTA_BIC:
            chosen, ref = best_s, singles[best_s]
        else:
            reasons.append(f'best single effect {best_s[0]} lowers the BIC by {gain_s:.1f} < {DELTA_BIC:g}')
    if pairs:
        best_p = min(pairs, key=lambda n: pairs[n].bic)
        gain_p = ref.bic - pairs[best_p].bic
        what = chosen[0] if chosen else 'the base model'
        if gain_p >= DELTA_BIC:
            chosen = best_p
            reasons.append(f'pair {" + ".join(best_p)} lowers the BIC of {what} by {gain_p:.1f} >= {DELTA_BIC:g}')
        else:
            reasons.append(f'best pair {" + ".join(best_p)} lowers the BIC of {what} by only {gain_p:.1f}')
    if not chosen:
        return Selection((), [], [], reasons, 0.0)
    ambiguous = []
    if len(chosen) == 2:
        weak = _not_identifiable(fits[chosen], chosen, all_fits, reasons)
        if weak:
            single = ref.names if ref is not base else None
            if single and set(single) <= set(chosen):
                # the pair's extra effect cannot be told apart from its partner: the single stands
                ambiguous += [e for e in chosen if e not in single]
                reasons.append(f'the pair is not identifiable: {single[0]} alone is kept')
                chosen = single
            else:
                ambiguous += list(chosen)
    fc = fits[chosen]
    named = list(chosen)
    alternatives = []
    # rule 3: close alternatives naming other effects
    for n, f in fits.items():
        if n == chosen or f.bic - fc.bic >= DELTA_BIC:
            continue
        if len(n) < len(chosen) and set(n) <= set(chosen):
            continue      # a subset of the chosen model would already have been chosen
        if len(n) > len(chosen) and set(chosen) <= set(n):
            continue      # a superset adds a parameter that does not pay for itself
        for e in sorted(set(chosen) ^ set(n)):
            if e not in ambiguous:
                ambiguous.append(e)
        alternatives.append(n)
        reasons.append(f'{" + ".join(n)} explains the recording almost as well '
                       f'(BIC {f.bic - fc.bic:+.1f})')
    # the motion depends on I_cm / m only: mass and roll inertia are never identifiable apart
    for e in INERTIA_PAIR:
        if e in chosen:
            reasons.append('mass and roll_inertia are not identifiable apart from the motion (only I_cm / m is)')
            ambiguous += [x for x in INERTIA_PAIR if x not in ambiguous]
            break
    rms = float(np.sqrt(fc.chi2 / max(fc.n, 1)))
    if rms > GOF_MAX:
        reasons.append(f'the best model still misses the recording by {rms:.1f} times the tolerance '
                       f'(> {GOF_MAX:g}): the candidate library does not explain it')
        ambiguous += [e for e in chosen if e not in ambiguous]
    named = [e for e in named if e not in ambiguous]
    return Selection(chosen, named, ambiguous, reasons, float(base.bic - fc.bic), alternatives)


def _not_identifiable(fc, chosen, all_fits, reasons):
    """Rule 4: the effects of a chosen pair whose parameters cannot be told apart (empty if they can).

    Parameters of the two effects correlated beyond MAX_CORRELATION trade off against each other.
    Two effects at different impacts (the wheel impact C and the ROPS impact E) leave signatures
    at different times: both are named if each pays for itself with the other free (the pair
    lowers the BIC of either single by DELTA_BIC: drop-one test). Two effects of the same impact,
    or an effect of the whole motion (a parameter, a sensor, the release or the slope), change the
    same few observed quantities: correlated beyond MAX_CORRELATION, they are not identifiable apart.
    """
    a, b = chosen
    idx = {k: i for i, k in enumerate(fc.keys)}
    for ka in _effect_keys(fc, a):
        for kb in _effect_keys(fc, b):
            r = fc.correlation[idx[ka], idx[kb]]
            if not (np.isfinite(r) and abs(r) > MAX_CORRELATION):
                continue
            where = {BY_NAME[a].acts_on, BY_NAME[b].acts_on}
            if len(where) < 2 or 'all' in where:
                reasons.append(f'{ka} and {kb} are correlated (r = {r:.2f}) and act on the same '
                               f'{"impact" if where <= {"C", "E"} else "motion"}: not identifiable apart')
                return [a, b]
            keep_only = {e: all_fits[(e,)].bic - fc.bic if (e,) in all_fits else np.inf for e in chosen}
            cost = {a: keep_only[b], b: keep_only[a]}      # what dropping each effect costs
            weak = [e for e in chosen if cost[e] < DELTA_BIC]
            if weak:
                reasons.append(f'{ka} and {kb} are correlated (r = {r:.2f}) and dropping {" or ".join(weak)} '
                               f'costs less than {DELTA_BIC:g} in BIC: not identifiable apart')
                return [a, b]
            reasons.append(f'{ka} and {kb} are correlated (r = {r:.2f}): their values trade off, but they act '
                           f'on different impacts and each is required (dropping {a} costs {cost[a]:.1f}, '
                           f'dropping {b} costs {cost[b]:.1f} in BIC)')
    return []
