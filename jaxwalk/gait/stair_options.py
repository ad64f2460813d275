"""Stair options of the GPG that the thesis proposes but did not build (Sec. 7.3, 7.4, 8.2).

Postures (:class:`~jaxwalk.gait.generator.GaitConfig` fields, 0 = off; the generator adds them):

* **Upper-body lean** ``stair_lean`` [rad, + = forward] (7.4: "lean the upper body forwards in order to
  reduce the torques in the knees when the feet are on different stairs"): a CoB pitch feed-forward
  ``0 -> stair_lean -> 0`` (the swap profile, eq. 3.3-3.5, over the step) in every *upper-support*
  step, whose support foot stands higher than the swing foot's start or end (climbing: the trailing
  foot's swing; descending: the lead foot's). The walking module's CoB pose includes the pitch, so
  the IK turns the pelvis and the torso about the hip centre and the balance controllers take it as
  their desired IMU pitch.
* ``stair_lead_lean`` [rad] (beyond the thesis): the same profile in every *lower-support* step (the
  swing foot ends or starts above the support foot). Negative leans back: climbing, the lead leg's
  hip pitch (URDF limit 1.2566 rad) is what :mod:`jaxwalk.gait.feasibility` finds binding first when
  the swing foot reaches 25 cm ahead and a rise + 6 cm up while the hip stays over the support foot.
* **Lower CoB on stairs** ``stair_cob_drop`` [m] (7.4: "bring the CoB down, but this would increase
  the torques in the knees because they are more bent"): the plan's CoB height above the Virtual
  Slope lowered at the end of every step that leaves the feet on different levels; the generator's
  body-height quintic (Sec. 3.5) moves between the step targets, so the CoB is lowest at the
  transfer between the levels, where the trailing (climbing) or the lead (descending) leg is out of
  reach otherwise.

Every function here is written against ``xp`` and is elementwise in the option values, so a batched
evaluator can ``vmap`` them over candidate values (plain arrays there; static floats in the
config). The builder options (extra small step, swing height from the stair edge) live in
:func:`jaxwalk.gait.footsteps.stairs`; the step times from the joint speed and torque limits in
:func:`auto_step_times`; the torque check in :mod:`jaxwalk.gait.feasibility`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxwalk.gait.footsteps import FOOT_BACK, FOOT_FRONT
from jaxwalk.gait.swing import swap_profile
from jaxwalk.types import RIGHT_SWING, STANDING
from jaxwalk.xp import namespace

# Ranges a search may give the options (the tuner's bounds): thesis-guided guesses, not validated on the
# robot. 0.3 rad = 17 deg; a drop past 0.08 m bends the support knee past what the 15 cm plan leaves.
SEARCH_BOUNDS = {
    "stair_lean": (0.0, 0.3, "rad"),
    "stair_lead_lean": (-0.5, 0.1, "rad"),
    "stair_cob_drop": (0.0, 0.08, "m"),
}


def _prev(a, xp):
    return xp.concatenate([a[..., :1, :], a[..., :-1, :]], axis=-2)


def support_levels(plan, min_rise=0.01):
    """``(upper, lower)`` float 0/1 masks (S,): swing steps whose support foot stands more than
    ``min_rise`` above (upper) or below (lower) the swing foot's start or end."""
    xp = namespace(*plan)
    mf = plan.moving_foot
    right = mf == RIGHT_SWING
    rz, lz = plan.rf[..., 2], plan.lf[..., 2]
    rz0, lz0 = _prev(plan.rf, xp)[..., 2], _prev(plan.lf, xp)[..., 2]
    sup = xp.where(right, lz, rz)
    m0, m1 = xp.where(right, rz0, lz0), xp.where(right, rz, lz)
    swing = mf != STANDING
    f = xp.result_type(float)
    upper = swing & ((sup > m0 + min_rise) | (sup > m1 + min_rise))
    lower = swing & ((m0 > sup + min_rise) | (m1 > sup + min_rise))
    return upper.astype(f), lower.astype(f)


def split_steps(plan, min_rise=0.01):
    """Float 0/1 mask (S,): steps at whose end the feet stand on levels more than ``min_rise`` apart."""
    xp = namespace(*plan)
    return (xp.abs(plan.rf[..., 2] - plan.lf[..., 2]) > min_rise).astype(xp.result_type(float))


def apply_cob_drop(plan, cob_drop=0.0, min_rise=0.01):
    """The plan with ``cob_height - cob_drop`` on the :func:`split_steps`."""
    return plan._replace(cob_height=plan.cob_height - cob_drop * split_steps(plan, min_rise))


def lean_profile(t, step_start, step_end, j, plan, lean=0.0, lead_lean=0.0, min_rise=0.01):
    """CoB pitch feed-forward [rad] (n,) at ticks ``t`` of steps ``j`` (the module doc's profiles)."""
    upper, lower = support_levels(plan, min_rise)
    amp = lean * upper + lead_lean * lower
    return swap_profile(t, step_start, step_end, amp[j])


# ------------------------------------------------------------------------ step times (thesis 7.3)
class AutoTiming(NamedTuple):
    plan: object  # the plan with the new step durations
    report: object  # feasibility.TorqueReport of that plan
    iterations: int
    converged: bool  # every swing within the speed and torque limits


def with_durations(plan, durations, keep_dsp_time=True):
    """The plan with new step durations [s] (S,) (t_end = their cumulative sum); with ``keep_dsp_time``
    each step's DSP keeps its duration (``dsp_ratio`` scaled by old / new duration): only the SSP grows."""
    new = np.asarray(durations, np.float64)
    out = plan._replace(t_end=np.cumsum(new))
    if keep_dsp_time:
        old = np.asarray(plan.durations(), np.float64)
        out = out._replace(dsp_ratio=np.asarray(plan.dsp_ratio, np.float64) * old / new)
    return out


def auto_step_times(plan, config=None, model=None, speed_margin=0.8, torque_margin=1.0, max_step_time=4.0,
                    max_growth=1.5, iterations=8, dt=0.008, **kw) -> AutoTiming:
    """Longer swing steps until every leg joint stays below ``speed_margin x`` the H54 no-load speed
    (3.47 rad/s, :data:`jaxwalk.servo.NO_LOAD_SPEED`) and ``torque_margin x`` its peak torque.

    Thesis 7.3: "the step duration should be computed by the GPG ... by automatically checking the
    velocities ... and increasing the step duration if they are too high". Per iteration every swing
    step s whose peak joint speed ratio ``r_v = max_j |qdot| / (margin w0)`` or torque ratio ``r_t``
    exceeds 1 is stretched by ``min(max(r_v, sqrt(r_t)), max_growth)`` (speeds scale as 1/T, the
    dynamic torques as 1/T^2; the static part does not scale, so a torque excess may not go away),
    rounded up to the tick and capped at ``max_step_time``; only the SSP grows, the DSP keeps its
    duration (a longer DSP lets the CoM run further ahead of the trailing foot on stairs and
    overstretches that leg: 10 cm stairs at 3 s steps and DSP ratio 0.13 are out of reach, at
    DSP ratio 0.07 they are not). The reference is regenerated and checked again
    (:func:`jaxwalk.gait.feasibility.plan_torques`). ``converged`` is False when the limits are
    still exceeded after ``iterations`` or at the cap: refuse such a plan with
    :func:`jaxwalk.gait.feasibility.check_torques`.
    """
    # MuJoCo boundary: the generator imports this module, and the NumPy runtime plans without MuJoCo
    # (feasibility's inverse dynamics need it; feasibility also imports the generator)
    from jaxwalk.gait import feasibility as F
    from jaxwalk.robot import load_model

    model = model if model is not None else load_model("johnny5")
    dur = np.asarray(plan.durations(), np.float64).copy()
    swing = np.asarray(plan.moving_foot) != STANDING
    rep, it = None, 0
    for it in range(iterations + 1):
        p = with_durations(plan, dur)
        rep = F.plan_torques(p, config, model, **kw)
        r_v = np.max(rep.peak_speed / (speed_margin * rep.no_load_speed), axis=1)
        r_t = np.max(rep.peak_torque / (torque_margin * rep.limit), axis=1)
        grow = np.maximum(np.maximum(r_v, np.sqrt(np.maximum(r_t, 0.0))), 1.0)
        grow = np.where(swing, np.minimum(grow, max_growth), 1.0)
        need = swing & ((r_v > 1.0) | (r_t > 1.0))
        if not np.any(need):
            return AutoTiming(p, rep, it, True)
        new = np.where(need, np.minimum(np.ceil(dur * grow / dt - 1e-9) * dt, max_step_time), dur)
        if it == iterations or np.allclose(new, dur):
            break
        dur = new
    return AutoTiming(with_durations(plan, dur), rep, it, False)


def climb_length(tread, extra_step):
    """Horizontal travel [m] of a stair swing with an extra small step of ``extra_step`` per tread."""
    return tread - extra_step


def auto_extra_step(tread, max_climb=0.25, margin_x=0.01):
    """The extra small step [m] that keeps every stair swing at ``max_climb`` (thesis 7.4: the robot
    climbed 25 cm treads in simulation; on 28 cm treads "an additional small step (of 3 cm)").

    ``0`` where the tread is short enough. The feet stand ``extra_step / 2`` behind and ahead of the
    tread centre, so the sole (0.22 m) must fit: ``extra_step <= tread - 0.22 - 2 margin_x``;
    a ``ValueError`` names the values otherwise.
    """
    e = max(0.0, float(tread) - float(max_climb))
    room = float(tread) - (FOOT_FRONT + FOOT_BACK) - 2.0 * margin_x
    if e > room + 1e-12:
        raise ValueError(f"extra_step={e:.3f} m (tread {tread} m - max_climb {max_climb} m) does not fit the tread: "
                         f"the sole needs extra_step <= tread - 0.22 m - 2 margin_x = {room:.3f} m")
    return e if e > 1e-12 else 0.0


__all__ = ["SEARCH_BOUNDS", "AutoTiming", "apply_cob_drop", "auto_extra_step", "auto_step_times", "climb_length",
           "lean_profile", "split_steps", "support_levels", "with_durations"]
