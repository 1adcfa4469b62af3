"""Fitting a model (base + a set of candidate effects) to the recording: scipy least_squares.

The residual vector, whitened by the noise plus the model-discrepancy floor (docs/diagnosis.md):

* the roll rate in bins of BIN_S (rate-independent), over the still part, the fall and the
  impacts: (data - model) / sqrt(sigma_gyro^2 / n + floor^2), floor = FLOOR_ABS +
  FLOOR_REL |w| + FLOOR_TIME |dw/dt| (the rigid model against a real, soft contact);
* the impact times C and E seen by the accelerometer against the model's (the accelerometer
  shares the physical time base; a gyro lag moves only the gyro);
* the tilt at rest (accelerometer) against the model's release angle.

Every model fits the nuisance parameters (release time, angle past the tipping point, contact
duration) as well as its own. Simulations are cached by their physics values, so the
Jacobian columns of sensor, timing and contact parameters cost no simulation.
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.optimize import least_squares

from rollover_monitor.diagnosis.candidates import BY_NAME, NUISANCE
from rollover_monitor.diagnosis.prediction import PHYSICS_KEYS, fine_rate, measured, run_physics

BIN_S = 0.005          # s, bin width of the roll-rate comparison (or one sample if slower)
POST_S = 0.1           # s compared after the ROPS impact (the first flight or rotation that follows)
PRE_S = 1.0            # s of still data compared before the release
FLOOR_ABS = 0.02       # rad/s
FLOOR_REL = 0.03       # of |w|
FLOOR_TIME = 0.003     # s: timing tolerance of a soft contact against the rigid model
STILL_FLOOR = 1e-4     # rad/s: the held machine does not move
TIMING_TOL = 0.003     # s, added to the sample period for the impact-time residuals
LANDING_TOL = 0.015    # s, and LANDING_REL of the time since E: the landing after E (contact details matter)
LANDING_REL = 0.1
LANDING_SPAN = 0.15    # s simulated past the data's landing after E
TILT_TOL = np.radians(0.3)   # rad: mount alignment and contact-geometry tolerance of the still tilt
MAX_NFEV = 100
GRID_POINTS = 12
U0 = 100.0
DIFF_STEP = 1e-5


@dataclass
class FitResult:
    names: tuple                  # candidate names ('' for none)
    values: dict                  # every fitted value by key
    uncertainties: dict
    correlation: np.ndarray
    keys: list
    chi2: float
    n: int
    k: int
    bic: float
    residuals: np.ndarray
    success: bool
    nfev: int
    extra: dict = field(default_factory=dict)


class Problem:
    """The recording, its events and the tractor: builds residual vectors for any candidate set."""

    def __init__(self, rec, events, tractor, slope_deg):
        self.rec, self.ev, self.tractor, self.slope_deg = rec, events, tractor, float(slope_deg)
        t = rec.t
        last = events.t_e or events.t_c or events.t_peak_rate
        self.t0 = max(float(t[0]), events.t_release - PRE_S)
        self.t1 = min(float(t[-1]), last + POST_S)
        sel = (t >= self.t0) & (t <= self.t1)
        self.ts = t[sel]
        w = events.direction * rec.gyro[sel, 0]
        ok = ~rec.saturated[sel]
        width = max(BIN_S, 1.0 / rec.rate)
        ids = np.floor((self.ts - self.t0) / width + 1e-9).astype(int)
        ids[~ok] = -1
        self.sample_ok = ok
        good = ids >= 0
        self.nb = int(ids.max()) + 1
        cnt = np.bincount(ids[good], minlength=self.nb)
        keep = cnt > 0
        self.ids, self.good, self.cnt, self.keep = ids, good, cnt, keep
        self.w_data = w
        self.data_bins = self._bin(w)
        self.t_bins = self._bin(self.ts)
        sig_g = events.gyro_sigma[0]
        # data-based floor: smoothed |w| and |dw/dt| of the recording, binned
        n10 = max(int(round(0.01 * rec.rate)), 1)
        ws = uniform_filter1d(w, n10, mode='nearest')
        dw = np.abs(np.gradient(ws, self.ts))
        floor = FLOOR_ABS + FLOOR_REL * np.abs(self._bin(ws)) + FLOOR_TIME * self._bin(dw)
        # while the machine is held still the model (w = 0) is exact: noise only
        floor[self.t_bins <= events.still[1]] = STILL_FLOOR
        self.sigma_bins = np.sqrt(sig_g ** 2 / self.cnt[keep] + floor ** 2)
        self.sigma_gyro = sig_g
        # impact times seen by the accelerometer
        self.timing = []
        sig_t = np.hypot(0.5 / rec.rate, TIMING_TOL)
        for label, tt in (('C', events.t_c), ('E', events.t_e)):
            src = next((i[3] for i in events.impacts if i[0] == tt), None)
            if tt is not None and src == 'acc':
                self.timing.append((label, tt, sig_t))
        # the landing after E: how the tractor left the ROPS (thrown up by a springing ROPS, skipping
        # along the slope, or pivoting on) decides when it comes down again
        self.t_landing = None
        if events.t_e is not None:
            nxt = next((i for i in events.impacts if i[0] > events.t_e and i[3] == 'acc'), None)
            if nxt is not None:
                self.t_landing = nxt[0]
                self.timing.append(('L', nxt[0], float(np.hypot(sig_t, LANDING_TOL
                                                                 + LANDING_REL * (nxt[0] - events.t_e)))))
        ay = events.acc_sigma[1]
        self.sigma_tilt = float(np.hypot(ay / 9.81 / np.sqrt(max(events.n_still, 1)), TILT_TOL))
        self._cache = OrderedDict()

    def _bin(self, x):
        s = np.bincount(self.ids[self.good], weights=x[self.good], minlength=self.nb)
        return s[self.keep] / self.cnt[self.keep]

    @property
    def n_residuals(self):
        return int(self.keep.sum()) + len(self.timing) + 1

    def physics(self, values):
        key = tuple(round(values.get(k, np.nan), 12) if k in values else None for k in PHYSICS_KEYS)
        hit = self._cache.get(key)
        if hit is None:
            # up to the end of the compared window (plus the smoothing margin) and past the landing
            # after E by LANDING_SPAN
            span = max(self.t1 + 0.12, (self.t_landing or 0.0) + LANDING_SPAN) - values['t_release_abs']
            hit = run_physics(self.tractor, self.slope_deg, values, max(span, 0.5))
            self._cache[key] = hit
            if len(self._cache) > 48:
                self._cache.popitem(last=False)
        return hit

    def predict(self, values):
        """Binned model gyro reading (roll rate towards the downhill side) and the physics run."""
        phys = self.physics(values)
        grid, w = fine_rate(phys, values, self.t0, self.t1)
        y = measured(grid, w, values, self.ts)
        return self._bin(y), phys, (grid, w)

    def residuals(self, values):
        yb, phys, _ = self.predict(values)
        r = [(self.data_bins - yb) / self.sigma_bins]
        tr = []
        dur = values.get('ground_absorption.duration_s', 0.0)
        for label, tt, sig in self.timing:
            tm = {'C': phys.t_c, 'E': phys.t_e, 'L': phys.t_next}[label]
            if tm is None and label == 'L' and phys.t_e is not None:
                # no landing by the end of the run: it lands later than that (a bound, continuous)
                tm = float(phys.t[-1])
            if tm is None:
                tr.append(5.0)        # the model has no such impact: a large, bounded miss
                continue
            tm = values['t_release_abs'] + tm + (0.5 * dur if label == 'E' else 0.0)
            tr.append(float(np.clip((tm - tt) / sig, -50, 50)))
        r.append(np.array(tr))
        r.append(np.array([(phys.phi0 - self.ev.tilt) / self.sigma_tilt]))
        return np.concatenate(r)


def param_specs(names):
    specs = [(p.name, p) for p in NUISANCE if not (p.name == 'release_rate' and 'initial_velocity' in names)]
    for n in names:
        for p in BY_NAME[n].params:
            specs.append((f'{n}.{p.name}', p))
    return specs


def _values(problem, specs, x):
    v = {k: float(xi) for (k, _), xi in zip(specs, x)}
    v['t_release_abs'] = problem.ev.t_release + v['t_release']
    return v


def initial_alignment(problem, values):
    """Shift the model release so that its wheel impact C falls on the detected one."""
    v = dict(values)
    v['t_release_abs'] = problem.ev.t_release
    phys = problem.physics(v)
    target = problem.ev.t_c if problem.ev.t_c is not None else problem.ev.t_peak_rate
    t_model = phys.t_c if phys.t_c is not None else float(phys.t[np.argmax(phys.omega)])
    return target - t_model - problem.ev.t_release


def chi2_at(problem, names, values):
    """chi^2 of a model at given values, with the release re-aligned on the wheel impact."""
    specs = param_specs(names)
    x = [values.get(k, p.start) for k, p in specs]
    x[0] = initial_alignment(problem, _values(problem, specs, x))
    v = _values(problem, specs, x)
    r = problem.residuals(v)
    return float(r @ r), {k: xi for (k, _), xi in zip(specs, x)}


def scan_start(problem, names, base_values, points=GRID_POINTS):
    """Best starting point of a fit: the base solution, each candidate's own start, and a grid
    over the physics parameters (fits of impact laws are not convex: a bounce moves the next
    impact in time)."""
    specs = [(k, p) for k, p in param_specs(names) if k not in {q.name for q in NUISANCE}]
    trials = []
    grids = []
    for k, p in specs:
        if p.cheap or BY_NAME[k.split('.')[0]].kind == 'sensor':
            grids.append([base_values.get(k, p.start)])
        else:
            grids.append(sorted({p.base, p.start, *np.linspace(p.lower, p.upper, points).tolist()}))
    for combo in np.array(np.meshgrid(*grids, indexing='ij')).reshape(len(specs), -1).T if specs else [[]]:
        v = dict(base_values)
        for (k, _), x in zip(specs, combo):
            v[k] = float(x)
        trials.append(v)
    best = None
    for v in trials:
        c2, vals = chi2_at(problem, names, v)
        if best is None or c2 < best[0]:
            best = (c2, vals)
    return best[1]


def fit(problem, names, start=None, max_nfev=MAX_NFEV) -> FitResult:
    """Least-squares fit of the nuisance and the candidates' parameters."""
    specs = param_specs(names)
    x0 = []
    for k, p in specs:
        x0.append(start[k] if start and k in start else p.start)
    i_ln = [k for k, _ in specs].index('ln_delta')
    if not start or 'ln_delta' not in start:
        tilt_delta = problem.ev.tilt - problem.tractor.static_tip_angle
        x0[i_ln] = float(np.log(np.clip(tilt_delta, 2e-4, 0.05)))
    x0[0] = initial_alignment(problem, _values(problem, specs, x0))
    lo = np.array([p.lower for _, p in specs])
    hi = np.array([p.upper for _, p in specs])
    sc = np.array([p.scale for _, p in specs])
    x0 = np.clip(np.array(x0, float), lo + 1e-9 * sc, hi - 1e-9 * sc)
    ref = x0.copy()

    # Unknowns u = U0 + (x - ref) / scale: scipy's relative diff_step then gives a finite-difference
    # step of U0 * DIFF_STEP = 1e-3 of each parameter's scale.
    def fun(u):
        return problem.residuals(_values(problem, specs, ref + sc * (u - U0)))

    res = least_squares(fun, np.full(len(x0), U0), bounds=(U0 + (lo - ref) / sc, U0 + (hi - ref) / sc),
                        method='trf', diff_step=DIFF_STEP, max_nfev=max_nfev, x_scale=1.0)
    x = ref + sc * (res.x - U0)
    r = res.fun
    chi2 = float(r @ r)
    n, k = len(r), len(x)
    J = res.jac * 1.0
    try:
        cov_u = np.linalg.pinv(J.T @ J)
    except np.linalg.LinAlgError:
        cov_u = np.full((k, k), np.nan)
    s2 = max(1.0, chi2 / max(n - k, 1))
    cov = (sc[:, None] * cov_u * sc[None, :]) * s2
    sd = np.sqrt(np.clip(np.diag(cov), 0, None))
    with np.errstate(invalid='ignore', divide='ignore'):
        corr = cov / np.outer(sd, sd)
    keys = [kk for kk, _ in specs]
    values = _values(problem, specs, x)
    return FitResult(names=tuple(names), values=values, uncertainties=dict(zip(keys, sd.tolist())),
                     correlation=corr, keys=keys, chi2=chi2, n=n, k=k, bic=chi2 + k * np.log(n),
                     residuals=r, success=bool(res.success), nfev=int(res.nfev))
