"""Footstep plans (ROBOTIS ``StepData``, ROBOTIS_STACK §2.4; thesis Sec. 3.3) as fixed-shape arrays.

A :class:`FootstepPlan` is a NamedTuple of arrays with a leading step axis ``S`` (and a bypass axis
``B``), so equal-shaped plans stack into a batch that ``jax.vmap`` maps over. Step ``j`` spans
``(t_end[j-1], t_end[j]]`` (``t_end`` is ROBOTIS ``abs_step_time``, ``t_end[-1] = 0``); the feet
targets are the sole poses at the end of the step in S_global (x forward, y left, z up, floor at
z = 0 under the start stance, start feet at (0, -/+0.093, 0), right foot y < 0). Step 0 is the
STANDING start phase at the initial stance (ROBOTIS ``start_end_time``, 1.6 s default) and every
builder ends with a STANDING end phase of the same length.

Builders (host, NumPy): :func:`straight_walk`, :func:`walk_in_place`, :func:`stand`,
:func:`stairs`, :func:`plateau`, :func:`slope`, :func:`turn`; :func:`pad_plan` and
:func:`stack_plans` give equal shapes for a batch. The builders check their arguments before building
(a one-line ``ValueError`` naming the argument, the value passed and the limit, e.g.
``step_time=-1.0 s must be >= 0.4 s``), so an error never shows a value derived from them.
:func:`check_plan` (``xp``, jit-safe) returns
per-step violation flags; :func:`validate_plan` raises a ``ValueError`` naming the step, the value
and the limit (mirroring ROBOTIS ``add_step_data`` and going further).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from jaxwalk.gait import swing as sw
from jaxwalk.kinematics import ANKLE_LENGTH, CALF_LENGTH, INITIAL_COB_HEIGHT, LEG_SIDE_OFFSET, THIGH_LENGTH
from jaxwalk.types import LEFT_SWING, RIGHT_SWING, STANDING
from jaxwalk.xp import namespace

HALF_HIP = LEG_SIDE_OFFSET / 2.0  # 0.093 m
FOOT_FRONT = 0.11  # m, sole box front edge ahead of the foot frame (thormang3 README, 0.22 m sole)
FOOT_BACK = 0.11  # m
MINIMUM_STEP_TIME = 0.4  # s, ROBOTIS foot step generator MINIMUM_STEP_TIME_SEC
START_END_TIME = 1.6  # s, ROBOTIS start_end_time_sec_


class FootstepPlan(NamedTuple):
    """Footstep plan; every field has the leading step axis (S,)."""

    t_end: object  # (S,) s, absolute end time of each step (abs_step_time)
    moving_foot: object  # (S,) int32, STANDING / RIGHT_SWING / LEFT_SWING
    rf: object  # (S, 6) right sole target pose x, y, z, roll, pitch, yaw (S_global)
    lf: object  # (S, 6) left sole target pose
    dsp_ratio: object  # (S,) in [0, 1)
    swing_height: object  # (S,) m, ROBOTIS foot_z_swap (= dZ_min of the improved trajectory, 3.13b)
    body_z_swap: object  # (S,) m, ROBOTIS body_z_swap dZ_cob (Sec. 3.5.1)
    cob_height: object  # (S,) m, CoB height: above the Virtual Slope (thesis) / absolute body z (robotis)
    cob_rpy: object  # (S, 3) rad, CoB orientation target (Sec. 3.5.3)
    bypass: object  # (S, B, 2) bypass points (d, z): distance along the swing from its start [m], height [m]
    bypass_valid: object  # (S, B) bool
    approach: object  # (S,) m, dZ_appro of each swing (3.9, Table E.3); NaN: the SwingConfig's dz_appro

    @property
    def n_steps(self) -> int:
        return self.t_end.shape[-1]

    def durations(self):
        """Step durations [s] (S,)."""
        xp = namespace(self.t_end)
        t0 = xp.concatenate([xp.zeros_like(self.t_end[..., :1]), self.t_end[..., :-1]], axis=-1)
        return self.t_end - t0


class StepTiming(NamedTuple):
    """Per-step times (ROBOTIS_STACK §4): ssp_start = t0 + rho T / 2, ssp_end = t1 - rho T / 2."""

    t_start: object
    t_end: object
    ssp_start: object
    ssp_end: object


def plan_approach(plan: FootstepPlan, swing_cfg):
    """dZ_appro of every step [m]: the plan's ``approach``, the SwingConfig's where it is NaN."""
    xp = namespace(plan.approach)
    return xp.where(xp.isnan(plan.approach), swing_cfg.dz_appro, plan.approach)


def step_timing(plan: FootstepPlan) -> StepTiming:
    xp = namespace(plan.t_end)
    t1 = plan.t_end
    t0 = xp.concatenate([xp.zeros_like(t1[..., :1]), t1[..., :-1]], axis=-1)
    half = 0.5 * plan.dsp_ratio * (t1 - t0)
    return StepTiming(t0, t1, t0 + half, t1 - half)


def plan_ticks(plan: FootstepPlan, dt: float = 0.008) -> int:
    """Number of ticks covering the plan, ``round(t_end[-1] / dt) + 1`` (host; the plan must be concrete)."""
    t = np.asarray(plan.t_end)
    return int(round(float(np.max(t[..., -1])) / dt)) + 1


# ------------------------------------------------------------------------ checks
class PlanLimits(NamedTuple):
    """Limits of :func:`check_plan` (SI units)."""

    min_step_time: float = MINIMUM_STEP_TIME  # s, swing steps (ROBOTIS)
    min_standing_time: float = 0.008  # s, one tick
    max_step_length: float = 0.5  # m, horizontal travel of a swing foot
    max_rise: float = 0.25  # m, |dz| of a swing (dZ_max 0.30 minus dZ_appro,min 0.06 leaves 0.24 up)
    max_feet_yaw: float = math.radians(30.0)  # rad, IK guard (hip-to-foot yaw within +-30 deg)
    min_foot_separation: float = 0.12  # m, lateral distance of the feet in the left... right order
    leg_reach: float = 0.995 * (THIGH_LENGTH + CALF_LENGTH)  # m, hip centre -> ankle centre at the step end
    max_abs_tilt: float = math.radians(30.0)  # rad, foot / CoB roll and pitch


def _wrap(a, xp):
    return xp.arctan2(xp.sin(a), xp.cos(a))


def _rot_z(v, yaw, xp):
    c, s = xp.cos(yaw), xp.sin(yaw)
    return xp.stack([c * v[..., 0] - s * v[..., 1], s * v[..., 0] + c * v[..., 1]], axis=-1)


def check_plan(plan: FootstepPlan, limits: PlanLimits = PlanLimits(), variant: str = "thesis"):
    """Per-step violation flags (dict name -> bool (..., S)), and the offending values (dict name -> array).

    ``variant`` sets how the CoB height of the reach check is read: "thesis" relative to the feet
    (Virtual Slope), "robotis" absolute.
    """
    xp = namespace(*plan)
    dur = plan.durations()
    mf = plan.moving_foot
    swing = mf != STANDING
    rf_prev = xp.concatenate([plan.rf[..., :1, :], plan.rf[..., :-1, :]], axis=-2)
    lf_prev = xp.concatenate([plan.lf[..., :1, :], plan.lf[..., :-1, :]], axis=-2)
    mov = xp.where((mf == RIGHT_SWING)[..., None], plan.rf, plan.lf)
    mov_prev = xp.where((mf == RIGHT_SWING)[..., None], rf_prev, lf_prev)
    sup = xp.where((mf == RIGHT_SWING)[..., None], plan.lf, plan.rf)
    sup_prev = xp.where((mf == RIGHT_SWING)[..., None], lf_prev, rf_prev)
    d_sup = xp.max(xp.abs(sup - sup_prev), axis=-1)
    d_all = xp.maximum(xp.max(xp.abs(plan.rf - rf_prev), axis=-1), xp.max(xp.abs(plan.lf - lf_prev), axis=-1))
    length = xp.sqrt(xp.sum((mov[..., :2] - mov_prev[..., :2]) ** 2, axis=-1))
    rise = mov[..., 2] - mov_prev[..., 2]
    yaw_r, yaw_l = plan.rf[..., 5], plan.lf[..., 5]
    dyaw = _wrap(yaw_l - yaw_r, xp)
    heading = yaw_r + 0.5 * dyaw
    rel = _rot_z(plan.lf[..., :2] - plan.rf[..., :2], -heading, xp)
    # reach at the step end: CoB above the feet middle, hips at +-0.093 along the heading
    mid = 0.5 * (plan.rf[..., :3] + plan.lf[..., :3])
    cob_z = plan.cob_height + (mid[..., 2] if variant == "thesis" else 0.0)
    reach = []
    for foot, sgn in ((plan.rf, -1.0), (plan.lf, 1.0)):
        hip_xy = mid[..., :2] + _rot_z(xp.stack([0 * heading, sgn * HALF_HIP + 0 * heading], axis=-1), heading, xp)
        r, p = foot[..., 3], foot[..., 4]
        # ankle centre = sole + R_foot (0, 0, ANKLE_LENGTH); R = Rz Ry Rx, third column
        cy, sy = xp.cos(foot[..., 5]), xp.sin(foot[..., 5])
        col = xp.stack([cy * xp.sin(p) * xp.cos(r) + sy * xp.sin(r), sy * xp.sin(p) * xp.cos(r) - cy * xp.sin(r),
                        xp.cos(p) * xp.cos(r)], axis=-1)
        ankle = foot[..., :3] + ANKLE_LENGTH * col
        dxy = hip_xy - ankle[..., :2]
        reach.append(xp.sqrt(xp.sum(dxy**2, axis=-1) + (cob_z - ankle[..., 2]) ** 2))
    reach = xp.maximum(reach[0], reach[1])
    tilt = xp.max(xp.abs(xp.concatenate([plan.rf[..., 3:5], plan.lf[..., 3:5], plan.cob_rpy[..., :2]], axis=-1)), axis=-1)
    bp_d = plan.bypass[..., 0]
    bp_bad = plan.bypass_valid & (~swing[..., None] | (bp_d < -1e-9) | (bp_d > length[..., None] + 1e-9))
    finite = xp.all(xp.isfinite(xp.concatenate(
        [plan.t_end[..., None], plan.rf, plan.lf, plan.dsp_ratio[..., None], plan.swing_height[..., None],
         plan.body_z_swap[..., None], plan.cob_height[..., None], plan.cob_rpy], axis=-1)), axis=-1)
    idx = xp.arange(plan.t_end.shape[-1])
    flags = {
        "non_finite": ~finite,
        "start_not_standing": (idx == 0) & swing,
        "non_increasing_time": dur <= 0,
        "step_time_too_short": swing & (dur < limits.min_step_time - 1e-9),
        "standing_time_too_short": ~swing & (dur < limits.min_standing_time - 1e-9),
        "dsp_ratio_out_of_range": (plan.dsp_ratio < 0) | (plan.dsp_ratio >= 1),
        "bad_moving_foot": (mf != STANDING) & (mf != RIGHT_SWING) & (mf != LEFT_SWING),
        "negative_swing_height": plan.swing_height < 0,
        "support_foot_moves": xp.where(swing, d_sup, d_all) > 1e-9,
        "step_too_long": swing & (length > limits.max_step_length),
        "rise_too_high": swing & (xp.abs(rise) > limits.max_rise),
        "feet_yaw_too_large": xp.abs(dyaw) > limits.max_feet_yaw,
        "feet_crossed": rel[..., 1] < limits.min_foot_separation,
        "beyond_leg_reach": reach > limits.leg_reach,
        "tilt_too_large": tilt > limits.max_abs_tilt,
        "bad_bypass_point": xp.any(bp_bad, axis=-1),
        "approach_not_positive": ~xp.isnan(plan.approach) & ~(plan.approach > 0),
    }
    values = {
        "non_finite": finite, "start_not_standing": mf, "non_increasing_time": plan.t_end,
        "step_time_too_short": dur, "standing_time_too_short": dur, "dsp_ratio_out_of_range": plan.dsp_ratio,
        "bad_moving_foot": mf, "negative_swing_height": plan.swing_height,
        "support_foot_moves": xp.where(swing, d_sup, d_all), "step_too_long": length, "rise_too_high": rise,
        "feet_yaw_too_large": dyaw, "feet_crossed": rel[..., 1], "beyond_leg_reach": reach,
        "tilt_too_large": tilt, "bad_bypass_point": xp.sum(xp.where(bp_bad, bp_d, 0.0), axis=-1),
        "approach_not_positive": plan.approach,
    }
    return flags, values


_LIMIT_TEXT = {
    "non_finite": lambda l: "all values must be finite",
    "start_not_standing": lambda l: "step 0 must be STANDING (start phase at the initial stance)",
    "non_increasing_time": lambda l: "t_end must be > 0 and strictly increasing",
    "step_time_too_short": lambda l: f"swing step duration must be >= {l.min_step_time} s",
    "standing_time_too_short": lambda l: f"standing step duration must be >= {l.min_standing_time} s",
    "dsp_ratio_out_of_range": lambda l: "dsp_ratio must be in [0, 1)",
    "bad_moving_foot": lambda l: f"moving_foot must be {STANDING}, {RIGHT_SWING} or {LEFT_SWING}",
    "negative_swing_height": lambda l: "swing_height must be >= 0 m",
    "support_foot_moves": lambda l: "a support foot (or a foot in a STANDING step) must keep its pose (max |change| 1e-9)",
    "step_too_long": lambda l: f"horizontal swing travel must be <= {l.max_step_length} m",
    "rise_too_high": lambda l: f"|swing rise| must be <= {l.max_rise} m",
    "feet_yaw_too_large": lambda l: f"|yaw between the feet| must be <= {l.max_feet_yaw:.4f} rad",
    "feet_crossed": lambda l: f"left foot must be >= {l.min_foot_separation} m left of the right foot",
    "beyond_leg_reach": lambda l: f"hip-to-ankle distance at the step end must be <= {l.leg_reach:.4f} m",
    "tilt_too_large": lambda l: f"|roll|, |pitch| of feet and CoB must be <= {l.max_abs_tilt:.4f} rad",
    "bad_bypass_point": lambda l: "bypass points only in swing steps, with 0 <= d <= swing length",
    "approach_not_positive": lambda l: "approach (dZ_appro) must be > 0 m, or NaN for the SwingConfig's",
}


_FINITE_FIELDS = ("t_end", "rf", "lf", "dsp_ratio", "swing_height", "body_z_swap", "cob_height", "cob_rpy")


def _show_array(a) -> str:
    a = np.asarray(a)
    return _show(a[()]) if a.ndim == 0 else repr(a.tolist())


def validate_plan(plan: FootstepPlan, limits: PlanLimits = PlanLimits(), variant: str = "thesis", swing_cfg=None,
                  check_swing: bool = True) -> FootstepPlan:
    """Host check: raise ``ValueError`` naming the first bad step, value and limit; return the plan.

    With ``check_swing`` and ``variant == "thesis"`` the improved swing trajectory of every step is
    planned (eq. 3.13-3.15, Appendix B/C) and an infeasible one is an error; with "robotis" a
    bypass point below the ROBOTIS trajectory is an error.
    """
    plan = FootstepPlan(*(np.asarray(a) for a in plan))
    if plan.t_end.ndim != 1:
        raise ValueError(f"validate_plan takes one plan (t_end of shape (S,)), got shape {plan.t_end.shape}")
    S = plan.t_end.shape[0]
    shapes = {"moving_foot": (S,), "rf": (S, 6), "lf": (S, 6), "dsp_ratio": (S,), "swing_height": (S,),
              "body_z_swap": (S,), "cob_height": (S,), "cob_rpy": (S, 3)}
    for name, shp in shapes.items():
        if getattr(plan, name).shape != shp:
            raise ValueError(f"plan.{name} has shape {getattr(plan, name).shape}, expected {shp}")
    if plan.bypass.shape[:1] != (S,) or plan.bypass.shape[-1:] != (2,) or plan.bypass_valid.shape != plan.bypass.shape[:2]:
        raise ValueError(f"plan.bypass {plan.bypass.shape} / bypass_valid {plan.bypass_valid.shape} must be (S, B, 2) / (S, B)")
    flags, values = check_plan(plan, limits, variant)
    for name, f in flags.items():
        bad = np.flatnonzero(f)
        if bad.size:
            j = int(bad[0])
            if name == "non_finite":  # the flag's value is a bool: show the field and the number instead
                field = next(f for f in _FINITE_FIELDS if not np.all(np.isfinite(getattr(plan, f)[j])))
                raise ValueError(f"step {j}: non_finite (plan.{field}[{j}] = {_show_array(getattr(plan, field)[j])}): "
                                 f"{_LIMIT_TEXT[name](limits)}")
            raise ValueError(f"step {j}: {name} (value {_show_array(np.asarray(values[name])[j])}): {_LIMIT_TEXT[name](limits)}")
    if check_swing:
        info = swing_inputs(plan)
        tim = step_timing(plan)
        if variant == "thesis":
            cfg = swing_cfg or sw.SwingConfig()
            p = sw.plan_swing(tim.ssp_start, tim.ssp_end, info["z0"], info["z1"], info["length"], plan.swing_height,
                              plan.bypass, plan.bypass_valid, cfg, plan_approach(plan, cfg))
            bad = np.flatnonzero(~np.asarray(p.feasible) & (plan.moving_foot != STANDING))
            if bad.size:
                j = int(bad[0])
                raise ValueError(
                    f"step {j}: infeasible swing-foot trajectory (thesis 3.4.2): z_start={info['z0'][j]:.4f} m, "
                    f"z_end={info['z1'][j]:.4f} m, z_max={float(p.z_max[j]):.4f} m (limit z_max - min(z_start, z_end) "
                    f"<= dZ_max={cfg.dz_max} m, eq. 3.13a), SSP {tim.ssp_end[j] - tim.ssp_start[j]:.3f} s "
                    f"(must exceed dT_appro={cfg.dt_appro} s), bypass points {plan.bypass[j][plan.bypass_valid[j]].tolist()} "
                    f"(d [m], z [m]) must be passed above")
        else:
            ok = sw.robotis_bypass_ok(info["length"], info["z0"], info["z1"], plan.swing_height, plan.bypass,
                                      plan.bypass_valid)
            bad = np.flatnonzero(~ok & (plan.moving_foot != STANDING))
            if bad.size:
                j = int(bad[0])
                raise ValueError(f"step {j}: the ROBOTIS swing trajectory (foot_z_swap={plan.swing_height[j]} m) "
                                 f"passes below a bypass point {plan.bypass[j][plan.bypass_valid[j]].tolist()}")
    return plan


def swing_inputs(plan: FootstepPlan):
    """Start/end pose of the moving foot of each step, horizontal travel and heights (xp)."""
    xp = namespace(*plan)
    mf = plan.moving_foot
    rf_prev = xp.concatenate([plan.rf[..., :1, :], plan.rf[..., :-1, :]], axis=-2)
    lf_prev = xp.concatenate([plan.lf[..., :1, :], plan.lf[..., :-1, :]], axis=-2)
    right = (mf == RIGHT_SWING)[..., None]
    p1 = xp.where(right, plan.rf, plan.lf)
    p0 = xp.where(right, rf_prev, lf_prev)
    length = xp.sqrt(xp.sum((p1[..., :2] - p0[..., :2]) ** 2, axis=-1))
    return {"p0": p0, "p1": p1, "length": length, "z0": p0[..., 2], "z1": p1[..., 2],
            "rf_prev": rf_prev, "lf_prev": lf_prev}


# ------------------------------------------------------------------------ step duration (beyond the thesis, Sec. 7.3)
def auto_step_time(length, rise=0.0, swing_height=0.1, dsp_ratio=0.2, v_max=0.6, a_max=4.0, dt_appro=0.16,
                   min_step_time=MINIMUM_STEP_TIME, dt=0.008, variant="thesis"):
    """Shortest step duration [s] keeping the swing foot within ``v_max`` [m/s] and ``a_max`` [m/s^2].

    A rest-to-rest quintic over distance D in time T peaks at ``v = 15 D / (8 T)`` and
    ``a = 10 D / (sqrt(3) T^2)`` (Lemma 1 polynomial). Horizontally D = ``length`` over the SSP
    (minus dT_appro for the improved trajectory, eq. 3.6); vertically each half of the lift
    (swing complement, eq. 3.3-3.5, or phases 1/3) moves ``swing_height + |rise|`` over half of
    it. The result is rounded up to the tick and floored at the ROBOTIS minimum 0.4 s. The thesis
    leaves the choice of T_step open (Sec. 7.3).
    """
    if not (v_max > 0 and a_max > 0):
        raise ValueError(f"v_max={v_max} m/s and a_max={a_max} m/s^2 must be > 0")
    if not (0 <= dsp_ratio < 1):
        raise ValueError(f"dsp_ratio={dsp_ratio} must be in [0, 1)")

    def need(D):
        return max(15.0 * D / (8.0 * v_max), math.sqrt(10.0 * D / (math.sqrt(3.0) * a_max)))

    t_h = need(abs(length)) + (dt_appro if variant == "thesis" else 0.0)
    t_v = 2.0 * need(abs(swing_height) + abs(rise))
    t_ssp = max(t_h, t_v)
    T = max(t_ssp / (1.0 - dsp_ratio), min_step_time)
    return math.ceil(T / dt - 1e-9) * dt


# ------------------------------------------------------------------------ builders
def _pose(x, y, z=0.0, yaw=0.0, pitch=0.0, roll=0.0):
    return np.array([x, y, z, roll, pitch, yaw], dtype=np.float64)


def _foot_at(cx, cy, cyaw, side, ground):
    sgn = -1.0 if side == "right" else 1.0
    x = cx - sgn * HALF_HIP * math.sin(cyaw)
    y = cy + sgn * HALF_HIP * math.cos(cyaw)
    z, pitch = ground(x, y)
    return _pose(x, y, z, cyaw, pitch)


def _flat(x, y):
    return 0.0, 0.0


def _show(value) -> str:
    """The value as the user passed it: ``-1.0``, ``nan``, ``'fast'`` (no NumPy wrapper)."""
    if isinstance(value, (bool, np.bool_)):
        return repr(bool(value))
    if isinstance(value, (int, np.integer)):
        return repr(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return repr(value)


def _arg(name, value, unit="", *, lo=None, lo_open=False, hi=None, hi_open=False, integer=False, why=""):
    """Check one builder argument up front; ``ValueError`` in one line naming the argument, the value
    passed and the limit (e.g. ``step_time=-1.0 s must be >= 0.4 s (ROBOTIS MINIMUM_STEP_TIME)``;
    ``why`` is said after a range limit). Returns the value as a float (an int with ``integer``)."""
    u = f" {unit}" if unit else ""
    what = f"{name}={_show(value)}{u}"
    tail = f" ({why})" if why else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{what} must be {'an integer' if integer else 'a number'}")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{what} must be finite")
    if integer and x != int(x):
        raise ValueError(f"{what} must be an integer")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        raise ValueError(f"{what} must be {'>' if lo_open else '>='} {lo!r}{u}{tail}")
    if hi is not None and (x > hi or (hi_open and x == hi)):
        raise ValueError(f"{what} must be {'<' if hi_open else '<='} {hi!r}{u}{tail}")
    return int(x) if integer else x


def _check_timing(step_time, dsp_ratio, swing_height, body_z_swap, start_end_time, cob_height, validate):
    """The arguments every walking builder shares, checked before any step is built (issue 19 item 6:
    an error shows the number the user passed, not a value derived from it). With ``validate`` the
    limits are those :func:`validate_plan` applies (:class:`PlanLimits` defaults); without, only
    what a plan needs to exist (finite, positive durations)."""
    lim = PlanLimits()
    if isinstance(step_time, str):
        if step_time != "auto":
            raise ValueError(f"step_time={step_time!r} must be a duration in s or 'auto'")
    elif validate:
        _arg("step_time", step_time, "s", lo=lim.min_step_time, why="ROBOTIS MINIMUM_STEP_TIME; validate=False skips it")
    else:
        _arg("step_time", step_time, "s", lo=0.0, lo_open=True)
    _arg("dsp_ratio", dsp_ratio, lo=0.0, hi=1.0, hi_open=True)
    _arg("swing_height", swing_height, "m", lo=0.0)
    _arg("body_z_swap", body_z_swap, "m")
    _check_standing("start_end_time", start_end_time, validate)
    _arg("cob_height", cob_height, "m", lo=0.0, lo_open=True)


def _check_standing(name, duration, validate=True):
    if validate:
        _arg(name, duration, "s", lo=PlanLimits().min_standing_time, why="one 8 ms control tick")
    else:
        _arg(name, duration, "s", lo=0.0, lo_open=True)


class _Builder:
    """Accumulates steps from the initial stance (host)."""

    def __init__(self, start_end_time, cob_height, dsp_ratio, swing_height, body_z_swap, approach=None):
        if not start_end_time > 0:
            raise ValueError(f"start_end_time={start_end_time} s must be > 0")
        self.rf = _pose(0.0, -HALF_HIP)
        self.lf = _pose(0.0, HALF_HIP)
        self.kw = dict(dsp=dsp_ratio, swing_height=swing_height, body_z_swap=body_z_swap,
                       approach=np.nan if approach is None else float(approach))
        self.cob_height = cob_height
        self.steps = []
        self.start_end_time = start_end_time
        self.standing(start_end_time)

    def standing(self, duration):
        self.steps.append(dict(moving=STANDING, rf=self.rf.copy(), lf=self.lf.copy(), T=float(duration),
                               dsp=self.kw["dsp"], swing_height=0.0, body_z_swap=0.0, cob_height=self.cob_height,
                               cob_rpy=np.array([0.0, 0.0, self._yaw()]), bypass=[], approach=np.nan))

    def _yaw(self):
        a, b = self.rf[5], self.lf[5]
        return float(a + 0.5 * math.atan2(math.sin(b - a), math.cos(b - a)))

    def swing(self, side, target, T, bypass=(), **over):
        p0 = self.rf if side == "right" else self.lf
        if T == "auto":
            T = auto_step_time(float(np.hypot(*(target[:2] - p0[:2]))), float(target[2] - p0[2]),
                               over.get("swing_height", self.kw["swing_height"]), self.kw["dsp"],
                               **over.get("auto", {}))
        if side == "right":
            self.rf = target.copy()
        else:
            self.lf = target.copy()
        self.steps.append(dict(moving=RIGHT_SWING if side == "right" else LEFT_SWING, rf=self.rf.copy(),
                               lf=self.lf.copy(), T=float(T), dsp=self.kw["dsp"],
                               swing_height=over.get("swing_height", self.kw["swing_height"]),
                               body_z_swap=self.kw["body_z_swap"], cob_height=self.cob_height,
                               cob_rpy=np.array([0.0, 0.0, self._yaw()]), bypass=list(bypass),
                               approach=self.kw["approach"]))

    def build(self, n_bypass=None) -> FootstepPlan:
        self.standing(self.start_end_time)
        st = self.steps
        B = max([len(s["bypass"]) for s in st] + [0]) if n_bypass is None else int(n_bypass)
        S = len(st)
        bp = np.zeros((S, B, 2))
        bv = np.zeros((S, B), bool)
        for j, s in enumerate(st):
            if len(s["bypass"]) > B:
                raise ValueError(f"step {j} has {len(s['bypass'])} bypass points > n_bypass={B}")
            for b, pt in enumerate(s["bypass"]):
                bp[j, b], bv[j, b] = pt, True
        plan = FootstepPlan(
            t_end=np.cumsum([s["T"] for s in st]),
            moving_foot=np.array([s["moving"] for s in st], np.int32),
            rf=np.stack([s["rf"] for s in st]), lf=np.stack([s["lf"] for s in st]),
            dsp_ratio=np.array([s["dsp"] for s in st], float),
            swing_height=np.array([s["swing_height"] for s in st], float),
            body_z_swap=np.array([s["body_z_swap"] for s in st], float),
            cob_height=np.array([s["cob_height"] for s in st], float),
            cob_rpy=np.stack([s["cob_rpy"] for s in st]), bypass=bp, bypass_valid=bv,
            approach=np.array([s["approach"] for s in st], float))
        return plan


def _sides(first):
    if first not in ("right", "left"):
        raise ValueError(f"first_foot={first!r}: must be 'right' or 'left'")
    other = "left" if first == "right" else "right"
    return first, other


def _alternating(n_steps, dx, dy, dyaw, step_time, dsp_ratio, swing_height, body_z_swap, start_end_time,
                 cob_height, first_foot, ground=_flat, snap=None, n_bypass=None, validate=True, auto=None):
    n_steps = _arg("n_steps", n_steps, lo=0, integer=True)
    _check_timing(step_time, dsp_ratio, swing_height, body_z_swap, start_end_time, cob_height, validate)
    first, other = _sides(first_foot)
    b = _Builder(start_end_time, cob_height, dsp_ratio, swing_height, body_z_swap)
    cx = cy = cyaw = 0.0
    for k in range(1, int(n_steps) + 1):
        side = first if k % 2 == 1 else other
        if k < n_steps:
            cx += dx * math.cos(cyaw) - dy * math.sin(cyaw)
            cy += dx * math.sin(cyaw) + dy * math.cos(cyaw)
            cyaw += dyaw
            if snap is not None:
                cx = snap(cx)
        b.swing(side, _foot_at(cx, cy, cyaw, side, ground), step_time, auto=auto or {})
    plan = b.build(n_bypass)
    return validate_plan(plan) if validate else plan


def straight_walk(n_steps=10, length=0.1, step_time=1.0, dsp_ratio=0.2, swing_height=0.1, body_z_swap=0.01,
                  start_end_time=START_END_TIME, cob_height=INITIAL_COB_HEIGHT, first_foot="right", side_length=0.0,
                  n_bypass=None, validate=True, auto_limits=None) -> FootstepPlan:
    """Straight walk of ``n_steps`` swing steps (ROBOTIS foot step generator pattern).

    Footprint k (k < n_steps) lies ``k * length`` ahead of the start (first and last swing travel
    ``length``, the others ``2 length``); the last step brings the foot alongside. Total duration
    ``2 start_end_time + n_steps step_time`` (default 1.6 + 10 + 1.6 = 13.2 s), advance
    ``(n_steps - 1) length``. ``step_time="auto"`` picks each duration from the swing-foot limits
    ``auto_limits`` (dict of :func:`auto_step_time` keywords, default v_max 0.6 m/s, a_max 4 m/s^2).
    """
    _arg("length", length, "m")
    _arg("side_length", side_length, "m")
    return _alternating(n_steps, length, side_length, 0.0, step_time, dsp_ratio, swing_height, body_z_swap,
                        start_end_time, cob_height, first_foot, n_bypass=n_bypass, validate=validate, auto=auto_limits)


def walk_in_place(n_steps=10, **kw) -> FootstepPlan:
    """:func:`straight_walk` with zero step length (duration ``2 start_end_time + n_steps step_time``)."""
    kw.setdefault("length", 0.0)
    return straight_walk(n_steps, **kw)


def stand(duration=3.2, cob_height=INITIAL_COB_HEIGHT, n_bypass=0) -> FootstepPlan:
    """Standing still at the initial stance for ``duration`` s (one STANDING step)."""
    _check_standing("duration", duration)
    _arg("cob_height", cob_height, "m", lo=0.0, lo_open=True)
    n_bypass = _arg("n_bypass", n_bypass, lo=0, integer=True)
    b = _Builder(duration, cob_height, 0.2, 0.0, 0.0)
    plan = FootstepPlan(*(np.asarray(a)[:1] if i not in (9, 10) else
                          np.zeros((1, n_bypass) + ((2,) if i == 9 else ()), bool if i == 10 else float)
                          for i, a in enumerate(b.build(0))))
    return validate_plan(plan)


def turn(angle_per_step=math.radians(10.0), n_steps=6, length=0.0, step_time=1.0, dsp_ratio=0.2, swing_height=0.1,
         body_z_swap=0.01, start_end_time=START_END_TIME, cob_height=INITIAL_COB_HEIGHT, first_foot=None,
         n_bypass=None, validate=True) -> FootstepPlan:
    """Turn by ``angle_per_step`` [rad] per swing (total ``(n_steps - 1) angle_per_step``), optionally on an arc.

    The first foot defaults to the one on the turning side (left for a positive, CCW angle).
    Duration ``2 start_end_time + n_steps step_time``.
    """
    _arg("angle_per_step", angle_per_step, "rad")
    _arg("length", length, "m")
    first_foot = first_foot or ("left" if angle_per_step >= 0 else "right")
    return _alternating(n_steps, length, 0.0, angle_per_step, step_time, dsp_ratio, swing_height, body_z_swap,
                        start_end_time, cob_height, first_foot, n_bypass=n_bypass, validate=validate)


def slope(grade=0.1, n_steps=8, length=0.1, ramp_start=0.12, step_time=1.0, dsp_ratio=0.2, swing_height=0.1,
          body_z_swap=0.01, start_end_time=START_END_TIME, cob_height=INITIAL_COB_HEIGHT, first_foot="right",
          n_bypass=None, validate=True) -> FootstepPlan:
    """Walk from flat ground onto a ramp ``z = grade (x - ramp_start)`` for x > ramp_start.

    Feet on the ramp are pitched ``-atan(grade)`` (nose up for an upward grade, ZYX). Footprints
    that would straddle the ramp start are moved to the first full position on the ramp. Duration
    ``2 start_end_time + n_steps step_time``.
    """
    _arg("grade", grade, lo=-0.5, hi=0.5)
    _arg("length", length, "m")
    _arg("ramp_start", ramp_start, "m")
    x_on = ramp_start + FOOT_BACK + 0.005

    def ground(x, y):
        if x >= x_on - 1e-9:
            return grade * (x - ramp_start), -math.atan(grade)
        return 0.0, 0.0

    def snap(cx):
        return x_on if ramp_start - FOOT_FRONT < cx < x_on else cx

    return _alternating(n_steps, length, 0.0, 0.0, step_time, dsp_ratio, swing_height, body_z_swap, start_end_time,
                        cob_height, first_foot, ground=ground, snap=snap, n_bypass=n_bypass, validate=validate)


def level_profile(levels, tread):
    """Terrain of :func:`stairs`/:func:`plateau`: list of ``(x_from, x_to, z_top)``; level k spans
    ``[(k - 1/2) tread, (k + 1/2) tread]`` (level 0 from -inf, the last to +inf)."""
    out = []
    for k, z in enumerate(levels):
        x0 = -math.inf if k == 0 else (k - 0.5) * tread
        x1 = math.inf if k == len(levels) - 1 else (k + 0.5) * tread
        out.append((x0, x1, float(z)))
    return out


def _step_to(levels, tread, step_time, dsp_ratio, swing_height, body_z_swap, start_end_time, cob_height, first_foot,
             margin_x, margin_z, n_bypass, validate, use_bypass=True, extra_step=0.0, extra_step_height=0.03,
             extra_step_time=None, approach=None):
    """Both feet on every level ("step-to" gait): level k at x = k tread, z = levels[k].

    Bypass points (Sec. 3.4.2, Fig. 3.13): stepping up, the toe must be above the upper level before
    reaching the edge and the heel until it has passed it; stepping down, the heel until it has passed it
    (``margin_x``, ``margin_z``: the clearance to the edge).

    Options beyond the thesis' GPG (its proposals, Sec. 7.4; the defaults build the thesis' plan):

    * ``extra_step`` [m] (or ``"auto"``, :func:`jaxwalk.gait.stair_options.auto_extra_step`): the
      additional small step on each tread. The level-changing swings land ``extra_step / 2`` behind
      the tread centre and travel ``tread - extra_step``; then each foot makes a flat step of
      ``extra_step`` (lift ``extra_step_height``, duration ``extra_step_time``, default
      ``step_time``) to ``extra_step / 2`` ahead of it, first on the start floor. The sole must fit
      on the tread at both places (``ValueError`` otherwise).
    * ``swing_height="edge"``: each swing's dZ_min (3.13b) from the stair edge it passes, the higher
      level plus ``margin_z`` above the start (stepping up ``rise + margin_z``, down ``margin_z``),
      instead of one height for all.
    * ``approach`` [m]: every swing's vertical approach distance dZ_appro (3.9; Table E.3: 0.03 m, the
      default None keeps the SwingConfig's). Phase 3 starts no lower than ``z_end + 2 dZ_appro``
      (3.15a): on 10 cm stairs 3 cm lifts the lead foot to 16 cm and its hip pitch past its limit.
    """
    _arg("tread", tread, "m", lo=FOOT_FRONT + FOOT_BACK, lo_open=True, why="the sole length")
    _arg("margin_x", margin_x, "m", lo=0.0)
    _arg("margin_z", margin_z, "m", lo=0.0)
    edge_height = isinstance(swing_height, str)
    if edge_height and swing_height != "edge":
        raise ValueError(f"swing_height={swing_height!r} must be a height in m or 'edge'")
    _check_timing(step_time, dsp_ratio, 0.1 if edge_height else swing_height, body_z_swap, start_end_time, cob_height,
                  validate)
    if isinstance(extra_step, str):
        if extra_step != "auto":
            raise ValueError(f"extra_step={extra_step!r} must be a length in m or 'auto'")
        from jaxwalk.gait.stair_options import auto_extra_step  # import cycle: stair_options imports footsteps

        extra_step = auto_extra_step(tread, margin_x=margin_x)
    room = tread - (FOOT_FRONT + FOOT_BACK) - 2.0 * margin_x
    _arg("extra_step", extra_step, "m", lo=0.0, hi=round(max(room, 0.0), 12),
         why="the sole (0.22 m) and margin_x on each side must fit on the tread at +-extra_step/2")
    _arg("extra_step_height", extra_step_height, "m", lo=0.0)
    t_small = step_time if extra_step_time is None else extra_step_time
    if extra_step_time is not None and not isinstance(extra_step_time, str):
        _arg("extra_step_time", extra_step_time, "s", lo=PlanLimits().min_step_time if validate else 0.0)
    e = float(extra_step)
    if approach is not None:
        _arg("approach", approach, "m", lo=0.0, lo_open=True)
    b = _Builder(start_end_time, cob_height, dsp_ratio, 0.1 if edge_height else swing_height, body_z_swap, approach)
    first, other = _sides(first_foot)

    def shuffle(k):
        for side in (first, other):
            b.swing(side, _pose(k * tread + e / 2, -HALF_HIP if side == "right" else HALF_HIP, levels[k]), t_small,
                    swing_height=extra_step_height)

    if e > 0 and len(levels) > 1:
        shuffle(0)
    for k in range(1, len(levels)):
        z_prev, z = levels[k - 1], levels[k]
        x_start = (k - 1) * tread + (e / 2 if e > 0 else 0.0)
        x = k * tread - e / 2
        length = tread if e == 0 else x - x_start
        edge = (k - 0.5) * tread
        pts = []
        if use_bypass and z > z_prev + 1e-9:
            pts = [(edge - FOOT_FRONT - margin_x - x_start, z + margin_z), (edge + FOOT_BACK + margin_x - x_start, z + margin_z)]
        elif use_bypass and z < z_prev - 1e-9:
            pts = [(edge + FOOT_BACK + margin_x - x_start, z_prev + margin_z)]
        pts = [(min(max(d, 0.0), length), zz) for d, zz in pts]
        over = {"swing_height": max(z, z_prev) + margin_z - z_prev} if edge_height else {}
        for side in (first, other):
            b.swing(side, _pose(x, -HALF_HIP if side == "right" else HALF_HIP, z), step_time, bypass=pts, **over)
        if e > 0 and k < len(levels) - 1:
            shuffle(k)
    plan = b.build(n_bypass)
    return validate_plan(plan) if validate else plan


def stairs(rise=0.05, tread=0.25, n_steps=3, up=True, step_time=1.0, dsp_ratio=0.2, swing_height=0.1,
           body_z_swap=0.01, start_end_time=START_END_TIME, cob_height=INITIAL_COB_HEIGHT, first_foot="right",
           margin_x=0.01, margin_z=0.02, n_bypass=2, bypass=True, validate=True, extra_step=0.0, extra_step_height=0.03,
           extra_step_time=None, approach=None) -> FootstepPlan:
    """``n_steps`` stairs of ``rise`` [m] and ``tread`` [m], up or down, both feet on every stair.

    Stair k (1..n_steps) spans x in [(k - 1/2) tread, (k + 1/2) tread] at height +-k rise (the last
    continues as a landing), see :func:`level_profile`. 2 n_steps swing steps with bypass points at
    the stair edges; duration ``2 start_end_time + 2 n_steps step_time``. ``extra_step``,
    ``swing_height="edge"``, ``approach``: see :func:`_step_to` (thesis 7.4 proposals; off by default). CoB lean
    and lowering on stairs are generator options (``GaitConfig.stair_lean``, ``stair_cob_drop``).
    """
    _arg("rise", rise, "m", lo=0.0, why="use up=False to go down")
    n_steps = _arg("n_steps", n_steps, lo=0, integer=True)
    sgn = 1.0 if up else -1.0
    levels = [sgn * k * rise for k in range(n_steps + 1)]
    return _step_to(levels, tread, step_time, dsp_ratio, swing_height, body_z_swap, start_end_time, cob_height,
                    first_foot, margin_x, margin_z, n_bypass, validate, bypass, extra_step, extra_step_height,
                    extra_step_time, approach)


def plateau(height=0.05, n_on=2, tread=0.25, step_time=1.0, dsp_ratio=0.2, swing_height=0.1, body_z_swap=0.01,
            start_end_time=START_END_TIME, cob_height=INITIAL_COB_HEIGHT, first_foot="right", margin_x=0.01,
            margin_z=0.02, n_bypass=2, bypass=True, validate=True) -> FootstepPlan:
    """Step onto a plateau of ``height`` [m] (``n_on`` positions of ``tread`` on top), then down (Fig. 7.3-7.4).

    Plateau over x in [tread/2, (n_on + 1/2) tread]; 2 (n_on + 1) swing steps; duration
    ``2 start_end_time + 2 (n_on + 1) step_time``.
    """
    _arg("height", height, "m")
    n_on = _arg("n_on", n_on, lo=0, integer=True)
    levels = [0.0] + [float(height)] * n_on + [0.0]
    return _step_to(levels, tread, step_time, dsp_ratio, swing_height, body_z_swap, start_end_time, cob_height,
                    first_foot, margin_x, margin_z, n_bypass, validate, bypass)


# ------------------------------------------------------------------------ padding / batching
def pad_plan(plan: FootstepPlan, n_steps=None, n_bypass=None, t_end=None, pad_time=MINIMUM_STEP_TIME) -> FootstepPlan:
    """Pad ``plan`` with STANDING steps at its final stance to ``n_steps`` steps and ``n_bypass`` slots.

    With ``t_end`` the plan ends exactly at ``t_end`` [s] (extra steps share the extra time, or the
    last STANDING step is stretched); otherwise each extra step lasts ``pad_time``.
    """
    p = FootstepPlan(*(np.asarray(a) for a in plan))
    S, B = p.t_end.shape[0], p.bypass.shape[1]
    n_steps = S if n_steps is None else int(n_steps)
    n_bypass = B if n_bypass is None else int(n_bypass)
    if n_steps < S:
        raise ValueError(f"n_steps={n_steps} < the plan's {S} steps")
    if n_bypass < B and np.any(p.bypass_valid[:, n_bypass:]):
        raise ValueError(f"n_bypass={n_bypass} drops valid bypass points (plan uses {B} slots)")
    bp = np.zeros((S, n_bypass, 2))
    bv = np.zeros((S, n_bypass), bool)
    m = min(B, n_bypass)
    bp[:, :m], bv[:, :m] = p.bypass[:, :m], p.bypass_valid[:, :m]
    extra = n_steps - S
    t_last = float(p.t_end[-1])
    t_target = t_last + extra * pad_time if t_end is None else float(t_end)
    if t_target < t_last - 1e-9:
        raise ValueError(f"t_end={t_target} s is before the plan end {t_last} s")
    t_new = p.t_end.astype(float).copy()
    if extra == 0 and t_target > t_last + 1e-9:
        if p.moving_foot[-1] != STANDING:
            raise ValueError("cannot stretch a plan whose last step is not STANDING; pad with n_steps")
        t_new[-1] = t_target
    if extra > 0 and t_target - t_last < extra * 0.008 - 1e-9:
        raise ValueError(f"t_end={t_target} s leaves < 8 ms for each of the {extra} padding steps")

    def rep(a, fill=None):
        last = a[-1:] if fill is None else fill
        return np.concatenate([a, np.repeat(last, extra, axis=0)], axis=0)

    pad_t = t_last + (t_target - t_last) * np.arange(1, extra + 1) / max(extra, 1)
    return FootstepPlan(
        t_end=np.concatenate([t_new, pad_t]), moving_foot=rep(p.moving_foot, np.array([STANDING], np.int32)),
        rf=rep(p.rf), lf=rep(p.lf), dsp_ratio=rep(p.dsp_ratio), swing_height=rep(p.swing_height, np.zeros(1)),
        body_z_swap=rep(p.body_z_swap, np.zeros(1)), cob_height=rep(p.cob_height), cob_rpy=rep(p.cob_rpy),
        bypass=np.concatenate([bp, np.zeros((extra, n_bypass, 2))]),
        bypass_valid=np.concatenate([bv, np.zeros((extra, n_bypass), bool)]),
        approach=rep(p.approach, np.full(1, np.nan)))


def stack_plans(plans, n_steps=None, n_bypass=None, t_end=None) -> FootstepPlan:
    """Pad plans to a common number of steps, bypass slots and end time, and stack them (batch axis 0)."""
    plans = [FootstepPlan(*(np.asarray(a) for a in p)) for p in plans]
    n_steps = max(p.t_end.shape[0] for p in plans) if n_steps is None else n_steps
    n_bypass = max(p.bypass.shape[1] for p in plans) if n_bypass is None else n_bypass
    t_end = max(float(p.t_end[-1]) + (n_steps - p.t_end.shape[0]) * 0.008 for p in plans) if t_end is None else t_end
    padded = [pad_plan(p, n_steps, n_bypass, t_end) for p in plans]
    return FootstepPlan(*(np.stack(f) for f in zip(*padded)))
