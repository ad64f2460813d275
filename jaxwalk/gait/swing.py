"""Swing-foot trajectories (thesis Sec. 3.4, Appendix B, Appendix C), written once against ``xp``.

* ROBOTIS (Sec. 3.4.1, ROBOTIS_STACK §4): every axis a rest-to-rest quintic (eq. 3.1-3.2) over
  the SSP, plus the z "swing complement" ``0 -> dZ_foot -> 0`` (eq. 3.3-3.5).
* Improved (Sec. 3.4.2): x, y, roll, pitch, yaw quintics reach the target at
  ``t_appro = t_end - dT_appro`` (eq. 3.6); z is piecewise: phase 1 quintic up to ``z_max``,
  phase 2 constant, phase 3 quintic down to ``z_appro`` with ``(V_max, A_appro)`` (eq. 3.11-3.12),
  phase 4 the quadratic vertical landing (eq. 3.7-3.10). ``z_max`` and the timing follow eq.
  (3.13)-(3.15); ``t_max,end`` is moved by the Appendix B criteria until phase 3 is strictly
  decreasing; bypass points are handled by Algorithm 1 (Appendix C).

Every function is vectorised over leading axes and has no Python branch on values, so it runs
under ``jit``/``vmap`` (JAX) and in NumPy on the host. The iterative searches of Appendix B/C
("increase t_max,end until ...") are evaluated on fixed candidate grids and the first candidate
that satisfies the criterion is taken, which is the same result as the loop up to the grid step.
An infeasible trajectory is reported by ``feasible = False``, never by a silent null motion.
"""

from __future__ import annotations

from typing import NamedTuple

from jaxwalk.xp import namespace


class SwingConfig(NamedTuple):
    """Improved swing-foot parameters (thesis Table E.3) and search settings (Appendix B/C)."""

    dt_appro: float = 0.16  # s, vertical approach period dT_appro
    dz_appro: float = 0.03  # m, vertical approach distance dZ_appro
    dz_max: float = 0.30  # m, maximal global amplitude dZ_max (3.13a)
    n_mono: int = 64  # candidates for t_max,end in the Appendix B search
    n_bypass: int = 48  # iterations of the Algorithm 1 loops
    bypass_z_margin: float = 0.02  # m, z_max is raised until z_max >= bypass z + margin ("small", Alg. 1)
    bypass_z_step: float = 0.0025  # m, z_max increment per iteration (Alg. 1 lines 11, 24)
    max_xy_delay: float = 0.4  # fraction of [t_start, t_appro]: limit of t_xyrpy (Alg. 1 line 14)
    min_rise: float = 0.3  # fraction of the nominal phase-1 duration kept as limit of t_max,start
    min_descent: float = 0.15  # fraction of the nominal phase-3 duration kept as limit of t_max,end

    @property
    def v_max(self) -> float:
        """Landing velocity magnitude, eq. (3.10)."""
        return 2.0 * self.dz_appro / self.dt_appro

    @property
    def a_appro(self) -> float:
        """Approach acceleration, eq. (3.12)."""
        return 2.0 * self.dz_appro / self.dt_appro**2


# ------------------------------------------------------------------------ quintics (eq. 3.1-3.2)
def quintic_coeffs(p0, v0, a0, p1, v1, a1, T):
    """Coefficients ``c0..c5`` (local time) of the quintic with boundary conditions (3.2)."""
    xp = namespace(p0, v0, a0, p1, v1, a1, T)
    dp = p1 - p0
    c3 = (20 * dp - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3)
    c4 = (-30 * dp + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4)
    c5 = (12 * dp - 6 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5)
    z = xp.zeros_like(dp + T)
    return xp.stack([p0 + z, v0 + z, a0 / 2 + z, c3, c4, c5], axis=-1)


def quintic_eval(c, tau):
    """Position, velocity, acceleration of quintic ``c`` (..., 6) at local time ``tau``."""
    p = c[..., 0] + tau * (c[..., 1] + tau * (c[..., 2] + tau * (c[..., 3] + tau * (c[..., 4] + tau * c[..., 5]))))
    v = c[..., 1] + tau * (2 * c[..., 2] + tau * (3 * c[..., 3] + tau * (4 * c[..., 4] + tau * 5 * c[..., 5])))
    a = 2 * c[..., 2] + tau * (6 * c[..., 3] + tau * (12 * c[..., 4] + tau * 20 * c[..., 5]))
    return p, v, a


def min_jerk(s):
    """Normalised rest-to-rest quintic (Lemma 1, B.6): ``6s^5 - 15s^4 + 10s^3`` on s in [0, 1], clamped."""
    xp = namespace(s)
    s = xp.clip(s, 0.0, 1.0)
    return s**3 * (10.0 + s * (-15.0 + 6.0 * s))


def rest_to_rest(t, t0, t1, p0, p1):
    """ROBOTIS ``FifthOrderPolynomialTrajectory`` with zero boundary rates, clamped outside [t0, t1]."""
    xp = namespace(t, t0, t1, p0, p1)
    T = xp.maximum(t1 - t0, 1e-9)
    return p0 + (p1 - p0) * min_jerk((t - t0) / T)


def swap_profile(t, t0, t1, amp):
    """Swing complement / swap motion (eq. 3.3-3.5): 0 -> amp over [t0, mid], amp -> 0 over [mid, t1]."""
    xp = namespace(t, t0, t1, amp)
    mid = 0.5 * (t0 + t1)
    up = rest_to_rest(t, t0, mid, 0.0, amp)
    down = rest_to_rest(t, mid, t1, amp, 0.0)
    return xp.where(t <= mid, up, down)


def wrap_angle(a):
    xp = namespace(a)
    return xp.arctan2(xp.sin(a), xp.cos(a))


# ------------------------------------------------------------------------ ROBOTIS swing (3.4.1)
def robotis_swing_pose(t, t0, t1, pose0, pose1, dz_foot):
    """ROBOTIS swing-foot pose (6,) at ``t``: quintics over [t0, t1] (yaw wrapped) + eq. (3.3-3.5)."""
    xp = namespace(t, t0, t1, pose0, pose1, dz_foot)
    s = min_jerk((t - t0) / xp.maximum(t1 - t0, 1e-9))[..., None]
    d = pose1 - pose0
    d = xp.concatenate([d[..., :3], wrap_angle(d[..., 3:])], axis=-1)
    pose = pose0 + d * s
    lift = swap_profile(t, t0, t1, dz_foot)
    return pose + xp.stack([0 * lift, 0 * lift, lift, 0 * lift, 0 * lift, 0 * lift], axis=-1)


# ------------------------------------------------------------------------ improved swing (3.4.2)
class SwingParams(NamedTuple):
    """Per-step parameters of the improved z trajectory (Fig. 3.11) and horizontal timing."""

    t_start: object  # s, ssp_start
    t_xy: object  # s, start of the x/y/rpy quintics (t_xyrpy, delayed by bypass points)
    t_ms: object  # s, t_max,start
    t_me: object  # s, t_max,end (after the Appendix B adjustment)
    t_appro: object  # s, eq. (3.6)
    t_end: object  # s, ssp_end
    z_start: object  # m
    z_max: object  # m
    z_end: object  # m
    feasible: object  # bool
    dz_appro: object = None  # m, dZ_appro of the step (FootstepPlan.approach); None: the SwingConfig's


def phase3_coeffs(z_max, z_end, T, cfg: SwingConfig, dz_appro=None):
    """Quintic of phase 3 (eq. 3.11): (z_max, 0, 0) -> (z_appro, V_max, A_appro) over T.

    ``z_appro = z_end + dZ_appro`` (3.9), ``V_max = 2 dZ_appro / dT_appro`` (3.10),
    ``A_appro = 2 dZ_appro / dT_appro^2`` (3.12); ``dz_appro`` (broadcast with ``z_max``) overrides
    ``cfg.dz_appro`` per step.
    """
    xp = namespace(z_max, z_end, T)
    dz = cfg.dz_appro if dz_appro is None else dz_appro
    z_appro = z_end + dz  # (3.9)
    zero = xp.zeros_like(z_max + T + dz)
    # (3.10), (3.12); products with the constant factors keep float32 results of the default equal to cfg.v_max's
    v_max, a_appro = dz * (2.0 / cfg.dt_appro), dz * (2.0 / cfg.dt_appro**2)
    return quintic_coeffs(z_max + zero, zero, zero, z_appro + zero, -v_max + zero, a_appro + zero, T)


def phase3_decreasing(z_max, z_end, T, cfg: SwingConfig, dz_appro=None):
    """Appendix B criteria (i)-(vii): True where phase 3 is strictly decreasing on ]0, T].

    With ``a3 = a4 = a5`` handled by the zero start rates, ``zdot(t) = t^2 g(t)``,
    ``g = 5 a0 t^2 + 4 a1 t + 3 a2`` (coefficients of t^5, t^4, t^3, eq. B.14).
    """
    xp = namespace(z_max, z_end, T)
    c = phase3_coeffs(z_max, z_end, T, cfg, dz_appro)
    a0, a1, a2 = c[..., 5], c[..., 4], c[..., 3]
    disc = 16 * a1**2 - 60 * a0 * a2  # (B.16)
    scale = xp.abs(a1) * T + xp.abs(a2) + 1e-300
    a0_zero = xp.abs(a0) * T**2 <= 1e-12 * scale
    a1_zero = xp.abs(a1) * T <= 1e-12 * (xp.abs(a2) + 1e-300)
    sq = xp.sqrt(xp.maximum(disc, 0.0))
    den = xp.where(a0_zero, 1.0, 10 * a0)
    tm, tp = (-4 * a1 - sq) / den, (-4 * a1 + sq) / den  # (B.20)
    lo, hi = xp.minimum(tm, tp), xp.maximum(tm, tp)
    r = -3 * a2 / xp.where(a1_zero, 1.0, 4 * a1)  # (B.21)
    nz = ~a0_zero
    case_i = nz & (disc < 0) & (a0 < 0)
    case_ii = nz & (disc >= 0) & (a0 < 0) & (hi <= 0)
    case_iii = nz & (disc >= 0) & (a0 < 0) & (lo > T)
    case_iv = nz & (disc > 0) & (a0 > 0) & (lo <= 0) & (hi > T)
    case_v = a0_zero & ~a1_zero & (a1 > 0) & (r > T)
    case_vi = a0_zero & ~a1_zero & (a1 < 0) & (r <= 0)
    case_vii = a0_zero & a1_zero & (a2 < 0)
    return case_i | case_ii | case_iii | case_iv | case_v | case_vi | case_vii


def adjust_t_max_end(z_max, z_end, t_me_base, t_appro, cfg: SwingConfig, dz_appro=None):
    """Appendix B: smallest ``t_max,end >= t_me_base`` (grid of ``cfg.n_mono``) with phase 3 decreasing.

    Returns ``(t_me, ok)``. ``dz_appro``: per-step dZ_appro, shaped like ``z_max`` (None: ``cfg``'s).
    """
    xp = namespace(z_max, z_end, t_me_base, t_appro)
    k = xp.arange(cfg.n_mono) / cfg.n_mono
    span = (t_appro - t_me_base)[..., None]
    cand = t_me_base[..., None] + span * k
    T = xp.maximum(t_appro[..., None] - cand, 1e-6)
    dz = None if dz_appro is None else xp.asarray(dz_appro)[..., None]
    ok = phase3_decreasing(z_max[..., None], z_end[..., None], T, cfg, dz) & (span > 0)
    first = xp.argmax(ok, axis=-1)
    t_me = xp.take_along_axis(cand, first[..., None], axis=-1)[..., 0]
    return t_me, xp.any(ok, axis=-1)


def swing_z(t, p: SwingParams, cfg: SwingConfig):
    """z, zdot, zddot of the improved trajectory at ``t`` (Fig. 3.11, eq. 3.7, 3.11)."""
    xp = namespace(t, p.z_max)
    T1 = xp.maximum(p.t_ms - p.t_start, 1e-6)
    z1 = quintic_coeffs(p.z_start, 0.0 * T1, 0.0 * T1, p.z_max, 0.0 * T1, 0.0 * T1, T1)
    T3 = xp.maximum(p.t_appro - p.t_me, 1e-6)
    dz = cfg.dz_appro if p.dz_appro is None else p.dz_appro
    z3 = phase3_coeffs(p.z_max, p.z_end, T3, cfg, dz)
    ph1 = quintic_eval(z1, xp.clip(t - p.t_start, 0.0, T1))
    ph3 = quintic_eval(z3, xp.clip(t - p.t_me, 0.0, T3))
    k4 = dz * (1.0 / cfg.dt_appro**2)
    tl = xp.minimum(t - p.t_end, 0.0)
    ph4 = (k4 * tl**2 + p.z_end, 2 * k4 * tl, 2 * k4 + 0 * tl)  # (3.7)
    in1 = t < p.t_ms
    in2 = (t >= p.t_ms) & (t < p.t_me)
    in3 = (t >= p.t_me) & (t < p.t_appro)
    in4 = (t >= p.t_appro) & (t < p.t_end)
    zero = 0.0 * t
    out = []
    for i in range(3):
        before = p.z_start + zero if i == 0 else zero
        after = p.z_end + zero if i == 0 else zero
        plateau = p.z_max + zero if i == 0 else zero
        v = xp.where(in1, ph1[i], xp.where(in2, plateau, xp.where(in3, ph3[i], xp.where(in4, ph4[i], after))))
        v = xp.where(t < p.t_start, before, v)
        out.append(v)
    return tuple(out)


def horizontal_progress(t, p: SwingParams):
    """Normalised progress in [0, 1] of x, y, roll, pitch, yaw (quintic over [t_xy, t_appro])."""
    xp = namespace(t, p.t_xy)
    return min_jerk((t - p.t_xy) / xp.maximum(p.t_appro - p.t_xy, 1e-6))


def _inverse_min_jerk(u, iters: int = 40):
    """tau in [0, 1] with ``min_jerk(tau) = u`` (bisection; min_jerk is monotone, Lemma 1)."""
    xp = namespace(u)
    lo, hi = xp.zeros_like(u), xp.ones_like(u)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        below = min_jerk(mid) < u
        lo, hi = xp.where(below, mid, lo), xp.where(below, hi, mid)
    return 0.5 * (lo + hi)


def _z_at(t, t_start, t_ms, t_me, t_appro, t_end, z_start, z_max, z_end, cfg, dz_appro):
    xp = namespace(t, z_max)
    one = xp.ones_like(t + z_max + t_me + t_ms)
    p = SwingParams(t_start * one, t_start * one, t_ms * one, t_me * one, t_appro * one, t_end * one,
                    z_start * one, z_max * one, z_end * one, one > 0, dz_appro * one)
    return swing_z(t * one, p, cfg)[0]


def plan_swing(t_start, t_end, z_start, z_end, length, dz_min, bypass, bypass_valid, cfg: SwingConfig = SwingConfig(),
               dz_appro=None):
    """Improved swing-foot parameters of one or many steps (eq. 3.13-3.15, Appendix B, Algorithm 1).

    ``t_start``/``t_end``: ssp_start/ssp_end [s]; ``z_start``/``z_end``: sole heights [m];
    ``length``: horizontal travel [m]; ``dz_min``: dZ_min [m] (3.13b). ``bypass`` (..., B, 2) holds
    bypass points ``(d, z)``: horizontal distance from the start position along the swing path [m]
    and absolute height [m] that the foot frame must pass above; ``bypass_valid`` (..., B) masks
    padding slots. Returns :class:`SwingParams` with ``feasible`` False where (3.13a) fails, the SSP
    is shorter than dT_appro, no monotone phase 3 exists, or a bypass point cannot be passed.
    ``dz_appro``: dZ_appro per step [m] (:attr:`FootstepPlan.approach`; None: ``cfg.dz_appro``), kept in
    the returned params.
    """
    xp = namespace(t_start, t_end, z_start, z_end, length, dz_min, bypass)
    t_start, t_end, z_start, z_end = (xp.asarray(a) * 1.0 for a in (t_start, t_end, z_start, z_end))
    length, dz_min = xp.asarray(length) * 1.0, xp.asarray(dz_min) * 1.0
    dza = xp.zeros_like(t_start + z_end) + (cfg.dz_appro if dz_appro is None else xp.asarray(dz_appro) * 1.0)
    t_appro = t_end - cfg.dt_appro  # (3.6)
    feasible = t_appro > t_start + 1e-6
    z_max = xp.maximum(z_start + dz_min, z_end + 2 * dza)  # (3.14), (3.15a)
    z_lim = xp.minimum(z_start, z_end) + cfg.dz_max  # (3.13a)
    t_ms = 0.5 * (t_start + t_appro)  # (3.15b)
    t_me_base = t_ms
    t_xy = t_start
    t_me, ok = adjust_t_max_end(z_max, z_end, t_me_base, t_appro, cfg, dza)
    feasible = feasible & ok
    # limits of Algorithm 1 (fractions of the nominal timing)
    t_xy_lim = t_start + cfg.max_xy_delay * (t_appro - t_start)
    t_ms_lim = t_start + cfg.min_rise * (t_ms - t_start)
    t_me_lim = t_appro - cfg.min_descent * (t_appro - t_ms)
    B = bypass.shape[-2]
    K = cfg.n_bypass
    kk = xp.arange(K) / max(K - 1, 1)
    safe_len = xp.maximum(length, 1e-9)
    taus = []
    for b in range(B):
        d, zb = bypass[..., b, 0], bypass[..., b, 1]
        valid = bypass_valid[..., b]
        tau = _inverse_min_jerk(xp.clip(d / safe_len, 0.0, 1.0))
        tau = xp.where(length > 1e-9, tau, 0.0)
        taus.append(tau)
        # lines 3-5: raise z_max to the bypass height
        raise_now = valid & (z_max < zb)
        z_max = xp.where(raise_now, zb, z_max)
        t_me_r, ok_r = adjust_t_max_end(z_max, z_end, t_me_base, t_appro, cfg, dza)
        t_me = xp.where(raise_now, t_me_r, t_me)
        feasible = feasible & (ok_r | ~raise_now)
        t_x = t_xy + tau * (t_appro - t_xy)
        in1 = t_x < t_ms
        in34 = t_x >= t_me
        # candidate sequence k = 0..K-1 of the while loops
        zt = zb[..., None] + cfg.bypass_z_margin
        zk = xp.minimum(xp.maximum(z_max[..., None], xp.minimum(z_max[..., None] + cfg.bypass_z_step * xp.arange(K), zt)),
                        xp.maximum(z_lim, z_max)[..., None])
        # phase-1 case (lines 7-19): delay x/y/rpy, rise earlier
        t_xy1 = t_xy[..., None] + xp.maximum(t_xy_lim - t_xy, 0.0)[..., None] * kk
        t_ms1 = t_ms[..., None] - xp.maximum(t_ms - t_ms_lim, 0.0)[..., None] * kk
        t_me1, ok1 = adjust_t_max_end(zk, z_end[..., None], t_me_base[..., None] + 0 * kk, t_appro[..., None] + 0 * kk, cfg,
                                     dza[..., None] + 0 * kk)
        t_x1 = t_xy1 + tau[..., None] * (t_appro[..., None] - t_xy1)
        z1 = _z_at(t_x1, t_start[..., None], t_ms1, t_me1, t_appro[..., None], t_end[..., None],
                   z_start[..., None], zk, z_end[..., None], cfg, dza[..., None])
        pass1 = ok1 & (z1 >= zb[..., None] - 1e-9)
        # phase-3/4 case (lines 20-31): keep z_max longer
        t_meb3 = t_me_base[..., None] + xp.maximum(t_me_lim - t_me_base, 0.0)[..., None] * kk
        t_me3, ok3 = adjust_t_max_end(zk, z_end[..., None], t_meb3, t_appro[..., None] + 0 * kk, cfg,
                                     dza[..., None] + 0 * kk)
        z3 = _z_at(t_x[..., None], t_start[..., None], t_ms[..., None], t_me3, t_appro[..., None], t_end[..., None],
                   z_start[..., None], zk, z_end[..., None], cfg, dza[..., None])
        pass3 = ok3 & (z3 >= zb[..., None] - 1e-9)
        passk = xp.where(in1[..., None], pass1, pass3)
        first = xp.argmax(passk, axis=-1)[..., None]
        found = xp.any(passk, axis=-1)
        active = valid & (in1 | in34)

        def pick(a):
            return xp.take_along_axis(a, first, axis=-1)[..., 0]

        upd1 = active & in1 & found
        upd3 = active & ~in1 & found
        z_max = xp.where(upd1 | upd3, pick(zk), z_max)
        t_xy = xp.where(upd1, pick(t_xy1), t_xy)
        t_ms = xp.where(upd1, pick(t_ms1), t_ms)
        t_me = xp.where(upd1, pick(t_me1), xp.where(upd3, pick(t_me3), t_me))
        t_me_base = xp.where(upd3, pick(t_meb3), t_me_base)
        feasible = feasible & (found | ~active)
    feasible = feasible & (z_max - xp.minimum(z_start, z_end) <= cfg.dz_max + 1e-9)  # (3.13a)
    params = SwingParams(t_start, t_xy, t_ms, t_me, t_appro, t_end, z_start, z_max, z_end, feasible, dza)
    # final check: every bypass point passed above
    for b in range(B):
        zb, valid = bypass[..., b, 1], bypass_valid[..., b]
        t_x = t_xy + taus[b] * (t_appro - t_xy)
        zx = swing_z(t_x, params, cfg)[0]
        feasible = feasible & ((zx >= zb - 1e-9) | ~valid)
    return params._replace(feasible=feasible)


def improved_swing_pose(t, p: SwingParams, pose0, pose1, cfg: SwingConfig):
    """Swing-foot pose (6,) at ``t``: x, y, rpy quintics to ``t_appro`` (3.6) and the z of Fig. 3.11."""
    xp = namespace(t, pose0, pose1)
    s = horizontal_progress(t, p)[..., None]
    d = pose1 - pose0
    d = xp.concatenate([d[..., :3], wrap_angle(d[..., 3:])], axis=-1)
    pose = pose0 + d * s
    z = swing_z(t, p, cfg)[0]
    return xp.concatenate([pose[..., :2], z[..., None], pose[..., 3:]], axis=-1)


def robotis_z_at_progress(tau, dz_total, dz_foot):
    """ROBOTIS swing z above z_start at normalised time ``tau`` (same timing for x and z)."""
    return dz_total * min_jerk(tau) + swap_profile(tau, 0.0, 1.0, dz_foot)


def robotis_bypass_ok(length, z_start, z_end, dz_foot, bypass, bypass_valid):
    """True where the ROBOTIS trajectory passes above every valid bypass point (same ``(d, z)`` convention)."""
    xp = namespace(length, bypass)
    ok = xp.ones_like(xp.asarray(length) * 1.0) > 0
    for b in range(bypass.shape[-2]):
        tau = _inverse_min_jerk(xp.clip(bypass[..., b, 0] / xp.maximum(length, 1e-9), 0.0, 1.0))
        z = z_start + robotis_z_at_progress(tau, z_end - z_start, dz_foot)
        ok = ok & ((z >= bypass[..., b, 1] - 1e-9) | ~bypass_valid[..., b])
    return ok
