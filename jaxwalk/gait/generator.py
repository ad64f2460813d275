"""The gait pattern generator (thesis Fig. 3.1): a footstep plan -> a GaitReference per 8 ms tick.

``generate(plan, config)`` is pure JAX: the per-step swing parameters are planned vectorised over
the steps, the feet, ZMP reference, CoB height and orientation are closed-form functions of time,
and the ZMP preview control (eq. 2.12) runs as one ``lax.scan``. It is jit- and vmap-able over a
batch of equal-shaped plans (``jax.vmap(lambda p: generate(p, cfg, n_ticks))``); ``config`` is a
hashable dataclass (static under jit) because the preview gains are computed on the host. The
assembly itself is :func:`generate_xp`, written once against ``xp``; the NumPy runtime's
:func:`jaxwalk.gait.numpy_generator.generate_numpy` is the same function with NumPy and a Python
preview loop.

Variants (``GaitConfig.variant``):

* ``"robotis"``: ROBOTIS_STACK §2-§4 — piecewise-constant ZMP reference, H_com = 0.5 m, g = 9.8,
  robotis weighting, swing quintics + foot_z_swap, constant body height + body_z_swap.
* ``"thesis"``: thesis Ch. 3 — it changes only the vertical CoB motion and the swing foot, so the
  ZMP reference stays the ROBOTIS one (piecewise constant on the support foot); H_com = 0.7 m
  (Sec. 6.3.3), Kajita weighting, improved swing trajectory (Sec. 3.4.2) with bypass points,
  Virtual Slopes switched at mid-stance (Sec. 3.5.2), swap motion kept (Sec. 6.2.1).

Stair options (thesis 7.4, 8.2; off by default): ``stair_lean`` / ``stair_lead_lean`` (upper-body
pitch feed-forward) and ``stair_cob_drop`` (lower CoB on the Virtual Slope while the feet are on
different levels), :mod:`jaxwalk.gait.stair_options`.

Each block can be switched on its own (``zmp_reference``, ``swing``, ``vertical``). Frames: all
poses in S_global; :func:`to_robot_frame` gives S_robot (Sec. 6.2.1).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Optional, Tuple

from jaxwalk.gait import swing as sw
from jaxwalk.gait.footsteps import (
    FootstepPlan,
    PlanLimits,
    check_plan,
    plan_approach,
    plan_ticks,
    step_timing,
    swing_inputs,
)
from jaxwalk.gait.stair_options import apply_cob_drop, lean_profile
from jaxwalk.gait.virtual_slope import body_height, body_swap, virtual_slope_height
from jaxwalk.gait.zmp_preview import preview_gains, preview_scan
from jaxwalk.gait.zmp_reference import linear_dsp_zmp_ref, robotis_zmp_ref, step_index, zmp_waypoints
from jaxwalk.kinematics import legs_ik, within_limits
from jaxwalk.types import (
    RIGHT_SWING,
    STANDING,
    GaitReference,
    GaitVariant,
    PreviewWeighting,
    RobotFrame,
    SwingTrajectory,
    VerticalMotion,
    ZmpReference,
)
from jaxwalk.xp import namespace


@dataclasses.dataclass(frozen=True)
class GaitConfig:
    """Gait options (static, hashable). ``None`` fields take the variant's default; the modes are
    :mod:`jaxwalk.types` enums (or their strings; :meth:`resolved` checks them)."""

    variant: GaitVariant = GaitVariant.THESIS
    h_com: Optional[float] = None  # m, preview-model CoM height (robotis 0.5, thesis 0.7)
    dt: float = 0.008  # s
    horizon: int = 200  # preview samples (1.6 s)
    weighting: Optional[PreviewWeighting] = None  # robotis: "robotis", thesis: "kajita"
    q_e: float = 1.0
    r: float = 1e-6
    g: Optional[float] = None  # m/s^2 (robotis 9.8, thesis 9.81)
    # "robotis" (piecewise constant, both variants) | "linear_dsp" (foot to foot linearly in the DSP, as
    # Sun et al. in thesis Sec. 2.3.1; not the thesis' GPG: an option)
    zmp_reference: Optional[ZmpReference] = None
    swing: Optional[SwingTrajectory] = None  # robotis: "robotis", thesis: "improved"
    vertical: Optional[VerticalMotion] = None  # robotis: "constant", thesis: "virtual_slope"
    cob_swap: bool = True  # add the body_z_swap motion (Sec. 3.5.1 / 6.2.1)
    body_z_swap: Optional[float] = None  # m, overrides the plan's dZ_cob on swing steps
    foot_z_swap: Optional[float] = None  # m, overrides the plan's swing_height (dZ_foot / dZ_min)
    # m, extra CoB = CoM + R(yaw) offset of the GPG itself. 0 as on the robot: its one CoB offset is the
    # balance controller's manual adjustment (cob_x/y_offset_m, -0.010 m at module start, replaced by
    # balance_param.yaml's value, ROBOTIS_STACK §1.0, §1.5, §6.3; jaxwalk.balance.startup)
    cob_offset: Tuple[float, float] = (0.0, 0.0)
    zmp_foot_offset: Tuple[float, float] = (0.0, 0.0)  # m, thesis ZMP point in the foot frame (x, outward y)
    robot_frame: RobotFrame = RobotFrame.THESIS  # S_robot origin: "thesis" (6.2.1) | "robotis" (CoB with swap)
    swing_cfg: sw.SwingConfig = sw.SwingConfig()
    limits: PlanLimits = PlanLimits()
    # stairs (thesis 7.4 / 8.2 proposals, beyond its GPG; 0 = off; jaxwalk.gait.stair_options, whose
    # SEARCH_BOUNDS give a search's ranges). Levels differ when their heights differ by > stair_min_rise.
    stair_lean: float = 0.0  # rad, CoB pitch 0 -> lean -> 0 over each upper-support step, + = forward
    stair_lead_lean: float = 0.0  # rad, the same over each lower-support step (< 0: back, frees the lead hip)
    stair_cob_drop: float = 0.0  # m, CoB height target lowered at the end of each step leaving the feet split
    stair_min_rise: float = 0.01  # m
    # infeasible also where the reference's leg IK is unreachable or leaves the URDF joint limits at any
    # tick (off: today's check_plan + swing checks only). jaxwalk.gait.feasibility checks the same on the
    # host, plus the torques.
    check_reach: bool = False

    def resolved(self) -> "GaitConfig":
        if self.variant not in tuple(GaitVariant):
            raise ValueError(f"variant={self.variant!r}: must be 'robotis' or 'thesis'")
        rob = self.variant == "robotis"
        cfg = dataclasses.replace(
            self,
            h_com=self.h_com if self.h_com is not None else (0.5 if rob else 0.7),
            weighting=self.weighting or ("robotis" if rob else "kajita"),
            g=self.g if self.g is not None else (9.8 if rob else 9.81),
            zmp_reference=self.zmp_reference or "robotis",
            swing=self.swing or ("robotis" if rob else "improved"),
            vertical=self.vertical or ("constant" if rob else "virtual_slope"),
        )
        if cfg.zmp_reference == "thesis":
            raise ValueError("zmp_reference='thesis' was renamed 'linear_dsp' (the thesis GPG keeps the ROBOTIS "
                             "piecewise-constant reference, which both variants use by default)")
        tilt = cfg.limits.max_abs_tilt
        for name in ("stair_lean", "stair_lead_lean"):
            if not abs(getattr(cfg, name)) <= tilt:
                raise ValueError(f"{name}={getattr(cfg, name)!r} rad: |lean| must be <= {tilt:.4f} rad "
                                 "(PlanLimits.max_abs_tilt)")
        if not 0.0 <= cfg.stair_cob_drop <= 0.3:
            raise ValueError(f"stair_cob_drop={cfg.stair_cob_drop!r} m must be in [0, 0.3] m")
        if not cfg.stair_min_rise > 0:
            raise ValueError(f"stair_min_rise={cfg.stair_min_rise!r} m must be > 0")
        for name, mode in (("zmp_reference", ZmpReference), ("swing", SwingTrajectory), ("vertical", VerticalMotion),
                           ("robot_frame", RobotFrame)):
            allowed = tuple(m.value for m in mode)
            if getattr(cfg, name) not in allowed:
                raise ValueError(f"{name}={getattr(cfg, name)!r}: must be one of {allowed}")
        return cfg

    def gains(self):
        c = self.resolved()
        return preview_gains(c.h_com, c.dt, c.horizon, c.weighting, c.q_e, c.r, c.g)


def _wrap(a, xp):
    return xp.arctan2(xp.sin(a), xp.cos(a))


def _quintic_pose(t, t0, t1, p0, p1, xp):
    d = xp.concatenate([p1[..., :-3] - p0[..., :-3], _wrap(p1[..., -3:] - p0[..., -3:], xp)], axis=-1)
    return p0 + d * sw.min_jerk((t - t0) / xp.maximum(t1 - t0, 1e-9))[..., None]


def generate(plan: FootstepPlan, config: GaitConfig = GaitConfig(), n_ticks: Optional[int] = None,
             options=None) -> GaitReference:
    """GaitReference with a leading time axis (n_ticks,) at ``config.dt`` covering the plan (S_global).

    ``options``: the stair options as values, an object with ``stair_lean``, ``stair_lead_lean`` and
    ``stair_cob_drop`` (e.g. :class:`jaxwalk.params.GaitOptions`; scalars or traced arrays, so a batch
    of candidates can carry its own); ``None`` takes the config's static fields. With ``options`` the
    config's own stair options must be 0 (one source for each value).

    ``n_ticks`` defaults to :func:`jaxwalk.gait.footsteps.plan_ticks` (needs a concrete plan; pass
    it explicitly under jit/vmap). Ticks past the plan end hold the final stance.
    ``infeasible`` (same for every tick) is True when :func:`check_plan` finds a violation or a swing
    trajectory/bypass point cannot be realised. JAX: :func:`generate_xp` with ``jax.numpy`` and the
    ``lax.scan`` preview control :func:`~jaxwalk.gait.zmp_preview.preview_scan`.
    """
    if n_ticks is None:
        n_ticks = plan_ticks(plan, config.resolved().dt)
    # one compiled program per (config, n_ticks, shapes): called eagerly it ran op by op, hundreds of small
    # XLA compilations per plan; under an enclosing jit/vmap it is inlined as before
    return _generate_jit()(plan, options, config, int(n_ticks))


@functools.lru_cache(maxsize=None)
def _generate_jit():
    import jax  # JAX boundary: importing jaxwalk.gait loads no JAX (the NumPy runtime plans with it)
    import jax.numpy as jnp

    def gen(plan, options, config, n_ticks):
        return generate_xp(plan, config, n_ticks, xp=jnp, preview=preview_scan, options=options)

    return jax.jit(gen, static_argnums=(2, 3))


def generate_xp(plan: FootstepPlan, config: GaitConfig, n_ticks: Optional[int], *, xp, preview,
                options=None) -> GaitReference:
    """The generator assembly (thesis Fig. 3.1) written once against the array namespace ``xp``.

    ``preview(gains, zmp_ref_ext (n_ticks + N, 2)) -> (x (n_ticks, 2, 3), zmp_model (n_ticks, 2))``
    runs the ZMP preview control of eq. (2.12): :func:`~jaxwalk.gait.zmp_preview.preview_scan`
    (``lax.scan``) under JAX, :func:`jaxwalk.gait.numpy_generator.preview_run` (Python loop) under
    NumPy. See :func:`generate` for the output; floats are ``xp``'s default float dtype.
    """
    cfg = config.resolved()
    if n_ticks is None:
        n_ticks = plan_ticks(plan, cfg.dt)
    plan = FootstepPlan(*(xp.asarray(a) for a in plan))
    if options is None:  # static: off keeps the plan and the pose untouched
        lean, lead_lean, drop = cfg.stair_lean, cfg.stair_lead_lean, cfg.stair_cob_drop
        use_drop, use_lean = bool(drop), bool(lean or lead_lean)
    else:  # values (traced under vmap): always applied, 0 adds exactly 0
        if cfg.stair_lean or cfg.stair_lead_lean or cfg.stair_cob_drop:
            raise ValueError("generate(options=...) with non-zero stair options in the GaitConfig: give each "
                             "value once (the config's stair_lean, stair_lead_lean, stair_cob_drop must be 0)")
        lean, lead_lean, drop = options.stair_lean, options.stair_lead_lean, options.stair_cob_drop
        use_drop = use_lean = True
    if use_drop:
        plan = apply_cob_drop(plan, drop, cfg.stair_min_rise)
    fdt = xp.result_type(float)
    plan = plan._replace(t_end=plan.t_end.astype(fdt), moving_foot=plan.moving_foot.astype(xp.int32),
                         bypass_valid=plan.bypass_valid.astype(bool), rf=plan.rf.astype(fdt), lf=plan.lf.astype(fdt),
                         approach=plan.approach.astype(fdt))
    S = plan.t_end.shape[0]
    tim = step_timing(plan)
    info = swing_inputs(plan)
    mf = plan.moving_foot
    swing_step = mf != STANDING
    swing_h = plan.swing_height if cfg.foot_z_swap is None else xp.full_like(plan.swing_height, cfg.foot_z_swap)
    swing_h = xp.where(swing_step, swing_h, 0.0)
    zswap = plan.body_z_swap if cfg.body_z_swap is None else xp.full_like(plan.body_z_swap, cfg.body_z_swap)
    zswap = xp.where(swing_step & cfg.cob_swap, zswap, 0.0)

    t = xp.arange(n_ticks, dtype=fdt) * cfg.dt
    j = step_index(t, plan.t_end)
    g = lambda a: a[j]  # noqa: E731  per-tick gather

    # ---------------------------------------------------------------- feet (Sec. 3.4)
    infeasible = xp.zeros((), bool)
    if cfg.swing == "improved":
        sp = sw.plan_swing(tim.ssp_start, tim.ssp_end, info["z0"], info["z1"], info["length"], swing_h,
                           plan.bypass, plan.bypass_valid, cfg.swing_cfg, plan_approach(plan, cfg.swing_cfg))
        infeasible = infeasible | xp.any(~sp.feasible & swing_step)
        spt = sw.SwingParams(*(g(a) for a in sp))
        moving = sw.improved_swing_pose(t, spt, g(info["p0"]), g(info["p1"]), cfg.swing_cfg)
    else:
        ok = sw.robotis_bypass_ok(info["length"], info["z0"], info["z1"], swing_h, plan.bypass, plan.bypass_valid)
        infeasible = infeasible | xp.any(~ok & swing_step)
        moving = sw.robotis_swing_pose(t, g(tim.ssp_start), g(tim.ssp_end), g(info["p0"]), g(info["p1"]), g(swing_h))
    right = (g(mf) == RIGHT_SWING)[:, None]
    left = (g(mf) == 2)[:, None]
    rf = xp.where(right, moving, g(plan.rf))
    lf = xp.where(left, moving, g(plan.lf))

    flags, _ = check_plan(plan, cfg.limits, "thesis" if cfg.vertical == "virtual_slope" else "robotis")
    for f in flags.values():
        infeasible = infeasible | xp.any(f)

    # ---------------------------------------------------------------- ZMP reference + preview (Sec. 2.2)
    gains = cfg.gains()
    t_ext = xp.arange(n_ticks + cfg.horizon, dtype=fdt) * cfg.dt
    if cfg.zmp_reference == "robotis":
        zref_ext = robotis_zmp_ref(t_ext, plan, tim, cfg.zmp_foot_offset)
    else:
        zref_ext = linear_dsp_zmp_ref(t_ext, plan, tim, cfg.zmp_foot_offset)
    x, zmp_model = preview(gains, zref_ext)
    com_xy = x[:, :, 0]
    com_acc_xy = x[:, :, 2]

    # ---------------------------------------------------------------- CoB orientation (Sec. 3.5.3)
    cob_rpy_prev = xp.concatenate([plan.cob_rpy[:1], plan.cob_rpy[:-1]], axis=0)
    cob_rpy = _quintic_pose(t, g(tim.t_start), g(tim.t_end), g(cob_rpy_prev), g(plan.cob_rpy), xp)
    if use_lean:  # upper-body lean on stairs (thesis 7.4)
        pitch = lean_profile(t, g(tim.t_start), g(tim.t_end), j, plan, lean, lead_lean, cfg.stair_min_rise)
        cob_rpy = xp.concatenate([cob_rpy[:, :1], cob_rpy[:, 1:2] + pitch[:, None], cob_rpy[:, 2:]], axis=-1)
    yaw = cob_rpy[:, 2]
    c, s = xp.cos(yaw), xp.sin(yaw)
    ox, oy = cfg.cob_offset
    cob_xy = com_xy + xp.stack([c * ox - s * oy, s * ox + c * oy], axis=-1)

    # ---------------------------------------------------------------- CoB height (Sec. 3.5)
    h_prev = xp.concatenate([plan.cob_height[:1], plan.cob_height[:-1]])
    h = body_height(t, g(tim.t_start), g(tim.t_end), g(h_prev), g(plan.cob_height))
    swap = body_swap(t, g(tim.t_start), g(tim.t_end), g(zswap))
    if cfg.vertical == "virtual_slope":
        w = zmp_waypoints(plan, cfg.zmp_foot_offset)
        heading = rf[:, 5] + 0.5 * _wrap(lf[:, 5] - rf[:, 5], xp)
        vs_z, vs_n = virtual_slope_height(com_xy, heading, j, w)
        cob_z0 = vs_z + h
    else:
        cob_z0 = h
        vs_n = xp.tile(xp.array([0.0, 0.0, 1.0], fdt), (n_ticks, 1))
    cob_z = cob_z0 + swap
    cob_pos = xp.concatenate([cob_xy, cob_z[:, None]], axis=-1)
    zdd = xp.zeros_like(cob_z)
    if n_ticks >= 3:  # central second difference, 0 at both ends
        edge = xp.zeros_like(cob_z[:1])
        zdd = xp.concatenate([edge, (cob_z[2:] - 2 * cob_z[1:-1] + cob_z[:-2]) / cfg.dt**2, edge])
    com_acc = xp.concatenate([com_acc_xy, zdd[:, None]], axis=-1)

    if cfg.check_reach:
        q_ik, ok_ik = legs_ik(rf[:, :3], rf[:, 3:], lf[:, :3], lf[:, 3:], cob_pos, cob_rpy)
        infeasible = infeasible | ~xp.all(ok_ik) | ~xp.all(within_limits(q_ik))

    if cfg.robot_frame == "thesis":
        robot_pos = xp.concatenate([0.5 * (rf[:, :2] + lf[:, :2]), cob_z0[:, None]], axis=-1)
    else:
        robot_pos = cob_pos

    jn = xp.clip(j + 1, 0, S - 1)
    last = j == S - 1
    return GaitReference(
        t=t, cob_pos=cob_pos, cob_rpy=cob_rpy, rf_pos=rf[:, :3], rf_rpy=rf[:, 3:], lf_pos=lf[:, :3], lf_rpy=lf[:, 3:],
        com_acc=com_acc, zmp_ref=zref_ext[:n_ticks], zmp_model=zmp_model, step_index=j.astype(xp.int32),
        moving_foot=g(mf), next_moving_foot=xp.where(last, STANDING, mf[jn]).astype(xp.int32),
        step_start=g(tim.t_start), step_end=g(tim.t_end), ssp_start=g(tim.ssp_start), ssp_end=g(tim.ssp_end),
        next_ssp_start=xp.where(last, plan.t_end[-1], tim.ssp_start[jn]), vs_normal=vs_n,
        infeasible=xp.full((n_ticks,), infeasible), robot_pos=robot_pos)


def to_robot_frame(ref: GaitReference) -> GaitReference:
    """The same reference in S_robot (thesis Sec. 3.3, 6.2.1): origin ``ref.robot_pos``, yaw of the CoB.

    Positions ``p -> Rz(-yaw)(p - o)``, orientations ``yaw -> yaw - yaw_robot`` (exact for ZYX),
    vectors (``com_acc``, ``vs_normal``) rotated, ZMPs as points in the horizontal plane. Works on
    any leading axes, with JAX or NumPy arrays. Without ``robot_pos`` the origin is the feet middle
    at the CoB height.
    """
    xp = namespace(ref.cob_pos)
    o = ref.robot_pos
    if o is None:
        o = xp.concatenate([0.5 * (ref.rf_pos[..., :2] + ref.lf_pos[..., :2]), ref.cob_pos[..., 2:3]], axis=-1)
    yaw = ref.cob_rpy[..., 2]
    c, s = xp.cos(yaw)[..., None], xp.sin(yaw)[..., None]

    def rot(v):
        x, y = v[..., 0:1], v[..., 1:2]
        return xp.concatenate([c * x + s * y, -s * x + c * y, v[..., 2:]], axis=-1)

    def pt(p):
        return rot(p - o)

    def pt2(p):
        return rot(p - o[..., :2])

    def ang(r):
        return xp.concatenate([r[..., :2], xp.arctan2(xp.sin(r[..., 2:] - yaw[..., None]), xp.cos(r[..., 2:] - yaw[..., None]))], axis=-1)

    return ref._replace(
        cob_pos=pt(ref.cob_pos), cob_rpy=ang(ref.cob_rpy), rf_pos=pt(ref.rf_pos), rf_rpy=ang(ref.rf_rpy),
        lf_pos=pt(ref.lf_pos), lf_rpy=ang(ref.lf_rpy), com_acc=rot(ref.com_acc), zmp_ref=pt2(ref.zmp_ref),
        zmp_model=pt2(ref.zmp_model), vs_normal=rot(ref.vs_normal), robot_pos=xp.zeros_like(o))
