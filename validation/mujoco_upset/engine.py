"""Run one upset in MuJoCo: hold, release, tip, impacts; IMU at the simulation rate and an energy ledger.

Energy accounting (the truth labels): at every step the power of each contact's constraint
force on the system is `f_r * (J_r . v)` per constraint row r (normal and the two tangential
rows of an elliptic friction cone), with `v` the mean of the generalised velocities before and
after the step (exact kinetic-energy bookkeeping for MuJoCo's semi-implicit Euler step). The
energy a contact takes out of the tractor is minus that power integrated over time, kept per
contact sphere and per direction (normal / tangential). The soil damper's dissipation is
booked the same way, and so is the work of the force that carries the soil plate's weight
(`soil_weight`). A check: kinetic + potential energy + all these works stays equal to the
energy at the release (`ledger_residual_J`).
"""
from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from upset_model import TIMESTEP, Physics, build_mjcf, hold_angle

CONTACTS = ('P1', 'P2', 'SW', 'P3')     # SW: the tyre sidewall (elastic tyre only)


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
    in_contact: dict              # 'P1'/'P2'/'SW'/'P3' -> bool per step
    release_time: float
    soil_sink: np.ndarray | None = None   # m, soil plate displacement into the ground
    cm_downhill: np.ndarray | None = None  # m, cm position along the slope, downhill positive
    xml: str = ''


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
    geom_name = {m.geom(n).id: n for n in CONTACTS if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n) >= 0}
    soil_dof = m.joint('soil').dofadr[0] if physics.soil is not None else None
    keys = [f'{c}.{k}' for c in CONTACTS for k in ('normal', 'tangential')] + ['soil', 'soil_weight', 'hold']
    n_steps = int(round(t_max / TIMESTEP))
    nv = m.nv
    out_t, out_gyro, out_acc, out_roll, out_ke, out_pe, out_soil = [], [], [], [], [], [], []
    soil_q = m.joint('soil').qposadr[0] if physics.soil is not None else None
    body = m.body('tractor').id
    slope = np.radians(physics.slope_deg)
    downhill = np.array([s * np.cos(slope), -np.sin(slope)])     # world (y, z)
    out_cm = []
    work_rows = []
    contact_rows = []
    acc_work = dict.fromkeys(keys, 0.0)
    released = False
    first_rops = None
    release_step = int(round(hold_s / TIMESTEP))
    for step in range(n_steps):
        if step == release_step:
            d.eq_active[0] = 0
            d.qvel[m.joint('roll').dofadr[0]] = -s * physics.release_roll_rate
            mujoco.mj_forward(m, d)
            released = True
        v0 = d.qvel.copy()
        t_now = d.time
        roll_now = float(d.qpos[j_roll])
        mujoco.mj_step(m, d)
        # Sensors, energies, positions, constraint forces and Jacobians now belong to the state
        # at t_now (qpos and qvel are already the next step's).
        v_avg = 0.5 * (v0 + d.qvel)
        J = d.efc_J.reshape(-1, nv) if d.nefc else np.zeros((0, nv))
        power_rows = d.efc_force * (J @ v_avg) if d.nefc else np.zeros(0)
        touching = dict.fromkeys(CONTACTS, False)
        for i in range(d.ncon):
            con = d.contact[i]
            name = geom_name.get(con.geom1, geom_name.get(con.geom2))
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
            # The soil carries its own weight (gravcomp): that force's work, not a loss.
            acc_work['soil_weight'] -= d.qfrc_gravcomp[soil_dof] * v_avg[soil_dof] * TIMESTEP
        if released and touching['P3'] and first_rops is None:
            first_rops = t_now
        out_t.append(t_now)
        out_gyro.append(d.sensor('gyro').data.copy())
        out_acc.append(d.sensor('acc').data.copy())
        out_roll.append(roll_now)
        out_ke.append(d.energy[1])
        out_pe.append(d.energy[0])
        out_cm.append(float(d.xipos[body][1:] @ downhill))
        if soil_q is not None:
            out_soil.append(-d.qpos[soil_q])
        work_rows.append(dict(acc_work))
        contact_rows.append(touching)
        if first_rops is not None and t_now > first_rops + after_rops_s:
            break
    roll = np.array(out_roll)
    return Run(t=np.array(out_t), gyro=np.array(out_gyro), acc=np.array(out_acc), roll=roll,
               phi=-s * roll, kinetic=np.array(out_ke), potential=np.array(out_pe),
               work={k: np.array([w[k] for w in work_rows]) for k in keys},
               in_contact={c: np.array([r[c] for r in contact_rows]) for c in CONTACTS},
               release_time=release_step * TIMESTEP, xml=xml,
               soil_sink=np.array(out_soil) if soil_q is not None else None,
               cm_downhill=np.array(out_cm))


IMPACT_GAP_S = 0.002      # contact gaps shorter than this belong to the same impact
IMPACT_MAX_S = 0.100      # an impact window ends at the latest this long after its first contact


def impact_end(run: Run, contact: str, start: int) -> int:
    """First step after the impact that starts at step `start` at sphere `contact`.

    The impact is the first contact interval (steps with the contact loaded), gaps shorter
    than IMPACT_GAP_S bridged, capped at IMPACT_MAX_S.
    """
    on = run.in_contact[contact]
    gap = int(round(IMPACT_GAP_S / TIMESTEP))
    cap = min(len(on), start + int(round(IMPACT_MAX_S / TIMESTEP)))
    j, last_on = start, start
    while j < cap and j - last_on <= gap:
        if on[j]:
            last_on = j
        j += 1
    return last_on + 1


def energy_labels(run: Run) -> dict:
    """Truth energies of a run (J): kinetic energy before C, tyre loss at C, ROPS energy at E.

    Impact C starts at the first step after the release with the wheel face loaded (edge P2 or
    the tyre sidewall), impact E at the first step with the ROPS sphere P3 loaded.

    * tyre loss: the work taken out at the wheel contacts (P1, P2, sidewall) from C until E,
      which is the energy balance of the tractor over that interval;
    * ROPS energy: the work taken out at the ROPS contact during the ROPS impact (its first
      contact interval, `impact_end`), normal and tangential together: the kinetic energy the
      impact removes, as the rigid model's ledger books `rops` for the ROPS impulse. Its normal
      part alone (the crushing work) is `e_rops_normal_J`;
    * ROPS sliding: the friction work at the ROPS contact after the impact (the rigid ledger's
      `sliding`); soil: the work of the soil damper from E on.
    """
    after = run.t >= run.release_time
    face = run.in_contact['P2'] | run.in_contact['SW']
    i_c = int(np.argmax(after & face))
    i_e = int(np.argmax(after & run.in_contact['P3']))
    has_c = bool((after & face).any())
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
        'cm_travel_downhill_m': float(run.cm_downhill[last] - run.cm_downhill[i_r]),
    }
    if has_c:
        end = i_e if has_e else last + 1
        out['tyre_loss_J'] = sum(between(f'{c}.{d}', i_c, end) for c in ('P1', 'P2', 'SW')
                                 for d in ('normal', 'tangential'))
    if has_e:
        i_x = impact_end(run, 'P3', i_e)
        normal = between('P3.normal', i_e, i_x)
        out['e_rops_J'] = normal + between('P3.tangential', i_e, i_x)
        out['e_rops_normal_J'] = normal
        out['rops_impact_duration_s'] = (i_x - i_e) * TIMESTEP
        out['rops_sliding_J'] = between('P3.tangential', i_x, last + 1)
        out['rops_after_impact_J'] = between('P3.normal', i_x, last + 1)
        out['soil_J'] = between('soil', i_e, last + 1)
        if run.soil_sink is not None:
            out['soil_max_sink_m'] = float(np.max(run.soil_sink[i_e:]))
        out['ke_before_rops_impact_J'] = float(run.kinetic[i_e])
        out['ke_after_rops_impact_J'] = float(run.kinetic[min(i_x, last)])
        # Peak of the ROPS normal work within the impact: what a springy ROPS holds at most.
        out['e_rops_peak_J'] = float(np.max(w['P3.normal'][i_e:i_x])) - before('P3.normal', i_e)
    return out
