"""Sensor preprocessing shared by the controllers: F/T calibration, frames, IMU angles.

Robot conventions in (:class:`jaxwalk.types.Measurements`), controller conventions out:
wrenches the ankle exerts on each foot in S_robot axes (loaded foot ``Fz < 0``, thesis Sec. 4.1.3)
and the body roll/pitch (ZYX) and roll/pitch rates of the pelvis.
"""

from __future__ import annotations

import numpy as np

from jaxwalk.rotation import mat_to_quat, matrix_components, quat_to_mat_row2_c, row2_to_roll_pitch_c, rpy_to_matrix
from jaxwalk.xp import component, components, fast_namespace

RX_PI = np.diag([1.0, -1.0, -1.0])  # foot frame -> F/T frame (*_foot_ft_link, rpy (pi, 0, 0))
_RX_PI_DIAG = np.diag(RX_PI).copy()
RZ_PI = np.diag([-1.0, -1.0, 1.0])  # pelvis -> imu_link (rpy (0, 0, pi))


def ft_scale_factor(cal, mass, gravity):
    r"""F/T calibration scale, eq. (6.5):

    .. math::

        \alpha_{scale} = \frac{m_{total}\, g}{\tilde F^{ground}_{z,l} + \tilde F^{ground}_{z,r}
            - \tilde F^{air}_{z,l} - \tilde F^{air}_{z,r}}

    ``mass`` :math:`m_{total}` [kg], ``gravity`` :math:`g` [m/s^2], the raw calibration readings
    (``cal.gnd_*``: both feet on the ground, ``cal.air_*``: in the air) [N]; dimensionless.

    Positive for THORMANG3's sensors, which read a loaded foot as Fz > 0 in the z-down sensor
    frame (ground default +210 N); a sensor mounted upside down would give a negative factor and
    the same scaled wrench. 0 if the denominator is 0.
    """
    xp = fast_namespace(cal, mass)
    den = component(cal.gnd_l, 2) + component(cal.gnd_r, 2) - component(cal.air_l, 2) - component(cal.air_r, 2)
    ok = xp.abs(den) > 1e-9
    return xp.where(ok, mass * gravity / xp.where(ok, den, 1.0), 0.0)


def ft_scaled(raw, air, scale, force_clip, torque_clip):
    r"""Scaled wrench, eq. (6.3), then the walking module's clip per component:

    .. math::

        W^{scaled}_i = \operatorname{clip}\!\left(\alpha_{scale}\, (W^{raw}_i - \tilde W^{air}_i),\
            \pm[F_{clip}, F_{clip}, F_{clip}, \tau_{clip}, \tau_{clip}, \tau_{clip}]\right)

    ``raw``, ``air`` (6,) [N, N m] in the sensor frame, ``scale`` :math:`\alpha_{scale}`
    (:func:`ft_scale_factor`), ``force_clip`` [N], ``torque_clip`` [N m]."""
    xp = fast_namespace(raw, air, scale)
    return xp.stack(ft_scaled_c(components(raw, 6), components(air, 6), scale, force_clip, torque_clip), axis=-1)


def ft_scaled_c(raw, air, scale, force_clip, torque_clip):
    """:func:`ft_scaled` on the 6 components of one wrench (tuples of scalars in, a tuple out)."""
    xp = fast_namespace(raw, air, scale)
    fc, tc = force_clip, torque_clip
    return tuple([xp.clip(scale * (r - a), -lim, lim) for r, a, lim in zip(raw, air, (fc, fc, fc, tc, tc, tc))])


def ft_to_robot(scaled, foot_rpy, r_ft_on, r_ft, r_foot=None):
    r"""Sensor-frame scaled wrench -> S_i* (origin at the sole, S_robot axes), eq. (4.20)-(4.21):

    .. math::

        \mathbf F_i = R_i\, R_x(\pi)\, \mathbf F^{scaled}_i, \qquad
        \boldsymbol\tau_i = R_i\, R_x(\pi)\, \boldsymbol\tau^{scaled}_i
            + s\, (R_i\, \mathbf r_{ft}) \times \mathbf F_i, \qquad
        \mathbf r_{ft} = (0, 0, r_{ft})

    :math:`R_i` = ``rpy_to_matrix(foot_rpy)`` (the desired foot orientation in S_robot, as ROBOTIS),
    :math:`R_x(\pi)` the sensor mounting (``*_foot_ft_link`` is z down), ``r_ft`` [m] the sensor centre
    above the sole, :math:`s` = ``r_ft_on``. Forces [N], torques [N m]. With :math:`s = 1` this is
    eq. (4.20), :math:`R (\boldsymbol\tau + \mathbf r_{ft} \times \mathbf F) = R \boldsymbol\tau
    + (R \mathbf r_{ft}) \times (R \mathbf F)`; ROBOTIS and the thesis omit the lever (:math:`s = 0`).
    ``r_foot``: :math:`R_i` if the caller has it already. Returns (6,) ``[F, tau]``.
    """
    xp = fast_namespace(scaled, foot_rpy, r_ft_on)
    r_foot = rpy_to_matrix(foot_rpy) if r_foot is None else r_foot
    return xp.stack(ft_to_robot_c(components(scaled, 6), r_foot, r_ft_on, r_ft))


def ft_to_robot_c(scaled, r_foot, r_ft_on, r_ft):
    """:func:`ft_to_robot` on components: the 6 scaled sensor-frame components in, ``(F, tau)`` 6 out.
    ``r_foot``: a (3, 3) matrix or its 9 entries (:func:`jaxwalk.rotation.matrix_components`)."""
    s0, s1, s2, s3, s4, s5 = scaled
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = matrix_components(r_foot)
    # R_foot RX_PI v = R_foot (diag(RX_PI) v): the exact sign flips on the components, then R times them
    f1, f2, t1, t2 = -s1, -s2, -s4, -s5
    fx, fy, fz = m00 * s0 + m01 * f1 + m02 * f2, m10 * s0 + m11 * f1 + m12 * f2, m20 * s0 + m21 * f1 + m22 * f2
    tx, ty, tz = m00 * s3 + m01 * t1 + m02 * t2, m10 * s3 + m11 * t1 + m12 * t2, m20 * s3 + m21 * t1 + m22 * t2
    ex, ey, ez = m02, m12, m22  # R_foot e_z
    k = r_ft_on * r_ft  # lever = r_ft R_foot e_z; + r_ft_on * (lever x F) on the torque
    return (fx, fy, fz, tx + k * (ey * fz - ez * fy), ty + k * (ez * fx - ex * fz), tz + k * (ex * fy - ey * fx))


def imu_roll_pitch(quat):
    r"""Body (pelvis) roll and pitch [rad] from the ``imu_link`` quaternion (IMU axes -> world, z up).

    .. math::

        M = R_{world \leftarrow pelvis} = R(q)\, R_z(\pi), \qquad
        \phi = \operatorname{atan2}(m_{21}, m_{22}), \qquad
        \theta = \operatorname{atan2}\!\left(-m_{20}, \sqrt{m_{21}^2 + m_{22}^2}\right)

    as ROBOTIS (§5.2; :func:`jaxwalk.rotation.quat_to_mat_row2_c`, :func:`jaxwalk.rotation.row2_to_roll_pitch_c`).
    ROBOTIS pre-multiplies by Rx(pi) because the MicroStrain driver reports a z-down reference; our
    quaternion is z-up, so that factor is not applied here.
    """
    return imu_roll_pitch_c((quat[0], quat[1], quat[2], quat[3]))


def imu_roll_pitch_c(quat):
    """:func:`imu_roll_pitch` on the 4 components ``(w, x, y, z)`` of the quaternion."""
    r20, r21, r22 = quat_to_mat_row2_c(quat)
    # third row of quat_to_mat(q) @ RZ_PI = diag(-1, -1, 1): [-R20, -R21, R22]
    return row2_to_roll_pitch_c(-r20, -r21, r22)


def gyro_roll_pitch(gyro):
    """Roll and pitch rates of the pelvis: the negated IMU x and y rates (imu_link x back, y right; §5.2)."""
    return -gyro[0], -gyro[1]


def body_roll_pitch_quat(roll, pitch, yaw=0.0):
    """Inverse helper for tests and simulations: the ``imu_link`` quaternion (wxyz) of a pelvis
    orientation ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    xp = fast_namespace(roll, pitch, yaw)
    m = rpy_to_matrix(xp.stack([xp.asarray(roll) + 0.0, xp.asarray(pitch) + 0.0, xp.asarray(yaw) + 0.0]))
    m = m @ xp.asarray(RZ_PI, dtype=m.dtype)
    # a near-upright pelvis seen from imu_link is a rotation by ~pi about z: Shepperd's z branch
    return mat_to_quat(m)
