"""THORMANG3 leg kinematics: analytic IK and FK, written once for JAX and NumPy.

Conventions (ROBOTIS_STACK.md §3, thesis Sec. 3.3):

* The IK input is the pose of the sole point ("end" frame: 0.1145 m below the ankle centre, axes
  of the foot link) relative to the **hip centre** (where the hip yaw, roll and pitch axes meet),
  in axes parallel to the pelvis. Rotations are ZYX: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
* The raw chain is yaw (z), roll (x), pitch (y), knee pitch (y), ankle pitch (y), ankle roll (x),
  every axis positive. A physical joint angle is ``q = sign * raw``, where ``sign`` is the sign of
  the URDF/ROBOTIS joint axis (``JOINT_SIGNS``): the same knee flexion is negative on the right
  leg and positive on the left.
* Joint order (ROBOTIS ``out_angle_rad_``): r_leg_hip_y, r_leg_hip_r, r_leg_hip_p, r_leg_kn_p,
  r_leg_an_p, r_leg_an_r, then the same six for the left leg.
* The CoB frame of the walking module sits at the hip-centre height, 0.093 m below the pelvis
  origin, midway between the hips (hips at y = ±0.093).

Every function accepts NumPy or JAX inputs (see :mod:`jaxwalk.xp`); with JAX they are pure and
jit/vmap/grad-safe. Unreachable targets are clipped to the nearest reachable knee angle and
reported by a ``reachable`` flag, never by NaN.
"""

from __future__ import annotations

import numpy as np

from jaxwalk.rotation import (  # noqa: F401 (rotations re-exported: callers import them from kinematics)
    matmul_c,
    matmul_tn_c,
    matrix_components,
    matrix_of,
    matrix_to_rpy,
    matrix_to_rpy_c,
    matvec_t_c,
    rot_x,
    rot_y,
    rot_z,
    rpy_to_matrix,
    rpy_to_matrix_c,
)
from jaxwalk.xp import components, fast_namespace

# ---------------------------------------------------------------- constants (ROBOTIS_STACK §3.1)
THIGH_LENGTH = 0.300  # m, hip-pitch axis -> knee axis
CALF_LENGTH = 0.300  # m, knee axis -> ankle-pitch axis
ANKLE_LENGTH = 0.1145  # m, ankle centre -> sole (0.087 to the F/T frame + 0.0275)
ANKLE_TO_FT = 0.087  # m, ankle centre -> F/T frame
FT_TO_SOLE = 0.0275  # m, F/T frame -> sole plane
LEG_SIDE_OFFSET = 0.186  # m, lateral distance between the hip centres
HIP_CENTRE_BELOW_PELVIS = 0.093  # m, pelvis_link origin -> hip-centre plane (= CoB frame)
INITIAL_COB_HEIGHT = 0.63  # m, CoB above the soles in the ROBOTIS initial pose (§3.3)

LEG_JOINTS = (
    "r_leg_hip_y", "r_leg_hip_r", "r_leg_hip_p", "r_leg_kn_p", "r_leg_an_p", "r_leg_an_r",
    "l_leg_hip_y", "l_leg_hip_r", "l_leg_hip_p", "l_leg_kn_p", "l_leg_an_p", "l_leg_an_r",
)
# Sign of each joint's axis against the raw chain (z, x, y, y, y, x), ROBOTIS `joint_axis_` §3.2.
JOINT_SIGNS = np.array([-1, -1, -1, -1, 1, 1, -1, -1, 1, 1, -1, 1], dtype=np.float64)
# URDF joint limits [rad] in ROBOTIS order (shared/thormang3/README.md, leg kinematics table).
JOINT_LOWER = np.array([-1.4137, -0.9425, -1.2566, -2.1991, -1.4137, -1.4137,
                        -1.4137, -0.6283, -1.2566, -0.3142, -1.4137, -1.5708])
JOINT_UPPER = np.array([1.4137, 0.6283, 1.2566, 0.3142, 1.4137, 1.4137,
                        1.4137, 0.9425, 1.2566, 2.1991, 1.4137, 1.2566])
SIDES = ("right", "left")


def _side_index(side: str) -> int:
    if side not in SIDES:
        raise ValueError(f"side must be one of {SIDES}, got {side!r}")
    return SIDES.index(side)


_HIP_OFFSETS = (np.array([0.0, -LEG_SIDE_OFFSET / 2.0, 0.0]), np.array([0.0, LEG_SIDE_OFFSET / 2.0, 0.0]))
_SIGNS = (JOINT_SIGNS[0:6].copy(), JOINT_SIGNS[6:12].copy())
_HIP_Y = (-LEG_SIDE_OFFSET / 2.0, LEG_SIDE_OFFSET / 2.0)  # hip centres' y in the CoB frame [m]


def hip_offset(side: str) -> np.ndarray:
    """Hip centre in the CoB frame [m]: (0, -0.093, 0) right, (0, +0.093, 0) left."""
    return _HIP_OFFSETS[_side_index(side)].copy()


# ---------------------------------------------------------------- rotations (ZYX, ROBOTIS getRotation4d)
# The rotation maths lives in jaxwalk.rotation; kinematics uses it and keeps its names importable from here.


def _vec(m, v):
    """``m v`` for (..., 3, 3) and (..., 3) (one matmul for a single matrix and vector)."""
    if m.ndim == 2 and v.ndim == 1:  # static shapes: the same branch under jit
        return m @ v
    return (m @ v[..., None])[..., 0]


def _vecT(m, v):
    """``m^T v`` for (..., 3, 3) and (..., 3) (``v @ m`` for a single matrix and vector)."""
    if m.ndim == 2 and v.ndim == 1:
        return v @ m
    return (v[..., None, :] @ m)[..., 0, :]


# ---------------------------------------------------------------- one leg
def leg_fk_raw(raw):
    """Sole pose relative to the hip centre from the 6 raw angles (..., 6).

    Returns ``(position (..., 3), rotation (..., 3, 3))``:
    ``T = Rz(a1) Rx(a2) Ry(a3) Tz(-l_t) Ry(a4) Tz(-l_c) Ry(a5) Rx(a6) Tz(-l_a)``.
    """
    xp = fast_namespace(raw)
    raw = xp.asarray(raw)
    a1, a2, a3, a4, a5, a6 = (raw[..., i] for i in range(6))
    r_hip = rot_z(a1) @ rot_x(a2)
    r_thigh = r_hip @ rot_y(a3)
    r_shin = r_thigh @ rot_y(a4)
    r_foot = r_shin @ rot_y(a5) @ rot_x(a6)
    ez = xp.zeros(xp.shape(a1) + (3,), dtype=raw.dtype) + xp.asarray([0.0, 0.0, 1.0], dtype=raw.dtype)
    knee = -THIGH_LENGTH * _vec(r_thigh, ez)
    ankle = knee - CALF_LENGTH * _vec(r_shin, ez)
    sole = ankle - ANKLE_LENGTH * _vec(r_foot, ez)
    return sole, r_foot


def leg_ik_raw(pos, rot):
    """Analytic IK of one leg: raw angles (..., 6) and a ``reachable`` flag.

    ``pos``/``rot``: sole pose relative to the hip centre. The hip-to-ankle distance is
    ``C = |p + R e_z l_a|``; knee ``a4 = acos((C^2 - l_t^2 - l_c^2) / (2 l_t l_c))`` (§3.1);
    ankle roll/pitch from the hip seen in the foot frame; hip yaw/roll/pitch from
    ``R_hip = R Rx(-a6) Ry(-(a4 + a5)) = Rz(a1) Rx(a2) Ry(a3)``.
    """
    xp = fast_namespace(pos, rot)
    pos = xp.asarray(pos)
    rot = xp.asarray(rot)
    raw, reachable = leg_ik_raw_c(components(pos, 3), matrix_components(rot))
    return xp.stack(raw, axis=-1), xp.asarray(reachable)  # an array, never a Python bool


def leg_ik_raw_c(p, r):
    """:func:`leg_ik_raw` on components: ``p`` 3 components, ``r`` 9 entries (row-major) ->
    ``((a1, ..., a6), reachable)`` (Python floats and a bool in the NumPy runtime)."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = r
    px, py, pz = p
    xp = fast_namespace(px, r00)
    # hip centre seen from the ankle, foot axes: -R^T (p + l_a R e_z) = -R^T p - l_a e_z
    rx = -(r00 * px + r10 * py + r20 * pz)
    ry = -(r01 * px + r11 * py + r21 * pz)
    rz = -(r02 * px + r12 * py + r22 * pz) - ANKLE_LENGTH
    c2 = rx * rx + ry * ry + rz * rz
    cos_knee = (c2 - THIGH_LENGTH**2 - CALF_LENGTH**2) / (2.0 * THIGH_LENGTH * CALF_LENGTH)
    reachable = (cos_knee <= 1.0) & (cos_knee >= -1.0) & (rz > 0.0)
    eps = 1e-9
    a4 = xp.arccos(xp.clip(cos_knee, -1.0 + eps, 1.0 - eps))
    a6 = xp.arctan2(ry, rz)
    phi_u = xp.arctan2(rx, xp.sqrt(ry * ry + rz * rz))
    phi_w = xp.arctan2(-THIGH_LENGTH * xp.sin(a4), CALF_LENGTH + THIGH_LENGTH * xp.cos(a4))
    a5 = phi_w - phi_u
    # the needed entries of R_hip = R Rx(ax) Ry(ay), Rx Ry = [[cy, 0, sy], [s sy, c, -s cy], [-c sy, s, c cy]]
    ax, ay = -a6, -(a4 + a5)
    c, s, cy, sy = xp.cos(ax), xp.sin(ax), xp.cos(ay), xp.sin(ay)
    h01, h11, h21 = r01 * c + r02 * s, r11 * c + r12 * s, r21 * c + r22 * s
    h20 = r20 * cy + r21 * (s * sy) - r22 * (c * sy)
    h22 = r20 * sy - r21 * (s * cy) + r22 * (c * cy)
    a2 = xp.arcsin(xp.clip(h21, -1.0, 1.0))
    a1 = xp.arctan2(-h01, h11)
    a3 = xp.arctan2(-h20, h22)
    return (a1, a2, a3, a4, a5, a6), reachable


def leg_fk(q, side: str):
    """Sole pose (position, rotation) relative to the hip centre from 6 physical joint angles."""
    i = _side_index(side)
    xp = fast_namespace(q)
    return leg_fk_raw(xp.asarray(q) * JOINT_SIGNS[6 * i : 6 * i + 6])


def leg_ik(pos, rpy, side: str):
    """6 physical joint angles [rad] (ROBOTIS order and signs) and ``reachable`` for one leg."""
    i = _side_index(side)
    raw, ok = leg_ik_raw(pos, rpy_to_matrix(rpy))
    return raw * JOINT_SIGNS[6 * i : 6 * i + 6], ok


# ---------------------------------------------------------------- both legs, CoB frame
def legs_ik(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos=None, cob_rpy=None):
    """12 joint angles from the CoB and feet poses, all in one frame (e.g. S_robot).

    Each foot is expressed relative to its hip centre: ``p = R_cob^T (p_f - p_cob) - hip``,
    ``R = R_cob^T R_f``. Returns ``(q (..., 12), reachable (..., 2) [right, left])``.
    """
    q, ok, _ = legs_ik_rel(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos, cob_rpy)
    return q, ok


def legs_ik_rel(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos=None, cob_rpy=None):
    """:func:`legs_ik` that also returns the feet rotations relative to the CoB, ``R_cob^T R_f``
    (right, left), for checks on the same pose (the hip-yaw guard) without rebuilding them."""
    xp = fast_namespace(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos, cob_rpy)
    q, (ok_r, ok_l), (rel_r, rel_l) = legs_ik_rel_c(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos, cob_rpy)
    return q, xp.stack([xp.asarray(ok_r), xp.asarray(ok_l)], axis=-1), (matrix_of(rel_r), matrix_of(rel_l))


_SIGNS_F = tuple(JOINT_SIGNS.tolist())  # Python floats: a sign flip is exact on any float type


def legs_ik_rel_c(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos=None, cob_rpy=None):
    """:func:`legs_ik_rel` on components: returns ``(q (..., 12), (reachable right, left),
    (R_cob^T R_rf, R_cob^T R_lf) as 9 entries each)``. Poses: (..., 3) arrays or 3 components;
    ``cob_pos``/``cob_rpy`` None: the identity (the feet are in the CoB frame already)."""
    xp = fast_namespace(rf_pos, rf_rpy, lf_pos, lf_rpy, cob_pos, cob_rpy)
    c = (0.0, 0.0, 0.0) if cob_pos is None else components(cob_pos, 3)
    rc = None if cob_rpy is None else rpy_to_matrix_c(cob_rpy)
    raw, oks, rels = [], [], []
    for i, fp, frpy in ((0, rf_pos, rf_rpy), (1, lf_pos, lf_rpy)):
        f = components(fp, 3)
        d = (f[0] - c[0], f[1] - c[1], f[2] - c[2])
        r_f = rpy_to_matrix_c(frpy)
        if rc is not None:
            d = matvec_t_c(rc, d)
            r_f = matmul_tn_c(rc, r_f)
        p = (d[0], d[1] - _HIP_Y[i], d[2])  # p = R_cob^T (p_f - p_cob) - hip (hip x = z = 0)
        a, ok = leg_ik_raw_c(p, r_f)
        raw.extend(a)
        oks.append(ok)
        rels.append(r_f)
    q = xp.stack([a * s for a, s in zip(raw, _SIGNS_F)], axis=-1)
    return q, tuple(oks), tuple(rels)


def legs_fk(q):
    """Feet (sole) poses in the CoB frame from 12 joint angles.

    Returns ``(rf_pos, rf_rot, lf_pos, lf_rot)``.
    """
    xp = fast_namespace(q)
    q = xp.asarray(q)
    rp, rr = leg_fk(q[..., 0:6], "right")
    lp, lr = leg_fk(q[..., 6:12], "left")
    return rp + hip_offset("right"), rr, lp + hip_offset("left"), lr


def within_limits(q, margin: float = 0.0):
    """True where every joint of ``q`` (..., 12) lies inside its URDF limits shrunk by ``margin``."""
    xp = fast_namespace(q)
    return xp.all((q >= JOINT_LOWER + margin) & (q <= JOINT_UPPER - margin), axis=-1)


def initial_pose_angles(cob_x_offset: float = -0.010, cob_height: float = INITIAL_COB_HEIGHT) -> np.ndarray:
    """The 12 joint angles [rad] of the ROBOTIS initial pose (ROBOTIS_STACK §3.3).

    Feet at (-cob_x_offset, -/+0.093, -cob_height) relative to the CoB, level (``setInitialPose``
    with the CoB manual offset applied). The default reproduces ``ini_pose.yaml`` ``via_pose``.
    """
    x = -float(cob_x_offset)
    y = LEG_SIDE_OFFSET / 2.0
    zero = np.zeros(3)
    q, ok = legs_ik(np.array([x, -y, -cob_height]), zero, np.array([x, y, -cob_height]), zero)
    if not np.all(ok):
        raise ValueError(
            f"initial pose unreachable: cob_height={cob_height} m, cob_x_offset={cob_x_offset} m "
            f"(hip-to-sole distance must be <= {THIGH_LENGTH + CALF_LENGTH + ANKLE_LENGTH} m)"
        )
    return np.asarray(q, dtype=np.float64)
