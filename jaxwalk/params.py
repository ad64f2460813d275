"""Balance-control parameters: one typed pytree, defaults, units, bounds and ROBOTIS YAML keys.

Every gain, cut-off, threshold and limit of the balance controllers (:mod:`jaxwalk.balance`) is a
leaf of :class:`Params` (nested ``NamedTuple``s of floats / small arrays), so a parameter set can
be ``jax.vmap``-ed, differentiated, searched and exported. Each leaf's facts are written once, in its
field's annotation (``Annotated[Leaf, LeafMeta(...)]``): the unit, a safe lower/upper bound, a
description, the ROBOTIS YAML key where one exists (with its conversion ``yaml_value = leaf *
yaml_scale``), the source of an assumed value and the shape; :data:`METADATA` and
:func:`leaf_meta` read them from there.

Units. Leaves are SI (m, rad, N, s, Hz) except the 30 ``BalanceParam`` gains (``Params.balance``),
which are kept **exactly as the ROBOTIS walking module interprets them** so that the ``robotis``
controller is the robot's and the export is 1:1 (ROBOTIS_STACK.md §1.1, §6.2):

* gyro gains: the module multiplies the PD output by -0.1 (rad per rad/s),
* angle gains: multiplied by -1 (rad/rad),
* force gains: mm/N (the module multiplies by 0.001 to get m/N),
* torque gains: rad/(N m),
* every D gain of these PDs is per 8 ms sample (``D_sample = D_cont / Ts``).

The thesis' new controllers (Sec. 4.2-4.3, ``Params.thesis``) are in SI with continuous-time D
(discretised by backward difference, as the thesis states for eq. 4.18).

Presets (:func:`default_params`): ``"robotis"`` (ROBOTIS OPC ``balance_param.yaml``, what the
robot runs today), ``"ppc"`` (ROBOTIS PPC demo), ``"thor_mang"`` (thor-mang ``BalanceParameters.cfg``
defaults), ``"thesis_start"`` (the thesis BC's starting point: thesis Table E.7 gains for the
ROBOTIS loops it keeps, plus jaxwalk's starting guesses for the Table E.8 loops, which the thesis
never tuned), ``"zero"`` (all gains zero: open loop with the controller's structure, e.g. the
module state right after enable).

Sources. Every value below is from the thesis (section/table), the ROBOTIS stack, or marked
**assumption** with its reasoning. Table E.8 gives only the *types* of the new loops, no numbers.

This module imports only NumPy (the robot runtime imports it).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, NamedTuple, get_type_hints

import numpy as np

DEG = math.pi / 180.0
ROBOTIS_MASS = 42.533  # kg, calcTotalMass(0) of the ROBOTIS kinematics (ROBOTIS_STACK §1.5, Table E.1)
JOHNNY5_MASS = 48.5  # kg, measured mass of Johnny #5 (thesis Table E.2)


# --------------------------------------------------------------------------------------------- leaf facts
class LeafMeta(NamedTuple):
    """The facts of one parameter leaf, written once in its field's annotation (``Annotated[Leaf, LeafMeta(...)]``)."""

    unit: str
    lower: float  # safe bound (validate); the export ranges are jaxwalk.limits'
    upper: float
    description: str
    yaml_key: Any = None  # ROBOTIS YAML key: a str, a tuple of 12 str for the joint arrays, FIELD_KEY, or None
    yaml_scale: float = 1.0  # yaml_value = leaf * yaml_scale
    source: str = ""  # "assumption: why" for values no source gives (the thesis or ROBOTIS otherwise)
    shape: tuple = ()  # the leaf's shape; every leaf is float (float64 on the host, float32 in batched rollouts)


Leaf = Any  # a parameter leaf: a float or a float array of LeafMeta.shape
FIELD_KEY = "<field name>"  # LeafMeta.yaml_key: the ROBOTIS key is the field's own name (BalanceParam.msg)


def _joint_keys(kind: str) -> tuple:
    from_names = ("hip_y", "hip_r", "hip_p", "kn_p", "an_p", "an_r")
    return tuple(f"{s}_leg_{j}_{kind}_gain" for s in ("r", "l") for j in from_names)


# --------------------------------------------------------------------------------------------- trees
class Common(NamedTuple):
    """Constants shared by every block."""

    # F_des = -m a, -m g (eq. 6.5)
    mass: Annotated[Leaf, LeafMeta("kg", 20.0, 80.0, "total mass used by the controller (ROBOTIS 42.533, "
                                   "Johnny #5 48.5)")] = ROBOTIS_MASS
    gravity: Annotated[Leaf, LeafMeta("m/s^2", 9.7, 9.9, "gravity used by the controller (ROBOTIS 9.8)")] = 9.8
    dt: Annotated[Leaf, LeafMeta("s", 0.001, 0.02, "control period T_s")] = 0.008  # TIME_UNIT
    # 0: the pitch-torque PD uses its own gains
    pitch_torque_uses_roll_gains: Annotated[Leaf, LeafMeta(
        "1", 0.0, 1.0, "1: ROBOTIS bug, pitch-torque PD uses the roll-torque gains (§5.6)")] = 1.0


_LPF = "first-order low-pass cut-off (eq. 4.1-4.3); <= 0: no filtering"


class BalanceParam(NamedTuple):
    """The 30 fields of ROBOTIS ``BalanceParam.msg`` = ``balance_param.yaml`` keys, robot units."""

    cob_x_offset_m: Annotated[Leaf, LeafMeta(
        "m", -0.1, 0.1, "constant CoB x shift in the robot frame", FIELD_KEY)] = 0.0
    cob_y_offset_m: Annotated[Leaf, LeafMeta("m", -0.1, 0.1, "constant CoB y shift", FIELD_KEY)] = 0.0
    hip_roll_swap_angle_rad: Annotated[Leaf, LeafMeta(
        "rad", 0.0, 0.05, "peak hip-roll feedforward after IK in SSP (§4)", FIELD_KEY)] = 0.0
    foot_roll_gyro_p_gain: Annotated[Leaf, LeafMeta(
        "x(-0.1) rad/(rad/s)", 0.0, 2.0, "foot roll from roll rate (eq. 4.5)", FIELD_KEY)] = 0.0
    foot_roll_gyro_d_gain: Annotated[Leaf, LeafMeta(
        "x(-0.1) rad/(rad/s) per sample", 0.0, 2.0, "per-cycle D", FIELD_KEY)] = 0.0
    foot_pitch_gyro_p_gain: Annotated[Leaf, LeafMeta(
        "x(-0.1) rad/(rad/s)", 0.0, 2.0, "foot pitch from pitch rate (eq. 4.5)", FIELD_KEY)] = 0.0
    foot_pitch_gyro_d_gain: Annotated[Leaf, LeafMeta(
        "x(-0.1) rad/(rad/s) per sample", 0.0, 2.0, "per-cycle D", FIELD_KEY)] = 0.0
    foot_roll_angle_p_gain: Annotated[Leaf, LeafMeta(
        "x(-1) rad/rad", 0.0, 2.0, "foot roll from IMU roll (eq. 4.4)", FIELD_KEY)] = 0.0
    foot_roll_angle_d_gain: Annotated[Leaf, LeafMeta(
        "x(-1) rad/rad per sample", 0.0, 2.0, "per-cycle D", FIELD_KEY)] = 0.0
    foot_pitch_angle_p_gain: Annotated[Leaf, LeafMeta(
        "x(-1) rad/rad", 0.0, 2.0, "foot pitch from IMU pitch (eq. 4.4)", FIELD_KEY)] = 0.0
    foot_pitch_angle_d_gain: Annotated[Leaf, LeafMeta(
        "x(-1) rad/rad per sample", 0.0, 2.0, "per-cycle D", FIELD_KEY)] = 0.0
    foot_x_force_p_gain: Annotated[Leaf, LeafMeta(
        "mm/N", 0.0, 0.1, "foot x from Fx error (x0.001 -> m/N)", FIELD_KEY)] = 0.0
    foot_x_force_d_gain: Annotated[Leaf, LeafMeta("mm/N per sample", 0.0, 0.1, "per-cycle D", FIELD_KEY)] = 0.0
    foot_y_force_p_gain: Annotated[Leaf, LeafMeta(
        "mm/N", 0.0, 0.1, "foot y from Fy error (x0.001 -> m/N)", FIELD_KEY)] = 0.0
    foot_y_force_d_gain: Annotated[Leaf, LeafMeta("mm/N per sample", 0.0, 0.1, "per-cycle D", FIELD_KEY)] = 0.0
    foot_z_force_p_gain: Annotated[Leaf, LeafMeta(
        "mm/N", 0.0, 0.1, "foot z from Fz error (x0.001 -> m/N)", FIELD_KEY)] = 0.0
    foot_z_force_d_gain: Annotated[Leaf, LeafMeta("mm/N per sample", 0.0, 0.1, "per-cycle D", FIELD_KEY)] = 0.0
    foot_roll_torque_p_gain: Annotated[Leaf, LeafMeta(
        "rad/(N m)", 0.0, 0.1, "foot roll from Tx (CoP to the sole origin)", FIELD_KEY)] = 0.0
    foot_roll_torque_d_gain: Annotated[Leaf, LeafMeta("rad/(N m) per sample", 0.0, 0.1, "per-cycle D", FIELD_KEY)] = 0.0
    foot_pitch_torque_p_gain: Annotated[Leaf, LeafMeta(
        "rad/(N m)", 0.0, 0.1, "foot pitch from Ty (CoP to the sole origin)", FIELD_KEY)] = 0.0
    foot_pitch_torque_d_gain: Annotated[Leaf, LeafMeta(
        "rad/(N m) per sample", 0.0, 0.1, "per-cycle D", FIELD_KEY)] = 0.0
    roll_gyro_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    pitch_gyro_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    roll_angle_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    pitch_angle_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    foot_x_force_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    foot_y_force_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    foot_z_force_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    foot_roll_torque_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0
    foot_pitch_torque_cut_off_frequency: Annotated[Leaf, LeafMeta("Hz", 0.0, 50.0, _LPF, FIELD_KEY)] = 1.0


class BalanceOffset(NamedTuple):
    """Robot-side ``balance_offset.yaml`` (ROBOTIS_STACK §1.3): desired-IMU feedforward in SSP.

    The desired roll/pitch gets ``gain * f(t)`` with ``f`` a via-point minimum-jerk profile
    0 -> 1 deg -> 0 over the SSP window (deg per deg).
    """

    # used while the left foot supports (phases 2, 3)
    r_leg_to_body_roll_gain: Annotated[Leaf, LeafMeta(
        "deg/deg", -5.0, 5.0, "desired roll feedforward, left support", FIELD_KEY)] = 0.0
    # used while the right foot supports (phases 6, 7)
    l_leg_to_body_roll_gain: Annotated[Leaf, LeafMeta(
        "deg/deg", -5.0, 5.0, "desired roll feedforward, right support", FIELD_KEY)] = 0.0
    r_leg_to_body_pitch_gain: Annotated[Leaf, LeafMeta(
        "deg/deg", -5.0, 5.0, "desired pitch feedforward, left support", FIELD_KEY)] = 0.0
    l_leg_to_body_pitch_gain: Annotated[Leaf, LeafMeta(
        "deg/deg", -5.0, 5.0, "desired pitch feedforward, right support", FIELD_KEY)] = 0.0


class JointFeedback(NamedTuple):
    """Joint feedback after IK (Table E.5, ROBOTIS_STACK §1.2), ROBOTIS joint order:
    ``q_cmd = q_ik + P e + D (e - e_prev)``, ``e = q_ik - q_meas``."""

    p: Annotated[Leaf, LeafMeta("rad/rad", 0.0, 3.0, "joint feedback P after IK (Table E.5)", _joint_keys("p"),
                                shape=(12,))] = np.zeros(12)
    d: Annotated[Leaf, LeafMeta("rad/rad per sample", 0.0, 3.0, "joint feedback D (per sample)", _joint_keys("d"),
                                shape=(12,))] = np.zeros(12)  # per 8 ms sample


class FTCalibration(NamedTuple):
    """F/T air/ground calibration (eq. 6.3-6.5, ROBOTIS_STACK §5.7) and the module's clipping.

    ``W_scaled = s (W_raw - W_air)``, ``s = m g / (Fz_gnd,l + Fz_gnd,r - Fz_air,l - Fz_air,r)``.
    The defaults are an ideal calibration of :func:`jaxwalk.robot.true_measurements` readings
    (loaded foot Fz > 0 in the z-down F/T frame, as on the robot, whose ``ft_calibration_data.yaml``
    ships ground Fz = +210 N): air 0, ground +m g / 2 per foot, hence s = +1 and the scaled Fz of a
    loaded foot is negative (-m g / 2) after the Rx(pi) rotation into the z-up robot frame, as the
    ROBOTIS targets expect.
    """

    air_r: Annotated[Leaf, LeafMeta("N, N m", -3000.0, 3000.0, "right F/T reading in the air (eq. 6.3)",
                                    "ft_right_foot_air", shape=(6,))] = np.zeros(6)
    air_l: Annotated[Leaf, LeafMeta("N, N m", -3000.0, 3000.0, "left F/T reading in the air", "ft_left_foot_air",
                                    shape=(6,))] = np.zeros(6)
    gnd_r: Annotated[Leaf, LeafMeta("N, N m", -3000.0, 3000.0, "right F/T reading standing (eq. 6.5)",
                                    "ft_right_foot_gnd", shape=(6,))] = np.array([0.0, 0.0, 0.5 * ROBOTIS_MASS * 9.8,
                                                                                  0.0, 0.0, 0.0])
    gnd_l: Annotated[Leaf, LeafMeta("N, N m", -3000.0, 3000.0, "left F/T reading standing", "ft_left_foot_gnd",
                                    shape=(6,))] = np.array([0.0, 0.0, 0.5 * ROBOTIS_MASS * 9.8, 0.0, 0.0, 0.0])
    # in the walking module's process()
    force_clip: Annotated[Leaf, LeafMeta("N", 100.0, 5000.0, "|F| clip of the scaled forces")] = 2000.0
    torque_clip: Annotated[Leaf, LeafMeta("N m", 10.0, 1000.0, "|T| clip of the scaled torques")] = 300.0


class Saturation(NamedTuple):
    """Saturation of the BC corrections (Sec. 4.3.1, Table E.9; ROBOTIS §5.3)."""

    # ROBOTIS clamps y, z with the x limit; equal anyway
    cob_xyz: Annotated[Leaf, LeafMeta("m", 0.0, 0.1, "CoB position correction limit (Table E.9)")] = 0.05
    cob_rp: Annotated[Leaf, LeafMeta("rad", 0.0, 0.3, "CoB roll/pitch correction limit")] = 15.0 * DEG
    foot_xy: Annotated[Leaf, LeafMeta("m", 0.0, 0.1, "foot x/y correction limit (Table E.9)")] = 0.05
    foot_z: Annotated[Leaf, LeafMeta("m", 0.0, 0.1, "foot z correction limit")] = 0.05
    # the foot yaw correction is always 0
    foot_rp: Annotated[Leaf, LeafMeta("rad", 0.0, 0.3, "foot roll/pitch correction limit")] = 15.0 * DEG


class Thesis(NamedTuple):
    """The new controllers of thesis Sec. 4.2 (Table E.8), SI units, continuous-time D.

    Table E.8 lists only controller types; the thesis never tuned these loops (Sec. 6.4.3). Every
    value whose ``source`` is an **assumption** is a jaxwalk starting guess for the search, not a
    thesis value (:func:`assumptions`).
    """

    landing_threshold: Annotated[Leaf, LeafMeta(
        "N", -500.0, -20.0, "landing detector true below (Sec. 4.2.1)")] = -150.0
    swinging_threshold: Annotated[Leaf, LeafMeta("N", -300.0, 0.0, "landing detector false above")] = -50.0
    # the RAISING_* phase at the start of the SSP
    raising_duration: Annotated[Leaf, LeafMeta(
        "s", 0.0, 0.4, "RAISING phase length at SSP start",
        source="assumption: Table 4.1 names the RAISING phase without a length; a short window")] = 0.1
    # the LANDING_* phase at the end of the SSP
    landing_duration: Annotated[Leaf, LeafMeta(
        "s", 0.0, 0.4, "LANDING phase length at SSP end",
        source="assumption: the LANDING phase spans the vertical approach, Delta T_appro (Table E.3)")] = 0.16
    imu_xy_correction: Annotated[Leaf, LeafMeta(
        "1", 0.0, 1.0, "1: x/y/z IMU foot correction (eq. 4.12), 0: z only (4.6)")] = 1.0
    dsp_fz_p: Annotated[Leaf, LeafMeta(
        "m/N", 0.0, 1e-3, "DSP force-difference PD P (eq. 4.15)",
        source="assumption: 4 mm per 200 N disparity (half the weight), well inside the 0.03 m z limit "
               "(Table E.8 gives the type only)")] = 2e-5
    dsp_fz_d: Annotated[Leaf, LeafMeta("m s/N", 0.0, 1e-4, "DSP force-difference PD D",
                                       source="assumption: P only to start (Table E.8 gives the type only)")] = 0.0
    # Table E.8 type "damping": no mass term
    impact_m: Annotated[Leaf, LeafMeta("N s^2/m", 0.0, 1e4, "impact reducer k_m (eq. 4.18)")] = 0.0
    impact_d: Annotated[Leaf, LeafMeta(
        "N s/m", 0.0, 1e5, "impact reducer k_d",
        source="assumption: k_d/k_p = 0.1 s, 1 cm per 400 N at rest (Table E.8: type 'damping' only)")] = 4000.0
    impact_k: Annotated[Leaf, LeafMeta(
        "N/m", 0.0, 1e6, "impact reducer k_p",
        source="assumption: see impact_d; the spring term returns the correction to 0")] = 40000.0
    # a quarter sine from the measured Fz at the impact to the weight
    impact_ramp_time: Annotated[Leaf, LeafMeta(
        "s", 0.008, 1.0, "sinusoidal ramp of the desired force after impact",
        source="assumption: 'a part of a sinusoidal function' (Sec. 4.2.3) without a length")] = 0.1
    # 1: an early landing stops the vertical motion
    landing_offset_enable: Annotated[Leaf, LeafMeta("1", 0.0, 1.0, "early-landing offset Delta z_offset on/off")] = 1.0
    z_return_time: Annotated[Leaf, LeafMeta(
        "s", 0.008, 2.0, "quintic return of the vertical corrections to zero",
        source="assumption: half the 0.8 s SSP ('during the SSP', Sec. 4.2.3)")] = 0.4
    # the rocking study measures the sway onset near 0.015 on the stiff ankle (README)
    zmp_p: Annotated[Leaf, LeafMeta(
        "m/m", 0.0, 1.0, "ZMP control P on the CoB (Sec. 4.2.6)",
        source="assumption: a starting guess (Sec. 4.2.6 gives the type only; sway onset ~0.015 on the stiff "
               "ankle)")] = 0.05
    zmp_d: Annotated[Leaf, LeafMeta("s", 0.0, 0.5, "ZMP control D", source="assumption: P only to start")] = 0.0
    # the thesis neglects it (eq. 4.21)
    use_r_ft: Annotated[Leaf, LeafMeta("1", 0.0, 1.0, "1: include r_ft x F in the torques (eq. 4.20)")] = 0.0
    r_ft: Annotated[Leaf, LeafMeta("m", 0.0, 0.1, "F/T centre above the sole (eq. 4.21)")] = 0.0275
    cob_roll_offset: Annotated[Leaf, LeafMeta("rad", -0.1, 0.1, "CoB roll offset (Table E.6)")] = 0.0
    cob_pitch_offset: Annotated[Leaf, LeafMeta("rad", -0.1, 0.1, "CoB pitch offset (Table E.6)")] = 0.0


class Safety(NamedTuple):
    """Safety features (Sec. 4.3.2-4.3.3). A stop holds the last command."""

    # |roll| or |pitch| beyond it: a fall
    fall_angle: Annotated[Leaf, LeafMeta("rad", 0.05, 1.0, "fall detection threshold (Sec. 4.3.2)")] = 0.23
    # the IMU or an F/T sensor unchanged this long: a communication breakdown
    freeze_time: Annotated[Leaf, LeafMeta(
        "s", 0.0, 5.0, "frozen-sensor period for a comm breakdown (Sec. 4.3.3)",
        source="assumption: no period in Sec. 4.3.3; 25 control cycles, above the IMU's sample-and-hold and the "
               "F/T dropouts of the fault model, well below a fall (~0.5 s)")] = 0.2
    fall_enable: Annotated[Leaf, LeafMeta("1", 0.0, 1.0, "fall detection stops the robot")] = 1.0
    comm_enable: Annotated[Leaf, LeafMeta("1", 0.0, 1.0, "comm-breakdown detection stops the robot")] = 1.0


class GaitOptions(NamedTuple):
    """Stair options of the GPG as searchable leaves (issue 22; :mod:`jaxwalk.gait.stair_options`). The
    thesis proposes them (7.4) but built none; 0 = off, i.e. the thesis GPG. A rollout applies them
    only where its ``SimConfig.gait_from_params`` is on (a tuning job that searches a ``gait.*`` leaf);
    otherwise the static ``GaitConfig`` fields of the same names hold. The ROBOTIS walking module has
    no such option (robotis export refuses them non-zero)."""

    # rad, + = forward; |lean| <= PlanLimits.max_abs_tilt (30 deg)
    stair_lean: Annotated[Leaf, LeafMeta(
        "rad", -0.5, 0.5, "CoB pitch 0 -> lean -> 0 over each upper-support step (thesis 7.4: relieve the knees)",
        source="thesis 7.4 proposal, no value given; 0 = off")] = 0.0
    stair_lead_lean: Annotated[Leaf, LeafMeta(
        "rad", -0.5, 0.5, "the same over each lower-support step (< 0 leans back, frees the lead hip)",
        source="beyond the thesis (jaxwalk.gait.stair_options); 0 = off")] = 0.0
    stair_cob_drop: Annotated[Leaf, LeafMeta(
        "m", 0.0, 0.3, "CoB height lowered at the end of each step leaving the feet on two levels (7.4)",
        source="thesis 7.4 proposal ('bring the CoB down'), no value given; 0 = off")] = 0.0


class Params(NamedTuple):
    """All balance-control parameters (a pytree; leaves are floats or float arrays), plus the GPG's
    searchable stair options (``gait``)."""

    common: Common = Common()
    balance: BalanceParam = BalanceParam()
    balance_offset: BalanceOffset = BalanceOffset()
    joint_feedback: JointFeedback = JointFeedback()
    ft_calibration: FTCalibration = FTCalibration()
    saturation: Saturation = Saturation()
    thesis: Thesis = Thesis()
    safety: Safety = Safety()
    gait: GaitOptions = GaitOptions()


# --------------------------------------------------------------------------------------------- presets
_BP_KEYS = BalanceParam._fields
# OPC balance_param.yaml, PPC data/balance_param.yaml, thor-mang BalanceParameters.cfg (§1.1)
_OPC = dict(cob_x_offset_m=-0.015, cob_y_offset_m=0.0, hip_roll_swap_angle_rad=0.0,
            foot_roll_gyro_p_gain=0.25, foot_roll_gyro_d_gain=0.0, foot_pitch_gyro_p_gain=0.25,
            foot_pitch_gyro_d_gain=0.0, foot_roll_angle_p_gain=0.35, foot_roll_angle_d_gain=0.0,
            foot_pitch_angle_p_gain=0.25, foot_pitch_angle_d_gain=0.0, foot_x_force_p_gain=0.025,
            foot_x_force_d_gain=0.0, foot_y_force_p_gain=0.025, foot_y_force_d_gain=0.0,
            foot_z_force_p_gain=0.001, foot_z_force_d_gain=0.0, foot_roll_torque_p_gain=0.0006,
            foot_roll_torque_d_gain=0.0, foot_pitch_torque_p_gain=0.0003, foot_pitch_torque_d_gain=0.0,
            roll_gyro_cut_off_frequency=40.0, pitch_gyro_cut_off_frequency=40.0,
            roll_angle_cut_off_frequency=40.0, pitch_angle_cut_off_frequency=40.0,
            foot_x_force_cut_off_frequency=20.0, foot_y_force_cut_off_frequency=20.0,
            foot_z_force_cut_off_frequency=20.0, foot_roll_torque_cut_off_frequency=20.0,
            foot_pitch_torque_cut_off_frequency=20.0)
_PPC = dict(_OPC, foot_roll_gyro_p_gain=0.5, foot_pitch_gyro_p_gain=0.5, foot_roll_angle_p_gain=1.0,
            foot_roll_angle_d_gain=0.1, foot_pitch_angle_p_gain=1.0, foot_pitch_angle_d_gain=0.1,
            foot_x_force_p_gain=0.1, foot_y_force_p_gain=0.1, foot_z_force_p_gain=0.02,
            foot_roll_torque_p_gain=0.0015, foot_pitch_torque_p_gain=0.0015,
            **{k: 50.0 for k in _BP_KEYS[21:25]}, **{k: 40.0 for k in _BP_KEYS[25:]})
_THOR = dict(_OPC, foot_roll_gyro_p_gain=0.3, foot_pitch_gyro_p_gain=0.3, foot_roll_angle_p_gain=1.0,
             foot_pitch_angle_p_gain=1.0, foot_x_force_p_gain=0.05, foot_x_force_d_gain=0.001,
             foot_y_force_p_gain=0.05, foot_y_force_d_gain=0.001, foot_z_force_p_gain=0.02,
             foot_z_force_d_gain=0.001, foot_roll_torque_p_gain=0.0015, foot_roll_torque_d_gain=0.0002,
             foot_pitch_torque_p_gain=0.0015, foot_pitch_torque_d_gain=0.0002,
             **{k: 12.0 for k in _BP_KEYS[21:25]}, **{k: 10.0 for k in _BP_KEYS[25:]})
# Table E.5 (= OPC/PPC joint_feedback_gain.yaml): hip_y, hip_r, hip_p, kn_p, an_p, an_r
_JF_P = np.array([1.0, 1.5, 0.15, 0.15, 0.05, 0.05] * 2)
_ROBOTIS_SAT = Saturation()
_THESIS_SAT = Saturation(cob_xyz=0.05, cob_rp=15.0 * DEG, foot_xy=0.01, foot_z=0.03, foot_rp=0.13)
PRESETS = ("robotis", "ppc", "thor_mang", "thesis_start", "zero")
_RENAMED = {"thesis": "thesis_start"}  # old names: refused with the new one


def _calibration(mass: float, g: float = 9.8) -> FTCalibration:
    gnd = np.array([0.0, 0.0, 0.5 * mass * g, 0.0, 0.0, 0.0])
    return FTCalibration(gnd_r=gnd.copy(), gnd_l=gnd.copy())


def controller_preset(kind: str) -> str:
    """The preset a controller kind starts from: ``robotis``/``open_loop`` -> ``robotis``, ``thesis`` ->
    ``thesis_start``."""
    return "thesis_start" if kind == "thesis" else "robotis"


def default_params(preset: str = "robotis") -> Params:
    """Parameter set of a preset (see module docstring). Host-side; returns NumPy/float leaves.

    * ``robotis``: OPC ``balance_param.yaml`` + ``joint_feedback_gain.yaml`` +
      ``balance_offset.yaml`` (0.5 / -0.5), m = 42.533 kg, saturation +-0.05 m / +-15 deg, pitch-torque
      bug on, safety off (the ROBOTIS stack has none, Sec. 4.3).
    * ``ppc`` / ``thor_mang``: the same with the PPC / thor-mang gains (thor-mang removed the
      balance offset feedforward).
    * ``thesis_start``: the thesis BC's starting point, not tuned values. Table E.7 gains (= thor-mang
      cfg) for the ROBOTIS loops the thesis keeps, Table E.4 cut-offs (12 Hz IMU, 10 Hz F/T), Table
      E.5 joint gains, m = 48.5 kg (Table E.2), Table E.9 new saturation, safety on; the E.8 loops at
      jaxwalk's starting guesses (:class:`Thesis`, every one an assumption).
    * ``zero``: every gain zero (cut-offs <= 0: no filtering), ROBOTIS limits, safety off.
    """
    if preset in _RENAMED:
        raise ValueError(f"parameter preset {preset!r} was renamed {_RENAMED[preset]!r} (Table E.7 gains + "
                         f"jaxwalk's starting guesses for the E.8 loops, not thesis values)")
    if preset not in PRESETS:
        raise ValueError(f"unknown parameter preset {preset!r}; expected one of {PRESETS}")
    jf = JointFeedback(p=_JF_P.copy(), d=np.zeros(12))
    no_safety = Safety(fall_enable=0.0, comm_enable=0.0)
    if preset == "zero":
        bp = BalanceParam(**{k: 0.0 for k in _BP_KEYS})
        return Params(balance=bp, joint_feedback=JointFeedback(p=np.zeros(12), d=np.zeros(12)),
                      ft_calibration=_calibration(ROBOTIS_MASS), saturation=_ROBOTIS_SAT,
                      thesis=Thesis(dsp_fz_p=0.0, impact_d=0.0, impact_k=0.0, zmp_p=0.0,
                                    landing_offset_enable=0.0), safety=no_safety)
    if preset == "thesis_start":
        return Params(common=Common(mass=JOHNNY5_MASS, pitch_torque_uses_roll_gains=0.0),
                      balance=BalanceParam(**_THOR), joint_feedback=jf,
                      ft_calibration=_calibration(JOHNNY5_MASS), saturation=_THESIS_SAT,
                      thesis=Thesis(), safety=Safety())
    gains = {"robotis": _OPC, "ppc": _PPC, "thor_mang": _THOR}[preset]
    offset = (BalanceOffset() if preset == "thor_mang" else
              BalanceOffset(r_leg_to_body_roll_gain=0.5, l_leg_to_body_roll_gain=-0.5))
    return Params(balance=BalanceParam(**gains), balance_offset=offset, joint_feedback=jf,
                  ft_calibration=_calibration(ROBOTIS_MASS), saturation=_ROBOTIS_SAT, safety=no_safety)


# --------------------------------------------------------------------------------------------- metadata
def _metadata() -> dict:
    out = {}
    for g, group in get_type_hints(Params).items():
        for f, hint in get_type_hints(group, include_extras=True).items():
            meta = next(m for m in hint.__metadata__ if isinstance(m, LeafMeta))
            out[(g, f)] = meta._replace(yaml_key=f) if meta.yaml_key == FIELD_KEY else meta
    return out


METADATA: dict = _metadata()  # {(group, field): LeafMeta}, read from the fields' annotations


def assumptions() -> dict:
    """``{(group, field): reason}`` of every leaf whose default value no source gives."""
    return {k: m.source for k, m in METADATA.items() if m.source.startswith("assumption")}


def leaf_paths(params: Params = Params()):
    """``[(path, value)]`` for every leaf, path = (group, field)."""
    return [((g, f), getattr(getattr(params, g), f)) for g in Params._fields
            for f in getattr(params, g)._fields]


def leaf_meta(path) -> LeafMeta:
    """Metadata of a leaf path ``(group, field)``."""
    try:
        return METADATA[tuple(path)]
    except KeyError:
        raise KeyError(f"no metadata for parameter {path!r}") from None


def validate(params: Params) -> Params:
    """Host-side check of every leaf against its safe bounds; raises ``ValueError`` naming it."""
    for path, value in leaf_paths(params):
        meta = leaf_meta(path)
        v = np.asarray(value, dtype=np.float64)
        if not np.all(np.isfinite(v)):
            raise ValueError(f"parameter {'.'.join(path)} = {value!r} is not finite")
        if np.any(v < meta.lower) or np.any(v > meta.upper):
            raise ValueError(f"parameter {'.'.join(path)} = {value!r} [{meta.unit}] is outside its safe "
                             f"range [{meta.lower}, {meta.upper}]")
    if float(params.thesis.swinging_threshold) <= float(params.thesis.landing_threshold):
        raise ValueError(f"thesis.swinging_threshold = {params.thesis.swinging_threshold} N must be above "
                         f"thesis.landing_threshold = {params.thesis.landing_threshold} N (hysteresis)")
    return params


def balance_param_yaml(params: Params) -> dict:
    """The 30 ``balance_param.yaml`` keys -> float (ROBOTIS_STACK §6.1 item 1)."""
    return {k: float(np.asarray(getattr(params.balance, k)) * leaf_meta(("balance", k)).yaml_scale)
            for k in _BP_KEYS}


def joint_feedback_yaml(params: Params) -> dict:
    """The 24 ``joint_feedback_gain.yaml`` keys -> float."""
    out = {}
    for f in ("p", "d"):
        vals = np.broadcast_to(np.asarray(getattr(params.joint_feedback, f), dtype=np.float64), (12,))
        out.update({k: float(v) for k, v in zip(leaf_meta(("joint_feedback", f)).yaml_key, vals)})
    return out


def balance_offset_yaml(params: Params) -> dict:
    """The 4 robot-side ``balance_offset.yaml`` keys -> float."""
    return {k: float(np.asarray(getattr(params.balance_offset, k))) for k in BalanceOffset._fields}


def as_arrays(params: Params, dtype=np.float64) -> Params:
    """Every leaf as a NumPy array of ``dtype`` (fixed shapes/dtypes for jit, vmap and stacking)."""
    return Params(*[type(getattr(params, g))(*[np.asarray(getattr(getattr(params, g), f), dtype=dtype)
                                              for f in getattr(params, g)._fields])
                    for g in Params._fields])
