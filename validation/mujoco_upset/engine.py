"""Run one upset in MuJoCo: hold, release, tip, impacts; IMU at the simulation rate and an energy ledger.

Energy accounting (the truth labels): at every step the power of each contact's constraint
force on the system is `f_r * (J_r . v)` per constraint row r (normal and the two tangential
rows of an elliptic friction cone), with `v` the mean of the generalised velocities before and
after the step (exact kinetic-energy bookkeeping for MuJoCo's semi-implicit Euler step). The
energy a contact takes out of the tractor is minus that power integrated over time, kept per
contact sphere and per direction (normal / tangential). The soil damper's dissipation is
booked the same way. A check: kinetic + potential energy + all dissipations stays equal to the
energy at the release (`ledger_residual_J`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import mujoco
import numpy as np

from upset_model import TIMESTEP, Physics, build_mjcf, hold_angle

CONTACTS = ('P1', 'P2', 'P3')


@dataclass
class Run:
    """Raw result of one MuJoCo upset, sampled at every simulation step."""

    t: np.ndarray                 # s, from the start of the hold
    gyro: np.ndarray              # (N, 3) rad/s, body axes (REP-103)
    acc: np.ndarray               # (N, 3) m/s^2, specific force, body axes
    roll: np.ndarray              # rad, REP-103 roll (hinge angle)
    phi: np.ndarray               # rad, planar roll angle towards the downhill side
    kinetic: np.ndarray           # J
    potential: np.ndarray         # J (gravity + soil spring)
    work: dict                    # 'P2.normal' etc. -> cumulative J taken out of the tractor, per step
    in_contact: dict              # 'P1'/'P2'/'P3' -> bool per step
    release_time: float
    xml: str = ''
    events: dict = field(default_factory=dict)


def simulate_upset(tractor, physics: Physics, imu_site, hold_s: float = 2.0,
                   after_rops_s: float = 1.5, t_max: float = 8.0) -> Run:
    """Hold the tractor `hold_s` past its tipping point, release, and run until `after_rops_s`
    after the ROPS first touches (or `t_max`)."""
    xml = build_mjcf(tractor, physics, imu_site)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    s = physics.s
    j_roll = m.joint('roll').qposadr[0]
    d.qpos[j_roll] = -s * hold_angle(physics)
    mujoco.mj_forward(m, d)
    geom_name = {m.geom(n).id: n for n in CONTACTS}
    soil_dof = m.joint('soil').dofadr[0] if physics.soil is not None else None
    keys = [f'{c}.{k}' for c in CONTACTS for k in ('normal', 'tangential')] + ['soil', 'hold']
    n_steps = int(round(t_max / TIMESTEP))
    nv = m.nv
    out_t, out_gyro, out_acc, out_roll, out_ke, out_pe = [], [], [], [], [], []
    work_rows = []
    contact_rows = []
    acc_work = dict.fromkeys(keys, 0.0)
    released = False
    first_rops = None
    events = {}
    release_step = int(round(hold_s / TIMESTEP))
    for step in range(n_steps):
        if step == release_step:
            d.eq_active[0] = 0
            d.qvel[m.joint('roll').dofadr[0]] = -s * physics.release_roll_rate
            mujoco.mj_forward(m, d)
            released = True
        v0 = d.qvel.copy()
        t_now = d.time
        mujoco.mj_step(m, d)
        # Sensors, energies, constraint forces and Jacobians now belong to the state at t_now.
        v_avg = 0.5 * (v0 + d.qvel)
        J = d.efc_J.reshape(-1, nv) if d.nefc else np.zeros((0, nv))
        power_rows = d.efc_force * (J @ v_avg) if d.nefc else np.zeros(0)
        touching = dict.fromkeys(CONTACTS, False)
        for i in range(d.ncon):
            con = d.contact[i]
            name = geom_name.get(con.geom1) or geom_name.get(con.geom2)
            if name is None or con.efc_address < 0:
                continue
            adr, dim = con.efc_address, con.dim
            p = power_rows[adr:adr + dim]
            acc_work[f'{name}.normal'] -= p[0] * TIMESTEP
            acc_work[f'{name}.tangential'] -= float(np.sum(p[1:])) * TIMESTEP
            if d.efc_force[adr] > 0:
                touching[name] = True
        for r in range(d.nefc):
            if d.efc_type[r] == mujoco.mjtConstraint.mjCNSTR_EQUALITY:
                acc_work['hold'] -= power_rows[r] * TIMESTEP
        if soil_dof is not None:
            acc_work['soil'] -= d.qfrc_damper[soil_dof] * v_avg[soil_dof] * TIMESTEP
        if released and touching['P3'] and first_rops is None:
            first_rops = t_now
        out_t.append(t_now)
        out_gyro.append(d.sensor('gyro').data.copy())
        out_acc.append(d.sensor('acc').data.copy())
        out_roll.append(d.qpos[j_roll])
        out_ke.append(d.energy[1])
        out_pe.append(d.energy[0])
        work_rows.append(dict(acc_work))
        contact_rows.append(touching)
        if first_rops is not None and t_now > first_rops + after_rops_s:
            break
    roll = np.array(out_roll)
    return Run(t=np.array(out_t), gyro=np.array(out_gyro), acc=np.array(out_acc), roll=roll,
               phi=-s * roll, kinetic=np.array(out_ke), potential=np.array(out_pe),
               work={k: np.array([w[k] for w in work_rows]) for k in keys},
               in_contact={c: np.array([r[c] for r in contact_rows]) for c in CONTACTS},
               release_time=release_step * TIMESTEP, xml=xml, events=events)


def energy_labels(run: Run) -> dict:
    """Truth energies of a run (J): kinetic energy before C, tyre loss at C, ROPS energy at E.

    Windows: impact C starts at the first step with the wheel-face sphere P2 loaded after the
    release, impact E at the first step with the ROPS sphere P3 loaded. The tyre loss is all
    the work taken out at the wheel spheres P1 and P2 from C until E; the ROPS energy is the
    normal-direction work absorbed at the ROPS sphere P3 from E to the end; the ROPS point's
    friction (sliding) work is booked apart, as is the soil's.
    """
    after = run.t >= run.release_time
    i_c = int(np.argmax(after & run.in_contact['P2']))
    i_e = int(np.argmax(after & run.in_contact['P3']))
    has_c = bool((after & run.in_contact['P2']).any())
    has_e = bool((after & run.in_contact['P3']).any())
    w = run.work
    last = len(run.t) - 1

    def before(key, i):     # work done by the steps before step i
        return float(w[key][i - 1]) if i > 0 else 0.0

    def between(key, i, j):  # work of steps i .. j-1
        return before(key, j) - before(key, i)

    i_r = int(np.argmax(after))
    total_start = run.kinetic[i_r] + run.potential[i_r]
    dissipated = sum(w[k][last] - before(k, i_r) for k in w)
    out = {
        'ke_before_wheel_impact_J': float(run.kinetic[i_c]) if has_c else None,
        'tyre_loss_J': None, 'e_rops_J': None,
        't_wheel_impact_s': float(run.t[i_c]) if has_c else None,
        't_rops_impact_s': float(run.t[i_e]) if has_e else None,
        'ledger_J': {k: float(w[k][last]) - before(k, i_r) for k in w},
        'ledger_residual_J': float(run.kinetic[last] + run.potential[last] + dissipated - total_start),
    }
    if has_c:
        end = i_e if has_e else last + 1
        out['tyre_loss_J'] = between('P1.normal', i_c, end) + between('P1.tangential', i_c, end) \
            + between('P2.normal', i_c, end) + between('P2.tangential', i_c, end)
    if has_e:
        out['e_rops_J'] = between('P3.normal', i_e, last + 1)
        out['rops_sliding_J'] = between('P3.tangential', i_e, last + 1)
        out['soil_J'] = between('soil', i_e, last + 1)
        out['ke_before_rops_impact_J'] = float(run.kinetic[i_e])
        # Peak of the ROPS normal work within the impact: what a springy ROPS stores at most.
        out['e_rops_peak_J'] = float(np.max(w['P3.normal'][i_e:]) - before('P3.normal', i_e))
    return out
