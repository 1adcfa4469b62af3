"""Time-domain upset with bounces: pivots, impacts and free flight between contacts.

`simulate()` follows the thesis chain P1 -> P2 -> P3 with one impact each. A compliant tyre
or a ROPS that springs back makes the body leave the ground after an impact, fly (constant
roll rate, ballistic cm) and land again, possibly on another point; a body that stops in F
swings back. `simulate_upset()` follows that: the body is always in one of two modes,

* pivot about a ground contact P_k: I_k dw/dt = -m g (cm - P_k)_x (eq. 5.4), ended by
  another body point reaching the slope (exact event location);
* flight: cm ballistic, roll rate constant, ended by the first body point reaching the slope,

and every contact goes through the impact law of that point (P1 and P2: the model's wheel
law, P3: its ROPS law, the tyre sidewall SW of `model.sidewall`, if any: its own law). A law
that returns the post-impact cm velocity with `separates` (e.g. `RestitutionImpact` with
restitution > 0) starts a flight; otherwise the body pivots
about the new contact with the law's roll rate, as in the chain model. Without bounces the
run equals `simulate()` (same laws, same events, same energies).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from rollover_monitor.physics.chain import G
from rollover_monitor.physics.geometry import cross, downhill, ground_normal, rotate
from rollover_monitor.physics.impacts import FreeBodyContext, ImpactContext, ImpactOutcome, simultaneous_impulses

MAX_IMPACTS = 40
_FALL_CACHE = {}   # first pivot phase (release -> first contact) by its inputs
FLIGHT_LOOKAHEAD = 0.5    # s: how far past t_end a flight is followed to its landing
SEPARATION_SPEED = 1e-3    # m/s: a contact point leaving faster than this has bounced


@dataclass(frozen=True)
class TyreSidewall:
    """An elastic tyre: the sidewall bulges `bulge` (m) out of the wheel face at the foot of the cm.

    A fourth contact point (SW) for `simulate_upset()`: it reaches the slope before the wheel
    face does, and its push runs along the ground normal close to the cm, so it changes the cm's
    normal velocity and leaves the roll rate almost alone. With `impact` a restitution law
    (`RestitutionImpact(e, loss_name='tyres')`) the tyre returns the normal approach speed of the
    sidewall times e and the tractor bounces off and flies, its roll rate kept, until the next
    point lands (the ROPS, or the stiff wheel edge P2). e = 0 is a hard bulge: the tractor pivots
    over the sidewall onto P2.
    """

    bulge: float
    impact: object
    name: str = 'tyre_sidewall'

    def point(self, tractor):
        """Table 6.1 point of the sidewall contact: the foot of the cm on the face P1-P2, pushed out."""
        p1 = np.asarray(tractor.lower_wheel_edge, float)
        p2 = np.asarray(tractor.upper_wheel_edge, float)
        u = (p2 - p1) / np.hypot(*(p2 - p1))
        foot = p1 + u * float((np.asarray(tractor.cm, float) - p1) @ u)
        return foot + self.bulge * np.array([-u[1], u[0]])


@dataclass
class UpsetRun:
    """Samples of one upset and its impacts. Angles rad, rates rad/s, energies J."""

    t: np.ndarray
    phi: np.ndarray
    omega: np.ndarray
    mode: np.ndarray                 # 'P1', 'P2', 'P3', 'SW' (pivot) or 'flight' or 'rest' per sample
    impacts: list = field(default_factory=list)   # dicts: t, point, ke_before, ke_after, losses, separates
    e_rops: float = 0.0              # ROPS energy of the first ROPS impact (E)
    tyre_loss: float = 0.0           # energy lost at the wheel contacts from C until the ROPS touches

    def first(self, point):
        return next((i for i in self.impacts if i['point'] == point), None)

    @property
    def wheel_impact(self):
        """The first wheel-face contact C: the upper wheel edge P2 or the tyre sidewall SW."""
        return next((i for i in self.impacts if i['point'] in ('P2', 'SW')), None)


def simulate_upset(model, slope: float, phi0: float, omega0: float = 0.0, t_end: float = 3.0,
                   dt: float = 0.002) -> UpsetRun:
    """Simulate from rotation about P1 at roll angle phi0 (rad) with roll rate omega0 until t_end."""
    tr = model.tractor
    pts = [np.asarray(p, float) for p in tr.contact_points]
    laws = [model.wheel_impact, model.wheel_impact, model.rops_impact]
    names = ['P1', 'P2', 'P3']
    sidewall = getattr(model, 'sidewall', None)
    if sidewall is not None:
        pts.append(np.asarray(sidewall.point(tr), float))
        laws.append(sidewall.impact)
        names.append('SW')
    npt = len(pts)
    cm_b = np.asarray(tr.cm, float)
    m, ic = tr.mass, tr.roll_inertia_cm
    n = np.array(ground_normal(slope), float)
    tg = np.array(downhill(slope), float)
    gvec = np.array([0.0, -G])

    def world(point_b, c, phi):
        d = rotate(point_b - cm_b, phi)
        return np.array([c[0] + d[0], c[1] + d[1]])

    def heights(c, phi):
        return np.array([world(p, c, phi) @ n for p in pts])

    rows_t, rows_phi, rows_w, rows_mode = [], [], [], []
    impacts = []
    # start: pivot about P1 at the world origin
    t0, phi, omega = 0.0, float(phi0), float(omega0)
    mode, pivot_k, pivot_w = 'pivot', 0, np.zeros(2)
    c = pivot_w + np.array(rotate(cm_b - pts[0], phi))
    v = None
    slide_speed = 0.0

    def record(tt, ph, ww, md):
        rows_t.extend(tt)
        rows_phi.extend(ph)
        rows_w.extend(ww)
        rows_mode.extend([md] * len(tt))

    steps = 0
    while t0 < t_end - 1e-9 and len(impacts) < MAX_IMPACTS and steps < 3 * MAX_IMPACTS:
        steps += 1
        if mode == 'rest':
            record([t0, t_end], [phi, phi], [0.0, 0.0], 'rest')
            break
        if mode == 'pivot':
            k, pk = pivot_k, pivot_w
            ik = tr.inertia_about(pts[k])
            arm_b = cm_b - pts[k]

            a0, a1, gk = float(arm_b[0]), float(arm_b[1]), m * G / ik

            def rhs(_t, y, a0=a0, a1=a1, gk=gk):   # eq. 5.4; the x of rotate(arm_b, phi), inlined
                return [y[1], -gk * (a0 * math.cos(y[0]) - a1 * math.sin(y[0]))]
            evs = []
            others = [j for j in range(npt) if j != k]
            n0, n1 = float(n[0]), float(n[1])
            for j in others:
                r0, r1 = (float(x) for x in pts[j] - pts[k])
                h0 = float(pk @ n) + 1e-9

                def ev(_t, y, r0=r0, r1=r1, h0=h0):   # height of point j: (pk + rotate(rel, phi)) . n
                    c, s_ = math.cos(y[0]), math.sin(y[0])
                    return h0 + (r0 * c - r1 * s_) * n0 + (r0 * s_ + r1 * c) * n1
                ev.terminal, ev.direction = True, -1
                evs.append(ev)
            key = None
            if not impacts:   # the fall from the release depends on neither impact law: reuse it
                key = (float(phi), float(omega), float(t_end), float(slope), float(m), float(ic),
                       tuple(np.concatenate(pts).tolist()), tuple(cm_b.tolist()))
            sol = _FALL_CACHE.get(key) if key else None
            if sol is None:
                sol = solve_ivp(rhs, (t0, t_end), [phi, omega], method='DOP853', rtol=1e-9, atol=1e-11,
                                events=evs, dense_output=True)
                if key:
                    _FALL_CACHE[key] = sol
                    if len(_FALL_CACHE) > 16:
                        _FALL_CACHE.pop(next(iter(_FALL_CACHE)))
            t1 = float(sol.t[-1])
            grid = np.arange(np.ceil(t0 / dt) * dt, t1, dt)
            grid = grid[grid > t0]
            ys = sol.sol(grid) if len(grid) else np.zeros((2, 0))
            record([t0] + list(grid) + [t1], [phi] + list(ys[0]) + [float(sol.y[0, -1])],
                   [omega] + list(ys[1]) + [float(sol.y[1, -1])], names[k])
            phi, omega, t0 = float(sol.y[0, -1]), float(sol.y[1, -1]), t1
            if sol.status != 1:
                break
            hit = others[next(i for i, te in enumerate(sol.t_events) if len(te))]
            arm_old = tuple(rotate(arm_b, phi))
            c = pk + np.array(arm_old)
            ctx_new = cm_b - pts[hit]
            ctx = ImpactContext(mass=m, inertia_cm=ic, omega=np.float64(omega), arm_old=arm_old,
                                arm_new=tuple(rotate(ctx_new, phi)), normal=tuple(n), tangent=tuple(tg))
            v = np.array(ctx.cm_velocity, float)
        elif mode == 'slide':
            k, anchor = pivot_k, pivot_w
            mu = float(laws[k].mu)
            r_b = cm_b - pts[k]

            def slide_forces(y, r_b=r_b, mu=mu):
                phi_, om_, sd = y[2], y[3], y[1]
                r = np.array(rotate(r_b, phi_))                      # contact point -> cm
                kr = np.array([-r[1], r[0]])
                f_dir = n - mu * np.sign(sd) * tg
                cc = cross(-r, f_dir)
                den = m * cc * (kr @ n) / ic - 1.0
                if abs(den) < 1e-3:        # singular (friction lock): no sliding solution
                    return -1.0, 0.0, 0.0
                nn = m * (gvec @ n + om_ ** 2 * (r @ n)) / den
                alpha = nn * cc / ic
                sdd = (m * (gvec @ tg) + m * om_ ** 2 * (r @ tg) + nn * (f_dir @ tg) - m * alpha * (kr @ tg)) / m
                return nn, alpha, sdd

            def rhs_s(_t, y):
                _, alpha, sdd = slide_forces(y)
                return [y[1], sdd, y[3], alpha]

            def stick(_t, y):
                return y[1]
            stick.terminal, stick.direction = True, 0

            def lift(_t, y):
                return slide_forces(y)[0]
            lift.terminal, lift.direction = True, -1
            evs = [stick, lift]
            others = [j for j in range(npt) if j != k]
            for j in others:
                rel = pts[j] - pts[k]

                def ev(_t, y, rel=rel):
                    d = rotate(rel, y[2])
                    return (anchor[0] + y[0] * tg[0] + d[0]) * n[0] + (anchor[1] + y[0] * tg[1] + d[1]) * n[1] + 1e-9
                ev.terminal, ev.direction = True, -1
                evs.append(ev)
            y0 = [0.0, slide_speed, phi, omega]
            if slide_forces(y0)[0] <= 0:   # the ground cannot hold the point: it leaves at once
                mode = 'flight'
                r = np.array(rotate(r_b, phi))
                v = slide_speed * tg + omega * np.array([-r[1], r[0]])
                c = anchor + r
                continue
            sol = solve_ivp(rhs_s, (t0, t_end), y0, method='DOP853', rtol=1e-8,
                            atol=1e-10, events=evs, dense_output=True)
            t1 = float(sol.t[-1])
            grid = np.arange(np.ceil(t0 / dt) * dt, t1, dt)
            grid = grid[grid > t0]
            ys = sol.sol(grid) if len(grid) else np.zeros((4, 0))
            record([t0] + list(grid) + [t1], [phi] + list(ys[2]) + [float(sol.y[2, -1])],
                   [omega] + list(ys[3]) + [float(sol.y[3, -1])], 'slide')
            yend = sol.y[:, -1]
            phi, omega, t0 = float(yend[2]), float(yend[3]), t1
            if sol.status != 1:
                break
            which = next(i for i, te in enumerate(sol.t_events) if len(te))
            p_k = anchor + yend[0] * tg
            r = np.array(rotate(r_b, phi))
            c = p_k + r
            v = yend[1] * tg + omega * np.array([-r[1], r[0]])
            if which == 0:          # the sliding point stops: it sticks, the body pivots about it
                mode, pivot_w = 'pivot', p_k
                continue
            if which == 1:          # the contact force would pull: the body lifts off
                mode = 'flight'
                continue
            hit = others[which - 2]
            ctx = FreeBodyContext(mass=m, inertia_cm=ic, omega=np.float64(omega), arm_old=(0.0, 0.0),
                                  arm_new=tuple(rotate(cm_b - pts[hit], phi)), normal=tuple(n),
                                  tangent=tuple(tg), velocity=tuple(v))
        else:   # flight
            def state(tau):
                return c + v * tau + 0.5 * gvec * tau * tau, phi + omega * tau
            # a flight under way at t_end is followed to its landing (at most FLIGHT_LOOKAHEAD on)
            taus = np.arange(dt / 4, t_end - t0 + FLIGHT_LOOKAHEAD, dt / 4)
            cs = c[None, :] + v[None, :] * taus[:, None] + 0.5 * gvec[None, :] * taus[:, None] ** 2
            phis = phi + omega * taus
            hs = np.stack([(cs[:, 0] + rotate(p - cm_b, phis)[0]) * n[0]
                           + (cs[:, 1] + rotate(p - cm_b, phis)[1]) * n[1] for p in pts], axis=1)
            below = hs < 0
            first = [int(np.argmax(below[:, j])) if below[:, j].any() else None for j in range(npt)]
            cand = [(taus[i], j) for j, i in enumerate(first) if i is not None]
            if not cand:
                record(list(t0 + taus[::4]), list(phis[::4]), [omega] * len(taus[::4]), 'flight')
                t0 = t_end
                break
            tau_hit, hit = min(cand)
            i_hit = int(np.searchsorted(taus, tau_hit))
            lo = taus[i_hit - 1] if i_hit > 0 else 0.0
            f = lambda tau, j=hit: float(heights(*state(tau))[j])  # noqa: E731
            tau = brentq(f, lo, tau_hit, xtol=1e-10) if f(lo) > 0 else tau_hit
            keep = taus < tau
            record([t0] + list(t0 + taus[keep][::4]) + [t0 + tau],
                   [phi] + list(phis[keep][::4]) + [phi + omega * tau],
                   [omega] * (2 + len(taus[keep][::4])), 'flight')
            c, phi = state(tau)
            v = v + gvec * tau
            t0 += tau
            ctx = FreeBodyContext(mass=m, inertia_cm=ic, omega=np.float64(omega), arm_old=(0.0, 0.0),
                                  arm_new=tuple(rotate(cm_b - pts[hit], phi)), normal=tuple(n),
                                  tangent=tuple(tg), velocity=tuple(v))
        # impact at body point `hit`
        ke_before = float(ctx.kinetic_energy)
        v_before = np.array(ctx.cm_velocity, float)
        out = laws[hit].apply(ctx)
        omega = float(out.omega)
        arm_new = np.array(ctx.arm_new)
        hit_w = c - arm_new
        resting = _pushed_in(pts, cm_b, c, phi, out, hit, n, heights(c, phi), ctx)
        if resting and hasattr(laws[hit], 'restitution'):
            # another point lies on the ground and this impact would push it in: solve both at once
            law = laws[hit]
            contacts = [(tuple(-arm_new), float(law.restitution), law.mu)]
            contacts += [(tuple(rotate(pts[j] - cm_b, phi)), 0.0, None) for j in resting]
            vel, omega, _ = simultaneous_impulses(m, ic, ctx.cm_velocity, float(ctx.omega), contacts, n, tg)
            ke_after_all = 0.5 * m * (vel[0] ** 2 + vel[1] ** 2) + 0.5 * ic * omega ** 2
            loss = max(ke_before - ke_after_all, 0.0)
            u_hit = np.array(vel) + omega * np.array([arm_new[1], -arm_new[0]])
            out = ImpactOutcome(omega=np.float64(omega), losses={law.loss_name: loss},
                                rops_energy=loss if law.loss_name == 'rops' else 0.0, velocity=vel,
                                separates=bool(u_hit @ n > SEPARATION_SPEED))
        if out.velocity is not None and out.separates:
            v = np.array(out.velocity, float)
            mode = 'flight'
            ke_after = 0.5 * m * float(v @ v) + 0.5 * ic * omega ** 2
        elif out.velocity is not None and getattr(laws[hit], 'mu', None) is not None and \
                abs(_tangential(out, arm_new, tg)) > SEPARATION_SPEED:
            # the point slides on: the body moves with the point on the ground under Coulomb friction
            v = np.array(out.velocity, float)
            mode, pivot_k, pivot_w = 'slide', hit, hit_w
            slide_speed = _tangential(out, arm_new, tg)
            ke_after = 0.5 * m * float(v @ v) + 0.5 * ic * omega ** 2
        else:
            mode, pivot_k, pivot_w = 'pivot', hit, hit_w
            ke_after = 0.5 * tr.inertia_about(pts[hit]) * omega ** 2
            # a body lying on two contacts with little motion left comes to rest
            h = heights(c, phi)
            if abs(omega) < 0.05 and any(abs(h[j]) < 1e-4 for j in range(npt) if j != hit):
                mode = 'rest'
        v_after = v if mode in ('flight', 'slide') else omega * np.array([-arm_new[1], arm_new[0]])
        impacts.append({'t': t0, 'point': names[hit], 'roll_deg': float(np.degrees(phi)),
                        'dv_cm': float(np.hypot(*(v_after - v_before))),
                        'ke_before': ke_before, 'ke_after': ke_after,
                        'losses': {k: float(x) for k, x in out.losses.items()},
                        'rops_energy': float(out.rops_energy), 'separates': mode == 'flight',
                        'omega_after': omega})
        record([t0], [phi], [omega], mode if mode != 'pivot' else names[hit])
    run = UpsetRun(t=np.array(rows_t), phi=np.array(rows_phi), omega=np.array(rows_w),
                   mode=np.array(rows_mode), impacts=impacts)
    first_rops = run.first('P3')
    run.e_rops = first_rops['rops_energy'] if first_rops else 0.0
    c = run.wheel_impact
    if c is not None:   # every wheel-contact loss from C until the ROPS touches (bounces included)
        t_e = first_rops['t'] if first_rops else np.inf
        run.tyre_loss = float(sum(sum(i['losses'].values()) for i in impacts
                                  if i['point'] != 'P3' and c['t'] <= i['t'] < t_e))
    return run


def _pushed_in(pts, cm_b, c, phi, out, hit, n, h, ctx):
    """Points other than `hit` lying on the ground that the impact's outcome drives into it."""
    if out.velocity is not None:
        v = np.asarray(out.velocity, float)
    else:   # a pivot law: rotation about the hit point
        arm = np.asarray(ctx.arm_new, float)
        v = np.array([-out.omega * arm[1], out.omega * arm[0]])
    w = float(out.omega)
    res = []
    for j in range(len(pts)):
        if j == hit or abs(h[j]) > 1e-6:
            continue
        r = np.array(rotate(pts[j] - cm_b, phi))
        u = v + w * np.array([-r[1], r[0]])
        if u @ n < -1e-6:
            res.append(j)
    return res


def _tangential(out, arm_new, tg):
    """Velocity of the contact point along the ground after an impact (positive downhill)."""
    v = np.asarray(out.velocity, float)
    r = -np.asarray(arm_new, float)     # cm -> contact point
    u = v + float(out.omega) * np.array([-r[1], r[0]])
    return float(u @ tg)
