"""Dynamixel PRO H54 servo model: the robot's cascaded position P -> velocity PI -> torque limit.

THORMANG3's leg servos (H54-200-S500-R / -B500-R, H54-100-S500-R) run in position mode with
the gains the ROBOTIS manager writes from ``thormang3_manager/config/dxl_init.yaml``
(``position_p_gain`` 32; ``velocity_p_gain`` / ``velocity_i_gain`` hip_y 360/904, hip_r hip_p an_p
an_r 616/1546, kn_p 770/1932; ``goal_torque`` = ``torque_limit`` 1240 (620 on hip_y), ``goal_velocity``
0 = the Velocity Limit 17000; ROBOTIS_STACK §1.4, ``docs/servo_h54.md``). Per physics substep:

.. math::

    q_m &= \\mathrm{play}_{b}(q_m^-, q) + o \\quad\\text{(backlash play, offset error)},\\qquad
    \\hat q = \\Delta\\,\\mathrm{round}(q_m / \\Delta)  \\quad\\text{(encoder)}\\\\
    \\omega^* &= \\mathrm{clip}\\big(K_{pp}\\,(q_{goal} - \\hat q),\\ \\pm\\omega_{lim}\\big)
        \\quad [\\mathrm{rad/s}]\\\\
    I &\\leftarrow \\mathrm{clip}\\big(I + K_{vi}\\,(\\omega^* - \\dot q)\\,\\Delta t,\\ \\pm\\tau_{lim}\\big),\\qquad
    \\tau = \\mathrm{clip}\\big(K_{vp}\\,(\\omega^* - \\dot q) + I,\\ \\pm\\tau_{lim}\\big)
        \\quad [\\mathrm{N\\,m}]

``q_goal`` is the goal the ROBOTIS framework wrote at the start of this 8 ms cycle: the one the
walking module computed in the previous cycle (``robotis_controller::process()`` sync-writes the
buffered goals before the modules run; one cycle of command latency, :data:`COMMAND_DELAY_TICKS`).

Overload protection (Shutdown bit 5, "persistent load exceeds maximum output"; the e-manual gives no
numbers): a thermal state ``h`` follows ``(tau / tau_cont)^2`` with time constant ``T_h``, and the
servo turns its torque off when ``h > h_trip`` (latched until a reboot; the dynamic brake then damps
the joint). Thesis 6.4.2 (test 4): the support knee shut down once the robot stood on one foot for
a while, while walking (0.8 s SSPs, alternating feet) never tripped it.

Sources and assumptions (every scale below that no source gives is an **assumption**). The
randomisation draws only the world's servo errors on them (``jaxwalk.randomize.ModelSpec``:
``kp_scale`` U(0.8, 1.2) on the position loop, ``kv_scale`` U(0.8, 1.2) on the velocity PI,
``torque_scale`` U(0.8, 1.1) on the limit; :func:`jaxwalk.sim.dynamixel_model`). The wider
uncertainty of the loop scales (the variant ``dynamixel_soft`` halves them) and the overload and
brake constants are not randomised yet:

* units: position 501923 pulse/rev (1 pulse = 1.2518e-5 rad), velocity 0.00199234 rev/min per LSB at
  the output, current 33000/2048 = 16.11328 mA per LSB (e-manual H54-200-S500-R / H54-100-S500-R
  control tables, ``emanual: docs/en/dxl/pro/h54-200-s500-r.md``, ``_includes/en/dxl/control_table_604_goaltorque_pro.md``,
  ``control_table_600_goalvelocity_pro.md``, ``_data/dxl_pro_info.yml``);
* gains: the e-manual states the cascade ("The Position Controller is cascaded with the Velocity
  Controller", "The I Gain includes sampling time") but gives no register-to-SI formula for the PRO
  series. **assumption**: SI gain = register x a scale per loop (:data:`SCALE_POS`, :data:`SCALE_VEL_P`,
  :data:`SCALE_VEL_I`), chosen so that the knee's proportional stiffness ``K_pp K_vp`` equals ROBOTIS's own
  Gazebo knee ``p`` (10000 N m/rad) with a 32 1/s position loop; the registers keep their ratios;
* torque limit: 1240 LSB = 19.98 A (620 = 9.99 A on hip_y) times the torque constant; **assumption**
  K_t = continuous torque / continuous current of the datasheet (44.7 N m / 9.3 A, 25.3 N m / 5.5 A);
* backlash: 3.5 arcmin = 0.06 deg (e-manual ``_data/dxl_pro_info.yml``; the issue's "< 0.1 deg");
* speed-torque line (24 V supply, back EMF): the datasheets' no-load speed ``w0`` and continuous speed
  at the continuous torque (H54-200-S500-R 33.1 / 29.0 rev/min at 44.7 N m, H54-100-S500-R 33.3 / 29.2
  rev/min at 25.3 N m; emanual.robotis.com/docs/en/dxl/pro/h54-200-s500-r, h54-100-s500-r) give the
  motoring torque a servo can still produce at speed, ``|tau| <= k_s (w0 - |qd|)`` with
  ``k_s = tau_cont / (w0 - w_cont)`` (104 and 59 N m s/rad). Braking (tau against qd) is limited only by
  the current limit. Thesis 7.3: 0.25 m steps at 1 s need the swing knee at 3.47 rad/s = the no-load
  speed, "the joint velocities are too high";
* overload: **assumption** ``T_h`` 5 s, ``h_trip`` 1.6 (walking's alternating SSPs average ~1.3, single
  support of the 48.5 kg robot ~2.1 on the knee).

Written once for JAX and NumPy (:mod:`jaxwalk.xp`): the simulator runs it per MJX substep, and the
MuJoCo C reference in the tests runs the same function on NumPy arrays.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from jaxwalk.xp import fast_namespace

N = 12  # leg joints, ROBOTIS order r hip_y, hip_r, hip_p, kn_p, an_p, an_r, then l
PULSE = 2.0 * math.pi / 501923.0  # rad per encoder pulse (501923 pulse/rev, e-manual)
VEL_LSB = 0.00199234 * 2.0 * math.pi / 60.0  # rad/s per velocity LSB at the output (e-manual)
CURRENT_LSB = 33.0 / 2.048 / 1000.0  # A per current LSB (33000/2048 mA, e-manual)
BACKLASH = 3.5 / 60.0 * math.pi / 180.0  # rad, 3.5 arcmin (e-manual dxl_pro_info.yml)
COMMAND_DELAY_TICKS = 1  # control cycles between a goal's computation and its sync-write

# dxl_init.yaml registers per joint type (ROBOTIS_STACK §1.4)
_JOINTS = ("hip_y", "hip_r", "hip_p", "kn_p", "an_p", "an_r")
REG_POS_P = {j: 32 for j in _JOINTS}
REG_VEL_P = dict(hip_y=360, hip_r=616, hip_p=616, kn_p=770, an_p=616, an_r=616)
REG_VEL_I = dict(hip_y=904, hip_r=1546, hip_p=1546, kn_p=1932, an_p=1546, an_r=1546)
REG_TORQUE_LIMIT = dict(hip_y=620, hip_r=1240, hip_p=1240, kn_p=1240, an_p=1240, an_r=1240)
# datasheet continuous torque / current: H54-100 on hip_y, H54-200 elsewhere (e-manual dxl_pro_info.yml)
CONT_TORQUE = dict(hip_y=25.3, hip_r=44.7, hip_p=44.7, kn_p=44.7, an_p=44.7, an_r=44.7)
CONT_CURRENT = dict(hip_y=5.5, hip_r=9.3, hip_p=9.3, kn_p=9.3, an_p=9.3, an_r=9.3)
# datasheet no-load speed and continuous speed [rev/min] (the speed-torque line, module docstring)
RPM = 2.0 * math.pi / 60.0
NO_LOAD_SPEED = dict(hip_y=33.3, hip_r=33.1, hip_p=33.1, kn_p=33.1, an_p=33.1, an_r=33.1)
CONT_SPEED = dict(hip_y=29.2, hip_r=29.0, hip_p=29.0, kn_p=29.0, an_p=29.0, an_r=29.0)

# assumption: scales of the gain registers (no PRO formula in the e-manual; see the module docstring)
SCALE_POS = 1.0  # (1/s) per LSB: K_pp = 32 1/s
SCALE_VEL_P = 10000.0 / (32.0 * 770.0)  # (N m s/rad) per LSB: knee K_pp K_vp = 10000 N m/rad (Gazebo p)
SCALE_VEL_I = 4.0 * SCALE_VEL_P  # (N m/rad) per LSB: K_vi / K_vp = 4 1/s x (I / P registers), ~0.1 s
BRAKE_DAMPING = 20.0  # N m s/rad, assumption: the dynamic brake of a servo that shut down
THERMAL_TIME = 5.0  # s, assumption: time constant of the overload state
TRIP_LEVEL = 1.6  # assumption: overload state that trips (tau/tau_cont)^2
# model variants: factors on the (position P, velocity P, velocity I) scales above, the range of the scale
# assumption the reality checks explore (README): knee K_pp K_vp = 10000 (dynamixel), 4900 (dynamixel_mid)
# and 2500 N m/rad (dynamixel_soft)
VARIANTS = {"dynamixel": (1.0, 1.0, 1.0), "dynamixel_mid": (0.7, 0.7, 0.7), "dynamixel_soft": (0.5, 0.5, 0.5)}
SERVO_MODELS = ("spring", *VARIANTS)  # what SimConfig.servo, jobs and the CLI accept
# the default leg servo of every rollout, job and CLI command (README "reality checks": the variant that
# passes the most checks). Gradients stay on "spring" (the encoder's rounding has no derivative).
DEFAULT_SERVO = "dynamixel_mid"


def _per_joint(d) -> np.ndarray:
    return np.array([float(d[j]) for j in _JOINTS] * 2)


class ServoParams(NamedTuple):
    """Per-joint servo constants (12,), SI (a pytree: batched per rollout by the randomisation)."""

    kpp: Any  # 1/s, position loop
    kvp: Any  # N m s/rad, velocity loop P
    kvi: Any  # N m/rad, velocity loop I
    v_lim: Any  # rad/s, velocity limit (register 17000)
    tau_lim: Any  # N m, torque limit (goal_torque x K_t)
    tau_cont: Any  # N m, continuous rating (overload reference)
    backlash: Any  # rad, total play
    resolution: Any  # rad, encoder step
    thermal_time: Any  # s
    trip_level: Any  # 1
    w0: Any  # rad/s, no-load speed (speed-torque line)
    k_s: Any  # N m s/rad, slope of the speed-torque line: motoring |tau| <= k_s (w0 - |qd|)


def default_servo(torque_scale=None, variant: str = "dynamixel") -> ServoParams:
    """The H54 constants of :data:`REG_*` with the module's SI scales (NumPy, float64); ``variant``
    picks the gain-scale factors of :data:`VARIANTS`."""
    if variant not in VARIANTS:
        raise ValueError(f"servo variant {variant!r}: expected one of {tuple(VARIANTS)}")
    fp, fv, fi = VARIANTS[variant]
    kt = _per_joint(CONT_TORQUE) / _per_joint(CONT_CURRENT)
    tau_lim = _per_joint(REG_TORQUE_LIMIT) * CURRENT_LSB * kt
    if torque_scale is not None:
        tau_lim = tau_lim * np.asarray(torque_scale)
    return ServoParams(
        kpp=_per_joint(REG_POS_P) * SCALE_POS * fp, kvp=_per_joint(REG_VEL_P) * SCALE_VEL_P * fv,
        kvi=_per_joint(REG_VEL_I) * SCALE_VEL_I * fi, v_lim=np.full(N, 17000 * VEL_LSB), tau_lim=tau_lim,
        tau_cont=_per_joint(CONT_TORQUE), backlash=np.full(N, BACKLASH), resolution=np.full(N, PULSE),
        thermal_time=np.full(N, THERMAL_TIME), trip_level=np.full(N, TRIP_LEVEL),
        w0=_per_joint(NO_LOAD_SPEED) * RPM,
        k_s=_per_joint(CONT_TORQUE) / ((_per_joint(NO_LOAD_SPEED) - _per_joint(CONT_SPEED)) * RPM))


class ServoState(NamedTuple):
    q_m: Any  # (12,) rad, motor-side position (through the play)
    integ: Any  # (12,) N m, velocity-loop integrator
    heat: Any  # (12,) overload state
    tripped: Any  # (12,) bool, torque off (latched)


def servo_init(q, xp=np) -> ServoState:
    q = xp.asarray(q)
    z = 0.0 * q
    return ServoState(q_m=q, integ=z, heat=z, tripped=z > 1.0)


def play(q_m_prev, q, backlash):
    """Backlash play operator: the motor side stays within ``backlash / 2`` of the joint, moving only
    when the joint pushes it (hysteresis of width ``backlash``)."""
    xp = fast_namespace(q_m_prev, q)
    h = 0.5 * backlash
    return xp.clip(q_m_prev, q - h, q + h)


def servo_step(state: ServoState, q_goal, q, qd, p: ServoParams, dt: float, offset=0.0, quantize: bool = True):
    """One substep of the cascade (module docstring). ``q``, ``qd``: joint position and velocity;
    ``offset``: the joint's calibration error (the servo drives ``q + offset`` to the goal).
    ``quantize=False`` drops the encoder's rounding (``q_hat = q_m + offset``): the continuous servo of
    the calibration fit (:mod:`jaxwalk.calibrate`), whose derivatives the rounding would zero.
    Returns ``(state, tau)``; a tripped servo gives only the brake torque ``-BRAKE_DAMPING qd``."""
    xp = fast_namespace(state, q, qd)
    q_m = play(state.q_m, q, p.backlash)
    q_hat = p.resolution * xp.round((q_m + offset) / p.resolution) if quantize else q_m + offset
    w_cmd = xp.clip(p.kpp * (q_goal - q_hat), -p.v_lim, p.v_lim)
    e = w_cmd - qd
    integ = xp.clip(state.integ + p.kvi * e * dt, -p.tau_lim, p.tau_lim)
    tau = xp.clip(p.kvp * e + integ, -p.tau_lim, p.tau_lim)
    # back EMF: motoring torque falls linearly to 0 at the no-load speed; braking keeps the current limit
    t_emf = xp.clip(p.k_s * (p.w0 - xp.abs(qd)), 0.0, p.tau_lim)
    tau = xp.where(tau * qd > 0.0, xp.clip(tau, -t_emf, t_emf), tau)
    a = dt / p.thermal_time
    heat = state.heat + a * ((tau / p.tau_cont) ** 2 - state.heat)
    tripped = state.tripped | (heat > p.trip_level)
    tau = xp.where(tripped, -BRAKE_DAMPING * qd, tau)
    integ = xp.where(tripped, 0.0, integ)
    return ServoState(q_m=q_m, integ=integ, heat=heat, tripped=tripped), tau
