"""Time-domain simulation of a lateral rollover, phases A-F, with an energy ledger.

The free phases (A/B about P1, D about P2, F about P3) integrate eq. 5.4,
I_k * d(omega)/dt = m g b(phi) + sum of effect torques, with scipy's DOP853 at tight
tolerances and exact event location for each contact; the impacts C and E apply the model's
laws. Every sample carries time, roll angle, roll rate, kinetic and potential energy, the
cumulative losses by name and the phase label, so a run can be compared with a recording
sample by sample. The ledger KE + PE + losses stays equal to the initial energy.

(The thesis integrates with forward Euler and the trapezoidal rule, eq. 5.32-5.33; a
higher-order integrator with event location gives the same physics without step-size bias.)
"""
from __future__ import annotations

import csv
from dataclasses import dataclass, field

import numpy as np
from scipy.integrate import solve_ivp

from rollover_monitor.errors import ModelError
from rollover_monitor.physics.chain import G
from rollover_monitor.physics.geometry import ContactChain, downhill, ground_normal
from rollover_monitor.physics.impacts import ImpactContext

LEDGER_FIXED = ('tyres', 'rops', 'ground', 'sliding')


@dataclass
class Trajectory:
    """Samples of one simulated rollover. Angles in rad, energies in J."""

    slope: float
    t: np.ndarray
    phi: np.ndarray          # roll angle towards the downhill side, from upright on flat ground
    omega: np.ndarray        # roll rate, rad/s
    ke: np.ndarray
    pe: np.ndarray           # relative to the start
    phase: np.ndarray        # 'A'..'F' per sample
    losses: dict             # ledger name -> cumulative J per sample
    events: list = field(default_factory=list)
    outcome: str = ''        # 'continuous rolling', 'non-continuous rolling', 'stopped on the wheel face', 'no tip'
    e_rops: float = 0.0
    energy_start: float = 0.0

    @property
    def ke_max(self) -> float:
        return float(self.ke.max())

    @property
    def continuous(self) -> bool:
        return self.outcome == 'continuous rolling'

    def ledger_residual(self) -> np.ndarray:
        """Relative closure error of KE + PE + losses at every sample."""
        total = self.ke + self.pe + sum(self.losses.values())
        scale = max(float(np.max(self.ke + sum(self.losses.values()))), 1.0)
        return np.abs(total - self.energy_start) / scale

    def write_csv(self, path) -> None:
        names = list(self.losses)
        with open(path, 'w', newline='') as fh:
            w = csv.writer(fh)
            w.writerow(['t_s', 'phase', 'roll_deg', 'roll_rate_rad_s', 'kinetic_J', 'potential_J']
                       + [f'loss_{n}_J' for n in names])
            for i in range(len(self.t)):
                w.writerow([f'{self.t[i]:.6f}', self.phase[i], f'{np.degrees(self.phi[i]):.6f}',
                            f'{self.omega[i]:.6f}', f'{self.ke[i]:.6f}', f'{self.pe[i]:.6f}']
                           + [f'{self.losses[n][i]:.6f}' for n in names])


def simulate(model, slope: float, phi0: float | None = None, omega0: float = 0.01,
             dt: float = 0.002, t_max: float = 20.0) -> Trajectory:
    """Simulate one rollover on `slope` (rad) from roll angle phi0 with roll rate omega0.

    phi0 defaults to the static tipping point (cm over P1). A positive omega0 rolls downhill.
    """
    if not 0.0 <= slope < np.radians(60):
        raise ModelError(f'slope must be within [0, 60) degrees, got {np.degrees(slope):.2f}')
    if dt <= 0:
        raise ModelError('dt must be positive')
    t_ = model.tractor
    mg = t_.mass * G
    chain = ContactChain(t_.contact_points, t_.cm, np.float64(slope))
    inertia = [t_.inertia_about(p) for p in t_.contact_points]
    effects = list(model.effects)
    names = list(LEDGER_FIXED) + [e.name for e in effects]
    losses = {n: 0.0 for n in names}
    top = [float(chain.top(k)) for k in range(3)]
    phi = top[0] if phi0 is None else float(phi0)
    omega = float(omega0)
    y_start = float(chain.cm_height(0, phi))
    energy_start = 0.5 * inertia[0] * omega ** 2
    rows = []   # (t, phi, omega, ke, pe, phase, losses)
    events = []
    t0 = 0.0
    outcome = 'no tip'

    def pe_of(k, ph):
        return mg * (float(chain.cm_height(k, ph)) - y_start)

    def label(k, ph):
        return ('A' if ph < top[0] else 'B') if k == 0 else 'D' if k == 1 else 'F'

    for k in range(3):
        ik = inertia[k]

        def rhs(_t, y, k=k, ik=ik):
            ph, om = y[0], y[1]
            arm = chain.cm_arm(k, ph)
            lab = label(k, ph)
            taus = [e.torque(lab, ph, om) for e in effects]
            domega = (-mg * arm[0] + sum(taus)) / ik
            return [om, domega] + [-tau * om for tau in taus]

        ev = []
        if k < 2:
            phi_contact = float(chain.contact[k])

            def contact(_t, y, pc=phi_contact):
                return y[0] - pc
            contact.terminal, contact.direction = True, 1
            ev.append(contact)
        else:
            def over_top(_t, y):
                return y[0] - top[2]
            over_top.terminal, over_top.direction = True, 1
            ev.append(over_top)

        def stopped(_t, y):
            return y[1]
        stopped.terminal, stopped.direction = True, -1
        ev.append(stopped)
        if k == 2 and phi >= top[2]:
            outcome = 'continuous rolling'
            rows.append((t0, phi, omega, 0.5 * ik * omega ** 2, pe_of(k, phi), 'F', dict(losses)))
            break
        y0 = [phi, omega] + [losses[e.name] for e in effects]
        sol = solve_ivp(rhs, (t0, t0 + t_max), y0, method='DOP853', rtol=1e-11, atol=1e-12,
                        events=ev, dense_output=True)
        t_end = float(sol.t[-1])
        # Samples on the global grid k * dt (so runs line up with a recording), plus the phase's end.
        first = 0 if not rows else int(np.floor(t0 / dt)) + 1
        grid = dt * np.arange(first, int(np.ceil(t_end / dt)))
        grid = grid[grid < t_end]
        for tt in list(grid) + [t_end]:
            y = sol.sol(tt) if tt < t_end else sol.y[:, -1]
            ls = dict(losses)
            for j, e in enumerate(effects):
                ls[e.name] = float(y[2 + j])
            rows.append((float(tt), float(y[0]), float(y[1]), 0.5 * ik * y[1] ** 2, pe_of(k, y[0]),
                         label(k, y[0]), ls))
        yend = sol.y[:, -1]
        phi, omega = float(yend[0]), float(yend[1])
        for j, e in enumerate(effects):
            losses[e.name] = float(yend[2 + j])
        t0 = t_end
        hit = sol.status == 1 and len(sol.t_events[0]) > 0
        if not hit:
            if k == 0:
                outcome = 'no tip' if phi < top[0] else 'stopped on the wheel face'
            elif k == 1:
                outcome = 'stopped on the wheel face'
            else:
                outcome = 'non-continuous rolling'
            if sol.status == 0:
                outcome += ' (t_max reached)'
            break
        if k == 2:
            outcome = 'continuous rolling'
            break
        # Impact C (k = 0) or E (k = 1).
        law = model.wheel_impact if k == 0 else model.rops_impact
        ctx = ImpactContext(mass=t_.mass, inertia_cm=t_.roll_inertia_cm, omega=np.float64(omega),
                            arm_old=chain.cm_arm(k, phi), arm_new=chain.cm_arm(k + 1, phi),
                            normal=ground_normal(chain.slope), tangent=downhill(chain.slope))
        ke_before = 0.5 * ik * omega ** 2
        out = law.apply(ctx)
        for name, value in out.losses.items():
            losses[name] = losses.get(name, 0.0) + float(value)
        omega = float(out.omega)
        ke_after = 0.5 * inertia[k + 1] * omega ** 2
        phase = 'C' if k == 0 else 'E'
        events.append({'phase': phase, 't': t0, 'roll_deg': float(np.degrees(phi)), 'law': law.name,
                       'ke_before': ke_before, 'ke_after': ke_after,
                       'losses': {n: float(v) for n, v in out.losses.items()}})
        rows.append((t0, phi, omega, ke_after, pe_of(k + 1, phi), phase, dict(losses)))
        if omega <= 0:
            outcome = 'stopped on the wheel face' if k == 0 else 'non-continuous rolling'
            break
    arr = lambda i: np.array([r[i] for r in rows], dtype=float)  # noqa: E731
    names += [n for n in losses if n not in names]      # ledger entries a law adds (e.g. axis_change)
    loss_series = {n: np.array([r[6].get(n, 0.0) for r in rows]) for n in names}
    e_rops = float(loss_series['rops'][-1])
    return Trajectory(slope=float(slope), t=arr(0), phi=arr(1), omega=arr(2), ke=arr(3), pe=arr(4),
                      phase=np.array([r[5] for r in rows]), losses=loss_series, events=events,
                      outcome=outcome, e_rops=e_rops, energy_start=energy_start)
