"""Safety features (thesis Sec. 4.3): fall detection and communication-breakdown detection.

A detected fault latches a safety stop: no new command is sent (the last command is held).
The ROBOTIS stack has none of these (Sec. 4.3); its preset disables them.
"""

from __future__ import annotations

from typing import NamedTuple

from jaxwalk.types import Bool, Float, Int32
from jaxwalk.xp import components, fast_namespace, stack_as


class SafetyState(NamedTuple):
    imu_prev: Float[7]  # last raw IMU reading (quaternion + gyro)
    ft_prev: Float[12]  # last raw F/T readings [right, left]
    frozen_ticks: Int32[3]  # consecutive unchanged ticks of IMU, right F/T, left F/T
    stopped: Bool[()]  # latched safety stop


def safety_init(xp, dtype, meas=None):
    imu = xp.zeros(7, dtype=dtype) if meas is None else xp.concatenate([xp.asarray(meas.imu_quat, dtype=dtype), xp.asarray(meas.imu_gyro, dtype=dtype)])
    ft = xp.zeros(12, dtype=dtype) if meas is None else xp.concatenate([xp.asarray(meas.ft_r, dtype=dtype), xp.asarray(meas.ft_l, dtype=dtype)])
    return SafetyState(imu, ft, xp.zeros(3, dtype=xp.int32), xp.zeros((), dtype=bool))


def fall_detected(roll, pitch, fall_angle):
    """``|roll| > 0.23 rad or |pitch| > 0.23 rad`` (Sec. 4.3.2). The controllers pass the body tilt
    against the commanded CoB roll / pitch, which is 0 in every gait of the thesis (the Sec. 4.3.2
    absolute tilt there); a planned lean (the GPG's stair options) is then no fall."""
    xp = fast_namespace(roll, pitch, fall_angle)
    return (xp.abs(roll) > fall_angle) | (xp.abs(pitch) > fall_angle)


def safety_update(s: SafetyState, meas, roll, pitch, sp, dt):
    """One tick of the detectors. ``sp``: :class:`jaxwalk.params.Safety`.

    Communication breakdown (Sec. 4.3.3): the IMU or one F/T sensor reads exactly the same value
    for ``freeze_time`` (``<= 0`` disables). Returns ``(state, fall, comm_break, stopped)``.
    """
    xp = fast_namespace(meas, roll, s)
    imu = xp.concatenate([meas.imu_quat, meas.imu_gyro])
    ft = xp.concatenate([meas.ft_r, meas.ft_l])
    eq_ft = ft == s.ft_prev
    same = (xp.all(imu == s.imu_prev), xp.all(eq_ft[0:6]), xp.all(eq_ft[6:12]))
    prev = components(s.frozen_ticks, 3)  # per sensor on scalars (cheap in NumPy)
    ticks_i = [xp.where(same[i], prev[i] + 1, 0) for i in range(3)]
    ticks = stack_as(ticks_i, xp.int32, axis=0)
    lim = sp.freeze_time - 1e-9
    comm = (sp.freeze_time > 0.0) & ((ticks_i[0] * dt >= lim) | (ticks_i[1] * dt >= lim) | (ticks_i[2] * dt >= lim))
    fall = fall_detected(roll, pitch, sp.fall_angle)
    stop = s.stopped | (fall & (sp.fall_enable > 0.5)) | (comm & (sp.comm_enable > 0.5))
    return SafetyState(imu, ft, ticks, stop), fall, comm, stop
