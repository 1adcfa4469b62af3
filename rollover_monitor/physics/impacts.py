"""Impact laws for the contact changes C (wheel face) and E (ROPS), thesis section 5.3.2.

An impact law is an object with a `name` and `apply(ctx) -> ImpactOutcome`. The model
holds one law per impact, so a law can be swapped or refitted by name. All laws broadcast
over numpy arrays (one entry per scenario).

Sign convention of the elastic factor (the thesis uses two, see docs/physics.md):
`ke` in [0, 1], chapter 6's reading. ke = 0 is the hard impact: the angular momentum about
the new contact is conserved with the full cm velocity (eq. 2.10). ke = 1 is elastic: the
ground-normal component of the cm velocity is reversed before the balance (eq. 5.17-5.19).
In between, the normal component is scaled by (1 - 2 ke). Chapter 5's k_e relates as
k_e(chapter 5) = 1 - 2 ke (+1 inelastic, -1 elastic).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rollover_monitor.physics.geometry import cross


@dataclass
class ImpactContext:
    """State just before an impact. Vectors are world (x, y) pairs of arrays."""

    mass: float
    inertia_cm: float
    omega: np.ndarray          # rad/s about the old pivot (positive = rolling downhill)
    arm_old: tuple             # cm - old pivot
    arm_new: tuple             # cm - new pivot
    normal: tuple              # ground normal, out of the ground
    tangent: tuple             # along the ground, downhill

    @property
    def cm_velocity(self):
        """v_cm = omega z x arm_old (rotation about the old pivot)."""
        return -self.omega * self.arm_old[1], self.omega * self.arm_old[0]

    @property
    def inertia_new(self):
        return self.inertia_cm + self.mass * (self.arm_new[0] ** 2 + self.arm_new[1] ** 2)

    @property
    def inertia_old(self):
        return self.inertia_cm + self.mass * (self.arm_old[0] ** 2 + self.arm_old[1] ** 2)

    @property
    def kinetic_energy(self):
        return 0.5 * self.inertia_old * self.omega ** 2


@dataclass
class ImpactOutcome:
    """State just after an impact: rotation about the new pivot and where the energy went."""

    omega: np.ndarray                       # rad/s about the new pivot
    losses: dict = field(default_factory=dict)  # ledger name -> J dissipated in the impact
    sliding_energy: np.ndarray | float = 0.0    # J of translation kept as sliding along the ground
    rops_energy: np.ndarray | float = 0.0       # J absorbed by the ROPS in this impact
    velocity: tuple | None = None               # cm velocity after the impact (laws that compute it)
    separates: bool = False                     # the contact point leaves the ground (a bounce)


def _momentum_balance(ctx: ImpactContext, v):
    """Angular velocity about the new pivot from L conserved about it (eq. 2.10 / 5.18)."""
    L = ctx.inertia_cm * ctx.omega + ctx.mass * cross(ctx.arm_new, v)
    return L / ctx.inertia_new


@dataclass
class _ContactFrame:
    """A free planar body meeting the ground at one point: what every impulse law at that point needs.

    r: cm -> contact point; un, ut: the contact point's velocity along the ground normal and
    tangent; k_nn, k_tt, k_nt: the contact velocity change per unit impulse (Delassus matrix).
    Broadcasts over arrays like the laws.
    """

    ctx: ImpactContext
    r: tuple
    un: np.ndarray
    ut: np.ndarray
    k_nn: np.ndarray
    k_tt: np.ndarray
    k_nt: np.ndarray

    @classmethod
    def of(cls, ctx: ImpactContext) -> '_ContactFrame':
        m, ic = ctx.mass, ctx.inertia_cm
        v, w = ctx.cm_velocity, ctx.omega
        r = (-ctx.arm_new[0], -ctx.arm_new[1])
        n, t = ctx.normal, ctx.tangent
        u = (v[0] - w * r[1], v[1] + w * r[0])
        rn, rt = cross(r, n), cross(r, t)
        return cls(ctx, r, u[0] * n[0] + u[1] * n[1], u[0] * t[0] + u[1] * t[1],
                   1 / m + rn * rn / ic, 1 / m + rt * rt / ic, rn * rt / ic)

    @property
    def det(self):
        return self.k_nn * self.k_tt - self.k_nt * self.k_nt

    def after(self, pn, pt):
        """cm velocity (vx, vy), roll rate and kinetic energy after the impulses pn (normal), pt (tangential)."""
        ctx = self.ctx
        n, t = ctx.normal, ctx.tangent
        m, ic = ctx.mass, ctx.inertia_cm
        v = ctx.cm_velocity
        px, py = pn * n[0] + pt * t[0], pn * n[1] + pt * t[1]
        vx, vy = v[0] + px / m, v[1] + py / m
        omega = ctx.omega + cross(self.r, (px, py)) / ic
        return vx, vy, omega, 0.5 * m * (vx * vx + vy * vy) + 0.5 * ic * omega ** 2


def _rops_losses(loss, ground_absorption):
    """Ledger of a ROPS impact loss split with the ground by k_g (eq. 5.38): (losses, rops energy)."""
    kg = np.asarray(ground_absorption, float)
    return {'rops': loss * (1 - kg), 'ground': loss * kg}, loss * (1 - kg)


@dataclass
class HardImpact:
    """Totally inelastic impact: angular momentum about the new contact conserved (eq. 2.10, 5.12-5.15).

    The loss goes to `loss_name` (e.g. 'tyres' at C). With `rops=True` it counts as ROPS
    energy, split with the ground by `ground_absorption` (eq. 5.38 with no translation).
    """

    loss_name: str = 'tyres'
    rops: bool = False
    ground_absorption: float | np.ndarray = 0.0
    name: str = 'hard'

    def apply(self, ctx: ImpactContext) -> ImpactOutcome:
        omega = _momentum_balance(ctx, ctx.cm_velocity)
        loss = ctx.kinetic_energy - 0.5 * ctx.inertia_new * omega ** 2
        if not self.rops:
            return ImpactOutcome(omega=omega, losses={self.loss_name: loss})
        losses, rops = _rops_losses(loss, self.ground_absorption)
        return ImpactOutcome(omega=omega, losses=losses, rops_energy=rops)


@dataclass
class ElasticTyreImpact:
    """Wheel-face impact with tyre elasticity `ke` (eq. 5.16-5.22, chapter 6 convention).

    The cm velocity keeps its component along the ground; its ground-normal component is
    scaled by (1 - 2 ke) (ke = 0: hard, ke = 1: reversed) before the angular-momentum
    balance about the new contact. The kinetic energy lost goes to 'tyres'. A combination
    that would create energy (possible only for unusual geometry) is capped at no loss.
    """

    ke: float | np.ndarray = 0.9
    name: str = 'tyre_elasticity'

    def apply(self, ctx: ImpactContext) -> ImpactOutcome:
        ke = np.asarray(self.ke, float)
        v = ctx.cm_velocity
        vn = v[0] * ctx.normal[0] + v[1] * ctx.normal[1]
        scale = -2.0 * ke * vn
        v_after = (v[0] + scale * ctx.normal[0], v[1] + scale * ctx.normal[1])
        omega = _momentum_balance(ctx, v_after)
        ke_before = ctx.kinetic_energy
        ke_after = 0.5 * ctx.inertia_new * omega ** 2
        capped = ke_after > ke_before
        if np.any(capped):
            omega = np.where(capped, np.sign(omega) * np.sqrt(2 * ke_before / ctx.inertia_new), omega)
            ke_after = np.where(capped, ke_before, ke_after)
        return ImpactOutcome(omega=omega, losses={'tyres': ke_before - ke_after})


@dataclass
class SlidingRopsImpact:
    """ROPS impact with translation and Coulomb friction (the thesis' mixed model, eq. 5.25-5.38).

    Physical reading of eq. 5.27-5.30 taken here: the ROPS point receives a normal impulse
    that stops its motion into the ground (no bounce) and a tangential friction impulse
    bounded by `mu` times the normal one. If that bound suffices the ROPS point sticks and
    the law equals the hard impact (eq. 2.10); otherwise the ROPS slides and the tractor
    keeps a translation along the ground. The kinetic energy lost in the impulse is the
    energy absorbed at the contact: a share `ground_absorption` (k_g) goes to the ground,
    the rest to the ROPS (eq. 5.38). After the impact the tractor rotates about the ROPS
    point with the post-impact angular velocity; the remaining translational energy
    (eq. 5.30) is booked as 'sliding' and dissipated by ground friction while the ROPS
    slides (it is not absorbed by the ROPS).
    """

    mu: float | np.ndarray = 0.5
    ground_absorption: float | np.ndarray = 0.0
    name: str = 'rops_sliding'

    def apply(self, ctx: ImpactContext) -> ImpactOutcome:
        mu = np.asarray(self.mu, float)
        f = _ContactFrame.of(ctx)
        un, ut, k_nn, k_tt, k_nt = f.un, f.ut, f.k_nn, f.k_tt, f.k_nt
        pn_stick = (-un * k_tt + ut * k_nt) / f.det
        pt_stick = (-ut * k_nn + un * k_nt) / f.det
        sticks = np.abs(pt_stick) <= mu * pn_stick
        direction = np.sign(pt_stick)
        pn_slide = -un / (k_nn + k_nt * direction * mu)
        pn = np.where(sticks, pn_stick, pn_slide)
        pt = np.where(sticks, pt_stick, direction * mu * pn_slide)
        _, _, omega, ke_after = f.after(pn, pt)
        impact_loss = ctx.kinetic_energy - ke_after
        ke_rot = 0.5 * ctx.inertia_new * omega ** 2
        over = ke_rot > ke_after
        if np.any(over):   # rotation about the contact cannot carry more than the body has
            omega = np.where(over, np.sign(omega) * np.sqrt(2 * ke_after / ctx.inertia_new), omega)
            ke_rot = np.where(over, ke_after, ke_rot)
        sliding = ke_after - ke_rot
        losses, rops = _rops_losses(impact_loss, self.ground_absorption)
        return ImpactOutcome(omega=omega, losses={**losses, 'sliding': sliding},
                             sliding_energy=sliding, rops_energy=rops)


def hard_rops(ground_absorption=0.0) -> HardImpact:
    """The hard ROPS impact of the inelastic and elastic cases of Table 6.2."""
    return HardImpact(loss_name='rops', rops=True, ground_absorption=ground_absorption, name='hard_rops')


IMPACT_LAWS = {
    'hard': lambda tractor: HardImpact(),
    'tyre_elasticity': lambda tractor: ElasticTyreImpact(ke=tractor.impact.tyre_elasticity),
    'hard_rops': lambda tractor: hard_rops(tractor.impact.ground_absorption),
    'rops_sliding': lambda tractor: SlidingRopsImpact(mu=tractor.impact.rops_friction,
                                                      ground_absorption=tractor.impact.ground_absorption),
}



@dataclass
class FreeBodyContext(ImpactContext):
    """State just before an impact of a body that is not rotating about a ground contact (in flight).

    `velocity` is the cm velocity; `omega` the body's angular velocity; `arm_old` is unused.
    """

    velocity: tuple = (0.0, 0.0)

    @property
    def cm_velocity(self):
        return self.velocity

    @property
    def kinetic_energy(self):
        v = self.velocity
        return 0.5 * self.mass * (v[0] * v[0] + v[1] * v[1]) + 0.5 * self.inertia_cm * self.omega ** 2


@dataclass
class RestitutionImpact:
    """Impact of a contact point with Newton restitution and Coulomb friction (free-body impulses).

    The contact point leaves the ground with `-restitution` times its normal approach velocity
    (0: plastic, the hard impact of eq. 2.10; up to 1: elastic). Tangentially it sticks, or
    with a finite `mu` it slides under a friction impulse bounded by `mu` times the normal
    impulse (the reading of eq. 5.27-5.31 in `SlidingRopsImpact`). Impulses are solved with the
    2x2 contact (Delassus) matrix of the free planar body, so the law also applies to a body
    arriving in flight (`FreeBodyContext`). With restitution the point separates and the
    body bounces: a compliant, lightly damped tyre at the wheel face (C), a ROPS that springs
    back (E). The kinetic energy lost is booked as `loss_name` ('tyres' or 'rops'; ROPS
    losses split with the ground by `ground_absorption`, eq. 5.38). With restitution 0 and
    mu None it equals `HardImpact`; with restitution 0 and a finite mu, `SlidingRopsImpact`.

    `convex=True` takes the convex relaxation of Coulomb's law (Anitescu) used by MuJoCo and
    other optimisation-based simulators: a sliding point leaves the ground with a normal speed
    of mu times its slip speed instead of none, so a sliding ROPS skips off the slope.
    """

    restitution: float = 0.0
    mu: float | None = None
    loss_name: str = 'rops'
    ground_absorption: float = 0.0
    convex: bool = False
    name: str = 'restitution'

    def apply(self, ctx: ImpactContext) -> ImpactOutcome:
        e = float(self.restitution)
        f = _ContactFrame.of(ctx)
        un, ut, k_nn, k_tt, k_nt = f.un, f.ut, f.k_nn, f.k_tt, f.k_nt
        dn = -(1 + e) * un                            # wanted normal velocity change
        pn = (dn * k_tt + ut * k_nt) / f.det
        pt = (-ut * k_nn - dn * k_nt) / f.det
        if self.mu is not None and abs(pt) > self.mu * pn:
            direction = np.sign(pt)
            mu = self.mu
            if self.convex:
                # convex relaxation: a sliding point leaves with normal speed mu * |slip speed|;
                # the slip runs against the friction impulse: u_t' = -direction * |u_t'|
                a = k_nn + k_nt * direction * mu
                b = k_nt + k_tt * direction * mu
                pn = -(un * (1 + e) + mu * direction * ut) / (a + mu * direction * b)
                pn = max(pn, dn / a)
            else:
                pn = dn / (k_nn + k_nt * direction * mu)
            pt = direction * mu * pn
        vx, vy, omega, ke_after = f.after(pn, pt)
        loss = max(float(ctx.kinetic_energy - ke_after), 0.0)
        r, n = f.r, ctx.normal
        un_after = (vx - omega * r[1]) * n[0] + (vy + omega * r[0]) * n[1]
        if self.loss_name == 'rops':
            losses, rops = _rops_losses(loss, self.ground_absorption)
        else:
            losses, rops = {self.loss_name: loss}, 0.0
        return ImpactOutcome(omega=np.float64(omega), losses=losses, rops_energy=float(rops),
                             velocity=(float(vx), float(vy)), separates=bool(un_after > 1e-3))


def simultaneous_impulses(mass, inertia_cm, velocity, omega, contacts, normal, tangent, iterations=60):
    """Impulses of several contact points at once (projected Gauss-Seidel, accumulated impulses).

    `contacts`: list of (r, restitution, mu) with r = contact point - cm (world) and mu None for
    sticking. Each point's normal impulse is >= 0 and brings its normal velocity to
    -restitution times its approach velocity (if it was approaching), its tangential impulse
    is bounded by mu times the normal one. Used when a point hits while another one is still
    on the ground (the ROPS hits while the wheel face lies on the slope), so that the resting
    contact takes its share of the impact instead of being pushed into the ground.
    Returns (velocity, omega, impulses as [(p_n, p_t)]).
    """
    n = np.asarray(normal, float)
    t = np.asarray(tangent, float)
    v = np.asarray(velocity, float).copy()
    w = float(omega)

    def point_velocity(r):
        return v + w * np.array([-r[1], r[0]])

    target = []
    for r, e, _ in contacts:
        un = float(point_velocity(r) @ n)
        target.append(-e * un if un < 0 else 0.0)
    acc = [[0.0, 0.0] for _ in contacts]
    for _ in range(iterations):
        for i, (r, _e, mu) in enumerate(contacts):
            rn, rt = cross(r, n), cross(r, t)
            k_nn = 1 / mass + rn * rn / inertia_cm
            k_tt = 1 / mass + rt * rt / inertia_cm
            u = point_velocity(r)
            # normal
            dpn = (target[i] - float(u @ n)) / k_nn
            pn_new = max(acc[i][0] + dpn, 0.0)
            dpn = pn_new - acc[i][0]
            acc[i][0] = pn_new
            imp = dpn * n
            v += imp / mass
            w += cross(r, imp) / inertia_cm
            # tangential
            u = point_velocity(r)
            dpt = -float(u @ t) / k_tt
            limit = np.inf if mu is None else mu * acc[i][0]
            pt_new = float(np.clip(acc[i][1] + dpt, -limit, limit))
            dpt = pt_new - acc[i][1]
            acc[i][1] = pt_new
            imp = dpt * t
            v += imp / mass
            w += cross(r, imp) / inertia_cm
    return (float(v[0]), float(v[1])), w, [tuple(a) for a in acc]
