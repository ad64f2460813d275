"""Rerun replays of closed-loop rollouts: see what a rollout did (issue 9).

:func:`write_rrd` turns the NumPy :class:`jaxwalk.sim.Log` of a batch (leading axes ``(B, n_ticks)``,
from ``jaxwalk.sim.simulate(..., log=True)``) into one offline ``.rrd`` file (rerun-sdk 0.41,
``rr.RecordingStream`` + ``save``; open it with ``rerun FILE.rrd``). Everything is on the
``sim_time`` timeline (duration, 8 ms ticks) and written columnar (``send_columns``). Each
selected rollout ``i`` gets its own entity root: ``/best_rollout_{i}``, ``/median_rollout_{i}``,
``/worst_rollout_{i}`` for the picks of :func:`select_rollouts` and of a tuning run's replay, else
``/rollout_{i}`` (:func:`entity_root`); its 3D content sits under ``ROOT/world``, shifted by
``j * spacing`` along y so that several rollouts stand side by side. Entity layout of one rollout
(all positions in the MuJoCo world frame, m)::

    world/robot/<body>             Transform3D per tick (MuJoCo xpos, xquat), static boxes/capsules below
    world/terrain                  the true terrain boxes (planned + terrain error), static
    world/footsteps/{right,left}   planned footholds (sole rectangles, thesis Fig. 3.2), static
    world/paths/{cob_ref,zmp_ref,com}  whole trajectories, static
    world/support_polygon          convex hull of the loaded soles (grf > 20 N), per tick
    world/{com,com_ground,cob,cob_ref,feet_ref}   per tick points
    world/zmp/{ref,preview,estimated,cop}   per tick points on the ground
    world/grf                      normal contact force of each loaded foot at its CoP (1 mm/N)
    ft/{right,left}/{fx,fy,fz,tx,ty}/{true,meas,filtered}   F/T [N, N m], sensor frame (z down, loaded Fz > 0)
    imu/{roll,pitch,gyro_roll,gyro_pitch}/{true,meas,filtered}, imu/acc_{x,y,z}/{true,meas}
    zmp/{x,y}/{ref,preview,estimated,cop}, com/{x,y,z}/{com,cob,cob_ref}   plan frame (S_global)
    zmp/support_margin                      support-foot CoP to sole edge in SSP [m] (support_margin)
    grf/{right,left}, torque/max_abs, joints/<joint>/{cmd,actual}
    corrections/{cob,rf,lf}/{dx,dy,dz,droll,dpitch,dyaw}, corrections/f_des/{right,left}_{fx,fy,fz}
    phase/{phase,robotis_phase}, landing/{right,left}/{status,detect}
    safety/{alive,saturated,zmp_ok,fall,comm_break,stopped,ik_hold,dsp_active}
    events                         TextLog: phase changes, landing statuses, safety events, failure

Frames: ``xpos``/``xquat`` are MuJoCo world; ``cob``/``com``/``ref``/``cop`` are the plan frame
(S_global). The offset world - plan is recovered exactly from the log (:func:`world_offset`).
The estimated ZMP is the thesis controller's own (``diag.zmp_est``, S_robot, mapped back with the
reference's ``robot_pos`` and CoB yaw: inverse of :func:`jaxwalk.gait.to_robot_frame`); the ROBOTIS
controller estimates none, so for it (and open loop) the same estimator (thesis Sec. 4.2.5) is
applied to its filtered F/T here (:func:`ft_zmp_global`). The filtered F/T
(``diag.ft``, S_robot axes, thesis eq. 4.20) is shown in sensor axes (``Rx(pi)`` back: Fy, Fz, Ty
negated; foot tilt ignored) so that it overlays the raw readings; it also includes the F/T scale
factor of eq. (6.5). IMU angles are the pelvis roll/pitch of
:func:`jaxwalk.balance.preprocess.imu_roll_pitch` (ROBOTIS §5.2), for the true and the faulty
readings alike.

:func:`read_rrd` reads a file back (``rerun.chunk.RrdReader``, no query server needed) and
:func:`select_rollouts` picks best / median / worst rollouts of a batch. This module does not
import JAX.

The web viewer (issue 18): :func:`serve_web` serves a recording in rerun's web viewer (the rerun
CLI that the rerun-sdk wheel ships, ``rerun --serve-web FILE``: an HTTP server for the viewer and a
gRPC server holding the recording, both on 127.0.0.1) and :func:`web_viewer_url` is the page that
opens it; ``jaxwalk replay FILE.rrd --web`` runs both. :func:`screenshot_web` loads such a page in
headless Chromium (the Debian package, driven over the Chrome DevTools Protocol) and saves a PNG
(the test of the viewer, ``docs/replay.png``).
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Optional, Sequence
from urllib.parse import quote

import mujoco
import numpy as np

from jaxwalk import robot
from jaxwalk import terrain as T
from jaxwalk.balance.phases import LANDING_STATUS_NAMES, ROBOTIS_PHASE_NAMES, THESIS_PHASE_NAMES
from jaxwalk.balance.preprocess import gyro_roll_pitch, imu_roll_pitch
from jaxwalk.balance.zmp_estimation import estimate_zmp
from jaxwalk.gait import to_robot_frame
from jaxwalk.kinematics import LEG_JOINTS, rpy_to_matrix
from jaxwalk.metrics import FAILURE_NAMES
from jaxwalk.robot import leg_qpos_cols
from jaxwalk.terrain import SOLE_LATERAL_OFFSET, SOLE_LENGTH, SOLE_WIDTH, quat_to_mat
from jaxwalk.types import LEFT_SWING, RIGHT_SWING

TIMELINE = "sim_time"
GRF_LOADED = 20.0  # N, a foot with more normal force is loaded (same threshold as the Log's CoP)
ARROW_SCALE = 1e-3  # m per N for the force arrows
LINK_RADIUS = 0.03  # m, capsule radius of the leg links
DEFAULT_SPACING = 2.5  # m between rollouts along y (terrain boxes are 2 m wide)
FT_NAMES = ("fx", "fy", "fz", "tx", "ty", "tz")
FT_SENSOR_SIGN = np.array([1.0, -1.0, -1.0, 1.0, -1.0])  # S_robot axes -> sensor axes (Rx(pi)), [Fx Fy Fz Tx Ty]
ADJ_NAMES = ("dx", "dy", "dz", "droll", "dpitch", "dyaw")
SIDES = ("right", "left")
ROLLOUT_ROOT = "/rollout_{}"
PICK_NAMES = ("best", "median", "worst")

_RIGHT, _LEFT = (220, 60, 60, 255), (60, 90, 230, 255)
_COLORS = dict(true=(40, 40, 40, 255), meas=(230, 120, 20, 255), filtered=(30, 150, 60, 255),
               ref=(120, 120, 120, 255), preview=(150, 60, 200, 255), estimated=(30, 150, 60, 255),
               cop=(220, 40, 40, 255), com=(230, 160, 0, 255), cob=(0, 160, 200, 255), cob_ref=(120, 120, 120, 255),
               cmd=(120, 120, 120, 255), actual=(40, 40, 40, 255))


# ------------------------------------------------------------------------------------ helpers
def _take(tree, i):
    """Index ``i`` on the leading axis of every array leaf of a (nested) NamedTuple; None stays None."""
    if tree is None:
        return None
    if isinstance(tree, tuple) and hasattr(tree, "_fields"):
        return type(tree)(*[_take(x, i) for x in tree])
    if isinstance(tree, (tuple, list)):
        return type(tree)(_take(x, i) for x in tree)
    if isinstance(tree, dict):
        return {k: _take(v, i) for k, v in tree.items()}
    return np.asarray(tree)[i]


def _quat_to_mat(q):
    """Rotation matrices (..., 3, 3) of wxyz quaternions (..., 4)."""
    return quat_to_mat(np.asarray(q, float))


def _wxyz_to_xyzw(q):
    q = np.asarray(q, float)
    return q[..., [1, 2, 3, 0]]


def _model(model):
    if model is None:
        model = robot.load_model("johnny5")
    return model


def world_offset(log, model=None) -> np.ndarray:
    """World minus plan frame offset (..., 3) of each rollout, recovered from the log: the CoB site
    is rigid in the pelvis, so ``offset = xpos_pelvis + R(xquat_pelvis) p_cob - cob_plan``
    (:func:`jaxwalk.sim.rollout`), averaged over the alive ticks (it is a constant per rollout)."""
    model = _model(model)
    sid = model.site("cob").id
    body = int(model.site_bodyid[sid])
    p = np.asarray(model.site_pos[sid], float)
    xpos = np.asarray(log.xpos, float)[..., body, :]
    rot = _quat_to_mat(np.asarray(log.xquat, float)[..., body, :])
    site = xpos + rot @ p
    off = site - np.asarray(log.cob, float)
    alive = np.asarray(log.alive, bool)[..., None]
    ok = alive & np.all(np.isfinite(off), axis=-1, keepdims=True)
    w = np.where(ok, 1.0, 0.0)
    n = np.maximum(w.sum(axis=-2), 1.0)
    mean = np.where(ok, off, 0.0).sum(axis=-2) / n
    # a rollout dead from tick 0: fall back to its first tick
    return np.where(w.sum(axis=-2) > 0, mean, off[..., 0, :])


def _series_lines(rec, path, name, color=None):
    import rerun as rr  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    kw = dict(names=[name])
    if color is not None:
        kw["colors"] = [color]
    rec.log(path, rr.SeriesLines(**kw), static=True)


def _send_scalars(rec, path, t, values, name=None, color=None):
    """One scalar series; non-finite samples are left out (gaps)."""
    import rerun as rr  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    v = np.asarray(values, float).reshape(-1)
    ok = np.isfinite(v)
    if not ok.any():
        return
    _series_lines(rec, path, name or path.rsplit("/", 1)[-1], color)
    rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=np.asarray(t, float)[ok])],
                     columns=rr.Scalars.columns(scalars=v[ok]))


def _rect_corners(pos, rpy, side_sign, z_off=0.0):
    """Corners (..., 5, 3) (closed) of the sole rectangle of a foot pose (sole frame, S_global),
    the rectangle centre ``SOLE_LATERAL_OFFSET`` outboard (thesis / thormang3 README)."""
    hx, hy = SOLE_LENGTH / 2, SOLE_WIDTH / 2
    c = side_sign * SOLE_LATERAL_OFFSET
    loc = np.array([[hx, c + hy, z_off], [-hx, c + hy, z_off], [-hx, c - hy, z_off], [hx, c - hy, z_off],
                    [hx, c + hy, z_off]])
    r = rpy_to_matrix(np.asarray(rpy, float))
    return np.asarray(pos, float)[..., None, :] + np.einsum("...ij,kj->...ki", r, loc)


def _hull2d(pts):
    """Convex hull (counter-clockwise, closed) of 2-D points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(pts, 6))))
    if len(pts) <= 2:
        return np.array(pts + pts[:1])

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    return np.array(hull + hull[:1])


def sole_corners_world(log, model=None) -> np.ndarray:
    """World corners (..., 2, 4, 3) of the right and left sole rectangles from the foot body poses
    (the ``*_foot_visual`` box bottom face of the MJCF)."""
    model = _model(model)
    out = []
    for side in ("r", "l"):
        g = model.geom(f"{side}_foot_visual").id
        b = int(model.geom_bodyid[g])
        gp, gs = np.asarray(model.geom_pos[g], float), np.asarray(model.geom_size[g], float)
        loc = np.array([[sx * gs[0], sy * gs[1], -gs[2]] for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))]) + gp
        rot = _quat_to_mat(np.asarray(log.xquat, float)[..., b, :])
        out.append(np.asarray(log.xpos, float)[..., b, None, :] + np.einsum("...ij,kj->...ki", rot, loc))
    return np.stack(out, axis=-3)


def support_polygons(log, model=None, threshold=GRF_LOADED):
    """Per tick the closed convex hull (m, 3) of the loaded soles' corners (world frame; z the mean
    corner height), or an empty (0, 3) array when no foot carries more than ``threshold`` N."""
    corners = sole_corners_world(log, model)  # (T, 2, 4, 3)
    grf = np.asarray(log.grf, float)
    polys = []
    for k in range(corners.shape[0]):
        loaded = grf[k] > threshold
        if not loaded.any():
            polys.append(np.zeros((0, 3)))
            continue
        c = corners[k][loaded].reshape(-1, 3)
        h = _hull2d(c[:, :2])
        polys.append(np.concatenate([h, np.full((len(h), 1), c[:, 2].mean())], axis=1))
    return polys


def footholds(ref, side: int, tol: float = 1e-3):
    """Planned footholds of one foot from the per-tick reference (S_global): the foot poses held
    while the foot is not swinging (``moving_foot`` != its swing code or outside the SSP),
    deduplicated (to ``tol``) in time order. Returns (positions (n, 3), rpy (n, 3))."""
    pos = np.asarray(ref.rf_pos if side == 0 else ref.lf_pos, float)
    rpy = np.asarray(ref.rf_rpy if side == 0 else ref.lf_rpy, float)
    t = np.asarray(ref.t, float)
    swing = (np.asarray(ref.moving_foot) == (RIGHT_SWING if side == 0 else LEFT_SWING)) & \
        (t > np.asarray(ref.ssp_start)) & (t < np.asarray(ref.ssp_end))
    out_p, out_r = [], []
    for k in np.flatnonzero(~swing):
        if not out_p or np.max(np.abs(pos[k] - out_p[-1])) > tol:
            out_p.append(pos[k])
            out_r.append(rpy[k])
    return np.array(out_p).reshape(-1, 3), np.array(out_r).reshape(-1, 3)


def zmp_est_global(ref, zmp_est):
    """S_robot -> S_global for points (inverse of :func:`jaxwalk.gait.to_robot_frame`):
    ``p = Rz(yaw_cob) p_r + robot_pos``."""
    yaw = np.asarray(ref.cob_rpy, float)[..., 2]
    o = np.asarray(ref.robot_pos if ref.robot_pos is not None else ref.cob_pos, float)
    if ref.robot_pos is None:
        o = np.concatenate([0.5 * (np.asarray(ref.rf_pos)[..., :2] + np.asarray(ref.lf_pos)[..., :2]),
                            np.asarray(ref.cob_pos)[..., 2:3]], axis=-1)
    p = np.asarray(zmp_est, float)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * p[..., 0] - s * p[..., 1], s * p[..., 0] + c * p[..., 1], p[..., 2]], axis=-1) + o


def ft_zmp_global(ref, ft_filtered, threshold=GRF_LOADED):
    """ZMP (T, 3) in S_global from the filtered F/T (``diag.ft``, S_robot axes, eq. 4.20) with the
    thesis estimator (Sec. 4.2.5: SSP eq. 4.28, DSP eq. D.5-D.9, on the Virtual Slope eq. 4.24),
    the feet at their reference poses; a foot is on the ground when its filtered ``-Fz`` exceeds
    ``threshold`` N. NaN where no foot is loaded. For controllers that estimate no ZMP themselves
    (ROBOTIS, open loop)."""
    rr_ = to_robot_frame(ref)
    ft = np.asarray(ft_filtered, float)
    rf, lf, vs = (np.asarray(a, float) for a in (rr_.rf_pos, rr_.lf_pos, rr_.vs_normal))
    out = np.full((ft.shape[0], 3), np.nan)
    for k in range(ft.shape[0]):
        on = -ft[k, :, 2] > threshold
        if not on.any():
            continue
        torque = np.concatenate([ft[k, :, 3:5], np.zeros((2, 1))], axis=1)
        p, ok = estimate_zmp(ft[k, :, 0:3], torque, np.stack([rf[k], lf[k]]), vs[k], on)
        if ok:
            out[k] = p
    return zmp_est_global(ref, out)


def support_margin(log, model=None, min_load: float = 50.0):
    """Per tick the support foot's CoP margin from the log, the NumPy counterpart of the in-loop
    metric (``Outcome.min_zmp_margin`` / ``time_tipping``): in the SSP, with the support sole
    loaded above ``min_load`` N, the signed distance (m, > 0 inside) of its true CoP to the sole
    rectangle's edge in the sole frame; +inf elsewhere. Returns ``(margin (..., T), edge (..., T))``
    with ``edge`` 0 where the nearest edge is the toe or heel, 1 where it is a side. Ticks after a
    failure (frozen state) are included: mask them with ``log.alive``, as the in-loop metric does.

    The CoP comes back to the world through :func:`world_offset`; the sole frame is the
    ``*_sole`` site of the foot body at the logged foot pose.
    """
    model = _model(model)
    ref = log.ref
    t = np.asarray(ref.t, float)
    ssp = (t >= np.asarray(ref.ssp_start)) & (t < np.asarray(ref.ssp_end))
    mf = np.asarray(ref.moving_foot)
    cop_w = np.asarray(log.cop, float) + world_offset(log, model)[..., None, None, :]
    grf = np.asarray(log.grf, float)
    out, edge = np.full(t.shape, np.inf), np.zeros(t.shape, int)
    for s, name, swing_other, sign in ((0, "r_sole", LEFT_SWING, -1.0), (1, "l_sole", RIGHT_SWING, 1.0)):
        sid = model.site(name).id
        b = int(model.site_bodyid[sid])
        rot = _quat_to_mat(np.asarray(log.xquat, float)[..., b, :])
        site = np.asarray(log.xpos, float)[..., b, :] + rot @ np.asarray(model.site_pos[sid], float)
        p = np.einsum("...ji,...j->...i", rot, cop_w[..., s, :] - site)
        mx = SOLE_LENGTH / 2 - np.abs(p[..., 0])
        my = SOLE_WIDTH / 2 - np.abs(p[..., 1] - sign * SOLE_LATERAL_OFFSET)
        sup = ssp & (mf == swing_other) & (grf[..., s] > min_load) & np.isfinite(mx) & np.isfinite(my)
        out = np.where(sup, np.minimum(mx, my), out)
        edge = np.where(sup, (my < mx).astype(int), edge)
    return out, edge


def combined_cop(cop, grf):
    """Whole-body CoP (..., 3): the normal-force-weighted mean of the loaded feet's CoPs; NaN when unloaded."""
    cop = np.asarray(cop, float)
    w = np.where(np.isfinite(cop[..., 0]), np.asarray(grf, float), 0.0)
    tot = w.sum(axis=-1)
    num = np.nansum(np.where(np.isfinite(cop), cop, 0.0) * w[..., None], axis=-2)
    return np.where(tot[..., None] > GRF_LOADED, num / np.maximum(tot, 1e-9)[..., None], np.nan)


# ------------------------------------------------------------------------------------ selection
def select_rollouts(outcome, score=None):
    """Best, median and worst rollout of a batch: ``(indices, labels)``, duplicates removed.

    ``score`` (lower is better, (B,)) defaults to: successful rollouts by CoB RMS error, failed
    ones after them, the earlier failure the worse."""
    if score is None:
        ok = np.asarray(outcome.success, bool)
        err = np.asarray(outcome.cob_rms_error, float)
        ft = np.asarray(outcome.fall_time, float)
        score = np.where(ok, err, 1e3 - np.where(np.isfinite(ft), ft, 0.0))
    score = np.asarray(score, float)
    if score.ndim != 1 or score.size == 0:
        raise ValueError(f"score must be a non-empty (B,) array, got shape {score.shape}")
    order = np.argsort(score, kind="stable")
    picks = [("best", order[0]), ("median", order[(len(order) - 1) // 2]), ("worst", order[-1])]
    idx, labels = [], []
    for name, i in picks:
        if int(i) not in idx:
            idx.append(int(i))
            labels.append(f"{name} (#{int(i)})")
    return idx, labels


# ------------------------------------------------------------------------------------ robot geometry
def _side_color(name):
    return _RIGHT if name.startswith("r_") else _LEFT if name.startswith("l_") else (150, 150, 165, 255)


def _robot_geometry(rec, base, model):
    """Static boxes / capsules of each body in its own frame: the MJCF visual boxes, sole-corner
    spheres, and one capsule from each body origin to each child body origin (the leg links)."""
    import rerun as rr  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    names = [model.body(b).name for b in range(model.nbody)]
    gtype, gbody = np.asarray(model.geom_type), np.asarray(model.geom_bodyid)
    for b in range(1, model.nbody):
        path = f"{base}/{names[b]}"
        boxes = np.flatnonzero((gbody == b) & (gtype == mujoco.mjtGeom.mjGEOM_BOX))
        if boxes.size:
            if names[b].endswith("foot_link"):
                col = [_side_color(names[b])] * boxes.size
            else:
                col = [tuple(int(x) for x in np.asarray(model.geom_rgba[g]) * 255) for g in boxes]
            rec.log(f"{path}/boxes", rr.Boxes3D(centers=model.geom_pos[boxes], half_sizes=model.geom_size[boxes],
                                                quaternions=_wxyz_to_xyzw(model.geom_quat[boxes]), colors=col,
                                                fill_mode="solid"), static=True)
        spheres = np.flatnonzero((gbody == b) & (gtype == mujoco.mjtGeom.mjGEOM_SPHERE))
        if spheres.size:
            rec.log(f"{path}/contacts", rr.Points3D(model.geom_pos[spheres], radii=model.geom_size[spheres, 0],
                                                    colors=[(40, 40, 40, 255)]), static=True)
        segs = [np.asarray(model.body_pos[c], float) for c in range(model.nbody)
                if model.body_parentid[c] == b and c != b]
        segs = [s for s in segs if np.linalg.norm(s) > 0.01]
        if segs:
            lengths, quats = [], []
            z = np.array([0.0, 0.0, 1.0])
            for s in segs:  # rotation taking +z (the capsule axis) onto the segment
                n = np.linalg.norm(s)
                axis = np.cross(z, s / n)
                sa = np.linalg.norm(axis)
                ang = np.arctan2(sa, float(np.dot(z, s / n)))
                axis = axis / sa if sa > 1e-9 else np.array([1.0, 0.0, 0.0])
                quats.append(np.concatenate([axis * np.sin(ang / 2), [np.cos(ang / 2)]]))  # xyzw
                lengths.append(n)
            rec.log(f"{path}/links", rr.Capsules3D(lengths=lengths, radii=[LINK_RADIUS] * len(segs),
                                                   translations=np.zeros((len(segs), 3)), quaternions=np.array(quats),
                                                   colors=[_side_color(names[b])]), static=True)


# ------------------------------------------------------------------------------------ one rollout
def _events(lg, t, phase_names, failure_name, thesis=False):
    """Rows (t, level, text) of the discrete events of one rollout, up to its failure: balance phase
    changes (ROBOTIS §5.4 / thesis Table 4.1), landing statuses and detections (Table 4.1),
    saturation, IK holds, safety events (fall, communication breakdown, stop) and the failure."""
    d = lg.diag
    ev = []

    ph = np.asarray(d.phase).astype(int)
    for k in np.flatnonzero(np.concatenate([[True], ph[1:] != ph[:-1]])):
        name = phase_names[ph[k]] if 0 <= ph[k] < len(phase_names) else str(ph[k])
        ev.append((t[k], "DEBUG", f"phase {ph[k]}: {name}"))
    if phase_names is not ROBOTIS_PHASE_NAMES:
        rp = np.asarray(d.robotis_phase).astype(int)
        for k in np.flatnonzero(np.concatenate([[True], rp[1:] != rp[:-1]])):
            n = ROBOTIS_PHASE_NAMES[rp[k]] if 0 <= rp[k] < len(ROBOTIS_PHASE_NAMES) else str(rp[k])
            ev.append((t[k], "TRACE", f"ROBOTIS phase {rp[k]}: {n}"))
    ls = np.asarray(d.landing_status).astype(int)
    ld = np.asarray(d.landing_detect, bool)
    for s, side in enumerate(SIDES):
        x = ls[:, s]
        for k in np.flatnonzero(np.concatenate([[False], x[1:] != x[:-1]])):
            n = LANDING_STATUS_NAMES[x[k]] if 0 <= x[k] < len(LANDING_STATUS_NAMES) else str(x[k])
            ev.append((t[k], "INFO", f"{side} foot landing status: {n}"))
        for k in np.flatnonzero(ld[1:, s] & ~ld[:-1, s]) + 1:
            ev.append((t[k], "INFO", f"{side} foot landing detected"))
    flags = [("saturated", "WARN", "a balance correction saturated"), ("zmp_ok", None, None),
             ("ik_hold", "WARN", "IK failed: previous command held"), ("fall", "ERROR", "safety: fall detected"),
             ("comm_break", "ERROR", "safety: communication breakdown"), ("stopped", "ERROR", "safety stop")]
    for name, level, text in flags:
        x = np.asarray(getattr(d, name), bool)
        if name == "zmp_ok":
            if not thesis:
                continue
            for k in np.flatnonzero(np.concatenate([[not x[0]], x[:-1] & ~x[1:]])):
                ev.append((t[k], "WARN", "estimated ZMP outside the support polygon"))
            continue
        on = np.flatnonzero(np.concatenate([[x[0]], x[1:] & ~x[:-1]]))
        off = np.flatnonzero(np.concatenate([[False], ~x[1:] & x[:-1]]))
        for k in on:
            ev.append((t[k], level, text))
        if name == "saturated":
            for k in off:
                ev.append((t[k], "DEBUG", "saturation released"))
    alive = np.asarray(lg.alive, bool)
    dead = np.flatnonzero(~alive)
    if dead.size:  # after a failure the rollout is frozen: its later phases are not events
        ev = [e for e in ev if e[0] <= t[dead[0]]]
        ev.append((t[dead[0]], "CRITICAL", f"rollout failed ({failure_name}); state frozen from here"))
    ev.sort(key=lambda e: e[0])
    return ev


def _log_rollout(rec, lg, root, label, y_shift, model, terrain=None, controller="robotis", failure_name="failed",
                 info_text=""):
    import rerun as rr  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    t = np.asarray(lg.t, float)
    n = t.shape[0]
    tcol = [rr.TimeColumn(TIMELINE, duration=t)]
    off = world_offset(lg, model)
    ref, d = lg.ref, lg.diag
    w = f"{root}/world"
    rec.log(w, rr.Transform3D(translation=[0.0, y_shift, 0.0]), static=True)
    rec.log(f"{root}/info", rr.TextDocument(f"# {label}\n\n{info_text}", media_type="text/markdown"), static=True)

    # ---- robot: one Transform3D column per body
    names = [model.body(b).name for b in range(model.nbody)]
    _robot_geometry(rec, f"{w}/robot", model)
    xpos, xquat = np.asarray(lg.xpos, float), np.asarray(lg.xquat, float)
    for b in range(1, model.nbody):
        rec.send_columns(f"{w}/robot/{names[b]}", indexes=tcol,
                         columns=rr.Transform3D.columns(translation=xpos[:, b], quaternion=_wxyz_to_xyzw(xquat[:, b])))

    # ---- terrain (world frame, as MJX sees it) and a floor patch
    if terrain is not None:
        pos, size, quat = (np.asarray(a, float) for a in terrain)
        used = pos[:, 2] > -5.0
        if used.any():
            rec.log(f"{w}/terrain", rr.Boxes3D(centers=pos[used], half_sizes=size[used],
                                               quaternions=_wxyz_to_xyzw(quat[used]),
                                               colors=[(140, 125, 110, 255)], fill_mode="solid"), static=True)
    x0, x1 = float(np.nanmin(xpos[:, 1:, 0])) - 0.5, float(np.nanmax(xpos[:, 1:, 0])) + 0.5
    rec.log(f"{w}/floor", rr.Boxes3D(centers=[[0.5 * (x0 + x1), 0.0, -0.0025]],
                                     half_sizes=[[0.5 * (x1 - x0), 1.0, 0.0025]],
                                     colors=[(205, 205, 205, 255)], fill_mode="solid"), static=True)

    # ---- plan: footholds, reference paths
    for s, side in enumerate(SIDES):
        p, r = footholds(ref, s)
        if len(p):
            rect = _rect_corners(p + off, r, -1.0 if s == 0 else 1.0, z_off=0.002)
            rec.log(f"{w}/footsteps/{side}", rr.LineStrips3D(list(rect), radii=0.004,
                                                             colors=[_RIGHT if s == 0 else _LEFT]), static=True)
    cob_ref = np.asarray(ref.cob_pos, float) + off
    zmp_ref = np.concatenate([np.asarray(ref.zmp_ref, float), np.zeros((n, 1))], axis=1) + off
    z_feet = np.minimum(np.asarray(ref.rf_pos, float)[:, 2], np.asarray(ref.lf_pos, float)[:, 2]) + off[2]
    zmp_ref[:, 2] = z_feet + 0.003
    rec.log(f"{w}/paths/cob_ref", rr.LineStrips3D([cob_ref], radii=0.003, colors=[_COLORS["cob_ref"]]), static=True)
    rec.log(f"{w}/paths/zmp_ref", rr.LineStrips3D([zmp_ref], radii=0.003, colors=[_COLORS["ref"]]), static=True)
    com = np.asarray(lg.com, float) + off
    rec.log(f"{w}/paths/com", rr.LineStrips3D([com], radii=0.002, colors=[_COLORS["com"]]), static=True)

    # ---- per-tick 3D: CoM, CoB, references, ZMPs, support polygon, forces
    cob = np.asarray(lg.cob, float) + off
    com_ground = np.concatenate([com[:, :2], z_feet[:, None]], axis=1)
    feet_ref = np.stack([np.asarray(ref.rf_pos, float), np.asarray(ref.lf_pos, float)], axis=1) + off
    for name, pts, rad, col in (("com", com, 0.025, _COLORS["com"]), ("com_ground", com_ground, 0.012, _COLORS["com"]),
                                ("cob", cob, 0.02, _COLORS["cob"]), ("cob_ref", cob_ref, 0.015, _COLORS["cob_ref"])):
        rec.log(f"{w}/{name}", rr.Points3D.from_fields(radii=[rad], colors=[col]), static=True)
        rec.send_columns(f"{w}/{name}", indexes=tcol, columns=rr.Points3D.columns(positions=pts))
    rec.log(f"{w}/feet_ref", rr.Points3D.from_fields(radii=[0.012], colors=[_RIGHT, _LEFT]), static=True)
    rec.send_columns(f"{w}/feet_ref", indexes=tcol,
                     columns=rr.Points3D.columns(positions=feet_ref.reshape(-1, 3)).partition([2] * n))
    zmp_prev = np.concatenate([np.asarray(ref.zmp_model, float), np.zeros((n, 1))], axis=1) + off
    zmp_prev[:, 2] = zmp_ref[:, 2]
    if controller == "thesis":  # the controller's own estimate (last valid value held)
        zmp_est_g = zmp_est_global(ref, np.asarray(d.zmp_est, float))
    else:
        zmp_est_g = ft_zmp_global(ref, d.ft)
    zmp_est = zmp_est_g + off
    zmp_est[:, 2] = zmp_ref[:, 2]
    cop_all = combined_cop(lg.cop, lg.grf)
    cop_w = cop_all + off
    for name, pts in (("ref", zmp_ref), ("preview", zmp_prev), ("estimated", zmp_est), ("cop", cop_w)):
        ok = np.all(np.isfinite(pts), axis=1)
        if not ok.any():
            continue
        rec.log(f"{w}/zmp/{name}", rr.Points3D.from_fields(radii=[0.015], colors=[_COLORS[name]]), static=True)
        rec.send_columns(f"{w}/zmp/{name}", indexes=[rr.TimeColumn(TIMELINE, duration=t[ok])],
                         columns=rr.Points3D.columns(positions=pts[ok]))
    polys = support_polygons(lg, model)
    rec.log(f"{w}/support_polygon", rr.LineStrips3D.from_fields(radii=[0.004], colors=[(20, 170, 90, 255)]), static=True)
    rec.send_columns(f"{w}/support_polygon", indexes=tcol,
                     columns=rr.LineStrips3D.columns(strips=[p if len(p) else np.zeros((0, 3)) for p in polys]))
    cop_f = np.asarray(lg.cop, float) + off
    grf = np.asarray(lg.grf, float)
    origins, vectors, colors, counts = [], [], [], []
    for k in range(n):
        c = 0
        for s in range(2):
            if grf[k, s] > GRF_LOADED and np.all(np.isfinite(cop_f[k, s])):
                origins.append(cop_f[k, s])
                vectors.append([0.0, 0.0, grf[k, s] * ARROW_SCALE])
                colors.append(_RIGHT if s == 0 else _LEFT)
                c += 1
        counts.append(c)
    if origins:
        rec.send_columns(f"{w}/grf", indexes=tcol,
                         columns=rr.Arrows3D.columns(origins=np.array(origins), vectors=np.array(vectors),
                                                     colors=np.array(colors, np.uint8)).partition(counts))

    # ---- time series
    S = lambda path, v, **kw: _send_scalars(rec, f"{root}/{path}", t, v, **kw)  # noqa: E731
    ft_t, ft_m, ft_f = (np.asarray(a, float) for a in (lg.ft_true, lg.ft_meas, d.ft))
    for s, side in enumerate(SIDES):
        for j, nm in enumerate(FT_NAMES):
            S(f"ft/{side}/{nm}/true", ft_t[:, s, j], color=_COLORS["true"])
            S(f"ft/{side}/{nm}/meas", ft_m[:, s, j], color=_COLORS["meas"])
            if j < 5:
                S(f"ft/{side}/{nm}/filtered", FT_SENSOR_SIGN[j] * ft_f[:, s, j], color=_COLORS["filtered"])
    imu_t, imu_m, imu_f = (np.asarray(a, float) for a in (lg.imu_true, lg.imu_meas, d.imu))
    for nm, arr in (("true", imu_t), ("meas", imu_m)):
        q = arr[:, 0:4]
        rp = np.array([imu_roll_pitch(q[k]) for k in range(n)]).reshape(n, 2)
        g = np.stack(gyro_roll_pitch(arr[:, 4:7].T), axis=-1)
        S(f"imu/roll/{nm}", rp[:, 0], color=_COLORS[nm])
        S(f"imu/pitch/{nm}", rp[:, 1], color=_COLORS[nm])
        S(f"imu/gyro_roll/{nm}", g[:, 0], color=_COLORS[nm])
        S(f"imu/gyro_pitch/{nm}", g[:, 1], color=_COLORS[nm])
        for j, ax in enumerate("xyz"):
            S(f"imu/acc_{ax}/{nm}", arr[:, 7 + j], color=_COLORS[nm])
    for j, nm in enumerate(("gyro_roll", "gyro_pitch", "roll", "pitch")):
        S(f"imu/{nm}/filtered", imu_f[:, j], color=_COLORS["filtered"])
    for j, ax in enumerate("xy"):
        S(f"zmp/{ax}/ref", np.asarray(ref.zmp_ref, float)[:, j], color=_COLORS["ref"])
        S(f"zmp/{ax}/preview", np.asarray(ref.zmp_model, float)[:, j], color=_COLORS["preview"])
        S(f"zmp/{ax}/estimated", zmp_est_g[:, j], color=_COLORS["estimated"])
        S(f"zmp/{ax}/cop", cop_all[:, j], color=_COLORS["cop"])
    margin, _ = support_margin(lg, model)  # SSP only (gaps elsewhere); 0 = the foot rolls on an edge
    S("zmp/support_margin", np.where(np.isfinite(margin), margin, np.nan), color=_COLORS["cop"])
    for j, ax in enumerate("xyz"):
        S(f"com/{ax}/com", np.asarray(lg.com, float)[:, j], color=_COLORS["com"])
        S(f"com/{ax}/cob", np.asarray(lg.cob, float)[:, j], color=_COLORS["cob"])
        S(f"com/{ax}/cob_ref", np.asarray(ref.cob_pos, float)[:, j], color=_COLORS["cob_ref"])
    for s, side in enumerate(SIDES):
        S(f"grf/{side}", grf[:, s], color=_RIGHT if s == 0 else _LEFT)
    S("torque/max_abs", np.max(np.abs(np.asarray(lg.torque, float)), axis=1))
    qpos, qcmd = np.asarray(lg.qpos, float), np.asarray(lg.q_cmd, float)

    legs = leg_qpos_cols(qpos.shape[1])
    for j, jn in enumerate(LEG_JOINTS):
        S(f"joints/{jn}/cmd", qcmd[:, j], color=_COLORS["cmd"])
        S(f"joints/{jn}/actual", qpos[:, legs[j]], color=_COLORS["actual"])
    for grp, arr in (("cob", d.cob_adj), ("rf", d.rf_adj), ("lf", d.lf_adj)):
        arr = np.asarray(arr, float)
        for j, nm in enumerate(ADJ_NAMES):
            S(f"corrections/{grp}/{nm}", arr[:, j])
    fd = np.asarray(d.f_des, float)
    for s, side in enumerate(SIDES):
        for j, ax in enumerate("xyz"):
            S(f"corrections/f_des/{side}_f{ax}", fd[:, s, j])
    S("phase/phase", np.asarray(d.phase, float))
    S("phase/robotis_phase", np.asarray(d.robotis_phase, float))
    for s, side in enumerate(SIDES):
        S(f"landing/{side}/status", np.asarray(d.landing_status, float)[:, s], color=_RIGHT if s == 0 else _LEFT)
        S(f"landing/{side}/detect", np.asarray(d.landing_detect, float)[:, s])
    S("safety/alive", np.asarray(lg.alive, float))
    for nm in ("saturated", "zmp_ok", "fall", "comm_break", "stopped", "ik_hold", "dsp_active"):
        if nm in ("zmp_ok", "dsp_active") and controller != "thesis":
            continue  # not computed by the ROBOTIS controller
        S(f"safety/{nm}", np.asarray(getattr(d, nm), float))

    # ---- events
    names_ph = ROBOTIS_PHASE_NAMES if controller in ("robotis", "open_loop") else THESIS_PHASE_NAMES
    ev = _events(lg, t, names_ph, failure_name, thesis=controller == "thesis")
    if ev:
        rec.send_columns(f"{root}/events", indexes=[rr.TimeColumn(TIMELINE, duration=np.array([e[0] for e in ev]))],
                         columns=rr.TextLog.columns(text=[e[2] for e in ev], level=[e[1] for e in ev]))


# ------------------------------------------------------------------------------------ blueprint
def make_blueprint(roots: Sequence[str], labels: Sequence[str]):
    """3D view of all rollouts on the left, below it the info text of each rollout (one tab each);
    on the right one tab per rollout with its time series (F/T, IMU, ZMP, CoM/CoB, corrections,
    phases, safety, events), plus a comparison tab."""
    import rerun.blueprint as rrb  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    def ts(origin, name, contents="$origin/**"):
        return rrb.TimeSeriesView(origin=origin, name=name, contents=contents)

    tabs = []
    if len(roots) > 1:
        tabs.append(rrb.Vertical(
            ts("/", "F/T right Fz (meas)", [f"{r}/ft/right/fz/meas" for r in roots]),
            ts("/", "F/T left Fz (meas)", [f"{r}/ft/left/fz/meas" for r in roots]),
            ts("/", "ZMP y estimated", [f"{r}/zmp/y/estimated" for r in roots]),
            ts("/", "pitch (true)", [f"{r}/imu/pitch/true" for r in roots]),
            name="compare"))
    for r, lab in zip(roots, labels):
        tabs.append(rrb.Vertical(
            rrb.Grid(
                ts(f"{r}/ft/right/fz", "F/T right Fz [N]"), ts(f"{r}/ft/left/fz", "F/T left Fz [N]"),
                ts(f"{r}/ft/right", "F/T right (all)"), ts(f"{r}/ft/left", "F/T left (all)"),
                ts(f"{r}/zmp/x", "ZMP x [m]"), ts(f"{r}/zmp/y", "ZMP y [m]"),
                ts(f"{r}/imu/roll", "roll [rad]"), ts(f"{r}/imu/pitch", "pitch [rad]"),
                ts(f"{r}/imu", "IMU (all)"), ts(f"{r}/com", "CoM / CoB [m]"),
                ts(f"{r}/corrections/cob", "CoB corrections"), ts(f"{r}/corrections/f_des", "desired foot forces"),
                ts(f"{r}/corrections/rf", "right foot corrections"), ts(f"{r}/corrections/lf", "left foot corrections"),
                ts(f"{r}/phase", "phases"), ts(f"{r}/landing", "landing"),
                ts(f"{r}/safety", "safety flags"), ts(f"{r}/grf", "GRF [N]"),
                grid_columns=2),
            rrb.TextLogView(origin=f"{r}/events", name="events"),
            row_shares=[4, 1], name=lab))
    # one text view per rollout: a TextDocumentView shows one document only (the web viewer says so)
    infos = [rrb.TextDocumentView(origin=f"{r}/info", name="info" if len(roots) == 1 else f"info: {lab}")
             for r, lab in zip(roots, labels)]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(rrb.Spatial3DView(origin="/", name="rollouts", contents=[f"{r}/world/**" for r in roots]),
                         infos[0] if len(infos) == 1 else rrb.Tabs(*infos, active_tab=0), row_shares=[5, 1]),
            rrb.Tabs(*tabs, active_tab=0),
            column_shares=[3, 2]),
        rrb.TimePanel(state="expanded"), rrb.SelectionPanel(state="collapsed"), rrb.BlueprintPanel(state="collapsed"))


# ------------------------------------------------------------------------------------ public entry
def _terrain_of(scenarios, i):
    """The true terrain (8 boxes, world frame) of rollout ``i`` of a RolloutInputs batch (NumPy)."""
    w = scenarios.world
    tp = T.TerrainParams(*[np.asarray(x)[i] for x in w.terrain])
    return T.perturb(T.make_terrain(tp), np.asarray(w.terrain_error.dz)[i], np.asarray(w.terrain_error.dx)[i])


def entity_root(label: str, i: int) -> str:
    """Entity root of rollout ``i``: ``/best_rollout_12`` for a label "best (#12)" (best, median or
    worst first: the picks say what they are), else ``/rollout_{i}``."""
    word = str(label).split(" ", 1)[0].lower()
    return f"/{word}_rollout_{i}" if word in PICK_NAMES else ROLLOUT_ROOT.format(i)


def write_rrd(path, log, info: Optional[dict] = None, indices: Optional[Sequence[int]] = None,
              labels: Optional[Sequence[str]] = None, outcome=None, scenarios=None, terrain=None, model=None,
              spacing: float = DEFAULT_SPACING, application_id: str = "jaxwalk", blueprint=True,
              numbers: Optional[Sequence[int]] = None, progress=None) -> Path:
    """Write rollouts of a batch :class:`jaxwalk.sim.Log` (NumPy, axes ``(B, n_ticks, ...)``) to ``path``.

    ``info``: the dict of :func:`jaxwalk.sim.simulate` (``controller``, ``names``, optional ``scenarios``);
    ``indices``: rollouts to write (default: best/median/worst from ``outcome`` when given, else all
    up to 8); ``labels``: their names (tab titles); ``outcome``: the batch :class:`jaxwalk.metrics.Outcome`
    (failure names, selection, info text); ``scenarios``: the :class:`jaxwalk.sim.RolloutInputs` batch for the
    terrain (else ``info["scenarios"]``); ``terrain``: a :class:`jaxwalk.terrain.Terrain` with a leading
    batch axis instead; none of them: flat floor only. ``model``: the MjModel the rollouts used
    (default ``johnny5``). Rollout ``j`` of the selection is drawn ``j * spacing`` m along +y.
    Entity roots: :func:`entity_root` of each label and rollout number (``numbers``, default the
    indices: e.g. the held-out rollout numbers of a tuning replay). ``blueprint``: True for
    :func:`make_blueprint`, False for none (the viewer lays the views out itself), or a
    ``rerun.blueprint.Blueprint`` of your own. ``progress(k, n, label)``: after each rollout
    written. Returns the path.
    """
    import rerun as rr  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    info = dict(info or {})
    if log is None:
        raise ValueError("log is None: run jaxwalk.sim.simulate(..., log=True)")
    t = np.asarray(log.t)
    if t.ndim != 2:
        raise ValueError(f"log.t has shape {t.shape}: expected (B, n_ticks) (a batch Log from jaxwalk.sim.simulate)")
    nb = t.shape[0]
    if indices is None:
        if outcome is not None:
            indices, auto = select_rollouts(outcome)
            labels = auto if labels is None else labels
        else:
            indices = list(range(min(nb, 8)))
    indices = [int(i) for i in indices]
    bad = [i for i in indices if not 0 <= i < nb]
    if bad or not indices:
        raise ValueError(f"indices {indices}: each must be in [0, {nb}) and at least one given")
    if labels is None:
        labels = [f"rollout {i}" for i in indices]
    labels = [str(x) for x in labels]
    if len(labels) != len(indices):
        raise ValueError(f"{len(labels)} labels for {len(indices)} indices")
    if not np.isfinite(spacing) or spacing < 0:
        raise ValueError(f"spacing={spacing}: must be >= 0 m")
    scenarios = scenarios if scenarios is not None else info.get("scenarios")
    model = _model(model)
    controller = info.get("controller", "robotis")
    names = info.get("names")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)

    numbers = indices if numbers is None else [int(n) for n in numbers]
    if len(numbers) != len(indices):
        raise ValueError(f"{len(numbers)} numbers for {len(indices)} indices")
    rec = rr.RecordingStream(application_id)
    roots = [entity_root(lab, n) for lab, n in zip(labels, numbers)]
    if len(set(roots)) != len(roots):
        raise ValueError(f"entity roots {roots} repeat: give distinct labels or numbers")
    if blueprint is True:
        blueprint = make_blueprint(roots, labels)
    rec.save(str(path), default_blueprint=blueprint or None)
    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for j, (i, root, lab) in enumerate(zip(indices, roots, labels)):
        lg = _take(log, i)
        if terrain is not None:
            ter = _take(terrain, i)
        elif scenarios is not None:
            ter = _terrain_of(scenarios, i)
        else:
            ter = None
        fail = "failed"
        text = [f"rollout {i} of {nb}", f"controller: {controller}", f"noise: {info.get('noise', '?')}"]
        if names is not None:
            text.insert(1, f"scenario: {names[i]}")
        if outcome is not None:
            o = _take(outcome, i)
            fail = FAILURE_NAMES.get(int(o.failure), str(int(o.failure)))
            text += [f"success: {bool(o.success)}", f"failure: {fail}", f"fall time: {float(o.fall_time):.3f} s",
                     f"min ZMP margin: {float(o.min_zmp_margin):.4f} m", f"CoB RMS error: {float(o.cob_rms_error):.4f} m",
                     f"peak landing Fz: {float(o.peak_landing_fz):.0f} N", f"distance: {float(o.distance):.3f} m"]
        _log_rollout(rec, lg, root, lab, j * spacing, model, ter, controller, fail, "\n".join(f"- {x}" for x in text))
        if progress is not None:
            progress(j + 1, len(indices), lab)
    rec.flush()
    rec.disconnect()
    return path


# ------------------------------------------------------------------------------------ reading back
def read_rrd(path, prefix: str = "/") -> dict:
    """Read an ``.rrd`` back with the pinned rerun (``rerun.chunk.RrdReader``, no server).

    Returns ``{entity_path: {component: (times [s] or None for static, [row values])}}`` for the
    entities under ``prefix``, rows sorted by time; a Scalars row is a list of floats, a Points3D
    row a list of [x, y, z], and so on (``pyarrow`` ``to_pylist`` of the column)."""
    from rerun.chunk import RrdReader  # optional: rerun-sdk (a GPU box may lack it; the replay is then deferred)

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no .rrd file at {path}")
    acc = {}
    for chunk in RrdReader(str(path)).stream():
        ent = chunk.entity_path
        if not ent.startswith(prefix):
            continue
        rb = chunk.to_record_batch()
        cols = {f.name: f for f in rb.schema}
        times = None
        if TIMELINE in cols:
            times = np.asarray(rb.column(TIMELINE).cast("int64").to_numpy(zero_copy_only=False), float) * 1e-9
        for name, f in cols.items():
            kind = (f.metadata or {}).get(b"rerun:kind", b"").decode()
            if kind != "data":
                continue
            vals = rb.column(name).to_pylist()
            slot = acc.setdefault(ent, {}).setdefault(name, ([], []))
            slot[0].append(times if times is not None else np.full(len(vals), np.nan))
            slot[1].extend(vals)
    out = {}
    for ent, comps in acc.items():
        out[ent] = {}
        for name, (ts, vals) in comps.items():
            tt = np.concatenate(ts)
            if np.all(np.isnan(tt)):
                out[ent][name] = (None, vals)
                continue
            order = np.argsort(tt, kind="stable")
            out[ent][name] = (tt[order], [vals[k] for k in order])
    return out


def scalar_series(data: dict, entity: str):
    """``(t, values)`` NumPy arrays of a Scalars entity from :func:`read_rrd` (one value per row)."""
    if entity not in data or "Scalars:scalars" not in data[entity]:
        raise KeyError(f"no Scalars series at {entity!r}")
    t, v = data[entity]["Scalars:scalars"]
    return t, np.array([row[0] if row else np.nan for row in v], float)


def write_simulation(path, outcome, log, info: Optional[dict] = None, indices: Optional[Sequence[int]] = None,
                     labels: Optional[Sequence[str]] = None, **kw) -> Path:
    """``jaxwalk simulate --rrd FILE``: the best, median and worst rollouts of the batch (by
    :func:`select_rollouts`; one rollout when the batch has one) side by side, or ``indices``.
    Keyword arguments go to :func:`write_rrd`."""
    return write_rrd(path, log, info, indices=indices, labels=labels, outcome=outcome, **kw)


# ------------------------------------------------------------------------------------ web viewer
WEB_PORT, GRPC_PORT = 9090, 9876  # rerun's own defaults: the viewer's HTTP page, the recording's gRPC server
HOST = "127.0.0.1"  # both servers listen here only (reach them from elsewhere through ssh -L)
CHROMIUM = "/usr/bin/chromium"  # the Debian package
# Headless, no sandbox (root in CI), WebGL on SwiftShader (no GPU: the viewer says "Software rasterizer"),
# nothing fetched from the network, a fresh profile per call (added by screenshot_web).
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--hide-scrollbars",
                  "--remote-debugging-port=0")


def rerun_cli() -> Path:
    """The rerun CLI binary that the rerun-sdk wheel ships (``rerun_cli/rerun``, the one behind the
    ``rerun`` command); ``$RERUN_CLI_PATH`` overrides it, as it does for ``rerun``."""
    if os.environ.get("RERUN_CLI_PATH"):
        return Path(os.environ["RERUN_CLI_PATH"])
    import rerun_cli  # optional: the rerun CLI of rerun-sdk

    exe = Path(rerun_cli.__file__).with_name("rerun")
    if not exe.is_file():
        raise FileNotFoundError(2, "the rerun CLI binary is missing from rerun-sdk (pip install rerun-sdk==0.41.0)",
                                str(exe))
    return exe


def web_viewer_url(web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT) -> str:
    """The page of :func:`serve_web`: the viewer at ``http://127.0.0.1:WEB_PORT`` opening the
    recording of the gRPC server (``?url=rerun+http://127.0.0.1:GRPC_PORT/proxy``)."""
    return f"http://{HOST}:{web_port}/?url={quote(f'rerun+http://{HOST}:{grpc_port}/proxy', safe='')}"


def port_free(port: int) -> bool:
    """Whether ``127.0.0.1:port`` can be listened on now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind((HOST, int(port)))
        except OSError:
            return False
    return True


def wait_for_port(port: int, timeout: float = 30.0, proc: Optional[subprocess.Popen] = None) -> bool:
    """Wait until something listens on ``127.0.0.1:port`` (False after ``timeout`` s or when ``proc`` ended)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if proc is not None and proc.poll() is not None:
            return False
        try:
            with socket.create_connection((HOST, int(port)), timeout=1.0):
                return True
        except OSError:
            time.sleep(0.2)
    return False


def serve_web(path, web_port: int = WEB_PORT, grpc_port: int = GRPC_PORT, **popen) -> subprocess.Popen:
    """Serve the recording ``path`` in rerun's web viewer: starts the rerun-sdk CLI,
    ``rerun --serve-web FILE --web-viewer-port WEB_PORT --port GRPC_PORT --bind 127.0.0.1``, which
    loads the file (its blueprint included) into a gRPC server and hosts the viewer's page; open
    :func:`web_viewer_url` in a browser. Returns the server process (it runs until terminated);
    ``popen`` goes to ``subprocess.Popen``. Refuses a missing file, one that is not an ``.rrd`` and
    a port in use (OSError, before anything starts)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(2, "no such recording" if not path.exists() else "not a file", str(path))
    if path.suffix != ".rrd":
        raise OSError(f"{path}: not a rerun recording (.rrd)")
    for opt, port in (("port", web_port), ("grpc-port", grpc_port)):
        if not 0 < int(port) < 65536:
            raise OSError(f"--{opt} {port}: a port is 1 .. 65535")
        if not port_free(port):
            raise OSError(f"--{opt} {port}: {HOST}:{port} is in use (another viewer?); give another --{opt}")
    cmd = [str(rerun_cli()), "--serve-web", str(path), "--web-viewer-port", str(int(web_port)),
           "--port", str(int(grpc_port)), "--bind", HOST]
    return subprocess.Popen(cmd, **popen)


class _Cdp:
    """The few Chrome DevTools Protocol calls :func:`screenshot_web` needs (one page, over websockets)."""

    def __init__(self, ws):
        self.ws = ws  # a websockets.sync.client connection
        self.n = 0

    def __call__(self, method: str, timeout: float = 60.0, **params):
        self.n += 1
        self.ws.send(json.dumps({"id": self.n, "method": method, "params": params}))
        while True:  # events arrive in between; only the answer counts
            msg = json.loads(self.ws.recv(timeout=timeout))
            if msg.get("id") == self.n:
                if "error" in msg:
                    raise RuntimeError(f"Chromium {method}: {msg['error']}")
                return msg["result"]

    def eval(self, js: str):
        res = self("Runtime.evaluate", expression=js, returnByValue=True)
        if "exceptionDetails" in res:
            raise RuntimeError(f"Chromium: {js}: {res['exceptionDetails'].get('text')}")
        return res["result"].get("value")



def screenshot_web(url: str, png, size=(1600, 900), timeout: float = 90.0, settle: float = 1.0,
                   chromium: str = CHROMIUM) -> dict:
    """Load ``url`` (a :func:`web_viewer_url`) in headless Chromium and save a PNG of the viewer.

    Waits until the viewer runs (``window._handle``, its WebHandle), has opened a recording (its
    Viewer Control state names one) and the picture stopped changing (three screenshots ``settle``
    s apart alike); raises TimeoutError after ``timeout`` s, RuntimeError if the viewer panicked.
    Chromium runs with :data:`CHROMIUM_FLAGS` and a fresh profile, and is ended afterwards.
    Returns ``{"png": path, "seconds": load time, "state": the viewer's state bytes}``."""
    from websockets.sync.client import connect  # optional: websockets (dev extra), screenshots only

    png = Path(png)
    prof = Path(tempfile.mkdtemp(prefix="jaxwalk-chromium-"))
    log = open(prof / "chromium.log", "wb")  # a file, not a pipe: nobody reads it while the page loads
    proc = subprocess.Popen([chromium, *CHROMIUM_FLAGS, f"--window-size={size[0]},{size[1]}",
                             f"--user-data-dir={prof}", "about:blank"], stdout=subprocess.DEVNULL,
                            stderr=log, start_new_session=True)
    t0 = time.monotonic()
    try:
        port_file = prof / "DevToolsActivePort"
        while not (port_file.is_file() and port_file.read_text().strip()):
            if proc.poll() is not None:
                tail = (prof / "chromium.log").read_text(errors="replace")[-500:]
                raise RuntimeError(f"{chromium} exited ({proc.returncode}): {tail}")
            if time.monotonic() - t0 > 30:
                raise TimeoutError(f"{chromium} opened no DevTools port in 30 s")
            time.sleep(0.1)
        port = port_file.read_text().split()[0]
        pages = json.load(urllib.request.urlopen(f"http://{HOST}:{port}/json/list", timeout=10))
        ws_url = [p for p in pages if p["type"] == "page"][0]["webSocketDebuggerUrl"]
        with connect(ws_url, max_size=None, open_timeout=30) as ws:
            state, shot = _load_and_shoot(_Cdp(ws), url, size, t0, timeout, settle)
        png.parent.mkdir(parents=True, exist_ok=True)
        png.write_bytes(base64.b64decode(shot))
        return {"png": png, "seconds": time.monotonic() - t0, "state": state}
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)  # the browser and its helpers (their own session)
            proc.wait(10)
        except (ProcessLookupError, subprocess.TimeoutExpired):
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.wait()
        log.close()
        shutil.rmtree(prof, ignore_errors=True)


def _load_and_shoot(cdp, url, size, t0, timeout, settle):
    """Open ``url`` in the page, wait for the viewer and a recording, return (state, PNG base64)."""
    cdp("Emulation.setDeviceMetricsOverride", width=int(size[0]), height=int(size[1]), deviceScaleFactor=1,
        mobile=False)
    cdp("Page.navigate", url=url)
    state, shots = b"", []
    while True:
        if time.monotonic() - t0 > timeout:
            what = "the viewer did not start" if not state else "no recording opened" \
                if b"Recording:" not in state else "the picture kept changing"
            raise TimeoutError(f"{url}: {what} within {timeout:.0f} s")
        if cdp.eval("typeof window._handle") == "object":
            if cdp.eval("window._handle.has_panicked()"):
                raise RuntimeError(f"the rerun viewer panicked: {cdp.eval('window._handle.panic_message()')}")
            state = bytes(cdp.eval("Array.from(window._handle.viewer_state())") or b"") or b"-"
            if b"Recording:" in state:
                shots = (shots + [cdp("Page.captureScreenshot", format="png")["data"]])[-3:]
                if len(shots) == 3 and len(set(shots)) == 1:
                    return state, shots[-1]
        time.sleep(settle if shots else 0.5)
