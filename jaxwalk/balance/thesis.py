"""The ``thesis`` controller: improved balance control of thesis Sec. 4.2-4.3 (Fig. 4.3, Table E.8).

Per tick:

* phases and landing detector (Sec. 4.2.1, Table 4.1; :mod:`jaxwalk.balance.phases`);
* IMU control always on, ROBOTIS gyro/angle loops with the x/y/z foot correction of eq. (4.12)-(4.13);
* torque PDs for terrain adaptation (the horizontal-force and per-foot Fz loops are removed);
* landing offset ``dz_offset`` (an early landing stops the foot's vertical motion);
* impact reducer ``k_m dz'' + k_d dz' + k_p dz = F_des - F_meas`` (eq. 4.18, backward differences),
  with the desired force of the landed foot reset to the measured one at the impact and brought to
  the weight it is about to carry with a quarter sine (Sec. 4.2.3, :func:`landing_force_target`);
* DSP force-difference PD (eq. 4.15-4.17), on from the landing (or at the latest on entering
  DSP_x_TO_MID) until a detector returns false after both returned true;
* vertical corrections returned to zero by a quintic once their controller is off (Sec. 4.2.3);
* ZMP estimation on the Virtual Slope (eq. 4.20-4.30, App. D) and ZMP PD on the CoB (Sec. 4.2.6);
* saturation (Table E.9), fall and communication-breakdown detection, safety stop (Sec. 4.3).

Total foot correction eq. (4.19): roll/pitch = imu + torque; x, y = imu; z = imu + dsp + offset + landing.
"""

from __future__ import annotations

import math

from jaxwalk.balance.core import (
    BalanceState,
    apply_adjustment_c,
    diagnostics,
    filter_signals_c,
    foot_rotations,
    ft_gains_c,
    last_step,
    saturate_stacked,
    sense_c,
    with_poses,
)
from jaxwalk.balance.filters import min_jerk, pd
from jaxwalk.balance.phases import (
    DSP_L_TO_MID,
    DSP_R_TO_MID,
    EARLY_LANDING,
    LATE_LANDING,
    fz_traj_update,
    landing_update,
    robotis_desired_forces,
    robotis_phase,
    thesis_phase,
)
from jaxwalk.balance.robotis import imu_corrections
from jaxwalk.balance.safety import safety_update
from jaxwalk.balance.zmp_estimation import estimate_zmp_c
from jaxwalk.rotation import matrix_components, rpy_to_matrix_c
from jaxwalk.types import LEFT_SWING, RIGHT_SWING, STANDING
from jaxwalk.xp import component, components, entry, fast_namespace, logical_not, stack_as, stack_rows


def imu_foot_offsets(r_adj, rf_pos, lf_pos, xy_weight):
    r"""Foot position corrections of the new IMU control, eq. (4.12)-(4.13) (``xy_weight`` = 1), or
    ROBOTIS' z-only correction, eq. (4.6)-(4.9) (``xy_weight`` = 0).

    With the IMU roll and pitch corrections :math:`\Delta\phi_{imu}`, :math:`\Delta\theta_{imu}`
    [rad] (:func:`jaxwalk.balance.robotis.imu_corrections`) in ``r_adj``
    :math:`= R_y(\Delta\theta_{imu})\, R_x(\Delta\phi_{imu})` (a matrix or its 9 entries), and the
    desired offset [m] of the right foot from the feet's midpoint in S_robot (eq. 4.7-4.8, with z):

    .. math::

        \mathbf{p}_{mid \to rf} = \tfrac12 \left(\mathbf{p}^{des}_{robot \to rf}
            - \mathbf{p}^{des}_{robot \to lf}\right)
          = (x_{mid \to rf},\ y_{mid \to rf},\ z_{mid \to rf}),

        \Delta\mathbf{p}_{imu,rf} = w \left( R_y(\Delta\theta_{imu}) R_x(\Delta\phi_{imu})\,
            \mathbf{p}_{mid \to rf} - \mathbf{p}_{mid \to rf} \right)
          + (1 - w) \begin{pmatrix} 0 \\ 0 \\ [0\ 0\ 1]\, R_y(\Delta\theta_{imu}) R_x(\Delta\phi_{imu})
            \begin{pmatrix} x_{mid \to rf} \\ y_{mid \to rf} \\ 0 \end{pmatrix} \end{pmatrix},

        \Delta\mathbf{p}_{imu,lf} = -\Delta\mathbf{p}_{imu,rf}

    ``w`` = ``thesis.imu_xy_correction``: 1 is eq. (4.12) (the feet stay coplanar and keep their
    relative position), 0 is eq. (4.6) (z only, the swing height ignored). Returns
    ``(d_rf (3,), d_lf (3,))`` [m], added to the desired foot positions (eq. 4.19).
    """
    xp = fast_namespace(r_adj, rf_pos, xy_weight)
    # written out on scalars (cheap in NumPy): full = R p_mid - p_mid, z_only = (R [px, py, 0])_z
    px, py, pz = components(0.5 * (rf_pos - lf_pos), 3)
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = matrix_components(r_adj)  # a matrix or its 9 entries
    z_only = m20 * px + m21 * py
    w, w0 = xy_weight, 1.0 - xy_weight
    d_r = xp.stack([w * (m00 * px + m01 * py + m02 * pz - px) + w0 * (0.0 * z_only),
                    w * (m10 * px + m11 * py + m12 * pz - py) + w0 * (0.0 * z_only),
                    w * (z_only + m22 * pz - pz) + w0 * z_only], axis=-1)
    return d_r, -d_r


def landing_weight(moving_foot, next_moving_foot, own_swing, m_g):
    """The Fz a foot that lands now will carry [N, z up], fixed at the impact: ``-m g`` when the
    robot walks on (it becomes the support foot), ``-m g / 2`` when the walk stops after this step
    (STANDING next, or a late landing inside a STANDING step)."""
    xp = fast_namespace(moving_foot, next_moving_foot, m_g)
    stops = xp.where(moving_foot == own_swing, next_moving_foot == STANDING, moving_foot == STANDING)
    return xp.where(stops, -0.5 * m_g, -m_g)


def landing_force_target(f_imp, f_end, t, t_imp, ramp_time):
    r"""Desired Fz of a landed foot (Sec. 4.2.3): set to the measured force at the impact, then
    "brought to the total weight of the robot using a part of a sinusoidal function":

    .. math::

        F^{des}_{z,i}(t) = F_{imp} + (F_{end} - F_{imp})\,\sin\!\left(\tfrac{\pi}{2}
        \min\!\left(1, \tfrac{t - t_{imp}}{T_{ramp}}\right)\right),
        \qquad F_{end} = -m g \;[\mathrm{N}],\ z \text{ up}

    ``F_end`` (:func:`landing_weight`, fixed at the impact) is ``-m g / 2`` when the walk ends with
    this landing: the foot then shares the weight with the other one, the ROBOTIS target of phases
    4/8 before STANDING (ROBOTIS_STACK §5.5; the thesis does not treat the last step: jaxwalk's
    choice, README "Deviations"). ``T_ramp`` = ``thesis.impact_ramp_time`` (assumption).
    """
    xp = fast_namespace(f_imp, t, ramp_time)
    tau = xp.clip((t - t_imp) / ramp_time, 0.0, 1.0)
    return f_imp + (f_end - f_imp) * xp.sin(0.5 * math.pi * tau)


def impact_reducer(e, z1, z2, km, kd, kp, dt):
    r"""Impact reducer of a landed foot, eq. (4.18): the mass-spring-damper

    .. math::

        k_m\, \Delta\ddot z_{landing,i} + k_d\, \Delta\dot z_{landing,i} + k_p\, \Delta z_{landing,i}
          = F^{des}_{z,i} - F^{meas}_{z,i}

    discretised with backward differences, :math:`\Delta\ddot z \approx (z_k - 2 z_{k-1} + z_{k-2}) / T_s^2`
    and :math:`\Delta\dot z \approx (z_k - z_{k-1}) / T_s`, and solved for :math:`z_k`:

    .. math::

        z_k = \frac{e + k_m (2 z_{k-1} - z_{k-2}) / T_s^2 + k_d\, z_{k-1} / T_s}
                   {k_m / T_s^2 + k_d / T_s + k_p}

    ``e`` = :math:`F^{des}_{z,i} - F^{meas}_{z,i}` [N] (z up: a loaded foot has :math:`F_z < 0`;
    :math:`F^{des}_{z,i}` is the landing target of :func:`landing_force_target`); ``z1``, ``z2`` =
    :math:`z_{k-1}, z_{k-2}` [m]; ``km`` :math:`k_m` [N s^2/m], ``kd`` :math:`k_d` [N s/m], ``kp``
    :math:`k_p` [N/m]; ``dt`` = :math:`T_s` [s]. Returns :math:`z_k = \Delta z_{landing,i}` [m], added
    to the foot's z (eq. 4.19); 0 where the denominator is 0 (every gain 0). Sign: an impact harder
    than desired (:math:`F^{meas}_{z,i} < F^{des}_{z,i}`, ``e`` > 0) raises the foot (yields).
    Table E.8 names the type "damping"; jaxwalk's defaults use :math:`k_d` and :math:`k_p`
    (README "Deviations from the thesis").
    """
    xp = fast_namespace(e, z1, km)
    den = km / (dt * dt) + kd / dt + kp
    num = e + km * (2.0 * z1 - z2) / (dt * dt) + kd * z1 / dt
    ok = den > 0.0
    return xp.where(ok, num / xp.where(ok, den, 1.0), 0.0)


def step(state: BalanceState, ref, meas, params):
    r"""One tick of the thesis controller. Returns ``(state, corrected ref, Diagnostics)``.

    Forces are the filtered wrenches on the feet in S_robot axes, z up (a loaded foot has
    :math:`F_z < 0`); :math:`T_s` = ``common.dt`` [s]. The blocks written out here (the others are
    their functions: :func:`imu_foot_offsets`, :func:`impact_reducer`, :func:`landing_force_target`,
    :func:`jaxwalk.balance.zmp_estimation.estimate_zmp_c`):

    **DSP force-difference PD**, eq. (4.15)-(4.17), one PD for both feet:

    .. math::

        e_{dsp} = \left(F^{des}_{z,rf} - F^{des}_{z,lf}\right) - \left(F^{meas}_{z,rf} - F^{meas}_{z,lf}\right)
            \;[\mathrm{N}],
        \qquad
        \Delta z_{dsp} = k_p\, e_{dsp,k} + k_d\, \frac{e_{dsp,k} - e_{dsp,k-1}}{T_s} \;[\mathrm{m}],

        \Delta z_{dsp,rf} = 0.5\, \Delta z_{dsp}, \qquad \Delta z_{dsp,lf} = -0.5\, \Delta z_{dsp}

    :math:`k_p` = ``thesis.dsp_fz_p`` [m/N], :math:`k_d` = ``thesis.dsp_fz_d`` [m s/N] (a derivative per
    second, where ROBOTIS' :func:`jaxwalk.balance.filters.pd` takes one per sample);
    :math:`e_{dsp,k-1} = e_{dsp,k}` on the tick it switches on (no derivative kick). On from the landing
    (or at the latest on entering DSP_x_TO_MID) until a detector returns false after both returned
    true; :math:`F^{des}_{z,i}` of a landed foot is the landing target, else ROBOTIS' nominal. Sign: a
    right foot that carries more than its share (:math:`F^{meas}_{z,rf}` more negative) gives
    :math:`e_{dsp} > 0` and rises, the left foot sinks.

    **ZMP control on the CoB**, Sec. 4.2.6 (no equation number), x and y:

    .. math::

        e_{zmp} = p_{zmp}^{model} - p^{est} \;[\mathrm{m}], \qquad
        \Delta x_{cob} = k_p\, e_{zmp,k} + k_d\, \frac{e_{zmp,k} - e_{zmp,k-1}}{T_s} \;[\mathrm{m}]

    :math:`p_{zmp}^{model}` = ``ref.zmp_model`` (the cart-table ZMP of the plan, eq. 2.3),
    :math:`p^{est}` the estimate on the Virtual Slope (eq. 4.22-4.30), :math:`k_p` = ``thesis.zmp_p``
    [m/m], :math:`k_d` = ``thesis.zmp_d`` [s]; while the estimate is invalid the last error is held.
    An estimated ZMP behind the model's (:math:`e_{zmp,x} > 0`) moves the CoB forward.

    **Sum**, eq. (4.19) as implemented (the horizontal-force and per-foot F_z loops removed), each
    vertical term returned to 0 by a quintic over ``thesis.z_return_time`` once its controller is off:

    .. math::

        \Delta\phi_i = \Delta\phi_{imu} + \Delta\phi_{ft,i}, \quad
        \Delta\theta_i = \Delta\theta_{imu} + \Delta\theta_{ft,i}, \quad
        \Delta x_i = \Delta x_{imu,i}, \quad \Delta y_i = \Delta y_{imu,i},

        \Delta z_i = \Delta z_{imu,i} + \Delta z_{dsp,i} + \Delta z_{offset,i} + \Delta z_{landing,i}

    with :math:`\Delta\phi_{ft,i}, \Delta\theta_{ft,i}` the torque PDs (desired torque 0, ROBOTIS'
    per-sample PD) and, for an early landing, :math:`\Delta z_{offset,i} = z^{rel}_i(t_{impact}) - z^{rel}_i(t)`
    [m] times ``thesis.landing_offset_enable``, with :math:`z^{rel}_i` the foot's planned height above
    the other foot (its vertical motion stops at the impact). The CoB gets
    ``balance.cob_x/y_offset_m`` + :math:`\Delta x_{cob}` and the ``thesis.cob_roll/pitch_offset``.
    """
    xp = fast_namespace(state, ref, meas, params)
    c, th = params.common, params.thesis
    dt, m_g, t = c.dt, c.mass * c.gravity, ref.t
    phase = thesis_phase(ref, th.raising_duration, th.landing_duration)
    rphase = robotis_phase(ref)
    traj = fz_traj_update(state.fz_traj, rphase, ref, dt, m_g)
    f_nom = robotis_desired_forces(rphase, traj, ref, c.mass, c.gravity)

    rot_feet = foot_rotations(ref)
    imu, ft = sense_c(meas, ref, params, th.use_r_ft, rot_feet)
    imu_c, (ftc_r, ftc_l) = filter_signals_c(state, imu, ft, params)  # components (scalars in NumPy)
    imu_f, ft_f = xp.stack(imu_c), stack_rows([ftc_r, ftc_l])
    fz = (ftc_r[2], ftc_l[2])

    # ---- landing detector / statuses (Sec. 4.2.1)
    ls, event = landing_update(state.landing, fz, ref, phase, th.landing_threshold, th.swinging_threshold,
                               th.impact_ramp_time)
    # ---- per foot, on scalars ([..., i]: NumPy scalars in the runtime, ~10x cheaper than (2,) arrays)
    # desired Fz reset to the measured one at the impact, sinusoid to the weight the foot will carry
    # (landing_force_target); landing offset and impact reducer (eq. 4.18)
    fz_i, fnom_i, ev_i = fz, (entry(f_nom, 0, 2), entry(f_nom, 1, 2)), components(event, 2)
    st_i, timp_i = components(ls.status, 2), components(ls.t_impact, 2)
    fimp_p, fend_p, zl_p = (components(a, 2) for a in (state.f_impact, state.f_end_impact, state.z_land_rel))
    z_r, z_l = component(ref.rf_pos, 2), component(ref.lf_pos, 2)
    z_rel_i = (z_r - z_l, z_l - z_r)
    feet = []
    for i in (0, 1):
        ev, st, fzi, fni, z_rel = ev_i[i], st_i[i], fz_i[i], fnom_i[i], z_rel_i[i]
        landed = (st == EARLY_LANDING) | (st == LATE_LANDING)
        f_imp = xp.where(ev, fzi, fimp_p[i])
        f_end = xp.where(ev, landing_weight(ref.moving_foot, ref.next_moving_foot, (RIGHT_SWING, LEFT_SWING)[i], m_g),
                         fend_p[i])
        fz_des = xp.where(landed, landing_force_target(f_imp, f_end, t, timp_i[i], th.impact_ramp_time), fni)
        z_land = xp.where(ev, z_rel, zl_p[i])
        dz_offset = th.landing_offset_enable * xp.where(st == EARLY_LANDING, z_land - z_rel, 0.0)
        z1 = xp.where(ev, 0.0, entry(state.imp_z, i, 0))
        z2 = xp.where(ev, 0.0, entry(state.imp_z, i, 1))
        z_imp = xp.where(landed, impact_reducer(fz_des - fzi, z1, z2, th.impact_m, th.impact_d, th.impact_k, dt),
                         0.0)
        feet.append((landed, f_imp, f_end, fz_des, z_land, dz_offset + z_imp,
                     xp.stack([z_imp, xp.where(landed, z1, 0.0)])))
    (landed_r, f_imp_r, f_end_r, fz_des_r, z_land_r, live_r, imp_r), \
        (landed_l, f_imp_l, f_end_l, fz_des_l, z_land_l, live_l, imp_l) = feet
    f_imp = xp.stack([f_imp_r, f_imp_l])
    f_end = xp.stack([f_end_r, f_end_l])
    fz_des = xp.stack([fz_des_r, fz_des_l])
    z_land_rel = xp.stack([z_land_r, z_land_l])
    imp_z = xp.stack([imp_r, imp_l])

    # ---- IMU control (eq. 4.12-4.13), always active
    d_roll, d_pitch, e_imu = imu_corrections(state, imu_c, ref.cob_rpy[0], ref.cob_rpy[1], params)
    r_adj = rpy_to_matrix_c((d_roll, d_pitch, 0.0 * d_roll))
    d_imu_r, d_imu_l = imu_foot_offsets(r_adj, ref.rf_pos, ref.lf_pos, th.imu_xy_correction)

    # ---- torque PDs (terrain adaptation), desired torque 0
    p_ft, d_ft = ft_gains_c(params)
    e_t = ((-ftc_r[3], -ftc_r[4]), (-ftc_l[3], -ftc_l[4]))
    out_t = [[pd(e[j], entry(state.ft_e, i, 3 + j), p_ft[3 + j], d_ft[3 + j]) for j in (0, 1)]
             for i, e in enumerate(e_t)]
    e_ft = stack_rows([(0.0, 0.0, 0.0) + e_t[0], (0.0, 0.0, 0.0) + e_t[1]])  # force errors: loops removed

    # ---- DSP force-difference PD (eq. 4.15-4.17)
    entering = (phase != state.phase_prev) & ((phase == DSP_L_TO_MID) | (phase == DSP_R_TO_MID))
    activate = logical_not(state.dsp_active) & (ev_i[0] | ev_i[1] | entering)
    det_r, det_l = components(ls.detect, 2)
    both = det_r & det_l
    deactivate = state.dsp_active & state.dsp_both & logical_not(both)
    dsp_active = (state.dsp_active | activate) & logical_not(deactivate)
    dsp_both = dsp_active & (state.dsp_both | both)
    e_dsp = (fz_des_r - fz_des_l) - (fz_i[0] - fz_i[1])
    e_dsp_prev = xp.where(activate, e_dsp, state.dsp_e)
    dz_dsp = xp.where(dsp_active, th.dsp_fz_p * e_dsp + th.dsp_fz_d * (e_dsp - e_dsp_prev) / dt, 0.0)

    # ---- quintic return to zero of the vertical corrections once their controller is off
    # [landing rf, landing lf, dsp], per element on scalars as above
    live_i, active_i = (live_r, live_l, dz_dsp), (landed_r, landed_l, dsp_active)
    z0_p, t0_p, lp_p, ap_p = (components(a, 3) for a in (state.ret_z0, state.ret_t0, state.live_prev,
                                                          state.active_prev))
    ret = []
    for i in (0, 1, 2):
        residual_prev = z0_p[i] * (1.0 - min_jerk((t - t0_p[i]) / th.z_return_time))
        falling = ap_p[i] & logical_not(active_i[i])
        z0 = xp.where(falling, lp_p[i] + residual_prev, z0_p[i])
        t0 = xp.where(falling, t, t0_p[i])
        residual = z0 * (1.0 - min_jerk((t - t0) / th.z_return_time))
        ret.append((z0, t0, xp.where(active_i[i], live_i[i], 0.0) + residual))
    live = xp.stack(live_i)
    active = stack_as(list(active_i), bool, axis=0)
    ret_z0 = xp.stack([r[0] for r in ret])
    ret_t0 = stack_as([r[1] for r in ret], state.ret_t0.dtype, axis=0)
    vert = [r[2] for r in ret]

    # ---- ZMP estimation (Sec. 4.2.5) and ZMP control on the CoB (Sec. 4.2.6)
    p_c, zmp_ok = estimate_zmp_c(ftc_r[0:3], ftc_r[3:5], ftc_l[0:3], ftc_l[3:5], components(ref.rf_pos, 3),
                                 components(ref.lf_pos, 3), ref.vs_normal, det_r, det_l)
    zmp_est = xp.where(zmp_ok, xp.stack(p_c), state.zmp_est)
    zm, ze_p = components(ref.zmp_model, 2), components(state.zmp_e, 2)
    e_zmp = [xp.where(zmp_ok, zm[i] - p_c[i], ze_p[i]) for i in (0, 1)]
    d_cob = [th.zmp_p * e + th.zmp_d * (e - ep) / dt for e, ep in zip(e_zmp, ze_p)]
    e_zmp = xp.stack(e_zmp)

    # ---- sum (eq. 4.19), saturation, poses
    zero = 0.0 * d_roll
    dr0, dr1, dr2 = components(d_imu_r, 3)
    dl0, dl1, dl2 = components(d_imu_l, 3)
    bp = params.balance
    adj = stack_rows([(bp.cob_x_offset_m + d_cob[0], bp.cob_y_offset_m + d_cob[1], zero,
                       th.cob_roll_offset + zero, th.cob_pitch_offset + zero, zero),
                      (dr0, dr1, dr2 + 0.5 * vert[2] + vert[0], d_roll + out_t[0][0], d_pitch + out_t[0][1], zero),
                      (dl0, dl1, dl2 - 0.5 * vert[2] + vert[1], d_roll + out_t[1][0], d_pitch + out_t[1][1], zero)])
    cob_adj, rf_adj, lf_adj, hit = saturate_stacked(adj, params.saturation)
    cob_pos, cob_rpy = apply_adjustment_c(ref.cob_pos, ref.cob_rpy, cob_adj)
    rf_pos, rf_rpy = apply_adjustment_c(ref.rf_pos, ref.rf_rpy, rf_adj, rot_feet[0])
    lf_pos, lf_rpy = apply_adjustment_c(ref.lf_pos, ref.lf_rpy, lf_adj, rot_feet[1])
    poses = stack_rows([cob_pos, cob_rpy, rf_pos, rf_rpy, lf_pos, lf_rpy])

    # ---- safety (Sec. 4.3.2-4.3.3): a stop holds the last command
    # the tilt against the commanded CoB roll / pitch: the thesis' absolute |roll|, |pitch| for every plan
    # without a body lean (all of its gaits), and a planned stair lean is no fall
    sf, fall, comm, stop = safety_update(state.safety, meas, imu_c[2] - ref.cob_rpy[0], imu_c[3] - ref.cob_rpy[1],
                                         params.safety, dt)
    poses = xp.where(stop, state.last_poses, poses)

    f_des = xp.concatenate([xp.zeros((2, 2), dtype=f_nom.dtype), fz_des[:, None]], axis=1)
    new = state._replace(
        imu_f=imu_f, ft_f=ft_f, imu_e=e_imu, ft_e=e_ft, fz_traj=traj, landing=ls, phase_prev=phase,
        f_impact=f_imp, f_end_impact=f_end, z_land_rel=z_land_rel, imp_z=imp_z, dsp_active=dsp_active,
        dsp_both=dsp_both, dsp_e=e_dsp, live_prev=live, active_prev=active, ret_z0=ret_z0, ret_t0=ret_t0,
        zmp_e=e_zmp, zmp_est=zmp_est, safety=sf, last_poses=poses)
    diag = diagnostics(xp, state, phase=phase, robotis_phase=rphase, f_des=f_des, ft=ft_f, imu=imu_f, cob_adj=cob_adj,
                       rf_adj=rf_adj, lf_adj=lf_adj, saturated=hit, landing_detect=ls.detect, landing_status=ls.status,
                       dsp_active=dsp_active, zmp_est=zmp_est, zmp_ok=zmp_ok, fall=fall, comm_break=comm, stopped=stop,
                       first_step=ls.n_landings == 0, last_step=last_step(ref))
    return new, with_poses(ref, poses), diag
