"""One interface for the balance controllers and the whole per-tick path to the joint commands.

``step(state, ref, meas, params, kind)`` with ``kind`` a :class:`jaxwalk.types.Controller` or its string
``"robotis" | "thesis" | "open_loop"`` (static: pass it with ``functools.partial`` or ``static_argnames`` under ``jit``)
returns ``(state, corrected ref, Diagnostics)``; ``control_tick`` adds the leg IK
(:func:`jaxwalk.kinematics.legs_ik`), the ROBOTIS hip-roll swap and the joint feedback (Table E.5)
and returns the 12 joint position commands. Everything is pure, fixed-shape and written against
:mod:`jaxwalk.xp`, so the same code runs under ``jax.jit``/``vmap``/``grad`` and in NumPy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxwalk.balance import robotis as _robotis
from jaxwalk.balance import thesis as _thesis
from jaxwalk.balance.core import BalanceState, diagnostics, init_balance_state, poses_of
from jaxwalk.balance.joint_feedback import hip_roll_swap, joint_feedback
from jaxwalk.balance.safety import safety_update
from jaxwalk.kinematics import initial_pose_angles, legs_ik_rel_c
from jaxwalk.rotation import rpy_to_matrix
from jaxwalk.types import CONTROLLERS, Controller
from jaxwalk.xp import as_int32, fast_namespace, logical_not, stack_as

MAX_HIP_YAW = 30.0 * 3.141592653589793 / 180.0  # rad, ROBOTIS IK guard (§1.5)


class ControllerState(NamedTuple):
    balance: BalanceState
    jf_err: object  # (12,) previous joint-feedback errors
    q_cmd: object  # (12,) last joint position command
    ik_fail_count: object  # int32, ticks whose IK failed (command held)


def _check_kind(kind) -> Controller:
    if kind not in CONTROLLERS:
        raise ValueError(f"unknown controller kind {kind!r}; expected one of {CONTROLLERS}")
    return Controller(kind)


def init_state(params, ref=None, meas=None, q0=None, xp=None, dtype=None) -> ControllerState:
    """Initial controller state.

    ``ref``/``meas`` (optional) warm-start the held poses and the low-pass filters (the ROBOTIS
    filters start at 0 otherwise); ``q0`` is the initial held command (default: ``meas.joint_pos``,
    else the ROBOTIS initial pose). ``xp``/``dtype``: array namespace and float dtype (default:
    from ``ref``/``meas``, else NumPy float64).
    """
    if xp is None:
        xp = fast_namespace(ref, meas, q0)
    if dtype is None:
        src = ref.rf_pos if ref is not None else (meas.ft_r if meas is not None else None)
        dtype = xp.asarray(src).dtype if src is not None else xp.asarray(np.zeros(1)).dtype
    bal = init_balance_state(xp, dtype, ref=ref, meas=meas, params=params if meas is not None else None)
    if q0 is None:
        q0 = meas.joint_pos if meas is not None else initial_pose_angles()
    return ControllerState(balance=bal, jf_err=xp.zeros(12, dtype=dtype), q_cmd=xp.asarray(q0, dtype=dtype),
                           ik_fail_count=xp.zeros((), dtype=xp.int32))


def _open_loop(state: BalanceState, ref, meas, params):
    """The reference poses plus the CoB manual adjustment only: the walking module with every balance
    gain at 0 still adds ``cob_x/y_offset_m`` (ROBOTIS_STACK §5.2 ``cob_adj``, clamped as in §5.3).
    Safety is monitored, never stopping."""
    xp = fast_namespace(state, ref, meas)
    roll, pitch = 0.0 * ref.t, 0.0 * ref.t
    lim, zero = params.saturation.cob_xyz, 0.0 * ref.t
    bp = params.balance
    cob_adj = xp.stack([xp.clip(bp.cob_x_offset_m + zero, -lim, lim), xp.clip(bp.cob_y_offset_m + zero, -lim, lim),
                        zero, zero, zero, zero]).astype(ref.rf_pos.dtype)
    ref = ref._replace(cob_pos=ref.cob_pos + cob_adj[0:3])
    sf, fall, comm, _ = safety_update(state.safety, meas, roll, pitch, params.safety._replace(
        fall_enable=0.0 * params.safety.fall_enable, comm_enable=0.0 * params.safety.comm_enable), params.common.dt)
    z6 = xp.zeros(6, dtype=ref.rf_pos.dtype)
    diag = diagnostics(xp, state, phase=xp.zeros((), dtype=xp.int32), robotis_phase=xp.zeros((), dtype=xp.int32),
                       f_des=xp.zeros((2, 3), dtype=z6.dtype), ft=state.ft_f, imu=state.imu_f, cob_adj=cob_adj,
                       rf_adj=z6, lf_adj=z6, comm_break=comm)
    return state._replace(safety=sf, last_poses=poses_of(ref)), ref, diag


def step(state: BalanceState, ref, meas, params, kind: Controller | str = Controller.ROBOTIS):
    """``step(state, references, measurements, params) -> (state, corrected poses, diagnostics)``.

    ``ref``: :class:`jaxwalk.types.GaitReference` in S_robot; ``meas``: :class:`jaxwalk.types.Measurements`;
    the corrected poses are returned as a ``GaitReference`` whose pose fields are replaced.
    """
    kind = _check_kind(kind)
    if kind is Controller.ROBOTIS:
        return _robotis.step(state, ref, meas, params)
    if kind is Controller.THESIS:
        return _thesis.step(state, ref, meas, params)
    return _open_loop(state, ref, meas, params)


def hip_yaw_ok(ref):
    """ROBOTIS guard: the hip-to-foot yaw of each leg within +-30 deg (§1.5). Returns (2,) bool."""
    xp = fast_namespace(ref)
    rc = xp.swapaxes(rpy_to_matrix(ref.cob_rpy), -1, -2)
    return _hip_yaw_ok_rel(rc @ rpy_to_matrix(ref.rf_rpy), rc @ rpy_to_matrix(ref.lf_rpy))


def _hip_yaw_ok_rel(r_rel_r, r_rel_l):
    """:func:`hip_yaw_ok` from the feet rotations relative to the CoB ``R_cob^T R_f``: their ZYX yaw
    ``atan2(m10, m00)`` (:func:`jaxwalk.rotation.matrix_to_rpy`)."""
    xp = fast_namespace(r_rel_r, r_rel_l)
    yr = xp.arctan2(r_rel_r[..., 1, 0], r_rel_r[..., 0, 0])
    yl = xp.arctan2(r_rel_l[..., 1, 0], r_rel_l[..., 0, 0])
    return xp.stack([xp.abs(yr) <= MAX_HIP_YAW, xp.abs(yl) <= MAX_HIP_YAW])


def control_tick(ctrl_state: ControllerState, ref, meas, params, kind: Controller | str = Controller.ROBOTIS):
    """Corrected poses -> leg IK -> hip-roll swap -> joint feedback -> 12 joint position commands.

    ``(ctrl_state, ref in S_robot, meas, params, kind) -> (ctrl_state, q_cmd (12,), Diagnostics)``.
    When the IK is unreachable (or the hip yaw guard fails) the previous command is kept and the
    joint-feedback state is not advanced (ROBOTIS returns early); ``diag.ik_hold`` flags it. A
    safety stop also holds the previous command.
    """
    xp = fast_namespace(ctrl_state, ref, meas, params)
    bal, out, diag = step(ctrl_state.balance, ref, meas, params, kind)
    q_ik, (reach_r, reach_l), (r_rel_r, r_rel_l) = legs_ik_rel_c(out.rf_pos, out.rf_rpy, out.lf_pos, out.lf_rpy,
                                                                 out.cob_pos, out.cob_rpy)
    # hip_yaw_ok(out) on the IK's own rotations (entries m10, m00 of R_cob^T R_f)
    ok_r = reach_r & (xp.abs(xp.arctan2(r_rel_r[3], r_rel_r[0])) <= MAX_HIP_YAW)
    ok_l = reach_l & (xp.abs(xp.arctan2(r_rel_l[3], r_rel_l[0])) <= MAX_HIP_YAW)
    ik_ok = stack_as([ok_r, ok_l], bool)
    q_ik = hip_roll_swap(q_ik, ref, params.balance.hip_roll_swap_angle_rad)
    jf = params.joint_feedback
    q_new, e_new = joint_feedback(q_ik, meas.joint_pos, ctrl_state.jf_err, jf.p, jf.d)
    bad = logical_not(ok_r & ok_l)
    hold = bad | diag.stopped
    q_cmd = xp.where(hold, ctrl_state.q_cmd, q_new)
    jf_err = xp.where(hold, ctrl_state.jf_err, e_new)
    fails = ctrl_state.ik_fail_count + xp.where(bad, 1, 0)
    diag = diag._replace(ik_ok=ik_ok, ik_hold=bad)
    return ControllerState(bal, jf_err, q_cmd, as_int32(fails)), q_cmd, diag
