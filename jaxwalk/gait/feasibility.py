"""Torque and speed feasibility of a planned walk, before it runs (host: NumPy + MuJoCo C).

Thesis 7.3/7.4 name the two ways a plan breaks the real robot: joint velocities too high for big
steps, and knee torques past what the DYNAMIXEL PRO can give on stairs (the support knee shut down
in 6.4.2). :func:`plan_torques` predicts, for every step of a plan and every leg joint, the peak
torque and speed the planned motion needs; :func:`check_torques` refuses a plan that needs more than
the servo's peak torque (``model.actuator_forcerange``), naming the step, its support and the joint.

Method (inverse dynamics of the planned motion, floating base, contact wrench distributed):

1. The reference: :func:`jaxwalk.gait.numpy_generator.generate_numpy` (the same GPG the rollouts run,
   S_global, one sample per 8 ms tick), optionally with the balance controller's constant CoB
   offset ``cob_offset`` (its ``cob_x/y_offset_m``, robot frame).
2. The joint trajectory: :func:`jaxwalk.kinematics.legs_ik` of the planned CoB and feet poses; the
   floating base is the pelvis, ``p_pelvis = p_cob + R_cob (0, 0, 0.093)``, ``R_pelvis = R_cob``
   (the walking module's CoB frame is the hip-centre frame, :mod:`jaxwalk.kinematics`); the rubber
   sole's hinges at 0. The planned feet poses are recovered by MuJoCo's own forward kinematics
   (checked by ``tests/test_gait_feasibility.py``).
3. Velocities and accelerations by central finite differences (``mj_differentiatePos``, so the
   base quaternion is differentiated on the manifold), the accelerations then averaged over
   ``smooth`` s (default 40 ms, about the servo position loop's time constant ``1 / K_pp`` = 31 ms):
   a kink of the reference (a Virtual Slope switch, a swing phase boundary) is a velocity step
   that no position servo follows in one tick; its one-tick finite difference is not a torque the
   plan needs. ``smooth=0`` keeps the raw differences.
4. ``mj_inverse`` with contacts and other constraints disabled gives ``qfrc_inverse``: the
   generalized forces that produce the motion, including the 6 of the floating base, which only
   the ground can supply. They are turned into the net ground wrench ``(F, M)`` (``A^T w =
   qfrc_base``, ``A`` the pelvis Jacobian's base columns).
5. Distribution over the feet: the swing foot carries nothing (SSP: the support foot takes the whole
   wrench). In double support (DSP and STANDING steps) the wrench is split by the position of the
   net centre of pressure (the ZMP the planned motion itself produces, on the plane of the mean sole
   height) projected on the segment between the two sole points: ``a_r = 1 - a_l``, foot i gets
   ``F_i = a_i F`` and the moment ``N_i = a_i (M - z_a x F)`` about its sole point, ``z_a = a_r p_r +
   a_l p_l``, which sums to the net wrench exactly. **Approximation**: a real DSP is statically
   indeterminate; its split depends on the sole compliance and the balance controller (the thesis'
   DSP force control aims at the same ZMP-based ratio, ROBOTIS ``f_des``). Impacts are not modelled
   (the improved swing lands at zero velocity, eq. 3.7).
6. Joint torques: ``tau = qfrc_inverse - sum_i J_i^T (F_i, N_i)`` (``J_i`` the 6 x nv Jacobian of the
   sole point on the foot link, ``mj_jac``), i.e. the stance leg's torques by the Jacobian transpose of
   its ground wrench plus the inverse dynamics of the whole tree. The base rows of ``tau`` vanish to
   round-off (reported as ``base_residual``). Armature (reflected rotor inertia) and joint damping
   are in ``qfrc_inverse``; the servos' friction loss (0.5 N m) is not.

Speed: the peak |qdot| per step and joint, against the H54 no-load speed (``jaxwalk.servo.NO_LOAD_SPEED``,
33.1 rev/min = 3.47 rad/s) and the speed-torque line of :mod:`jaxwalk.servo` (motoring torque at speed
``<= k_s (w0 - |qdot|)``), reported, refused only with ``check_speed``.

Everything here is open loop: the torques the *plan* needs on the nominal model, not those the
closed loop with the balance controller, the model errors and the servo lag will draw.
"""

from __future__ import annotations

from typing import NamedTuple, Optional

import mujoco
import numpy as np

from jaxwalk import servo as SV
from jaxwalk.gait.generator import GaitConfig
from jaxwalk.gait.numpy_generator import generate_numpy
from jaxwalk.kinematics import (
    ANKLE_LENGTH,
    CALF_LENGTH,
    HIP_CENTRE_BELOW_PELVIS,
    JOINT_LOWER,
    JOINT_UPPER,
    LEG_JOINTS,
    LEG_SIDE_OFFSET,
    THIGH_LENGTH,
    legs_ik,
    rpy_to_matrix,
)
from jaxwalk.robot import leg_dof_adr, leg_qpos_adr, load_model
from jaxwalk.types import LEFT_SWING, RIGHT_SWING, STANDING

DT = 0.008
HALF_HIP = LEG_SIDE_OFFSET / 2.0


class InfeasiblePlan(ValueError):
    """A plan the robot cannot execute: ``step``, ``joint``, ``needed`` and ``limit`` name why."""

    def __init__(self, message, step=None, joint=None, needed=None, limit=None, kind="torque"):
        super().__init__(message)
        self.step, self.joint, self.needed, self.limit, self.kind = step, joint, needed, limit, kind


class TorqueReport(NamedTuple):
    """Per step ``S`` and leg joint (12, ROBOTIS order) peaks of the planned motion."""

    peak_torque: np.ndarray  # (S, 12) N m, max |tau| over the step's ticks
    peak_time: np.ndarray  # (S, 12) s, tick of that maximum
    peak_speed: np.ndarray  # (S, 12) rad/s, max |qdot| over the step
    speed_margin: np.ndarray  # (S, 12) N m, min over the step of (available torque at speed - |tau|)
    limit: np.ndarray  # (12,) N m, peak torque of each servo (actuator forcerange)
    no_load_speed: np.ndarray  # (12,) rad/s
    moving_foot: np.ndarray  # (S,) STANDING / RIGHT_SWING / LEFT_SWING
    step_start: np.ndarray  # (S,) s
    reachable: np.ndarray  # (S, 2) bool, every tick of the step reachable by the IK [right, left]
    reach: np.ndarray  # (S, 2) m, max hip-to-ankle distance over the step (the IK reaches <= 0.6 m)
    reach_time: np.ndarray  # (S, 2) s, first unreachable tick of the step (else the tick of the max)
    within_limits: np.ndarray  # (S,) bool, every tick inside the URDF joint limits
    limit_excess: np.ndarray  # (S, 12) rad, max over the step of how far q leaves its URDF range (0 inside)
    limit_time: np.ndarray  # (S, 12) s, tick of that maximum
    # per tick (n,)
    t: np.ndarray
    tau: np.ndarray  # (n, 12) N m
    qdot: np.ndarray  # (n, 12) rad/s
    q: np.ndarray  # (n, 12) rad
    foot_share: np.ndarray  # (n, 2) share a_r, a_l of the net ground force
    swing_foot: np.ndarray  # (n,) RIGHT_SWING / LEFT_SWING in single support, STANDING in double support
    cop: np.ndarray  # (n, 2, 2) m, each foot's centre of pressure (x, y) in its sole frame (nan unloaded)
    base_residual: float  # N / N m, max |tau| on the floating base's rows (should be round-off)

    def worst(self):
        """(step, joint index, needed / limit) of the largest ratio over all steps."""
        r = self.peak_torque / self.limit
        s, j = np.unravel_index(int(np.argmax(r)), r.shape)
        return int(s), int(j), float(r[s, j])


def support_name(moving_foot) -> str:
    """"right support" for a left swing, "left support" for a right swing, "double support" standing."""
    mf = int(moving_foot)
    return {LEFT_SWING: "right support", RIGHT_SWING: "left support"}.get(mf, "double support")


def support_torque(report: TorqueReport, joint: str = "kn_p", steps=None):
    """RMS [N m] over the single-support ticks of the support leg's ``joint`` (``"kn_p"``, ``"an_p"``, ...),
    over the steps ``steps`` (a (S,) bool mask, default all): the sustained load that trips a servo's
    overload protection (thesis 6.4.2: the support knee shut down), not a peak."""
    i = LEG_JOINTS.index(f"r_leg_{joint}")
    right = report.swing_foot == LEFT_SWING  # right support
    left = report.swing_foot == RIGHT_SWING
    tau = np.where(right, report.tau[:, i], report.tau[:, i + 6])
    sel = right | left
    if steps is not None:
        j = np.searchsorted(report.step_start, report.t, side="right") - 1
        sel &= np.asarray(steps, bool)[np.clip(j, 0, len(report.step_start) - 1)]
    return float(np.sqrt(np.mean(tau[sel] ** 2))) if np.any(sel) else 0.0


def planned_qpos(model, ref, cob_offset=(0.0, 0.0)):
    """qpos (n, nq) of the planned motion, the IK's ``reachable`` (n, 2), ``q`` (n, 12) and each leg's
    hip-to-ankle distance (n, 2) [m] (reachable needs <= THIGH + CALF = 0.6 m).

    The base from the CoB pose (pelvis 0.093 m above the hip centre, same axes), the legs by
    :func:`jaxwalk.kinematics.legs_ik`, every other joint (the rubber sole's hinges) at 0.
    """
    cob = np.array(ref.cob_pos, np.float64)
    rpy = np.asarray(ref.cob_rpy, np.float64)
    yaw = rpy[:, 2]
    ox, oy = cob_offset
    cob[:, 0] += np.cos(yaw) * ox - np.sin(yaw) * oy
    cob[:, 1] += np.sin(yaw) * ox + np.cos(yaw) * oy
    q, ok = legs_ik(np.asarray(ref.rf_pos, np.float64), np.asarray(ref.rf_rpy, np.float64),
                    np.asarray(ref.lf_pos, np.float64), np.asarray(ref.lf_rpy, np.float64), cob, rpy)
    q, ok = np.asarray(q), np.asarray(ok)
    R = rpy_to_matrix(rpy)
    # hip-to-ankle distance of each leg (what the IK's reach compares with THIGH + CALF)
    reach = np.zeros((cob.shape[0], 2))
    for i, (fp, fr, hy) in enumerate(((ref.rf_pos, ref.rf_rpy, -HALF_HIP), (ref.lf_pos, ref.lf_rpy, HALF_HIP))):
        ankle = np.asarray(fp, np.float64) + rpy_to_matrix(np.asarray(fr, np.float64))[:, :, 2] * ANKLE_LENGTH
        rel = np.einsum("nji,nj->ni", R, ankle - cob) - np.array([0.0, hy, 0.0])
        reach[:, i] = np.linalg.norm(rel, axis=-1)
    n = cob.shape[0]
    qpos = np.zeros((n, model.nq))
    qpos[:, :3] = cob + R[:, :, 2] * HIP_CENTRE_BELOW_PELVIS
    quat = np.zeros(4)
    for k in range(n):
        mujoco.mju_mat2Quat(quat, R[k].reshape(9))
        qpos[k, 3:7] = quat
    qpos[:, leg_qpos_adr(model)] = q
    return qpos, ok, q, reach


def finite_differences(model, qpos, dt=DT, smooth=0.04):
    """qvel, qacc (n, nv): central differences of ``qpos`` (``mj_differentiatePos``), zero at both ends;
    qacc averaged over a centred window of ``smooth`` s (odd number of ticks, 0: none)."""
    n = qpos.shape[0]
    vmid = np.zeros((max(n - 1, 0), model.nv))
    for k in range(n - 1):
        mujoco.mj_differentiatePos(model, vmid[k], dt, qpos[k], qpos[k + 1])
    qvel = np.zeros((n, model.nv))
    qacc = np.zeros((n, model.nv))
    if n >= 3:
        qvel[1:-1] = 0.5 * (vmid[:-1] + vmid[1:])
        qacc[1:-1] = (vmid[1:] - vmid[:-1]) / dt
    w = int(round(smooth / dt))
    if w >= 2:
        w += 1 - w % 2  # odd
        ker = np.ones(w) / w
        pad = np.pad(qacc, ((w // 2, w // 2), (0, 0)), mode="edge")
        qacc = np.stack([np.convolve(pad[:, i], ker, mode="valid") for i in range(model.nv)], axis=-1)
    return qvel, qacc


def inverse_dynamics(model, qpos, qvel, qacc, moving_foot):
    """Joint torques (n, nv) of a floating-base motion whose ground wrench the feet share (module doc).

    ``moving_foot`` (n,): the swing foot per tick (STANDING: both feet on the ground). Returns
    ``(tau (n, nv), share (n, 2), cop (n, 2, 2), base_residual)``.
    """
    m = model
    dis = mujoco.mjtDisableBit
    old = int(m.opt.disableflags)
    m.opt.disableflags = old | int(dis.mjDSBL_CONTACT) | int(dis.mjDSBL_CONSTRAINT)
    d = mujoco.MjData(m)
    n = qpos.shape[0]
    sites = [m.site("r_sole").id, m.site("l_sole").id]
    bodies = [int(m.site_bodyid[s]) for s in sites]
    tau = np.zeros((n, m.nv))
    share = np.zeros((n, 2))
    cop = np.full((n, 2, 2), np.nan)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    resid = 0.0
    try:
        for k in range(n):
            d.qpos[:], d.qvel[:], d.qacc[:] = qpos[k], qvel[k], qacc[k]
            mujoco.mj_inverse(m, d)
            f = np.array(d.qfrc_inverse)
            # net ground wrench w = (F, N about the pelvis origin): A^T w = f[:6]
            mujoco.mj_jacBody(m, d, jp, jr, 1)
            A = np.vstack([jp[:, :6], jr[:, :6]])
            w = np.linalg.solve(A.T, f[:6])
            F, p_pel = w[:3], np.array(d.xpos[1])
            M0 = w[3:] + np.cross(p_pel, F)  # about the world origin
            p = [np.array(d.site_xpos[s]) for s in sites]
            mf = int(moving_foot[k])
            if mf == RIGHT_SWING:
                a = np.array([0.0, 1.0])
            elif mf == LEFT_SWING:
                a = np.array([1.0, 0.0])
            else:
                zc = 0.5 * (p[0][2] + p[1][2])
                fz = F[2] if abs(F[2]) > 1e-9 else 1e-9
                c = np.array([(zc * F[0] - M0[1]) / fz, (M0[0] + zc * F[1]) / fz])
                seg = p[1][:2] - p[0][:2]
                lam = float(np.clip(np.dot(c - p[0][:2], seg) / max(np.dot(seg, seg), 1e-12), 0.0, 1.0))
                a = np.array([1.0 - lam, lam])
            za = a[0] * p[0] + a[1] * p[1]
            Mr = M0 - np.cross(za, F)
            t = f.copy()
            for i in range(2):
                if a[i] == 0.0:
                    continue
                Fi, Ni = a[i] * F, a[i] * Mr
                mujoco.mj_jac(m, d, jp, jr, p[i], bodies[i])
                t -= jp.T @ Fi + jr.T @ Ni
                # centre of pressure in the sole frame (sole plane z = 0 of the site frame)
                Rs = np.array(d.site_xmat[sites[i]]).reshape(3, 3)
                Fl, Nl = Rs.T @ Fi, Rs.T @ Ni
                if Fl[2] > 1e-6:
                    cop[k, i] = (-Nl[1] / Fl[2], Nl[0] / Fl[2])
            share[k] = a
            resid = max(resid, float(np.max(np.abs(t[:6]))))
            tau[k] = t
    finally:
        m.opt.disableflags = old
    return tau, share, cop, resid


def plan_torques(plan, config=None, model=None, cob_offset=(0.0, 0.0), smooth=0.04, limit=None,
                 n_ticks: Optional[int] = None) -> TorqueReport:
    """Peak torque and speed per step and leg joint of ``plan`` generated with ``config`` (module doc).

    ``model``: a MuJoCo C model (default ``jaxwalk.robot.load_model("johnny5")``, the 48.5 kg robot
    with the rubber sole); ``limit`` (12,) N m overrides its ``actuator_forcerange``.
    """
    config = config or GaitConfig()
    model = model if model is not None else load_model("johnny5")
    ref = generate_numpy(plan, config, n_ticks)
    return reference_torques(plan, ref, model, cob_offset, smooth, limit, config.dt)


def reference_torques(plan, ref, model, cob_offset=(0.0, 0.0), smooth=0.04, limit=None, dt=DT) -> TorqueReport:
    """:func:`plan_torques` of an already generated reference ``ref`` (S_global, NumPy) of ``plan``."""
    qpos, ok, q, hip_ankle = planned_qpos(model, ref, cob_offset)
    qvel, qacc = finite_differences(model, qpos, dt, smooth)
    mf = np.asarray(ref.moving_foot)
    # the swing foot is off the ground only in the SSP of its step
    t = np.asarray(ref.t)
    in_ssp = (t >= np.asarray(ref.ssp_start)) & (t < np.asarray(ref.ssp_end))
    swing_foot = np.where(in_ssp, mf, STANDING)
    tau_all, share, cop, resid = inverse_dynamics(model, qpos, qvel, qacc, swing_foot)
    dof = leg_dof_adr(model)
    tau, qd = tau_all[:, dof], qvel[:, dof]
    lim = np.asarray(model.actuator_forcerange[:12, 1], np.float64) if limit is None else np.asarray(limit, np.float64)
    sp = SV.default_servo()
    w0, ks = np.asarray(sp.w0, np.float64), np.asarray(sp.k_s, np.float64)
    motoring = tau * qd > 0
    avail = np.where(motoring, np.minimum(lim, ks * np.maximum(w0 - np.abs(qd), 0.0)), lim)
    j = np.asarray(ref.step_index)
    S = int(np.asarray(plan.t_end).shape[0])
    pk, pt, ps = np.zeros((S, 12)), np.zeros((S, 12)), np.zeros((S, 12))
    marg, reach, inlim = np.full((S, 12), np.inf), np.ones((S, 2), bool), np.ones(S, bool)
    inside = (q >= JOINT_LOWER) & (q <= JOINT_UPPER)
    excess = np.maximum(np.maximum(JOINT_LOWER - q, q - JOINT_UPPER), 0.0)
    ex, ext = np.zeros((S, 12)), np.zeros((S, 12))
    rmax, rtime = np.zeros((S, 2)), np.zeros((S, 2))
    for s in range(S):
        sel = np.flatnonzero(j == s)
        if sel.size == 0:
            continue
        a = np.abs(tau[sel])
        i = np.argmax(a, axis=0)
        pk[s], pt[s] = a[i, np.arange(12)], t[sel][i]
        ps[s] = np.max(np.abs(qd[sel]), axis=0)
        marg[s] = np.min(avail[sel] - a, axis=0)
        reach[s] = np.all(ok[sel], axis=0)
        rmax[s] = np.max(hip_ankle[sel], axis=0)
        for leg in range(2):
            bad = np.flatnonzero(~ok[sel, leg])
            rtime[s, leg] = t[sel][bad[0]] if bad.size else t[sel][int(np.argmax(hip_ankle[sel, leg]))]
        inlim[s] = bool(np.all(inside[sel]))
        i = np.argmax(excess[sel], axis=0)
        ex[s], ext[s] = excess[sel][i, np.arange(12)], t[sel][i]
    t_end = np.asarray(plan.t_end, np.float64)
    return TorqueReport(pk, pt, ps, marg, lim, w0, np.asarray(plan.moving_foot), np.concatenate([[0.0], t_end[:-1]]),
                        reach, rmax, rtime, inlim, ex, ext, t, tau, qd, q, share, swing_foot, cop, resid)


def check_torques(plan, config=None, model=None, margin: float = 1.0, check_speed: bool = False,
                  report: Optional[TorqueReport] = None, **kw) -> TorqueReport:
    """:func:`plan_torques`, then raise :class:`InfeasiblePlan` for the first step (in time) that is
    unreachable by the IK, leaves the joint limits, or needs ``|tau| > margin x peak`` on a joint,
    e.g. ``step 3 (right support, t 4.2 s): r_leg_kn_p needs 118.0 N m > peak 107.3 N m``.
    ``check_speed`` also refuses a motoring torque above the servo's speed-torque line. Returns the
    report when the plan passes."""
    rep = report if report is not None else plan_torques(plan, config, model, **kw)
    S = rep.peak_torque.shape[0]
    for s in range(S):
        sup = support_name(rep.moving_foot[s])
        for leg, (side, ok) in enumerate(zip(("right", "left"), rep.reachable[s])):
            if not ok:
                raise InfeasiblePlan(f"step {s} ({sup}, t {rep.reach_time[s, leg]:.1f} s): the {side} foot is out of "
                                     f"the leg's reach (hip-to-ankle {rep.reach[s, leg]:.3f} m > "
                                     f"{THIGH_LENGTH + CALF_LENGTH:.3f} m)", step=s, joint=f"{side[0]}_leg",
                                     needed=float(rep.reach[s, leg]), limit=THIGH_LENGTH + CALF_LENGTH, kind="reach")
        if not rep.within_limits[s]:
            i = int(np.argmax(rep.limit_excess[s]))
            q_at = float(rep.q[int(np.argmin(np.abs(rep.t - rep.limit_time[s, i]))), i])
            lim = JOINT_UPPER[i] if q_at > JOINT_UPPER[i] else JOINT_LOWER[i]
            raise InfeasiblePlan(f"step {s} ({sup}, t {rep.limit_time[s, i]:.1f} s): {LEG_JOINTS[i]} at {q_at:.2f} rad "
                                 f"leaves its URDF limit {lim:.4f} rad", step=s, joint=LEG_JOINTS[i],
                                 needed=float(q_at), limit=float(lim), kind="joint_limit")
        over = rep.peak_torque[s] > margin * rep.limit
        if np.any(over):
            i = int(np.argmax(np.where(over, rep.peak_torque[s] / rep.limit, -np.inf)))
            lim = margin * rep.limit[i]
            raise InfeasiblePlan(f"step {s} ({sup}, t {rep.peak_time[s, i]:.1f} s): {LEG_JOINTS[i]} needs "
                                 f"{rep.peak_torque[s, i]:.1f} N m > peak {lim:.1f} N m", step=s, joint=LEG_JOINTS[i],
                                 needed=float(rep.peak_torque[s, i]), limit=float(lim))
        if check_speed and np.any(rep.speed_margin[s] < 0):
            i = int(np.argmin(rep.speed_margin[s]))
            raise InfeasiblePlan(f"step {s} ({sup}): {LEG_JOINTS[i]} at {rep.peak_speed[s, i]:.2f} rad/s needs "
                                 f"{-rep.speed_margin[s, i]:.1f} N m more than the servo's speed-torque line gives",
                                 step=s, joint=LEG_JOINTS[i], kind="speed")
    return rep


__all__ = ["InfeasiblePlan", "TorqueReport", "check_torques", "finite_differences", "inverse_dynamics",
           "plan_torques", "planned_qpos", "reference_torques", "support_name", "support_torque"]
