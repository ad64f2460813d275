"""State, diagnostics and the per-tick pieces shared by the ``robotis`` and ``thesis`` controllers."""

from __future__ import annotations

from typing import NamedTuple

from jaxwalk.balance.filters import lpf, lpf_alpha
from jaxwalk.balance.phases import LandingState, landing_init
from jaxwalk.balance.preprocess import ft_scale_factor, ft_scaled_c, ft_to_robot_c, imu_roll_pitch_c
from jaxwalk.balance.safety import SafetyState, safety_init
from jaxwalk.rotation import matmul_c, matrix_components, matrix_to_rpy_c, rpy_to_matrix_c
from jaxwalk.types import STANDING, Bool, Float, Int32
from jaxwalk.xp import components, fast_namespace, stack_rows


class BalanceState(NamedTuple):
    """Controller state (fixed shapes; both controllers share one structure). ``Float`` leaves take the
    rollout's float dtype (float32 batched, float64 in the NumPy runtime)."""

    imu_f: Float[4]  # filtered [gyro roll, gyro pitch, roll, pitch]
    ft_f: Float[2, 5]  # filtered S_robot-axes [Fx, Fy, Fz, Tx, Ty] of [right, left]
    imu_e: Float[4]  # previous PD errors of the IMU loops
    ft_e: Float[2, 5]  # previous PD errors of the F/T loops
    fz_traj: Float[4]  # ROBOTIS left-Fz blend [start, end, target, shift] (§5.5)
    landing: LandingState  # thesis landing detector / statuses
    phase_prev: Int32[()]  # thesis phase of the previous tick
    f_impact: Float[2]  # N, filtered Fz at the last impact
    f_end_impact: Float[2]  # N, Fz the landed foot is brought to, fixed at the impact (thesis.landing_weight)
    z_land_rel: Float[2]  # m, reference z of the foot relative to the other foot at the impact
    imp_z: Float[2, 2]  # m, impact reducer outputs [z_{k-1}, z_{k-2}] per foot
    dsp_active: Bool[()]  # DSP force-difference PD active
    dsp_both: Bool[()]  # both detectors true since activation
    dsp_e: Float[()]  # previous DSP PD error
    live_prev: Float[3]  # last live vertical outputs [landing rf, landing lf, dsp]
    active_prev: Bool[3]
    ret_z0: Float[3]  # quintic return start values
    ret_t0: Float[3]  # s, quintic return start times
    zmp_e: Float[2]  # previous ZMP error
    zmp_est: Float[3]  # last valid ZMP estimate (S_robot)
    safety: SafetyState
    last_poses: Float[6, 3]  # last commanded [cob_pos, cob_rpy, rf_pos, rf_rpy, lf_pos, lf_rpy]


class Diagnostics(NamedTuple):
    """What a controller did in one tick (logged, replayed). Built by :func:`diagnostics` only."""

    phase: Int32[()]  # controller phase (ROBOTIS 0-8 or thesis Table 4.1 index)
    robotis_phase: Int32[()]
    f_des: Float[2, 3]  # N, desired foot forces [right, left]
    ft: Float[2, 5]  # filtered wrenches in S_robot axes
    imu: Float[4]  # filtered [gyro roll, gyro pitch, roll, pitch]
    cob_adj: Float[6]  # CoB correction after saturation
    rf_adj: Float[6]  # right foot correction [dx, dy, dz, droll, dpitch, dyaw]
    lf_adj: Float[6]
    saturated: Bool[()]  # a correction hit its limit
    landing_detect: Bool[2]
    landing_status: Int32[2]
    dsp_active: Bool[()]
    zmp_est: Float[3]  # S_robot
    zmp_ok: Bool[()]
    fall: Bool[()]
    comm_break: Bool[()]
    stopped: Bool[()]
    first_step: Bool[()]  # Table 4.1
    last_step: Bool[()]
    ik_ok: Bool[2]  # filled by control_tick
    ik_hold: Bool[()]  # previous command held because IK failed (control_tick)


def diagnostics(xp, state: BalanceState, **fields) -> Diagnostics:
    """The tick's :class:`Diagnostics`: ``fields`` as given, every other flag at rest (``False``;
    ``ik_ok`` both ``True``, :func:`jaxwalk.balance.control_tick` fills it) and the landing statuses
    and ZMP estimate from ``state``. The one place a Diagnostics is built; the controllers give at
    least ``phase``, ``robotis_phase``, ``f_des``, ``ft``, ``imu`` and the three corrections."""
    f = xp.zeros((), dtype=bool)
    rest = dict(saturated=f, landing_detect=state.landing.detect, landing_status=state.landing.status, dsp_active=f,
                zmp_est=state.zmp_est, zmp_ok=f, fall=f, comm_break=f, stopped=f, first_step=f, last_step=f,
                ik_ok=xp.ones(2, dtype=bool), ik_hold=f)
    return Diagnostics(**(rest | fields))


def last_step(ref):
    """The current step is the plan's last (the next one is STANDING)."""
    return (ref.next_moving_foot == STANDING) & (ref.moving_foot != STANDING)


def poses_of(ref):
    xp = fast_namespace(ref)
    return xp.stack([ref.cob_pos, ref.cob_rpy, ref.rf_pos, ref.rf_rpy, ref.lf_pos, ref.lf_rpy])


def with_poses(ref, poses):
    return ref._replace(cob_pos=poses[0], cob_rpy=poses[1], rf_pos=poses[2], rf_rpy=poses[3],
                        lf_pos=poses[4], lf_rpy=poses[5])


def init_balance_state(xp, dtype, ref=None, meas=None, params=None):
    z = lambda *s: xp.zeros(s, dtype=dtype)  # noqa: E731
    st = BalanceState(
        imu_f=z(4), ft_f=z(2, 5), imu_e=z(4), ft_e=z(2, 5),
        fz_traj=xp.asarray([0.0, 0.0, 0.0, 0.0], dtype=dtype),
        landing=landing_init(xp, dtype), phase_prev=xp.zeros((), dtype=xp.int32),
        f_impact=z(2), f_end_impact=z(2), z_land_rel=z(2), imp_z=z(2, 2),
        dsp_active=xp.zeros((), dtype=bool), dsp_both=xp.zeros((), dtype=bool), dsp_e=z(),
        live_prev=z(3), active_prev=xp.zeros(3, dtype=bool), ret_z0=z(3), ret_t0=xp.full(3, -1e3, dtype=dtype),
        zmp_e=z(2), zmp_est=z(3), safety=safety_init(xp, dtype, meas),
        last_poses=z(6, 3) if ref is None else xp.asarray(poses_of(ref), dtype=dtype))
    if meas is not None and ref is not None and params is not None:
        # warm start: the filters begin at the first reading instead of 0 (ROBOTIS starts at 0)
        imu, ft = sense(meas, ref, params, 0.0)
        st = st._replace(imu_f=xp.asarray(imu, dtype=dtype), ft_f=xp.asarray(ft, dtype=dtype))
    return st


def sense(meas, ref, params, r_ft_on, r_feet=None):
    """Raw readings -> unfiltered controller signals: IMU (4,) and F/T (2, 5) in S_robot axes.

    F/T: calibration scaling (eq. 6.3-6.5) + clip, rotation into S_i* (eq. 4.20) with the desired
    foot orientation (as ROBOTIS); IMU: pelvis roll/pitch rates and angles (§5.2). ``r_feet``:
    the desired feet rotations ``(R_rf, R_lf)`` if the caller has them (:func:`foot_rotations`).
    """
    xp = fast_namespace(meas, ref, params)
    imu, (f_r, f_l) = sense_c(meas, ref, params, r_ft_on, r_feet)
    return xp.stack(imu), stack_rows([f_r, f_l])


def sense_c(meas, ref, params, r_ft_on, r_feet=None):
    """:func:`sense` on components: ``((gyro roll, gyro pitch, roll, pitch), (F/T right (5), F/T left (5)))``
    (Python floats in the NumPy runtime, 0-d arrays under JAX; the same element-wise operations)."""
    cal = params.ft_calibration
    s = ft_scale_factor(cal, params.common.mass, params.common.gravity)
    fc, tc = cal.force_clip, cal.torque_clip
    w_r = ft_scaled_c(components(meas.ft_r, 6), components(cal.air_r, 6), s, fc, tc)
    w_l = ft_scaled_c(components(meas.ft_l, 6), components(cal.air_l, 6), s, fc, tc)
    r_ft = params.thesis.r_ft
    r_rf, r_lf = foot_rotations(ref) if r_feet is None else r_feet
    f_r = ft_to_robot_c(w_r, r_rf, r_ft_on, r_ft)
    f_l = ft_to_robot_c(w_l, r_lf, r_ft_on, r_ft)
    gx, gy = components(meas.imu_gyro, 2)
    roll, pitch = imu_roll_pitch_c(components(meas.imu_quat, 4))
    return (-gx, -gy, roll, pitch), (f_r[0:5], f_l[0:5])  # gyro_roll_pitch: the negated x, y rates


def foot_rotations(ref):
    """``(R_rf, R_lf)`` = ``rpy_to_matrix`` of ``ref.rf_rpy``, ``ref.lf_rpy`` as 9 entries each (row-major,
    :func:`jaxwalk.rotation.rpy_to_matrix_c`), built once per tick for :func:`sense` and
    :func:`apply_adjustment` (which take them or (3, 3) matrices)."""
    return rpy_to_matrix_c(ref.rf_rpy), rpy_to_matrix_c(ref.lf_rpy)


def filter_signals(state, imu, ft, params):
    """First-order low-pass filters of every controller input (eq. 4.1-4.3)."""
    xp = fast_namespace(imu, ft, params)
    imu_f, (ft_r, ft_l) = filter_signals_c(state, components(imu, 4), (components(ft[0], 5), components(ft[1], 5)),
                                           params)
    return xp.stack(imu_f), stack_rows([ft_r, ft_l])


def lpf_alphas(params):
    """Eq. (4.3) smoothing factors ``(imu (4), ft (5))`` of the filters, as scalars."""
    bp, dt = params.balance, params.common.dt
    imu = tuple([lpf_alpha(f, dt) for f in (bp.roll_gyro_cut_off_frequency, bp.pitch_gyro_cut_off_frequency,
                                            bp.roll_angle_cut_off_frequency, bp.pitch_angle_cut_off_frequency)])
    ft = tuple([lpf_alpha(f, dt) for f in (bp.foot_x_force_cut_off_frequency, bp.foot_y_force_cut_off_frequency,
                                           bp.foot_z_force_cut_off_frequency, bp.foot_roll_torque_cut_off_frequency,
                                           bp.foot_pitch_torque_cut_off_frequency)])
    return imu, ft


def filter_signals_c(state, imu, ft, params):
    """:func:`filter_signals` on components (eq. 4.2): ``imu`` 4 scalars, ``ft`` (right 5, left 5) scalars;
    returns them filtered in the same layout (``state.imu_f``, ``state.ft_f`` hold the previous outputs)."""
    a_imu, a_ft = lpf_alphas(params)
    y_imu = components(state.imu_f, 4)
    y_r, y_l = components(state.ft_f[0], 5), components(state.ft_f[1], 5)
    imu_f = tuple([lpf(y, x, a) for y, x, a in zip(y_imu, imu, a_imu)])
    ft_r = tuple([lpf(y, x, a) for y, x, a in zip(y_r, ft[0], a_ft)])
    ft_l = tuple([lpf(y, x, a) for y, x, a in zip(y_l, ft[1], a_ft)])
    return imu_f, (ft_r, ft_l)


def imu_gains(params):
    xp = fast_namespace(params)
    p, d = imu_gains_c(params)
    return xp.stack(p), xp.stack(d)


def imu_gains_c(params):
    """IMU PD gains [gyro roll, gyro pitch, roll, pitch] as two tuples of 4 scalars."""
    bp = params.balance
    return ((bp.foot_roll_gyro_p_gain, bp.foot_pitch_gyro_p_gain, bp.foot_roll_angle_p_gain, bp.foot_pitch_angle_p_gain),
            (bp.foot_roll_gyro_d_gain, bp.foot_pitch_gyro_d_gain, bp.foot_roll_angle_d_gain, bp.foot_pitch_angle_d_gain))


def ft_gains(params):
    """F/T PD gains [x, y, z, roll torque, pitch torque]; the pitch torque takes the roll gains
    where ``common.pitch_torque_uses_roll_gains`` = 1 (ROBOTIS ``setBalanceParam`` bug, §5.6)."""
    xp = fast_namespace(params)
    p, d = ft_gains_c(params)
    return xp.stack(p), xp.stack(d)


def ft_gains_c(params):
    """:func:`ft_gains` as two tuples of 5 scalars."""
    bp, b = params.balance, params.common.pitch_torque_uses_roll_gains
    pp = b * bp.foot_roll_torque_p_gain + (1.0 - b) * bp.foot_pitch_torque_p_gain
    pd_ = b * bp.foot_roll_torque_d_gain + (1.0 - b) * bp.foot_pitch_torque_d_gain
    return ((bp.foot_x_force_p_gain, bp.foot_y_force_p_gain, bp.foot_z_force_p_gain, bp.foot_roll_torque_p_gain, pp),
            (bp.foot_x_force_d_gain, bp.foot_y_force_d_gain, bp.foot_z_force_d_gain, bp.foot_roll_torque_d_gain, pd_))


def saturate(cob_adj, rf_adj, lf_adj, sat):
    """Clamp the corrections (Sec. 4.3.1, Table E.9; ROBOTIS §5.3); yaw corrections forced to 0."""
    xp = fast_namespace(cob_adj, rf_adj, sat)
    return saturate_stacked(xp.stack([cob_adj, rf_adj, lf_adj]), sat)


def saturate_stacked(adj, sat):
    """:func:`saturate` of the stacked corrections ``adj`` (3, ..., 6) [cob, rf, lf]: one clip and one
    test for the three. Returns ``(cob, rf, lf, hit)``."""
    xp = fast_namespace(adj, sat)
    z = 0.0 * sat.cob_xyz
    lim = stack_rows([(sat.cob_xyz, sat.cob_xyz, sat.cob_xyz, sat.cob_rp, sat.cob_rp, z),
                      (sat.foot_xy, sat.foot_xy, sat.foot_z, sat.foot_rp, sat.foot_rp, z),
                      (sat.foot_xy, sat.foot_xy, sat.foot_z, sat.foot_rp, sat.foot_rp, z)])
    if adj.ndim > 2:  # explicit leading batch axes (static shape)
        lim = lim.reshape((3,) + (1,) * (adj.ndim - 2) + (6,))
    out = xp.clip(adj, -lim, lim)
    hit = xp.any(xp.abs(adj) > lim)
    return out[0], out[1], out[2], hit


def apply_adjustment(pos, rpy, adj, r_des=None):
    """ROBOTIS ``process()``: ``p + adj[0:3]``, ``R = Rz Ry Rx(adj[3:6]) R_des`` (robot-frame rotation).

    ``r_des``: ``rpy_to_matrix(rpy)`` (a matrix or its 9 entries) if the caller has it already."""
    xp = fast_namespace(pos, rpy, adj)
    p, r = apply_adjustment_c(pos, rpy, adj, r_des)
    return xp.stack(p, axis=-1), xp.stack(r, axis=-1)


def apply_adjustment_c(pos, rpy, adj, r_des=None):
    """:func:`apply_adjustment` on components: ``((x, y, z), (roll, pitch, yaw))`` of the modified pose."""
    a = components(adj, 6)
    p = components(pos, 3)
    r = matmul_c(rpy_to_matrix_c(a[3:6]), rpy_to_matrix_c(rpy) if r_des is None else matrix_components(r_des))
    return (p[0] + a[0], p[1] + a[1], p[2] + a[2]), matrix_to_rpy_c(r)
