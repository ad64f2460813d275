"""The ``robotis`` controller: ``BalanceControlUsingPDController`` as on the robot (ROBOTIS_STACK §5).

Per tick (thesis Sec. 4.1, eq. 4.1-4.11):

* phase 0-8 from the reference timing; desired forces ``F_x,y = -m a`` (50/50 in DSP), ``F_z``
  -m g/2, -m g / 0 in SSP, cycloid blend in the DSP phases 1, 4, 5, 8 (§5.4-5.5);
* desired IMU roll/pitch = body roll/pitch + the ``balance_offset.yaml`` feedforward in SSP (§1.3);
* first-order low-pass filters (eq. 4.1-4.3, f_c <= 0: none);
* gyro loops ``d_roll_g = -0.1 PD(0 - w_roll)``, angle loops ``d_roll_a = -1.0 PD(roll_des - roll)``
  (eq. 4.4-4.5), D per 8 ms sample;
* ``R_adj = Ry(d_pitch) Rx(d_roll)`` (gyro + angle) tilts the support polygon: each foot's z offset
  is the z of ``R_adj [x_mid->i, y_mid->i, 0]`` (eq. 4.6-4.9);
* F/T loops ``dx, dy, dz = 0.001 PD(F_des - F)`` (mm/N gains), ``d_roll, d_pitch = PD(0 - T)``;
  the pitch-torque PD uses the roll-torque gains (bug, §5.6) unless the switch is 0;
* foot_adj = [dx_F, dy_F, dz_rot + dz_F, d_roll_imu + d_roll_T, d_pitch_imu + d_pitch_T, 0],
  cob_adj = [cob_x_offset, cob_y_offset, 0, 0, 0, 0]; clamps +-0.05 m / +-15 deg (§5.3);
* modified poses: ``p + adj``, ``R = R(adj) R_des``.
"""

from __future__ import annotations

from jaxwalk.balance.core import (
    BalanceState,
    apply_adjustment,
    diagnostics,
    filter_signals_c,
    foot_rotations,
    ft_gains_c,
    imu_gains_c,
    last_step,
    saturate_stacked,
    sense_c,
    with_poses,
)
from jaxwalk.balance.filters import pd, via_point_profile
from jaxwalk.balance.phases import fz_traj_update, robotis_desired_forces, robotis_phase
from jaxwalk.balance.safety import safety_update
from jaxwalk.params import DEG
from jaxwalk.rotation import rpy_to_matrix
from jaxwalk.xp import components, entry, fast_namespace, stack_rows


def balance_offset_feedforward(phase, ref, bo):
    """Desired roll/pitch feedforward [rad] of ``balance_offset.yaml`` (§1.3): gain x 1 deg x the
    ``MinimumJerkViaPoint`` profile over the SSP window; r_leg gains in phases 2-3, l_leg in 6-7."""
    xp = fast_namespace(phase, ref, bo)
    span = ref.ssp_end - ref.ssp_start
    s = xp.where(span > 0.0, (ref.t - ref.ssp_start) / xp.where(span > 0.0, span, 1.0), 0.0)
    prof = via_point_profile(s) * DEG
    l_bal = (phase == 2) | (phase == 3)
    r_bal = (phase == 6) | (phase == 7)
    roll = xp.where(l_bal, bo.r_leg_to_body_roll_gain, xp.where(r_bal, bo.l_leg_to_body_roll_gain, 0.0))
    pitch = xp.where(l_bal, bo.r_leg_to_body_pitch_gain, xp.where(r_bal, bo.l_leg_to_body_pitch_gain, 0.0))
    return roll * prof, pitch * prof


def imu_corrections(state, imu_f, des_roll, des_pitch, params):
    r"""IMU control, gyro and angle loops (eq. 4.4-4.5, ROBOTIS §5): returns ``(d_roll, d_pitch, errors (4,))``.

    For roll (pitch :math:`\theta` the same, with its own gains):

    .. math::

        \Delta\phi_{imu} = -0.1\, \mathrm{PD}_{gyro}\!\left(0 - \omega_\phi^{meas}\right)
                         - 1.0\, \mathrm{PD}_{angle}\!\left(\phi^{des} - \phi^{meas}\right),
        \qquad \mathrm{PD}(e) = k_p\, e_k + k_d\, (e_k - e_{k-1})

    :math:`\omega_\phi^{meas}` [rad/s] and :math:`\phi^{meas}` [rad] are the filtered pelvis roll rate
    and roll (``imu_f``: [gyro roll, gyro pitch, roll, pitch], (4,) or 4 components);
    :math:`\phi^{des}` = ``des_roll`` [rad]; gains ``balance.foot_roll_gyro_p/d_gain``
    [rad/(rad/s)] and ``balance.foot_roll_angle_p/d_gain`` [rad/rad], the D terms per 8 ms sample
    (no :math:`1/T_s`). :math:`\Delta\phi_{imu}` [rad] rotates each foot about its own frame. Signs as
    implemented, which are ROBOTIS' and eq. (4.4)'s :math:`-(k_p e_\phi + k_d \dot e_\phi)` with
    :math:`\dot e_\phi = -\omega_\phi`: both terms negative, so a body rolled by :math:`+\phi` (or rolling
    that way) rolls the feet by :math:`+\phi` too (the thesis: "in the same direction"). Eq. (4.5) as printed has :math:`+k_{p2}(v^{des} - v^{meas})`
    on the rate term, the opposite sign of eq. (4.4) and the code.
    """
    xp = fast_namespace(imu_f, des_roll, params)
    f0, f1, f2, f3 = components(imu_f, 4)
    e = (0.0 - f0, 0.0 - f1, des_roll - f2, des_pitch - f3)
    p, d = imu_gains_c(params)
    out = [pd(ei, ep, pi, di) for ei, ep, pi, di in zip(e, components(state.imu_e, 4), p, d)]
    d_roll = -0.1 * out[0] - 1.0 * out[2]
    d_pitch = -0.1 * out[1] - 1.0 * out[3]
    return d_roll, d_pitch, xp.stack(e)


def step(state: BalanceState, ref, meas, params):
    r"""One tick of the ROBOTIS controller. Returns ``(state, corrected ref, Diagnostics)``.

    Written out here (forces in S_robot axes, z up: a loaded foot has :math:`F_z < 0`):

    **IMU z correction**, eq. (4.6)-(4.9), with :math:`\Delta\phi_{imu}, \Delta\theta_{imu}` [rad] of
    :func:`imu_corrections` and the desired foot positions [m]:

    .. math::

        \Delta z_{imu,rf} = [0\ 0\ 1]\, R_y(\Delta\theta_{imu})\, R_x(\Delta\phi_{imu})
            \begin{pmatrix} x_{mid \to rf} \\ y_{mid \to rf} \\ 0 \end{pmatrix}, \qquad
        \begin{pmatrix} x_{mid \to rf} \\ y_{mid \to rf} \end{pmatrix}
            = \tfrac12 \begin{pmatrix} x^{des}_{robot \to rf} - x^{des}_{robot \to lf} \\
                                      y^{des}_{robot \to rf} - y^{des}_{robot \to lf} \end{pmatrix},

        \Delta z_{imu,lf} = -\Delta z_{imu,rf}

    (computed per foot from its offset to the midpoint, which is the same).

    **F/T PDs**, Sec. 4.1.3, per foot :math:`i` and ROBOTIS' per-sample PD
    (:func:`jaxwalk.balance.filters.pd`):

    .. math::

        \Delta x_{ft,i} = 0.001\, \mathrm{PD}(F^{des}_{x,i} - F^{meas}_{x,i}), \quad
        \Delta y_{ft,i} = 0.001\, \mathrm{PD}(F^{des}_{y,i} - F^{meas}_{y,i}), \quad
        \Delta z_{ft,i} = 0.001\, \mathrm{PD}(F^{des}_{z,i} - F^{meas}_{z,i}) \;[\mathrm{m}],

        \Delta\phi_{ft,i} = \mathrm{PD}(0 - \tau^{meas}_{x,i}), \quad
        \Delta\theta_{ft,i} = \mathrm{PD}(0 - \tau^{meas}_{y,i}) \;[\mathrm{rad}]

    force gains in mm/N (hence the 0.001), torque gains in rad/(N m); :math:`F^{des}` of eq. (4.10)
    (:func:`jaxwalk.balance.phases.robotis_desired_forces`).

    **Sum**, eq. (4.11): :math:`\Delta\phi_i = \Delta\phi_{imu} + \Delta\phi_{ft,i}`,
    :math:`\Delta\theta_i = \Delta\theta_{imu} + \Delta\theta_{ft,i}`, :math:`\Delta x_i = \Delta x_{ft,i}`,
    :math:`\Delta y_i = \Delta y_{ft,i}`, :math:`\Delta z_i = \Delta z_{imu,i} + \Delta z_{ft,i}`;
    the CoB gets ``balance.cob_x/y_offset_m``.
    """
    xp = fast_namespace(state, ref, meas, params)
    c = params.common
    m_g = c.mass * c.gravity
    phase = robotis_phase(ref)
    traj = fz_traj_update(state.fz_traj, phase, ref, c.dt, m_g)
    f_des = robotis_desired_forces(phase, traj, ref, c.mass, c.gravity)

    rot_feet = foot_rotations(ref)
    imu, ft = sense_c(meas, ref, params, 0.0, rot_feet)
    imu_c, ft_c = filter_signals_c(state, imu, ft, params)  # components (scalars in NumPy)
    imu_f, ft_f = xp.stack(imu_c), stack_rows(ft_c)

    ff_roll, ff_pitch = balance_offset_feedforward(phase, ref, params.balance_offset)
    d_roll, d_pitch, e_imu = imu_corrections(state, imu_c, ref.cob_rpy[0] + ff_roll, ref.cob_rpy[1] + ff_pitch, params)

    # eq. (4.6)-(4.9): z of the feet's xy offsets from their midpoint, rotated by R_adj
    r_adj = rpy_to_matrix(xp.stack([d_roll, d_pitch, 0.0 * d_roll]))
    mid = 0.5 * (ref.rf_pos + ref.lf_pos)
    keep_xy = xp.asarray([1.0, 1.0, 0.0], dtype=ref.rf_pos.dtype)
    z_rot_r = (r_adj @ ((ref.rf_pos - mid) * keep_xy))[2]
    z_rot_l = (r_adj @ ((ref.lf_pos - mid) * keep_xy))[2]

    # F/T PDs per element on components: target [Fx, Fy, Fz, Tx=0, Ty=0]
    p_ft, d_ft = ft_gains_c(params)
    e_ft, out = [], []
    for i in (0, 1):
        fx, fy, fz = entry(f_des, i, 0), entry(f_des, i, 1), entry(f_des, i, 2)
        e = tuple([tg - f for tg, f in zip((fx, fy, fz, 0.0, 0.0), ft_c[i])])
        e_ft.append(e)
        out.append([pd(ei, ep, pj, dj) for ei, ep, pj, dj in zip(e, components(state.ft_e[i], 5), p_ft, d_ft)])
    e_ft = stack_rows(e_ft)
    zero = 0.0 * d_roll
    bp = params.balance
    adj = stack_rows([(bp.cob_x_offset_m + zero, bp.cob_y_offset_m + zero, zero, zero, zero, zero),
                      (0.001 * out[0][0], 0.001 * out[0][1], z_rot_r + 0.001 * out[0][2], d_roll + out[0][3],
                       d_pitch + out[0][4], zero),
                      (0.001 * out[1][0], 0.001 * out[1][1], z_rot_l + 0.001 * out[1][2], d_roll + out[1][3],
                       d_pitch + out[1][4], zero)])
    cob_adj, rf_adj, lf_adj, hit = saturate_stacked(adj, params.saturation)

    rf_pos, rf_rpy = apply_adjustment(ref.rf_pos, ref.rf_rpy, rf_adj, rot_feet[0])
    lf_pos, lf_rpy = apply_adjustment(ref.lf_pos, ref.lf_rpy, lf_adj, rot_feet[1])
    poses = xp.stack([ref.cob_pos + cob_adj[0:3], ref.cob_rpy, rf_pos, rf_rpy, lf_pos, lf_rpy])

    sf, fall, comm, stop = safety_update(state.safety, meas, imu_c[2] - ref.cob_rpy[0], imu_c[3] - ref.cob_rpy[1],
                                         params.safety, c.dt)  # tilt against the commanded CoB (see thesis.py)
    poses = xp.where(stop, state.last_poses, poses)

    new = state._replace(imu_f=imu_f, ft_f=ft_f, imu_e=e_imu, ft_e=e_ft, fz_traj=traj, safety=sf,
                         last_poses=poses)
    diag = diagnostics(xp, state, phase=phase, robotis_phase=phase, f_des=f_des, ft=ft_f, imu=imu_f, cob_adj=cob_adj,
                       rf_adj=rf_adj, lf_adj=lf_adj, saturated=hit, fall=fall, comm_break=comm, stopped=stop,
                       last_step=last_step(ref))
    return new, with_poses(ref, poses), diag


__all__ = ["step", "balance_offset_feedforward", "imu_corrections"]
