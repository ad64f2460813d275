"""Balancing phases, ROBOTIS desired foot forces, thesis phases and landing detector.

ROBOTIS phases 0-8 (ROBOTIS_STACK §5.4) and the desired-force generation with its stateful
cycloid blend (§5.5) follow ``THORMANG3OnlineWalking::calcDesiredPose`` tick by tick. The thesis'
phases add raising and landing phases (Sec. 4.2.1, Table 4.1); the landing detector has the
-150 N / -50 N hysteresis and the landing statuses NO_LANDING, HAS_NOT_LANDED, EARLY_LANDING,
LATE_LANDING.
"""

from __future__ import annotations

from typing import NamedTuple

from jaxwalk.balance.filters import wsigmoid_cycloid
from jaxwalk.types import LEFT_SWING, RIGHT_SWING, STANDING, Bool, Float, Int32
from jaxwalk.xp import as_int32, components, fast_namespace, logical_not, stack_as

# ROBOTIS balancing phases (9 is declared but never assigned)
DSP_START, DSP_R_TO_L, SSP_L_BALANCING1, SSP_L_BALANCING2, DSP_R_FROM_L = 0, 1, 2, 3, 4
DSP_L_TO_R, SSP_R_BALANCING1, SSP_R_BALANCING2, DSP_L_FROM_R = 5, 6, 7, 8
ROBOTIS_PHASE_NAMES = ("DSP : START", "DSP : R--O->L", "SSP : L_BALANCING1", "SSP : L_BALANCING2",
                       "DSP : R--O<-L", "DSP : R<-O--L", "SSP : R_BALANCING1", "SSP : R_BALANCING2",
                       "DSP : R->O--L")

# Thesis phases (Table 4.1)
THESIS_PHASE_NAMES = ("STANDING", "DSP_MID_TO_L", "RAISING_R", "SWINGING_R_1", "SWINGING_R_2", "LANDING_R",
                      "DSP_L_TO_MID", "DSP_MID_TO_R", "RAISING_L", "SWINGING_L_1", "SWINGING_L_2",
                      "LANDING_L", "DSP_R_TO_MID")
(STANDING_PH, DSP_MID_TO_L, RAISING_R, SWINGING_R_1, SWINGING_R_2, LANDING_R, DSP_L_TO_MID,
 DSP_MID_TO_R, RAISING_L, SWINGING_L_1, SWINGING_L_2, LANDING_L, DSP_R_TO_MID) = range(13)

# Landing statuses (Table 4.1)
NO_LANDING, HAS_NOT_LANDED, EARLY_LANDING, LATE_LANDING = 0, 1, 2, 3
LANDING_STATUS_NAMES = ("NO_LANDING", "HAS_NOT_LANDED", "EARLY_LANDING", "LATE_LANDING")


def robotis_phase(ref):
    """ROBOTIS balancing phase 0-8 of a tick from the reference timing (§5.4, ``<=`` as the robot)."""
    xp = fast_namespace(ref)
    t = ref.t
    mid = 0.5 * (ref.ssp_start + ref.ssp_end)
    sub = xp.where(t <= ref.ssp_start, 0, xp.where(t <= ref.ssp_end, xp.where(t <= mid, 1, 2), 3))
    return as_int32(xp.where(ref.moving_foot == RIGHT_SWING, 1 + sub,
                             xp.where(ref.moving_foot == LEFT_SWING, 5 + sub, 0)))


def fz_traj_update(traj, phase, ref, dt, m_g):
    """ROBOTIS left-foot Fz blend parameters ``traj = [start, end, target, shift]`` after a tick (§5.5).

    Mirrors the robot's order: the phase is taken at ``t``, the walking time is advanced to
    ``t + dt``, then the blend parameters are updated; phases 1/5 keep start and shift.
    """
    xp = fast_namespace(traj, phase, ref)
    t1 = ref.t + dt
    start, end, target, shift = traj[0], traj[1], traj[2], traj[3]
    dsp, ssp = -0.5 * m_g, -m_g
    nxt = ref.next_moving_foot
    nxt_target = xp.where(nxt == STANDING, dsp, xp.where(nxt == LEFT_SWING, 0.0, ssp))
    nxt_end = xp.where(nxt == STANDING, ref.step_end, ref.next_ssp_start)
    p = phase
    is0, is1, is4, is5, is8 = p == 0, p == 1, p == 4, p == 5, p == 8
    is48 = is4 | is8
    ssp_ph = logical_not(is0 | is1 | is48 | is5)
    start = xp.where(is0 | ssp_ph, t1, xp.where(is48, ref.ssp_end, start))
    end = xp.where(is0 | ssp_ph, t1, xp.where(is1 | is5, ref.ssp_start, xp.where(is48, nxt_end, end)))
    target = xp.where(is0, dsp, xp.where(is1, ssp, xp.where(is5, 0.0, xp.where(is48, nxt_target, target))))
    shift = xp.where(is0, dsp, xp.where(is4, ssp, xp.where(is8, 0.0, shift)))
    return xp.stack([start, end, target, shift])


def robotis_desired_forces(phase, traj, ref, mass, gravity):
    r"""Desired foot forces (2, 3) [right, left] x [Fx, Fy, Fz] in S_robot [N], z up (§5.5, eq. 4.10).

    .. math::

        F^{des}_{x,i} = -w_i\, m\, \ddot x^{des}_{com}, \quad F^{des}_{y,i} = -w_i\, m\, \ddot y^{des}_{com},
        \qquad w_i = \tfrac12 \text{ in DSP}, \quad 1 \text{ (support foot)} / 0 \text{ (swing foot) in SSP}

    ``mass`` :math:`m` [kg], :math:`\ddot x^{des}_{com}` = ``ref.com_acc`` [m/s^2] (the LIPM's). Eq. (4.10)
    writes the DSP split :math:`-\tfrac12 m \ddot x`; in SSP the whole force is on the support foot, as
    ROBOTIS. :math:`F^{des}_z`: :math:`-m g / 2` each in phase 0, :math:`-m g` / 0 in SSP, and in DSP the
    cycloid blend (:func:`jaxwalk.balance.filters.wsigmoid_cycloid`) for the left foot with
    :math:`F^{des}_{z,rf} = -m g - F^{des}_{z,lf}`.
    """
    xp = fast_namespace(phase, traj, ref, mass)
    m_g = mass * gravity
    ax, ay = ref.com_acc[0], ref.com_acc[1]
    l_ssp = (phase == 2) | (phase == 3)
    r_ssp = (phase == 6) | (phase == 7)
    w_r = xp.where(l_ssp, 0.0, xp.where(r_ssp, 1.0, 0.5))
    w_l = xp.where(l_ssp, 1.0, xp.where(r_ssp, 0.0, 0.5))
    blend = wsigmoid_cycloid(ref.t, traj[1] - traj[0], traj[0], traj[2] - traj[3], traj[3])
    l_fz = xp.where(phase == 0, -0.5 * m_g, xp.where(l_ssp, -m_g, xp.where(r_ssp, 0.0, blend)))
    r_fz = xp.where(phase == 0, -0.5 * m_g, xp.where(l_ssp, 0.0, xp.where(r_ssp, -m_g, -m_g - blend)))
    right = xp.stack([-w_r * mass * ax, -w_r * mass * ay, r_fz])
    left = xp.stack([-w_l * mass * ax, -w_l * mass * ay, l_fz])
    return xp.stack([right, left])


def thesis_phase(ref, raising_duration, landing_duration):
    """Thesis balancing phase (Table 4.1) from the reference timing.

    A swing step: ``DSP_MID_TO_x`` until ssp_start, ``RAISING`` for ``raising_duration``,
    ``SWINGING_1`` to mid-SSP, ``SWINGING_2``, ``LANDING`` for the last ``landing_duration`` of the
    SSP, then ``DSP_x_TO_MID`` until the step end.
    """
    xp = fast_namespace(ref, raising_duration, landing_duration)
    t = ref.t
    mid = 0.5 * (ref.ssp_start + ref.ssp_end)
    raise_end = xp.minimum(ref.ssp_start + raising_duration, mid)
    land_start = xp.maximum(ref.ssp_end - landing_duration, mid)
    sub = xp.where(t <= ref.ssp_start, 0, xp.where(t <= raise_end, 1, xp.where(t <= mid, 2, xp.where(
        t <= land_start, 3, xp.where(t <= ref.ssp_end, 4, 5)))))
    return as_int32(xp.where(ref.moving_foot == RIGHT_SWING, 1 + sub,
                             xp.where(ref.moving_foot == LEFT_SWING, 7 + sub, STANDING_PH)))


class LandingState(NamedTuple):
    detect: Bool[2]  # landing detector output [right, left]
    status: Int32[2]  # landing status
    lifted: Bool[2]  # the foot left the ground during its current swing
    t_impact: Float[2]  # s, time of the last landing event
    n_landings: Int32[()]  # landing events so far (First Step Boolean = none yet)


def landing_init(xp, dtype):
    return LandingState(detect=xp.ones(2, dtype=bool), status=xp.zeros(2, dtype=xp.int32),
                        lifted=xp.zeros(2, dtype=bool), t_impact=xp.full(2, -1e3, dtype=dtype),
                        n_landings=xp.zeros((), dtype=xp.int32))


_TRUE, _FALSE = True, False  # Python bools, as the runtime's other bool scalars (jaxwalk.xp.components)


def landing_update(ls: LandingState, fz, ref, phase, landing_threshold, swinging_threshold, ramp_time):
    """Landing detector and landing statuses of both feet (Sec. 4.2.1, Table 4.1).

    Detector: true when ``Fz < landing_threshold``, false when ``Fz > swinging_threshold``, else
    unchanged. Status of a swinging foot that has left the ground: EARLY_LANDING if it touches
    down before ssp_end; HAS_NOT_LANDED once ssp_end passes in the air, then LATE_LANDING at
    touch-down. A landed status returns to NO_LANDING when the other foot starts its SSP, or in
    STANDING once the impact ramp is over. Returns ``(state, event (2,) bool)``.
    """
    xp = fast_namespace(fz, ref, phase)
    t = ref.t
    in_ssp = t > ref.ssp_start
    before_end = t <= ref.ssp_end
    standing = phase == STANDING_PH
    swing = (ref.moving_foot == RIGHT_SWING, ref.moving_foot == LEFT_SWING)
    not_, not_ssp, after_end = logical_not, logical_not(in_ssp), logical_not(before_end)
    # per foot on scalars ([..., i]; NumPy scalars in the runtime, ~10x cheaper than (2,) arrays)
    fz_i = components(fz, 2)
    det_p, lift_p, st_p, timp_p = (components(a, 2) for a in (ls.detect, ls.lifted, ls.status, ls.t_impact))
    out = []
    for i in (0, 1):
        sw, other = swing[i], swing[1 - i]
        fzi, st, t_imp = fz_i[i], st_p[i], timp_p[i]
        detect = xp.where(fzi < landing_threshold, _TRUE, xp.where(fzi > swinging_threshold, _FALSE, det_p[i]))
        lifted = xp.where(sw & not_ssp, _FALSE, lift_p[i] | (sw & in_ssp & not_(detect)))
        air = sw & lifted & in_ssp
        from_none = xp.where(air & detect & before_end, EARLY_LANDING,
                             xp.where(air & after_end, xp.where(detect, LATE_LANDING, HAS_NOT_LANDED), NO_LANDING))
        from_hnl = xp.where(detect, LATE_LANDING, HAS_NOT_LANDED)
        landed = (st == EARLY_LANDING) | (st == LATE_LANDING)
        reset = (other & in_ssp) | (standing & (t - t_imp >= ramp_time))
        from_landed = xp.where(reset, NO_LANDING, st)
        status = xp.where(st == NO_LANDING, from_none, xp.where(st == HAS_NOT_LANDED, from_hnl, from_landed))
        event = ((status == EARLY_LANDING) | (status == LATE_LANDING)) & not_(landed)
        out.append((detect, status, lifted & not_(event), xp.where(event, t, t_imp), event))
    (d0, s0, l0, t0, e0), (d1, s1, l1, t1, e1) = out
    detect = stack_as([d0, d1], bool)
    status = stack_as([s0, s1], xp.int32)
    lifted = stack_as([l0, l1], bool)
    t_impact = stack_as([t0, t1], ls.t_impact.dtype)
    event = stack_as([e0, e1], bool)
    n = ls.n_landings + (xp.where(e0, 1, 0) + xp.where(e1, 1, 0))
    return LandingState(detect, status, lifted, t_impact, as_int32(n)), event
