"""The diagnosis as data (diagnosis.json) and as one plain sentence for a test engineer."""
from __future__ import annotations

import numpy as np

from rollover_monitor.diagnosis.candidates import BY_NAME
from rollover_monitor.diagnosis.events import IMPACT_HALF_WIDTH_S
from rollover_monitor.diagnosis.motion import kinetic_energy, roll_angle
from rollover_monitor.diagnosis.prediction import PHYSICS_KEYS
from rollover_monitor.diagnosis.fit import FLOOR_ABS, FLOOR_REL, FLOOR_TIME, TILT_TOL, TIMING_TOL
from rollover_monitor.diagnosis.selection import DELTA_BIC, MAX_CORRELATION, Z_MIN

SCHEMA_VERSION = 1


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x)))) if len(x) else None


def phase_residuals(problem, fit_result):
    """RMS of the whitened roll-rate residual (1 = at the tolerance) per data phase A-F."""
    n_b = int(problem.keep.sum())
    r = fit_result.residuals[:n_b]
    out = {}
    for ph, (a, b) in problem.ev.phase_windows(problem.t1).items():
        m = (problem.t_bins >= a) & (problem.t_bins < b)
        if m.any():
            out[ph] = round(_rms(r[m]), 3)
    return out


def _data_rate(problem, t, side):
    """Median data roll rate just before (side -1) or after (+1) an impact time."""
    h = IMPACT_HALF_WIDTH_S
    a, b = (t - h - 0.012, t - h) if side < 0 else (t + h, t + h + 0.012)
    m = (problem.t_bins >= a) & (problem.t_bins <= b)
    return float(np.median(problem.data_bins[m])) if m.any() else None


def impact_table(problem, base_phys, fit_phys, base_fit, best_fit):
    """Per impact: data and model roll-rate jumps, energy steps (planar), timing."""
    tr = problem.tractor
    inertia = [tr.inertia_about(p) for p in tr.contact_points]
    rows = []
    for label, t_data, k in (('C', problem.ev.t_c, 0), ('E', problem.ev.t_e, 1)):
        if t_data is None:
            continue
        wb, wa = _data_rate(problem, t_data, -1), _data_rate(problem, t_data, +1)
        row = {'impact': label, 't_s': round(t_data, 4),
               'data': {'rate_before_rad_s': _r(wb), 'rate_after_rad_s': _r(wa),
                        'rate_jump_rad_s': _r(wa - wb if wa is not None and wb is not None else None),
                        'energy_step_J': _r(kinetic_energy(wb, inertia[k]) - kinetic_energy(wa, inertia[k + 1])
                                            if wa is not None and wb is not None else None, 1)}}
        for tag, phys, f in (('base', base_phys, base_fit), ('fitted', fit_phys, best_fit)):
            ev = next((e for e in phys.events if e['point'] in (('P2', 'SW') if label == 'C' else ('P3',))), None)
            if ev is None:
                row[tag] = None
                continue
            t_model = f.values['t_release_abs'] + ev['t']
            i = int(np.searchsorted(phys.t, ev['t']))
            w_before = float(phys.omega[max(i - 1, 0)])
            row[tag] = {'t_s': round(t_model, 4), 'timing_error_s': round(t_model - t_data, 4),
                        'rate_before_rad_s': _r(w_before), 'rate_after_rad_s': _r(ev['omega_after']),
                        'energy_loss_J': _r(sum(ev['losses'].values()), 1)}
        rows.append(row)
    if problem.t_landing is not None:   # the landing after E (how the tractor left the ROPS)
        row = {'impact': 'landing after E', 't_s': round(problem.t_landing, 4), 'data': {}}
        for tag, phys, f in (('base', base_phys, base_fit), ('fitted', fit_phys, best_fit)):
            if phys.t_next is None:
                row[tag] = None
                continue
            t_model = f.values['t_release_abs'] + phys.t_next
            row[tag] = {'t_s': round(t_model, 4), 'timing_error_s': round(t_model - problem.t_landing, 4)}
        rows.append(row)
    return rows


def _roll_at(problem, times):
    """Roll angle (deg) of the recording at given times: tilt at rest plus the integrated gyro."""
    i0 = int(np.searchsorted(problem.ts, problem.ev.still[1]))
    phi = roll_angle(problem.ts, problem.w_data, problem.ev.tilt, min(i0, len(problem.ts) - 1))
    return [None if t is None else round(float(np.degrees(np.interp(t, problem.ts, phi))), 2) for t in times]


def _r(x, nd=3):
    return None if x is None else round(float(x), nd)


def effect_entries(problem, fit_result, names, base_fit, fits, fit_phys):
    out = []
    for name in names:
        cand = BY_NAME[name]
        values, unc = {}, {}
        for p in cand.params:
            k = f'{name}.{p.name}'
            values[p.name] = round(float(fit_result.values[k]), 6)
            unc[p.name] = round(float(fit_result.uncertainties.get(k, np.nan)), 6)
        if name == 'gyro_bias':     # back to the sensor's own x axis
            values['bias'] = round(problem.ev.direction * values['bias'], 6)
        single = fits.get((name,))
        evidence = {'delta_bic_vs_base': round(base_fit.bic - fit_result.bic, 1),
                    'delta_bic_single_vs_base': round(base_fit.bic - single.bic, 1) if single else None,
                    'z_from_base': {p.name: _r(abs(fit_result.values[f'{name}.{p.name}'] - p.base)
                                               / max(fit_result.uncertainties.get(f'{name}.{p.name}', np.nan), 1e-12), 1)
                                    for p in cand.params},
                    'mechanism': cand.description}
        out.append({'name': name, 'kind': cand.kind, 'values': values, 'uncertainties': unc,
                    'evidence': evidence})
    return out


def rops_energy_uncertainty(problem, fit_result):
    """Standard error (J) of the fitted model's ROPS energy: its gradient over the fitted physics
    parameters (central differences) through their covariance (correlations included)."""
    from rollover_monitor.diagnosis.fit import param_specs
    specs = dict(param_specs(fit_result.names))
    keys = [k for k in fit_result.keys if k in PHYSICS_KEYS]
    if not keys:
        return 0.0
    idx = [fit_result.keys.index(k) for k in keys]
    sd = np.array([fit_result.uncertainties.get(k, np.nan) for k in keys])
    if not np.all(np.isfinite(sd)):
        return None
    grad = []
    for k, s_k in zip(keys, sd):
        p = specs[k]
        h = max(min(0.25 * s_k, 0.1 * p.scale), 1e-4 * p.scale)
        up, lo = dict(fit_result.values), dict(fit_result.values)
        up[k] = min(fit_result.values[k] + h, p.upper)
        lo[k] = max(fit_result.values[k] - h, p.lower)
        grad.append((problem.physics(up).e_rops - problem.physics(lo).e_rops) / max(up[k] - lo[k], 1e-12))
    grad = np.array(grad)
    cov = fit_result.correlation[np.ix_(idx, idx)] * np.outer(sd, sd)
    cov = np.where(np.isfinite(cov), cov, 0.0)
    return float(np.sqrt(max(grad @ cov @ grad, 0.0)))


def _fmt_value(name, values, unc):
    parts = []
    for k, v in values.items():
        u = unc.get(k)
        parts.append(f'{k.replace("_", " ")} {v:.3g} ± {u:.2g}' if u is not None and np.isfinite(u) else f'{k} {v:.3g}')
    s = ', '.join(parts)
    if 'ke_equivalent' in values:
        s += f' (chapter-6 ke ≈ {values["ke_equivalent"]:.2f})'
    return s


def sentence(verdict, effects, ambiguous, e_base, e_fit, chi_before, chi_after, e_alt=(), e_sd=None):
    if verdict != 'mismatch':
        s = (f'The inelastic base model matches the recording within the sensor noise and the stated '
             f'model tolerance: no significant mismatch; ROPS energy {e_base:.0f} J.')
        if ambiguous:
            s += f' (Effects that could not be told apart: {", ".join(ambiguous)}.)'
        return s
    phrases = [f'{BY_NAME[e["name"]].sentence}: {e["name"]} {_fmt_value(e["name"], e["values"], e["uncertainties"])}'
               for e in effects]
    s = '; '.join(phrases) if phrases else 'the base model misses the recording, but no single explanation stands out'
    s = s[0].upper() + s[1:]
    if not effects:
        s += f'; ROPS energy of the base model {e_base:.0f} J (the best fit, not named, gives {e_fit:.0f} J)'
    elif e_alt:
        lo, hi = min(e_fit, *e_alt), max(e_fit, *e_alt)
        s += f'; the ROPS energy goes from {e_base:.0f} J to {lo:.0f}-{hi:.0f} J depending on the explanation'
    else:
        pm = f' ± {e_sd:.0f}' if e_sd is not None and e_sd > 0 else ''
        s += f'; the ROPS energy goes from {e_base:.0f} J to {e_fit:.0f}{pm} J'
    s += f'; the residual falls from {chi_before:.2f} to {chi_after:.2f} times the tolerance'
    if ambiguous:
        s += f' (not identifiable apart, not named: {", ".join(ambiguous)})'
    return s + '.'


def build(problem, base, fits, sel, base_phys, fit_phys, rec, tractor_file, slope_deg):
    chosen = fits.get(sel.chosen, base) if sel.chosen else base
    verdict = 'mismatch' if sel.chosen else 'no significant mismatch'
    named = sel.named if sel.chosen else []
    best = chosen
    effects = effect_entries(problem, best, named, base, fits, fit_phys)
    n_b = int(problem.keep.sum())
    rms_before = _rms(base.residuals[:n_b])
    rms_after = _rms(best.residuals[:n_b])
    ev = problem.ev
    e_base, e_fit = base_phys.e_rops, fit_phys.e_rops
    alt_models = [a for a in sel.alternatives if a in fits]
    e_alt = [problem.physics(fits[a].values).e_rops for a in alt_models]
    e_sd = rops_energy_uncertainty(problem, best) if sel.chosen else None
    text = sentence(verdict, effects, sel.ambiguous, e_base, e_fit, rms_before, rms_after, e_alt, e_sd)
    ranking = sorted(fits, key=lambda n: fits[n].bic)
    doc = {
        'schema_version': SCHEMA_VERSION,
        'recording': rec.source, 'tractor': str(tractor_file), 'slope_deg': slope_deg,
        'verdict': verdict,
        'effects': effects,
        'ambiguous': sel.ambiguous,
        'sentence': text,
        'rops_energy_J': {'base': round(e_base, 1), 'fitted': round(e_fit, 1),
                          'fitted_uncertainty': None if e_sd is None else round(e_sd, 1),
                          'alternatives': [{'model': list(a), 'e_rops': round(e, 1)} for a, e in zip(alt_models, e_alt)]},
        'tyre_loss_J': {'base': round(base_phys.tyre_loss, 1), 'fitted': round(fit_phys.tyre_loss, 1)},
        'residual': {
            'unit': 'RMS of the roll-rate residual divided by (noise + model tolerance); 1 = at the tolerance',
            'before': round(rms_before, 3), 'after': round(rms_after, 3),
            'reduction_percent': round(100 * (1 - rms_after / rms_before), 1) if rms_before else 0.0,
            'per_phase_before': phase_residuals(problem, base),
            'per_phase_after': phase_residuals(problem, best),
            'chi2_before': round(base.chi2, 1), 'chi2_after': round(best.chi2, 1), 'n': base.n,
        },
        'impacts': impact_table(problem, base_phys, fit_phys, base, best),
        'selection': {
            'criterion': 'BIC = chi2 + k ln N on residuals whitened by noise + model tolerance',
            'threshold_delta_bic': DELTA_BIC, 'max_correlation': MAX_CORRELATION, 'min_z': Z_MIN,
            'chosen_model': list(sel.chosen), 'delta_bic_vs_base': round(sel.delta_bic, 1),
            'pairs_fitted': sum(1 for n in fits if len(n) == 2),
            'pairs_skipped': sel.skipped_pairs,
            'pairs_rule': 'pairs are fitted among the candidates whose single fit lowers the base BIC',
            'reasons': sel.reasons,
            'ranking': [{'model': list(n), 'delta_bic_vs_base': round(base.bic - fits[n].bic, 1)}
                        for n in ranking[:12]],
        },
        'events': {
            'direction': 'right' if ev.direction > 0 else 'left',
            'release_s': round(ev.t_release, 4), 'still_s': [round(x, 4) for x in ev.still],
            'tilt_at_rest_deg': round(float(np.degrees(ev.tilt)), 3),
            'impacts_s': [round(i[0], 4) for i in ev.impacts],
            'wheel_impact_C_s': ev.t_c, 'rops_impact_E_s': ev.t_e,
            'roll_at_impacts_deg': _roll_at(problem, [ev.t_c, ev.t_e]),
            'phases': {k: [round(a, 4), round(b, 4)] for k, (a, b) in ev.phase_windows(problem.t1).items()},
        },
        'noise': {'gyro_sigma_rad_s': [round(float(x), 6) for x in ev.gyro_sigma],
                  'acc_sigma_m_s2': [round(float(x), 5) for x in ev.acc_sigma],
                  'gyro_bias_at_rest_rad_s': [round(float(x), 6) for x in ev.gyro_bias]},
        'tolerance': {'floor_abs_rad_s': FLOOR_ABS, 'floor_rel': FLOOR_REL, 'floor_timing_s': FLOOR_TIME,
                      'impact_timing_s': TIMING_TOL, 'tilt_deg': round(float(np.degrees(TILT_TOL)), 3)},
        'saturation': {'samples': int(rec.saturated.sum()), 'channels': rec.saturation_notes,
                       'policy': 'saturated samples are left out of every comparison'},
        'repaired_nan_samples': rec.repaired_nan,
        'sample_rate_hz': round(rec.rate, 2),
        'fitted_values': {k: round(v, 6) for k, v in best.values.items()},
    }
    return doc
