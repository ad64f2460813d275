"""Calibration (issue #21): fit the uncertain physical constants of the model to a robot log.

The fit replays the logged goal joint positions **open loop** through MJX (physics ``jax``) on short
windows of the log (default 0.5 s), each started from the state the log gives, and matches the
logged joint positions, both F/T wrenches and the IMU, each channel divided by its noise scale:

.. math::

    r_{w,k,c}(\\theta) = \\frac{y^{sim}_{w,k,c}(\\theta) - y^{log}_{w,k,c}}{\\sigma_c},\\qquad
    \\min_\\theta\\ \\tfrac12 \\sum_{w,k,c} r_{w,k,c}^2

over windows ``w``, ticks ``k`` (after a burn-in of :data:`BURN_IN` s) and channels ``c``
(:data:`SIGMA`). ``theta`` are the fitted constants in a normalised space
(:class:`Constant`: ``v = v_0 exp(s theta)`` for scale factors, ``v = v_0 + s theta`` for offsets),
so one step of the Levenberg-Marquardt iteration

.. math::

    (J^T J + \\lambda\\,\\mathrm{diag}(J^T J) + \\lambda I)\\,\\delta = -J^T r

is well scaled. ``J = dr/dtheta`` is computed in **forward mode** (``jax.jacfwd``: one JVP per
constant), which passes MJX's Newton ``lax.while_loop``; reverse mode cannot. The 1-sigma
uncertainty of each constant is the Gauss-Newton covariance scaled by the residual variance,

.. math::

    \\Sigma_\\theta = \\bar\\tau\\, \\hat s^2 (J^T J)^{-1},\\qquad \\hat s^2 = \\frac{r^T r}{N - p},

mapped to physical units by the transform's derivative; :math:`\\bar\\tau` is the residual's integrated
autocorrelation time (:func:`autocorrelation_time`): :math:`\\hat s^2` counts every tick as an
independent sample, which holds for residuals at the noise floor (:math:`\\bar\\tau \\approx 1`) but not for a
replay whose error persists over a window (a constant offset over T ticks has :math:`\\tau = T`: one sample per
window and signal). A constant is **not identified** when its
1-sigma exceeds its :attr:`Constant.tol` or when it dominates a singular vector of the
column-normalised ``J`` whose singular value is below :data:`SV_RATIO` of the largest (a confounded
combination). The integer command latency has no derivative: it is chosen on a grid (0 ..
:data:`MAX_LATENCY` ticks) with the other constants refitted; CMA-ES (evosax) is the derivative-free
fallback for the whole vector (``method="cmaes"``).

What the replay assumes (each an **assumption** of this fit, named so it can be checked):

* the initial state of a window: the leg joints at ``q_present``, their velocities ``dq_present``;
  the pelvis orientation that puts the feet level (their two solutions averaged by F/T Fz; the IMU's
  orientation, 2 mrad noise and worse static accuracy, tilts a sole onto its edge), yaw 0 (a flat floor
  has no preferred yaw); the pelvis
  angular velocity from the gyro; the pelvis height such that the lower sole sits at the height it
  has in the model's ``init`` keyframe (**feet on the ground**: the windows must start with a foot on
  the floor); the pelvis linear velocity such that the more loaded foot (larger F/T Fz) does not move;
* the servo's velocity-loop integrators start at the torque that holds that state still (the static
  joint torques under the logged F/T wrenches, :func:`hold_torques`, minus the cascade's proportional
  part), so a window does not begin with a sag; the integrators are not measured; the rubber soles'
  hinges at their static deflection under the same wrenches; the joints half the backlash beyond the
  encoders (which read the motor side, dragged through the play) on the side of the reading's last move;
* the servo model is the Dynamixel cascade of :mod:`jaxwalk.servo` **without the encoder's rounding**
  (``quantize=False``: the rounding has zero derivative; 1.25e-5 rad steps, far below :data:`SIGMA`);
* flat floor, no external force (a push that is not measured cannot be replayed: keep the pushes out of
  the windows), the MJX sensors read 2 ms before the tick's end, as in :func:`jaxwalk.sim.rollout`.

The F/T scale and the trunk mass are confounded (a stand reads ``s m g``, a squat ``s m (g + a)``):
only the legs' fixed masses and the servo dynamics separate them, weakly. The load split between the
feet depends on the CoM's lateral offset: fit ``com_offset`` with ``ft_scale`` (the nuisance of the
split), or use windows with one known support foot. The report names what the logs do not identify.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import NamedTuple, Optional, Sequence

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
from mujoco import mjx

from jaxwalk import model_file, robot, sim
from jaxwalk import randomize as RZ
from jaxwalk import servo as SV
from jaxwalk.logs import RobotLog
from jaxwalk.rotation import quat_conj, quat_from_rotvec, quat_mul, quat_to_mat, quat_to_roll_pitch

DT = sim.DT
MAX_LATENCY = 3  # ticks: the latency grid 0..3 (24 ms; the ROBOTIS framework's is 1, jaxwalk.servo)
BURN_IN = 0.04  # s at the start of every window left out of the residual (the soles' hinges settle): assumption
LATENCY_MARGIN = 0.05  # relative cost margin of the best latency over the next best (the stand's grid is flat): assumption
CORR_MAX = 0.95  # |correlation| of two constants' estimates above which neither counts as identified: assumption
SV_RATIO = 1e-3  # singular value / largest below which a direction counts as not identified: assumption
# Joint groups of the servo loop gains (LEG_JOINTS order r hip_y hip_r hip_p kn_p an_p an_r, then l)
GROUPS = {"hip": (0, 1, 2, 6, 7, 8), "knee": (3, 9), "ankle": (4, 5, 10, 11)}

# Noise scale of each channel [SI]. F/T and IMU: jaxwalk.sensors.sensor_params' white noise (F/T:
# assumption of that module; IMU: the MicroStrain 3DM-GX4 datasheet order). Joints: assumption, 1e-4 rad
# (8 encoder pulses: the present position's quantisation is 3.6e-6 rad RMS, the rest is model error).
SIGMA = {"q": 1e-4, "ft_force": (2.0, 2.0, 3.0), "ft_torque": (0.3, 0.3, 0.1), "gyro": 0.002, "accel": 0.02,
         "tilt": 0.002}
CHANNELS = ("q", "ft", "gyro", "accel", "tilt")
ENCODER_STEP = 2.0 * math.pi / 1_003_846  # rad, the H54's present-position pulse (jaxwalk.sensors)
ORIENTATION_NOISE_TICKS = 50  # 0.4 s: correlation of the synthetic orientation error (generate_log): assumption


@dataclasses.dataclass(frozen=True)
class Constant:
    """One fitted constant: its size, unit, value in the base model, transform and scale of ``theta``,
    the 1-sigma above which it counts as not identified, and where the base value comes from."""

    size: int
    unit: str
    base: float
    transform: str  # "log": v = base exp(scale theta); "lin": v = base + scale theta; "int": grid
    scale: float
    tol: float  # 1-sigma threshold (relative for "log", absolute otherwise): assumption of this module
    source: str


CONSTANTS = {
    "servo_hip": Constant(1, "1", 1.0, "log", 0.3, 0.05, "factor on the hip servos' K_pp, K_vp, K_vi "
                          "(jaxwalk.servo register scales: assumption; the variants explore x0.5-1)"),
    "servo_knee": Constant(1, "1", 1.0, "log", 0.3, 0.05, "factor on the knee servos' loops (as servo_hip)"),
    "servo_ankle": Constant(1, "1", 1.0, "log", 0.3, 0.05, "factor on the ankle servos' loops (as servo_hip)"),
    "latency": Constant(1, "tick", float(SV.COMMAND_DELAY_TICKS), "int", 1.0, 0.5,
                        "command latency, ticks of 8 ms (ROBOTIS framework: 1, jaxwalk.servo)"),
    "backlash": Constant(1, "rad", SV.BACKLASH, "log", 1.0, 0.3, "servo backlash, total play (e-manual 3.5 arcmin)"),
    "sole_k": Constant(1, "1", 1.0, "log", 0.5, 0.1, "factor on the rubber soles' pitch/roll stiffness "
                       "(build_mjcf.py 1e6 N/m per foot: assumption)"),
    "sole_c": Constant(1, "1", 1.0, "log", 0.5, 0.2, "factor on the rubber soles' hinge damping (loss factor 0.15: "
                       "assumption)"),
    "ft_scale": Constant(1, "1", 1.0, "log", 0.05, 0.01, "F/T scale of both feet, eq. (6.5) (1 = perfect calibration)"),
    "ft_offset": Constant(2, "N", 0.0, "lin", 10.0, 2.0, "F/T Fz offsets right, left (eq. (6.3) air wrench error)"),
    "gyro_bias": Constant(3, "rad/s", 0.0, "lin", 0.005, 0.001, "gyro bias, imu_link axes (MicroStrain: none by "
                          "default, jaxwalk.sensors)"),
    "trunk_mass": Constant(1, "kg", 0.0, "lin", 2.0, 0.5, "mass added to the pelvis/upper body (thesis 6.1: "
                           "48.5 kg weighed, URDF 42.5 kg)"),
    "com_offset": Constant(3, "m", 0.0, "lin", 0.01, 0.003, "pelvis CoM shift, pelvis frame (randomize.ModelSpec "
                           "range +-0.02 / 0.01 / 0.02 m)"),
}
_GROUP_MATRIX = np.zeros((12, len(GROUPS)))  # joint <- group factor
for _j, _idx in enumerate(GROUPS.values()):
    _GROUP_MATRIX[list(_idx), _j] = 1.0
ALIASES = {"servo_kp": ("servo_hip", "servo_knee", "servo_ankle")}


def parse_spec(spec) -> tuple:
    """``"servo_kp,sole_k,ft_scale"`` (or a sequence) -> the constants' names in :data:`CONSTANTS`
    order; ValueError names an unknown one and the choices."""
    names = [s.strip() for s in (spec.split(",") if isinstance(spec, str) else spec) if s.strip()]
    if not names:
        raise ValueError("--fit is empty: name at least one constant")
    out = []
    for n in names:
        if n in ALIASES:
            out.extend(ALIASES[n])
        elif n in CONSTANTS:
            out.append(n)
        else:
            raise ValueError(f"--fit {n!r}: unknown constant; expected one of "
                             f"{', '.join(list(CONSTANTS) + list(ALIASES))}")
    return tuple(n for n in CONSTANTS if n in out)


def base_values() -> dict:
    """Every constant at its base value (NumPy arrays of its size)."""
    return {k: np.full(c.size, c.base) for k, c in CONSTANTS.items()}


class Layout(NamedTuple):
    """The fitted continuous constants' slices of ``theta`` (static)."""

    names: tuple
    slices: tuple

    @property
    def n(self) -> int:
        return self.slices[-1].stop if self.slices else 0


def layout(fit: Sequence[str]) -> Layout:
    names, slices, i = [], [], 0
    for n in fit:
        c = CONSTANTS[n]
        if c.transform == "int":
            continue
        names.append(n)
        slices.append(slice(i, i + c.size))
        i += c.size
    return Layout(tuple(names), tuple(slices))


def to_values(theta, lay: Layout, start: dict) -> dict:
    """Physical values of all constants: the fitted ones from ``theta`` about ``start``, the others ``start``."""
    v = {k: jnp.asarray(x) for k, x in start.items()}
    for n, sl in zip(lay.names, lay.slices):
        c, t = CONSTANTS[n], theta[sl]
        v[n] = v[n] * jnp.exp(c.scale * t) if c.transform == "log" else v[n] + c.scale * t
    return v


def to_theta(values: dict, lay: Layout, start: dict) -> np.ndarray:
    out = np.zeros(lay.n)
    for n, sl in zip(lay.names, lay.slices):
        c = CONSTANTS[n]
        x, x0 = np.asarray(values[n], float), np.asarray(start[n], float)
        out[sl] = np.log(x / x0) / c.scale if c.transform == "log" else (x - x0) / c.scale
    return out


# ------------------------------------------------------------------------------------ the plant
@dataclasses.dataclass(frozen=True)
class Problem:
    """The static part of a fit: the base model (variant, sole, servo variant), MJX model and ids."""

    variant: str = "johnny5"
    sole: str = "rubber"
    servo: str = SV.DEFAULT_SERVO
    n_substeps: int = 4

    def __post_init__(self):
        if self.servo not in SV.VARIANTS:
            raise ValueError(f"servo={self.servo!r}: calibration fits the Dynamixel cascade, one of {tuple(SV.VARIANTS)}")

    @property
    def model(self):
        return _models(self.variant, self.sole)[0]

    @property
    def mx(self):
        return _models(self.variant, self.sole)[1]


_MODELS = {}


def _models(variant, sole):
    if (variant, sole) not in _MODELS:
        m = robot.load_model(variant, sole=sole)
        _MODELS[variant, sole] = (m, mjx.put_model(m))
    return _MODELS[variant, sole]


def errors_of(model, values: dict) -> RZ.ModelErrors:
    """:class:`jaxwalk.randomize.ModelErrors` of the constants (mass, CoM, servo factors, sole stiffness;
    everything else nominal), so the fit and the tuning's worlds change the model the same way."""
    xp = jnp if any(isinstance(v, jax.Array) for v in values.values()) else np
    nb = int(np.shape(model.body_mass)[0])
    g = xp.asarray(_GROUP_MATRIX) @ xp.concatenate([xp.asarray(values[f"servo_{grp}"]) for grp in GROUPS])
    fric = float(np.asarray(model.geom_friction)[RZ._contact_geom_ids(model)[0], 0])
    return RZ.ModelErrors(
        mass_total=float(np.sum(np.asarray(model.body_mass))) + values["trunk_mass"][0],
        link_mass_scale=xp.ones(nb - 2), com_offset=values["com_offset"], joint_offset=xp.zeros(12),
        kp_scale=g, kv_scale=g, torque_scale=xp.ones(12), friction=xp.asarray(fric),
        sole_stiffness_scale=values["sole_k"][0])


def plant(prob: Problem, values: dict):
    """``(mjx.Model, ServoParams)`` with the constants written in (pure, differentiable in ``values``)."""
    mx = prob.mx
    errors = errors_of(mx, values)
    m = mx.tree_replace(RZ.model_error_fields(mx, errors))
    _, did = RZ.sole_dofs(prob.model)
    if did.size:
        m = m.tree_replace({"dof_damping": m.dof_damping.at[did].set(mx.dof_damping[did] * values["sole_c"][0])})
    sp, m = sim.dynamixel_model(m, errors, prob.servo)
    sp = sp._replace(backlash=jnp.full(12, 1.0) * values["backlash"][0])
    return m, sp


# ------------------------------------------------------------------------------------ windows
class Window(NamedTuple):
    """One replay window (a pytree; windows stack on a leading axis). ``n`` ticks."""

    goals: object  # (MAX_LATENCY + n, 12) q_goal of log ticks k0 - MAX_LATENCY .. k0 + n - 1 (edge-padded)
    qpos0: object  # (nq,)
    qvel0: object  # (nv,)
    tau0: object  # (12,) N m, leg torques that hold the start still (hold_torques)
    play_side: object  # (12,) -1, 0, +1: where the joint sits in the backlash play relative to the encoder
    tau_sole: object  # (k,) N m, generalised force the rubber soles' hinges carry then (k = 4, 0 if rigid)
    q: object  # (n, 12) logged q_present at ticks k0 + 1 .. k0 + n
    ft: object  # (n, 2, 6)
    gyro: object  # (n, 3)
    accel: object  # (n, 3)
    tilt: object  # (n, 2) roll, pitch of the IMU orientation


def imu_site_quat(model) -> np.ndarray:
    """The ``imu`` site's rotation in the pelvis body (wxyz)."""
    return np.asarray(model.site_quat[model.site("imu").id], float)


def _yaw_free(q):
    """``q`` (wxyz) with its yaw (ZYX) removed: ``R_z(-yaw) R``."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float) / np.linalg.norm(q))
    R = R.reshape(3, 3)
    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s_ = math.cos(yaw), math.sin(yaw)
    out = np.zeros(4)
    mujoco.mju_mat2Quat(out, (np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 1.0]]) @ R).reshape(-1))
    return out


def _foot_level_quat(model, qpos, weights):
    """Pelvis orientation (wxyz, yaw 0) that puts the feet level, the two feet's solutions averaged
    with ``weights`` (their F/T Fz): the soles flat on the floor."""
    d = mujoco.MjData(model)
    q = np.array(qpos)
    q[3:7] = (1.0, 0.0, 0.0, 0.0)
    d.qpos[:] = q
    mujoco.mj_kinematics(model, d)
    sols = []
    for b in ("r_leg_foot_link", "l_leg_foot_link"):
        qf = np.zeros(4)
        mujoco.mju_mat2Quat(qf, d.xmat[model.body(b).id])  # foot in the pelvis frame
        sols.append(np.asarray(quat_conj(qf)))
    if np.dot(sols[0], sols[1]) < 0:
        sols[1] = -sols[1]
    w = np.clip(np.asarray(weights, float), 1e-3, None)
    return _yaw_free(sols[0] * w[0] + sols[1] * w[1])


_NO_CONTACT = {}


def hold_torques(model, qpos, qvel, ft_r=None, ft_l=None, qacc=None):
    """``((12,), (k,))`` N m: the leg torques that give ``(qpos, qvel)`` the acceleration ``qacc`` (default
    zero), and the
    generalised forces the rubber soles' ``k`` hinges must carry (their springs' static deflection).

    With F/T readings (log convention: the wrench the ankle exerts on the foot, ``*_foot_ft`` site frame)
    the ground's wrench on each foot subtree follows from its statics,
    ``F_g = -F_af - m_s g``, ``T_g = -T_af - (c_s - p) x m_s g`` (``p`` the sensor, ``m_s``, ``c_s`` the
    mass and CoM of the foot and sole plate), and the torques are inverse dynamics without contacts under
    that wrench, ``tau = qfrc_inverse - J^T w_g`` (MuJoCo ``mj_inverse``, ``mj_applyFT``): the static
    joint torques of the chain, whatever the split between the feet. Without F/T: ``mj_inverse`` with
    MuJoCo's soft contacts (the keyframe start of :func:`generate_log`)."""
    vlegs = robot.leg_dof_adr(model)
    if ft_r is None:
        d = mujoco.MjData(model)
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(model, d)
        d.qacc[:] = 0.0
        mujoco.mj_inverse(model, d)
        return np.array(d.qfrc_inverse[vlegs]), np.array(d.qfrc_inverse[RZ.sole_dofs(model)[1]])
    if id(model) not in _NO_CONTACT:
        m2 = _copy_model(model)
        m2.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        _NO_CONTACT[id(model)] = (model, m2)
    m2 = _NO_CONTACT[id(model)][1]
    d = mujoco.MjData(m2)
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m2, d)
    d.qacc[:] = 0.0 if qacc is None else qacc
    mujoco.mj_inverse(m2, d)
    qfrc_g = np.zeros(m2.nv)
    g = np.asarray(m2.opt.gravity)
    for side, ft in (("r", ft_r), ("l", ft_l)):
        sid, bid = m2.site(f"{side}_foot_ft").id, m2.body(f"{side}_leg_foot_link").id
        R, p = d.site_xmat[sid].reshape(3, 3), d.site_xpos[sid]
        f_af, t_af = R @ np.asarray(ft[:3]), R @ np.asarray(ft[3:])
        ms, cs = float(m2.body_subtreemass[bid]), d.subtree_com[bid]
        f_g = -f_af - ms * g
        t_g = -t_af - np.cross(cs - p, ms * g)
        names = robot.element_names(m2, "body")  # the ground acts on the sole plate (rubber sole) or the foot
        target = m2.body(f"{side}_sole_plate").id if f"{side}_sole_plate" in names else bid
        mujoco.mj_applyFT(m2, d, f_g, t_g, p, target, qfrc_g)
    did = RZ.sole_dofs(model)[1]
    return np.array(d.qfrc_inverse[vlegs] - qfrc_g[vlegs]), np.array(d.qfrc_inverse[did] - qfrc_g[did])


def _copy_model(model):
    import copy  # host helper: MjModel supports deepcopy

    return copy.deepcopy(model)


def initial_state(model, log: RobotLog, k: int):
    """``(qpos, qvel)`` at log tick ``k`` (module docstring: the assumptions; the fit refines the pelvis
    height, roll and pitch per window, :data:`NUISANCE`)."""
    data = mujoco.MjData(model)
    qpos = np.array(model.key_qpos[0])
    legs, vlegs = robot.leg_qpos_adr(model), robot.leg_dof_adr(model)
    qpos[legs] = log.q_present[k]
    sq = imu_site_quat(model)
    fz = np.array([log.ft_right[k, 2], log.ft_left[k, 2]])
    qpos[0:2], qpos[3:7] = 0.0, _foot_level_quat(model, qpos, fz)
    ids = [model.site("r_sole").id, model.site("l_sole").id]
    data.qpos[:] = model.key_qpos[0]
    mujoco.mj_kinematics(model, data)
    z0 = float(np.min(data.site_xpos[ids, 2]))
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    qpos[2] += z0 - float(np.min(data.site_xpos[ids, 2]))
    qvel = np.zeros(model.nv)
    qvel[vlegs] = log.dq_present[k]
    qvel[3:6] = np.asarray(quat_to_mat(sq)) @ log.gyro[k]  # free joint: angular velocity in the body frame
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    foot = ids[0] if fz[0] >= fz[1] else ids[1]
    jacp = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jacp, None, foot)
    qvel[0:3] -= jacp @ qvel  # the free joint's linear velocity is world-frame: J_p[:, 0:3] = I
    tau0, tau_sole = hold_torques(model, qpos, qvel, log.ft_right[k], log.ft_left[k],
                                  qacc=measured_qacc(model, log, k, qpos, sq))
    return qpos, qvel, tau0, tau_sole


def measured_qacc(model, log: RobotLog, k: int, qpos, site_quat):
    """The accelerations the log measures at tick ``k``: the joints' by second differences of ``q_present``,
    the pelvis' angular by differences of the gyro (body frame), its linear from the accelerometer,
    ``a = R acc + g`` (the IMU's 0.03 m lever arm neglected). The soles' hinges: 0."""
    qacc = np.zeros(model.nv)
    k0, k1 = max(k - 1, 0), min(k + 1, len(log) - 1)
    if k1 - k0 == 2:
        qacc[robot.leg_dof_adr(model)] = (log.q_present[k1] - 2 * log.q_present[k] + log.q_present[k0]) / DT**2
    rs = np.asarray(quat_to_mat(site_quat))
    if k1 > k0:
        qacc[3:6] = rs @ (log.gyro[k1] - log.gyro[k0]) / ((k1 - k0) * DT)
    r_world = np.asarray(quat_to_mat(np.asarray(quat_mul(qpos[3:7], site_quat))))
    qacc[0:3] = r_world @ log.accel[k] + np.asarray(model.opt.gravity)
    return qacc


def play_sides(q_present, k: int) -> np.ndarray:
    """(12,) the side of the backlash play each joint sits on at tick ``k``: the sign of the reading's last
    change before ``k`` (the joint drags the motor side along, jaxwalk.servo.play: a reading that last fell
    lags the joint from above, so the joint is below it), 0 where the reading never changed."""
    q = np.asarray(q_present[:k + 1])
    out = np.zeros(q.shape[1])
    dq = np.diff(q, axis=0)
    for j in range(q.shape[1]):
        nz = np.flatnonzero(np.abs(dq[:, j]) > 0.5 * ENCODER_STEP)
        out[j] = np.sign(dq[nz[-1], j]) if nz.size else 0.0
    return out


def roll_pitch(quat) -> np.ndarray:
    """(..., 2) roll, pitch of wxyz quaternions (NumPy)."""
    r, p = quat_to_roll_pitch(np.asarray(quat, float))
    return np.stack([np.asarray(r), np.asarray(p)], -1)


def make_windows(log: RobotLog, model, length: float = 0.5, stride: Optional[float] = None,
                 spans: Optional[Sequence] = None):
    """Windows of ``length`` s every ``stride`` s (default: back to back) inside ``spans``
    (``[(t0, t1), ...]`` in log seconds; default the whole log), stacked; returns ``(Window, start ticks)``.
    ValueError when none fits."""
    n = int(round(length / DT))
    if n < 2:
        raise ValueError(f"window length {length} s: must be >= {2 * DT} s")
    step = n if stride is None else max(1, int(round(stride / DT)))
    T = len(log)
    spans = [(0.0, log.duration)] if spans is None else spans
    starts = []
    for t0, t1 in spans:
        k, k_end = int(math.ceil(t0 / DT - 1e-9)), min(T - 1, int(math.floor(t1 / DT + 1e-9)))
        while k + n <= k_end:
            starts.append(k)
            k += step
    if not starts:
        raise ValueError(f"no {length} s window fits in the log ({log.duration:.2f} s, spans {spans})")
    pad = np.concatenate([np.repeat(log.q_goal[:1], MAX_LATENCY, 0), log.q_goal])
    tilt = roll_pitch(log.imu_quat)
    ws = []
    for k in starts:
        qpos0, qvel0, tau0, tau_sole = initial_state(model, log, k)
        sl = slice(k + 1, k + n + 1)
        ws.append(Window(goals=pad[k:k + MAX_LATENCY + n], qpos0=qpos0, qvel0=qvel0, tau0=tau0, play_side=play_sides(log.q_present, k),
                         tau_sole=tau_sole, q=log.q_present[sl],
                         ft=np.stack([log.ft_right[sl], log.ft_left[sl]], 1), gyro=log.gyro[sl], accel=log.accel[sl],
                         tilt=tilt[sl]))
    return jax.tree.map(lambda *xs: np.stack(xs).astype(np.float32), *ws), starts


def concat_windows(*windows: Window) -> Window:
    """Windows of several logs (the same length) stacked into one batch."""
    return jax.tree.map(lambda *xs: np.concatenate(xs), *windows)


# ------------------------------------------------------------------------------------ the replay
class Prediction(NamedTuple):
    q: object  # (n, 12) the encoders' reading: the motor side of the play (continuous)
    ft: object  # (n, 2, 6) after the F/T scale and offset
    gyro: object  # (n, 3) with the bias
    accel: object  # (n, 3)
    tilt: object  # (n, 2)
    quat: object  # (n, 4) IMU orientation (wxyz)
    qpos: object  # (n, nq) true state at each tick's end


# per-window nuisance of the initial state: pelvis height [m], roll, pitch [rad] offsets, theta scales
NUISANCE = ("z0", "roll0", "pitch0")

NUISANCE_SCALE = np.array([1e-3, 2e-3, 2e-3])  # m, rad: the size of the initial-state errors (assumption)


def start_state(w: Window, nu):
    """``(qpos0, qvel0)`` of a window with the nuisance ``nu`` (3,) [theta units]: the pelvis raised by
    ``nu_0 1 mm`` and turned by ``(nu_1, nu_2) 2 mrad`` (roll, pitch) in the world frame."""
    dz, dr, dp = (jnp.asarray(NUISANCE_SCALE, jnp.float32) * nu)
    qr = jnp.stack([jnp.cos(dr / 2), jnp.sin(dr / 2), 0.0 * dr, 0.0 * dr])
    qp = jnp.stack([jnp.cos(dp / 2), 0.0 * dp, jnp.sin(dp / 2), 0.0 * dp])
    q = quat_mul(quat_mul(qr, qp), w.qpos0[3:7])
    return w.qpos0.at[2].add(dz).at[3:7].set(q / jnp.linalg.norm(q)), w.qvel0


def replay(prob: Problem, values: dict, w: Window, latency, quantize: bool = False, nu=None) -> Prediction:
    """Open-loop replay of one window: the goal of tick ``k`` is ``q_goal[k0 + k - latency]``
    (``latency`` may be traced), ``prob.n_substeps`` MJX steps of the servo cascade per tick."""
    m, sp = plant(prob, values)
    legs, vlegs = robot.leg_qpos_adr(prob.model), robot.leg_dof_adr(prob.model)
    f32 = m.actuator_gainprm.dtype
    qpos0, qvel0 = (w.qpos0, w.qvel0) if nu is None else start_state(w, nu)
    # the encoders read the motor side (jaxwalk.servo), which the joint drags through the play: the joint
    # sits half the play beyond the reading on the side of the reading's last move (play_sides)
    qm0 = jnp.asarray(qpos0, f32)[legs]
    qpos0 = jnp.asarray(qpos0, f32).at[legs].add(0.5 * sp.backlash * jnp.asarray(w.play_side, f32))
    jid, did = RZ.sole_dofs(prob.model)
    if jid.size:  # the soles' springs at their static deflection: k theta = -tau_sole
        qadr = np.asarray(prob.model.jnt_qposadr)[jid]
        qpos0 = qpos0.at[qadr].set(-jnp.asarray(w.tau_sole, f32) / m.jnt_stiffness[jid])
    d = mjx.make_data(m).replace(qpos=qpos0, qvel=jnp.asarray(qvel0, f32))
    n = w.q.shape[0]
    g0 = jax.lax.dynamic_index_in_dim(w.goals, MAX_LATENCY - latency, keepdims=False)
    # integrators that hold the start still: the window's hold torques minus the cascade's P part
    qd0 = d.qvel[vlegs]
    p_part = sp.kvp * (jnp.clip(sp.kpp * (g0 - qm0), -sp.v_lim, sp.v_lim) - qd0)
    ss = SV.servo_init(qm0, jnp)._replace(integ=jnp.clip(jnp.asarray(w.tau0, f32) - p_part, -sp.tau_lim, sp.tau_lim))
    dt = m.opt.timestep
    s_ft = values["ft_scale"][0]
    off = jnp.zeros((2, 6)).at[:, 2].set(values["ft_offset"])
    L = robot.SENSOR_LAYOUT

    def tick(carry, k):
        d, ss = carry
        goal = jax.lax.dynamic_index_in_dim(w.goals, MAX_LATENCY + k - latency, keepdims=False)

        def sub(_, c):
            dd, s = c
            s, tau = SV.servo_step(s, goal, dd.qpos[legs], dd.qvel[vlegs], sp, dt, 0.0, quantize=quantize)
            return mjx.step(m, dd.replace(ctrl=dd.ctrl.at[:SV.N].set(tau.astype(f32)))), s

        d, ss = jax.lax.fori_loop(0, prob.n_substeps, sub, (d, ss))
        s = d.sensordata
        ft = jnp.stack([jnp.concatenate([s[L["r_foot_force"]], s[L["r_foot_torque"]]]),
                        jnp.concatenate([s[L["l_foot_force"]], s[L["l_foot_torque"]]])])
        r, p = quat_to_roll_pitch(s[L["imu_quat"]])
        out = (ss.q_m, s_ft * ft + off, s[L["imu_gyro"]] + values["gyro_bias"], s[L["imu_acc"]],
               jnp.stack([r, p]), s[L["imu_quat"]], d.qpos)
        return (d, ss), out

    _, out = jax.lax.scan(tick, (d, ss), jnp.arange(n))
    return Prediction(*out)


def _sigma_ft():
    return jnp.asarray(np.concatenate([SIGMA["ft_force"], SIGMA["ft_torque"]]), jnp.float32)


CHANNEL_WIDTH = {"q": 12, "ft": 12, "gyro": 3, "accel": 3, "tilt": 2}


def window_residuals(pred: Prediction, w: Window, burn: int) -> dict:
    """Normalised residuals per channel, ticks ``burn ..`` of the window."""
    sl = slice(burn, None)
    return {"q": (pred.q[sl] - w.q[sl]) / SIGMA["q"], "ft": (pred.ft[sl] - w.ft[sl]) / _sigma_ft(),
            "gyro": (pred.gyro[sl] - w.gyro[sl]) / SIGMA["gyro"], "accel": (pred.accel[sl] - w.accel[sl]) / SIGMA["accel"],
            "tilt": (pred.tilt[sl] - w.tilt[sl]) / SIGMA["tilt"]}


def _flat(res: dict, channels) -> jax.Array:
    return jnp.concatenate([res[c].reshape(-1) for c in channels])


def split_channels(r, n_windows: int, n_used: int, channels) -> dict:
    """The flat residual of :class:`Fitter` back into ``{channel: (W, ticks, width)}``."""
    r = np.asarray(r).reshape(n_windows, -1)
    out, i = {}, 0
    for c in channels:
        k = n_used * CHANNEL_WIDTH[c]
        out[c] = r[:, i:i + k].reshape(n_windows, n_used, CHANNEL_WIDTH[c])
        i += k
    return out


def autocorrelation_time(channels: dict) -> float:
    r"""The residual's integrated autocorrelation time [ticks], weighted over channels by their squared residual.

    Per channel (``{name: (W, T, width)}``, :func:`split_channels`), pooled over windows and components, with
    the raw (not de-meaned) residual so that a persistent offset counts as correlated:

    .. math::

        \rho_k = \frac{\sum_{w,j} \sum_{t < T-k} r_{w,t,j}\, r_{w,t+k,j}}{\sum_{w,j} \sum_t r_{w,t,j}^2},\qquad
        \tau_c = 1 + 2 \sum_{k=1}^{K} \rho_k,

    K the last lag before the first :math:`\rho_k \le 0` (white noise: :math:`\tau \approx 1`; a constant:
    :math:`\tau = T`). :math:`\bar\tau = \sum_c \tau_c \|r_c\|^2 / \sum_c \|r_c\|^2`, at least 1."""
    num = den = 0.0
    for r in channels.values():
        r = np.asarray(r, np.float64)
        r = np.where(np.isfinite(r), r, 0.0)
        e = float(np.sum(r * r))
        if e <= 0.0:
            continue
        T, tau = r.shape[1], 1.0
        for k in range(1, T):
            rho = float(np.sum(r[:, :-k] * r[:, k:])) / e
            if rho <= 0.0:
                break
            tau += 2.0 * rho
        num += min(tau, float(T)) * e
        den += e
    return max(num / den, 1.0) if den > 0 else 1.0


# ------------------------------------------------------------------------------------ the fit
@dataclasses.dataclass
class Fit:
    """What :func:`fit` returns (host-side, NumPy)."""

    fit: tuple  # fitted constants' names
    values: dict  # name -> fitted value (all constants; unfitted at their start value)
    start: dict
    sigma: dict  # name -> 1-sigma [unit] (fitted constants)
    identified: dict  # name -> bool
    why: dict  # name -> reason when not identified
    rms_before: dict  # channel -> RMS of the normalised residual (1 = the noise scale)
    rms_after: dict
    rms_si_before: dict  # channel -> RMS in SI
    rms_si_after: dict
    singular_values: list
    latency_costs: dict
    iterations: int
    cost_before: float
    cost_after: float
    n_residuals: int
    n_windows: int
    wall_s: float
    method: str
    nuisance: list  # per window (z0 [m], roll0, pitch0 [rad])
    history: list = dataclasses.field(default_factory=list)
    autocorr_ticks: float = 1.0  # the residual's integrated autocorrelation time: the covariance's factor


class Fitter:
    """The compiled residual and Jacobian of one problem shape (windows x ticks x fitted constants):
    build it once, fit several logs or starts with it (the tests reuse one).

    ``theta`` is the fitted constants' vector (:func:`layout`); every window also has its own initial-state
    nuisance ``nu`` (:data:`NUISANCE`; ``nuisance=False`` fixes it at 0). The Jacobian is block-sparse:
    window ``w``'s residuals depend on ``theta`` and ``nu_w`` only, so each window takes ``p + 3`` JVPs
    (forward mode, one per column, run one after the other with ``lax.map``: a ``vmap`` over tangents,
    ``jax.jacfwd``, ran 40x slower through MJX's solver loop on the CPU). ``single_program=True``
    evaluates residuals through the Jacobian's program too (one compilation instead of two; each residual
    then costs ``p + 3`` JVPs: the tests)."""

    def __init__(self, prob: Problem, fit: Sequence[str], n_windows: int, n_ticks: int, channels=CHANNELS,
                 burn: float = BURN_IN, nuisance: bool = True, single_program: bool = False):
        self.prob, self.fit_names = prob, tuple(n for n in CONSTANTS if n in fit)
        self.lay = layout(self.fit_names)
        self.channels = tuple(channels)
        self.burn = int(round(burn / DT))
        if self.burn >= n_ticks:
            raise ValueError(f"burn-in {burn} s leaves no tick of a {n_ticks * DT} s window")
        self.n_windows, self.n_ticks = n_windows, n_ticks
        self.n_used = n_ticks - self.burn
        self.nuisance, self.single = bool(nuisance), bool(single_program)
        self.k = len(NUISANCE) if nuisance else 0
        lay, burn_t, ch = self.lay, self.burn, self.channels
        p = lay.n

        def win_res(z, start, w, latency):
            v = to_values(z[:p], lay, start)
            nu = z[p:] if nuisance else None
            return _flat(window_residuals(replay(prob, v, w, latency, nu=nu), w, burn_t), ch)

        def res(theta, nus, start, windows, latency):
            zs = jnp.concatenate([jnp.broadcast_to(theta, (n_windows, p)), nus], 1)
            return jax.vmap(win_res, in_axes=(0, None, 0, None))(zs, start, windows, latency)

        def jac(theta, nus, start, windows, latency):
            def one(z, w):
                f = lambda zz: win_res(zz, start, w, latency)  # noqa: E731
                basis = jnp.eye(p + self.k, dtype=z.dtype)
                r, cols = jax.lax.map(lambda t: jax.jvp(f, (z,), (t,)), basis)
                return r[0], cols.T

            zs = jnp.concatenate([jnp.broadcast_to(theta, (n_windows, p)), nus], 1)
            return jax.vmap(one)(zs, windows)

        self._res = jax.jit(res)
        self._jac = jax.jit(jac)

    def _args(self, theta, nus, start, windows, latency):
        nus = np.zeros((self.n_windows, self.k)) if nus is None else nus
        return (jnp.asarray(theta, jnp.float32), jnp.asarray(nus, jnp.float32).reshape(self.n_windows, self.k),
                _f32(start), windows, jnp.int32(latency))

    def residual(self, theta, nus, start, windows, latency) -> np.ndarray:
        """(W, n_res) normalised residuals."""
        if self.single:
            return self.jacobian(theta, nus, start, windows, latency)[0]
        return np.asarray(self._res(*self._args(theta, nus, start, windows, latency)), np.float64)

    def jacobian(self, theta, nus, start, windows, latency):
        """``(r (W, n_res), J (W, n_res, p + 3))``: each window's residual and its Jacobian columns
        (the fitted constants', then its own nuisance's)."""
        r, J = self._jac(*self._args(theta, nus, start, windows, latency))
        return np.asarray(r, np.float64), np.asarray(J, np.float64)

    def channels_of(self, r) -> dict:
        return split_channels(r, self.n_windows, self.n_used, self.channels)


def _f32(d: dict) -> dict:
    return {k: jnp.asarray(v, jnp.float32) for k, v in d.items()}


def _cost(r):
    r = np.asarray(r, np.float64)
    return 0.5 * float(np.sum(np.where(np.isfinite(r), r, 1e6) ** 2))


def assemble(J: np.ndarray, p: int, k: int) -> np.ndarray:
    """The full Jacobian (W n_res, p + k W) of the block-sparse per-window one (W, n_res, p + k)."""
    W, n, _ = J.shape
    out = np.zeros((W * n, p + k * W))
    for w in range(W):
        out[w * n:(w + 1) * n, :p] = J[w, :, :p]
        out[w * n:(w + 1) * n, p + k * w:p + k * (w + 1)] = J[w, :, p:]
    return out


class JacobianNotFinite(ValueError):
    """The replay's Jacobian (or residual) has non-finite entries: :func:`fit` falls back to CMA-ES."""


def _check_finite(J, r, fitter: Fitter):
    if np.all(np.isfinite(J)) and np.all(np.isfinite(r)):
        return
    p, lay = fitter.lay.n, fitter.lay
    bad = [n for n, sl in zip(lay.names, lay.slices) if not np.all(np.isfinite(J[:, sl]))]
    if J.shape[1] > p and not np.all(np.isfinite(J[:, p:])):
        bad.append("window nuisance")
    raise JacobianNotFinite(f"d residual / d {', '.join(bad) or 'nothing'} not finite"
                            + ("" if np.all(np.isfinite(r)) else "; the residual itself not finite"))


def levenberg_marquardt(fitter: Fitter, theta0, nus0, start, windows, latency, iters: int = 12, lam: float = 1e-2,
                        tol: float = 1e-4, bound: float = 6.0, history=None):
    """LM on the normalised residual over ``(theta, nu_1 .. nu_W)``, with a unit Gaussian prior on the
    nuisance (``nu`` is in units of :data:`NUISANCE_SCALE`, the assumed size of the initial-state errors:
    cost ``+ |nu|^2 / 2``); returns ``(theta, nus, cost, full J, r, iterations)``. ``bound``: |x| limit.
    :class:`JacobianNotFinite` where the Jacobian or the residual at an iterate is not finite."""
    p, k, W = fitter.lay.n, fitter.k, fitter.n_windows
    x = np.concatenate([np.asarray(theta0, float), np.asarray(nus0, float).reshape(-1)])
    split = lambda x: (x[:p], x[p:].reshape(W, k))  # noqa: E731
    prior = np.r_[np.zeros(p), np.ones(k * W)]
    total = lambda r, x: _cost(r) + 0.5 * float(np.sum(prior * x * x))  # noqa: E731
    r, Jw = fitter.jacobian(*split(x), start, windows, latency)
    J, r = assemble(Jw, p, k), r.reshape(-1)
    _check_finite(J, r, fitter)
    cost = total(r, x)
    it = 0
    for it in range(1, iters + 1):
        A, g = J.T @ J + np.diag(prior), J.T @ r + prior * x
        accepted = False
        for _ in range(8):
            step = -np.linalg.solve(A + lam * (np.diag(np.diag(A)) + np.eye(len(x))), g)
            cand = np.clip(x + step, -bound, bound)
            r_c = fitter.residual(*split(cand), start, windows, latency).reshape(-1)
            c_c = total(r_c, cand)
            if c_c < cost:
                accepted = True
                break
            lam *= 4.0
        if history is not None:
            history.append({"iteration": it, "cost": c_c if accepted else cost, "lambda": lam, "accepted": accepted})
        if not accepted:
            break
        rel = (cost - c_c) / max(cost, 1e-12)
        x, cost = cand, c_c
        lam = max(lam / 3.0, 1e-7)
        r, Jw = fitter.jacobian(*split(x), start, windows, latency)
        J, r = assemble(Jw, p, k), r.reshape(-1)
        _check_finite(J, r, fitter)
        if rel < tol:
            break
    th, nus = split(x)
    return th, nus, cost, J, r, it


def cmaes_fit(fitter: Fitter, theta0, start, windows, latency, generations: int = 30, popsize: int = 8,
              sigma0: float = 0.5, seed: int = 0):
    """Derivative-free fallback: CMA-ES (evosax ``CMA_ES``) on the same cost over ``theta`` (nuisance at 0)."""
    from evosax.algorithms import CMA_ES  # optional path: only the CMA-ES fallback needs evosax

    n = len(theta0)
    es = CMA_ES(population_size=popsize, solution=jnp.zeros(n))
    params = es.default_params.replace(std_init=sigma0)
    key = jax.random.PRNGKey(seed)
    state = es.init(key, jnp.asarray(theta0, jnp.float32), params)
    cost = lambda th: _cost(fitter.residual(th, None, start, windows, latency))  # noqa: E731
    best, best_cost = np.asarray(theta0, float), cost(theta0)
    for _ in range(generations):
        key, ka, kt = jax.random.split(key, 3)
        x, state = es.ask(ka, state, params)
        costs = np.array([cost(np.asarray(xi)) for xi in np.asarray(x)])
        i = int(np.argmin(costs))
        if costs[i] < best_cost:
            best, best_cost = np.asarray(x[i], float), float(costs[i])
        state, _ = es.tell(kt, x, jnp.asarray(costs, jnp.float32), state, params)
    return best, best_cost


def _rms(res: dict) -> dict:
    return {c: float(np.sqrt(np.mean(np.asarray(v, np.float64) ** 2))) for c, v in res.items()}


def _rms_si(res: dict) -> dict:
    """Per-channel RMS in SI (the normalised residual times its noise scale; F/T forces and torques apart)."""
    out = {}
    for c, v in res.items():
        v = np.asarray(v, np.float64)
        if c == "ft":
            out["ft_force_N"] = float(np.sqrt(np.mean((v[..., [0, 1, 2, 6, 7, 8]] * np.tile(SIGMA["ft_force"], 2)) ** 2)))
            out["ft_torque_Nm"] = float(np.sqrt(np.mean((v[..., [3, 4, 5, 9, 10, 11]] * np.tile(SIGMA["ft_torque"], 2)) ** 2)))
        else:
            out[c] = float(np.sqrt(np.mean((v * SIGMA[c]) ** 2)))
    return out


def fit(prob: Problem, windows: Window, fit_names: Sequence[str], start: Optional[dict] = None,
        fitter: Optional[Fitter] = None, iters: int = 12, method: str = "lm", channels=CHANNELS,
        progress=None, cmaes_generations: int = 30) -> Fit:
    """Fit ``fit_names`` to the stacked ``windows`` from ``start`` (default: the base values): LM over the
    constants and the windows' initial-state nuisance, the latency on its grid (module docstring).
    Where the forward-mode Jacobian is not finite (:class:`JacobianNotFinite`), the constants are fitted by
    CMA-ES alone (``cmaes_generations``, the nuisance at 0), ``Fit.method`` says why, and no constant gets an
    uncertainty (none is reported identified)."""
    t0 = time.perf_counter()
    fit_names = tuple(n for n in CONSTANTS if n in fit_names)
    start = {k: np.asarray(v, float) for k, v in (start or base_values()).items()}
    nw, nt = int(windows.q.shape[0]), int(windows.q.shape[1])
    fitter = fitter or Fitter(prob, fit_names, nw, nt, channels)
    if fitter.fit_names != fit_names or (fitter.n_windows, fitter.n_ticks) != (nw, nt):
        raise ValueError(f"the Fitter was built for {fitter.fit_names} on {fitter.n_windows} x {fitter.n_ticks}, "
                         f"not {fit_names} on {nw} x {nt}")
    lay, k = fitter.lay, fitter.k
    say = progress or (lambda s: None)
    lat = int(round(float(start["latency"][0])))
    theta, nus = np.zeros(lay.n), np.zeros((nw, k))
    history, lat_costs = [], {}

    not_finite = []

    def lm(theta, nus, lat):
        say(f"  Levenberg-Marquardt: {lay.n} constants + {k} x {nw} window nuisance, {nw} windows x {nt} ticks, "
            f"latency {lat}")
        try:
            return levenberg_marquardt(fitter, theta, nus, start, windows, lat, iters=iters, history=history)
        except JacobianNotFinite as e:  # the derivative-free fallback (issue 21: where the gradient is not finite)
            not_finite.append(str(e))
            say(f"  the Jacobian is not finite ({e}): CMA-ES over the constants instead ({cmaes_generations} generations)")
            th, c = cmaes_fit(fitter, theta, start, windows, lat, generations=cmaes_generations) if lay.n else (theta, 0.0)
            nus0 = np.zeros((nw, k))
            return th, nus0, c, None, fitter.residual(th, nus0, start, windows, lat).reshape(-1), 0

    r0 = fitter.residual(theta, nus, start, windows, lat)
    res0 = fitter.channels_of(r0)
    cost0 = _cost(r0)
    if method == "cmaes" and lay.n:
        theta, _ = cmaes_fit(fitter, theta, start, windows, lat)
        method_note = "cmaes, then LM"
    else:
        method_note = "lm"
    theta, nus, cost, J, r, it = lm(theta, nus, lat)
    if "latency" in fit_names:
        prior = 0.5 * float(np.sum(np.asarray(nus) ** 2))
        for L_ in range(MAX_LATENCY + 1):
            lat_costs[L_] = cost if L_ == lat else _cost(fitter.residual(theta, nus, start, windows, L_)) + prior
        best = min(lat_costs, key=lat_costs.get)
        say("  latency grid (cost per tick delay): " + ", ".join(f"{a}: {b:.5g}" for a, b in lat_costs.items()))
        if best != lat:
            lat = best
            theta, nus, cost, J, r, it2 = lm(theta, nus, lat)
            it += it2
            lat_costs[lat] = cost
    if not_finite:
        method_note += f"; CMA-ES fallback: {not_finite[0]}"
    values = {a: np.asarray(b, float) for a, b in jax.tree.map(np.asarray, to_values(theta, lay, start)).items()}
    values["latency"] = np.array([float(lat)])
    res1 = fitter.channels_of(r.reshape(nw, -1))
    # uncertainty: Gauss-Newton covariance scaled by the residual variance, marginal over the nuisance
    N, p = len(r), lay.n
    sigma, identified, why, svals, tau = {}, {}, {}, [], 1.0
    if p and J is None:  # the CMA-ES fallback: no Jacobian, so no Gauss-Newton uncertainty
        for n in lay.names:
            sigma[n], identified[n] = np.full(CONSTANTS[n].size, np.nan), False
            why[n] = "no finite Jacobian (CMA-ES fallback): no uncertainty"
    elif p:
        tau = autocorrelation_time(res1)  # correlated residuals: fewer independent samples than ticks
        s2 = tau * float(r @ r) / max(N - J.shape[1], 1)
        A = J.T @ J + np.diag(np.r_[np.zeros(p), np.ones(J.shape[1] - p)])  # the nuisance's prior
        cov = s2 * np.linalg.pinv(A)[:p, :p]
        Jc = J[:, :p] - J[:, p:] @ np.linalg.lstsq(J[:, p:], J[:, :p], rcond=None)[0] if J.shape[1] > p else J[:, :p]
        col = np.sqrt(np.maximum(np.sum(Jc ** 2, 0), 1e-300))
        _, S, Vt = np.linalg.svd(Jc / col, full_matrices=False)
        svals = [float(x) for x in S]
        weak = [Vt[i] for i in range(len(S)) if S[i] < SV_RATIO * S[0]]
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        corr = cov / np.maximum(np.outer(sd, sd), 1e-300)
        owner = np.concatenate([[n] * (sl.stop - sl.start) for n, sl in zip(lay.names, lay.slices)])
        for n, sl in zip(lay.names, lay.slices):
            c = CONSTANTS[n]
            dv = values[n] * c.scale if c.transform == "log" else np.full(c.size, c.scale)
            sigma[n] = np.abs(dv) * sd[sl]
            rel = sigma[n] / np.maximum(np.abs(values[n]), 1e-300) if c.transform == "log" else sigma[n]
            conf = [float(np.max(np.abs(v[sl]))) > 0.5 for v in weak]
            others = owner != n
            rho = np.abs(corr[sl][:, others]) if np.any(others) else np.zeros((1, 1))
            partner = owner[others][np.unravel_index(np.argmax(rho), rho.shape)[1]] if np.any(others) else ""
            correlated = bool(np.max(rho) > CORR_MAX)
            identified[n] = not (bool(np.any(rel > c.tol)) or any(conf) or correlated
                                 or not np.all(np.isfinite(sigma[n])))
            if correlated and not (np.any(rel > c.tol) or any(conf)):
                why[n] = f"confounded with {partner} (|correlation| {np.max(rho):.3f} > {CORR_MAX:g})"
            elif not identified[n]:
                why[n] = (f"in a direction with singular value < {SV_RATIO:g} of the largest" if any(conf)
                          else f"1-sigma {np.array2string(rel, precision=3)}{' (relative)' if c.transform == 'log' else ' ' + c.unit}"
                          f" above the threshold {c.tol:g}")
    if "latency" in fit_names:
        srt = sorted(lat_costs.values())
        # identified when the best tick's cost is LATENCY_MARGIN below the next best's: assumption
        identified["latency"] = len(srt) > 1 and srt[1] - srt[0] > LATENCY_MARGIN * srt[0]
        sigma["latency"] = np.array([0.0 if identified["latency"] else float("nan")])
        if not identified["latency"]:
            why["latency"] = f"the latency grid's best cost is less than {LATENCY_MARGIN:.0%} below the next"
    nuis = [(np.asarray(a) * NUISANCE_SCALE).tolist() for a in nus] if k else []
    return Fit(fit=fit_names, values=values, start=start, sigma=sigma, identified=identified, why=why,
               rms_before=_rms(res0), rms_after=_rms(res1), rms_si_before=_rms_si(res0), rms_si_after=_rms_si(res1),
               singular_values=svals, latency_costs=lat_costs, iterations=it, cost_before=cost0, cost_after=cost,
               n_residuals=N, n_windows=nw, wall_s=time.perf_counter() - t0, method=method_note, nuisance=nuis,
               history=history, autocorr_ticks=float(tau))


# ------------------------------------------------------------------------------------ synthetic logs
def generate_log(prob: Problem, values: dict, goals: np.ndarray, noise_seed: int = 0, noise: float = 1.0,
                 t0_ns: int = 1_700_000_000 * 10**9) -> RobotLog:
    """A synthetic :class:`RobotLog` of the plant with ``values`` (the encoder's rounding on) driven by
    ``goals`` (T, 12) from the model's ``init`` keyframe; sensor noise ``noise`` x :data:`SIGMA` (F/T, IMU;
    the joints read through the H54's 1,003,846-pulse encoder). The identifiability proof's "robot"."""
    model = prob.model
    goals = np.asarray(goals, np.float64)
    T = goals.shape[0]
    qpos0 = np.array(model.key_qpos[0])
    qpos0[robot.leg_qpos_adr(model)] = goals[0]
    hold = hold_torques(model, qpos0, np.zeros(model.nv))
    w = Window(goals=np.concatenate([np.repeat(goals[:1], MAX_LATENCY, 0), goals[:-1]]), qpos0=qpos0,
               qvel0=np.zeros(model.nv), tau0=hold[0], play_side=np.zeros(12), tau_sole=hold[1], q=np.zeros((T - 1, 12)), ft=np.zeros((T - 1, 2, 6)), gyro=np.zeros((T - 1, 3)),
               accel=np.zeros((T - 1, 3)), tilt=np.zeros((T - 1, 2)))
    lat = int(round(float(values["latency"][0])))
    f = jax.jit(lambda v, w: replay(prob, v, w, lat, quantize=True))
    pred = jax.tree.map(lambda x: np.asarray(x, np.float64), f(_f32(values), jax.tree.map(jnp.asarray, w)))
    # row 0: the keyframe state (measured before the first tick), rows 1..T-1: after each tick
    rng = np.random.default_rng(noise_seed)
    res = ENCODER_STEP
    model_d = mujoco.MjData(model)
    model_d.qpos[:] = qpos0
    mujoco.mj_forward(model, model_d)
    # first row from MuJoCo C at the keyframe (sensors of the initial state, no F/T scale: the values apply)
    s0 = model_d.sensordata
    L = robot.SENSOR_LAYOUT
    ft0 = np.stack([np.r_[s0[L["r_foot_force"]], s0[L["r_foot_torque"]]], np.r_[s0[L["l_foot_force"]], s0[L["l_foot_torque"]]]])
    ft0 = values["ft_scale"][0] * ft0
    ft0[:, 2] += values["ft_offset"]
    q = np.concatenate([goals[:1], pred.q])
    ft = np.concatenate([ft0[None], pred.ft])
    gyro = np.concatenate([(s0[L["imu_gyro"]] + values["gyro_bias"])[None], pred.gyro])
    acc = np.concatenate([s0[L["imu_acc"]][None], pred.accel])
    quat = np.concatenate([s0[L["imu_quat"]][None], pred.quat])
    sig_ft = np.concatenate([SIGMA["ft_force"], SIGMA["ft_torque"]])
    ft = ft + noise * sig_ft * rng.standard_normal(ft.shape)
    gyro = gyro + noise * SIGMA["gyro"] * rng.standard_normal(gyro.shape)
    acc = acc + noise * SIGMA["accel"] * rng.standard_normal(acc.shape)
    # orientation error: the estimation filter's output varies slowly (assumption: white noise averaged over
    # ORIENTATION_NOISE_TICKS, std SIGMA["tilt"]); white per-sample noise would not match the gyro's rate
    k = ORIENTATION_NOISE_TICKS
    rv = noise * SIGMA["tilt"] * math.sqrt(k) * rng.standard_normal((T + k - 1, 3))
    rv = np.stack([np.convolve(rv[:, i], np.ones(k) / k, mode="valid") for i in range(3)], -1)
    quat = np.stack([np.asarray(quat_mul(qq, quat_from_rotvec(np.asarray(v, float)))) for qq, v in zip(quat, rv)])
    qm = res * np.round(q / res)
    dq = np.gradient(qm, DT, axis=0)
    t = np.arange(T) * DT
    return RobotLog(t=t, q_goal=goals, q_present=qm, dq_present=dq, ft_right=ft[:, 0], ft_left=ft[:, 1],
                    imu_quat=quat, gyro=gyro, accel=acc, meta={"t0_ns": int(t0_ns), "source": "jaxwalk.calibrate.generate_log"})


# ------------------------------------------------------------------------------------ model file and report
def values_from_file(cal) -> dict:
    """All constants' values from a :class:`jaxwalk.model_file.CalibratedModel` (base values where absent)."""
    v = base_values()
    for n in CONSTANTS:
        if cal.value(n) is not None:
            v[n] = np.asarray(cal.value(n), float)
    return v


def apply_to_mjmodel(model, values: dict):
    """Write the mass, CoM, servo (position-actuator kp/kv: the ``spring`` servo's) and sole constants into an
    MjModel in place (``jaxwalk model --model``'s standing check)."""
    errors = errors_of(model, {k: np.asarray(v, float) for k, v in values.items()})
    for k, v in RZ.model_error_fields(model, errors).items():
        getattr(model, k)[:] = v
    _, did = RZ.sole_dofs(model)
    if did.size:
        model.dof_damping[did] *= float(values["sole_c"][0]) / float(values["sole_k"][0])
    return model


def model_doc(res: Fit, prob: Problem, logs_info: list, settings: dict) -> dict:
    """The ``DIR/model.yaml`` document (:mod:`jaxwalk.model_file` reads it)."""
    consts = {}
    for n in res.fit:
        c = CONSTANTS[n]
        sig = res.sigma.get(n)
        consts[n] = {"value": [float(x) for x in res.values[n]],
                     "sigma": None if sig is None or not np.all(np.isfinite(sig)) else [float(x) for x in sig],
                     "identified": bool(res.identified.get(n, False)), "unit": c.unit,
                     "start": [float(x) for x in res.start[n]], "threshold_1sigma": c.tol,
                     "threshold_kind": "relative" if c.transform == "log" else "absolute", "meaning": c.source}
        if n in res.why:
            consts[n]["not_identified_because"] = res.why[n]
    return {
        "format": model_file.FORMAT,
        "base": {"variant": prob.variant, "sole": prob.sole, "servo": prob.servo},
        "fit": list(res.fit),
        "constants": consts,
        "not_identified": [n for n in res.fit if not res.identified.get(n, False)],
        "residual_rms": {"normalised_before": res.rms_before, "normalised_after": res.rms_after,
                         "si_before": res.rms_si_before, "si_after": res.rms_si_after,
                         "noise_scales": {k: (list(v) if isinstance(v, tuple) else v) for k, v in SIGMA.items()}},
        "singular_values": res.singular_values,
        "autocorr_ticks": res.autocorr_ticks,
        "latency_costs": {int(k): float(v) for k, v in res.latency_costs.items()},
        "logs": logs_info,
        "settings": dict(settings, method=res.method, iterations=res.iterations, windows=res.n_windows,
                         residuals=res.n_residuals, cost_before=res.cost_before, cost_after=res.cost_after,
                         wall_s=round(res.wall_s, 1)),
    }


def report_text(res: Fit, prob: Problem, logs_info: list) -> str:
    """``DIR/report.txt``: constants (start, fit, 1-sigma, identified), residuals per channel, what is not identified."""
    lines = [f"jaxwalk calibrate: {len(logs_info)} log(s), {res.n_windows} windows, base {prob.variant} + {prob.sole} "
             f"sole + {prob.servo} servo, {res.method}, {res.iterations} iterations, {res.wall_s:.1f} s",
             "", f"{'constant':12} {'unit':6} {'start':>24} {'fitted':>24} {'1-sigma':>22}  identified"]
    fmt = lambda a: " ".join(f"{x:.5g}" for x in np.atleast_1d(a))  # noqa: E731
    for n in res.fit:
        sig = res.sigma.get(n)
        lines.append(f"{n:12} {CONSTANTS[n].unit:6} {fmt(res.start[n]):>24} {fmt(res.values[n]):>24} "
                     f"{fmt(sig) if sig is not None else '-':>22}  {'yes' if res.identified.get(n) else 'NO'}")
    lines += ["", "residual RMS per channel (normalised by the noise scale; SI in brackets), before -> after:"]
    for c in res.rms_before:
        si = {"q": "q", "gyro": "gyro", "accel": "accel", "tilt": "tilt"}.get(c)
        extra = (f" [{res.rms_si_before[si]:.3g} -> {res.rms_si_after[si]:.3g}]" if si else
                 f" [force {res.rms_si_before['ft_force_N']:.3g} -> {res.rms_si_after['ft_force_N']:.3g} N, torque "
                 f"{res.rms_si_before['ft_torque_Nm']:.3g} -> {res.rms_si_after['ft_torque_Nm']:.3g} N m]")
        lines.append(f"  {c:6} {res.rms_before[c]:8.3f} -> {res.rms_after[c]:8.3f}{extra}")
    lines.append(f"1-sigma: Gauss-Newton covariance x the residual variance x its autocorrelation time "
                 f"{res.autocorr_ticks:.3g} ticks (1 for white residuals)")
    if res.latency_costs:
        lines.append("latency grid (cost per tick delay): " + ", ".join(f"{k}: {v:.5g}" for k, v in res.latency_costs.items()))
    bad = [n for n in res.fit if not res.identified.get(n)]
    lines += ["", "not identified by these logs: " + (", ".join(f"{n} ({res.why.get(n, '')})" for n in bad) if bad else "none"),
              f"(thresholds: 1-sigma above Constant.tol, or a singular value of the column-normalised Jacobian below "
              f"{SV_RATIO:g} of the largest; singular values {', '.join(f'{x:.3g}' for x in res.singular_values)})", ""]
    lines += ["logs:"] + [f"  {d['path']}  sha256 {d['sha256'][:16]}  {d['duration_s']:.2f} s" for d in logs_info]
    return "\n".join(lines) + "\n"
