"""Data passed between the blocks of one control tick (DESIGN.md data flow).

All are ``NamedTuple``s: pytrees for JAX (jit/vmap/scan) and plain tuples for NumPy, so the
same structures flow through the batched simulator and the NumPy runtime. SI units, angles in
rad, poses as position (3,) + roll/pitch/yaw (3,) with ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
Frames follow thesis Sec. 3.3 / 6.2.1: ``S_robot`` is the walking frame (horizontal, at the
feet middle, x forward, z up); foot poses are of the sole ("end") frame.

The modes of the library are ``str`` enums here, in one place (as MJX's ``types.py``): a member
equals, hashes and formats as its plain string, so job files, CLI choices, parameter files and
static ``jit`` arguments keep working with ``"robotis"``, and every API accepts the plain string
(``Controller(kind)`` checks it). Writers that need the exact ``str`` type (``yaml.safe_dump``) take
``.value``.
"""

from __future__ import annotations

import enum
from typing import Annotated, Any, NamedTuple, get_type_hints

Array = Any


# --------------------------------------------------------------------------------------------- shapes
class ArraySpec(NamedTuple):
    """Shape and dtype of a state or diagnostics leaf, read from its annotation (:func:`array_specs`)."""

    shape: tuple
    dtype: str  # "float": the rollout's float dtype (float32 batched, float64 in NumPy), "int32" or "bool"


class _Leaf:
    dtype = ""

    def __class_getitem__(cls, shape):
        return Annotated[Array, ArraySpec(shape if isinstance(shape, tuple) else (shape,), cls.dtype)]


class Float(_Leaf):
    """``Float[2, 5]``: a float array of shape (2, 5); ``Float[()]`` a scalar (jaxtyping's notation)."""

    dtype = "float"


class Int32(_Leaf):
    """``Int32[2]``: an int32 array of shape (2,)."""

    dtype = "int32"


class Bool(_Leaf):
    """``Bool[()]``: a bool scalar."""

    dtype = "bool"


def array_specs(cls) -> dict:
    """``{field: ArraySpec}`` of a NamedTuple annotated with :class:`Float` / :class:`Int32` / :class:`Bool`
    (fields of another type, e.g. a nested state, are left out)."""
    hints = get_type_hints(cls, include_extras=True)
    return {f: next(m for m in h.__metadata__ if isinstance(m, ArraySpec)) for f, h in hints.items()
            if hasattr(h, "__metadata__") and any(isinstance(m, ArraySpec) for m in h.__metadata__)}

# moving_foot codes (ROBOTIS StepData: STANDING, RIGHT_FOOT_SWING, LEFT_FOOT_SWING)
STANDING, RIGHT_SWING, LEFT_SWING = 0, 1, 2


# --------------------------------------------------------------------------------------------- modes
class Controller(enum.StrEnum):
    """Balance controller kind (:func:`jaxwalk.balance.step`, ``SimConfig.controller``, export files, jobs)."""

    ROBOTIS = "robotis"  # the ROBOTIS walking module's balance control, the robot's today (ROBOTIS_STACK §5)
    THESIS = "thesis"  # the thesis' redesign (Ch. 4)
    OPEN_LOOP = "open_loop"  # the references plus the manual CoB offset; safety monitored, never stopping


class Noise(enum.StrEnum):
    """Level of a fault / model-error distribution (:func:`jaxwalk.randomize.level_spec`, ``--noise``)."""

    NONE = "none"  # off: nominal model, ideal sensors, the terrain as planned, no pushes
    THESIS = "thesis"  # the thesis' magnitudes (:func:`jaxwalk.randomize.default_spec`)


class Physics(enum.StrEnum):
    """MJX physics backend (``SimConfig.physics``, ``physics`` in a job, ``--physics``): ``mjx.put_model`` /
    ``make_data`` / ``step`` with this ``impl``. The controller, sensors and metrics stay JAX either way."""

    JAX = "jax"  # MJX's JAX implementation (differentiable; the default)
    WARP = "warp"  # MuJoCo Warp through MJX (warp-lang; no gradients: mujoco doc/mjx.rst)


class GaitVariant(enum.StrEnum):
    """Gait pattern generator (``GaitConfig.variant``): the defaults of the options below."""

    ROBOTIS = "robotis"  # ROBOTIS_STACK §2-§4
    THESIS = "thesis"  # thesis Ch. 3


class PreviewWeighting(enum.StrEnum):
    """Weighting of the ZMP preview controller's cost (``GaitConfig.weighting``, eq. 2.12)."""

    ROBOTIS = "robotis"
    KAJITA = "kajita"


class ZmpReference(enum.StrEnum):
    """ZMP reference of the GPG (``GaitConfig.zmp_reference``)."""

    ROBOTIS = "robotis"  # piecewise constant on the support foot (both variants)
    LINEAR_DSP = "linear_dsp"  # foot to foot linearly in the DSP (Sun et al., thesis Sec. 2.3.1): an option


class SwingTrajectory(enum.StrEnum):
    """Swing-foot trajectory (``GaitConfig.swing``)."""

    ROBOTIS = "robotis"  # quintics + foot_z_swap
    IMPROVED = "improved"  # thesis Sec. 3.4.2: vertical landing, bypass points


class VerticalMotion(enum.StrEnum):
    """Vertical CoB motion (``GaitConfig.vertical``)."""

    CONSTANT = "constant"  # ROBOTIS: constant body height + body_z_swap
    VIRTUAL_SLOPE = "virtual_slope"  # thesis Sec. 3.5.2


class RobotFrame(enum.StrEnum):
    """Origin of S_robot (``GaitConfig.robot_frame``)."""

    THESIS = "thesis"  # thesis 6.2.1: feet middle, CoB height without swap
    ROBOTIS = "robotis"  # at the CoB, with the swap


CONTROLLERS = tuple(c.value for c in Controller)  # ("robotis", "thesis", "open_loop"): choices, messages
NOISE_LEVELS = tuple(n.value for n in Noise)  # ("none", "thesis")
PHYSICS = tuple(p.value for p in Physics)  # ("jax", "warp")


AUTO_PHYSICS = "auto"  # job / CLI default: warp on a GPU where warp-lang is installed (not for gradients), else jax


def default_physics(gradient: bool = False) -> str:
    """The backend ``physics = "auto"`` stands for: ``"warp"`` where JAX's default backend is a GPU and
    warp-lang is installed, unless the work needs gradients; ``"jax"`` otherwise (CPU: the tests, CI).
    Why: on one H100, one 4096 x 10 s closed-loop generation took 7.5 s on Warp and 21.5 s on JAX in the same
    call (``experiments/results/bench_warp_h100/``; README "Physics backend")."""
    import importlib.util  # only here: jaxwalk.types is imported by the NumPy runtime

    if gradient or importlib.util.find_spec("warp") is None:
        return Physics.JAX.value
    import jax  # JAX boundary: jaxwalk.types loads no JAX (the NumPy runtime imports it)

    return Physics.WARP.value if jax.default_backend() == "gpu" else Physics.JAX.value


def resolve_physics(physics, gradient: bool = False) -> str:
    """``physics`` (``"jax"``, ``"warp"`` or ``"auto"``) as a backend name; ``"auto"``: :func:`default_physics`.
    A ``ValueError`` of one line naming it and the choices otherwise."""
    if physics == AUTO_PHYSICS:
        return default_physics(gradient)
    if physics not in PHYSICS:
        raise ValueError(f"physics={physics!r}: expected one of {', '.join(PHYSICS + (AUTO_PHYSICS,))}")
    return physics


def check_physics(physics) -> Physics:
    """``physics`` as a :class:`Physics`; a ``ValueError`` of one line naming it and the choices otherwise."""
    if physics not in PHYSICS:
        raise ValueError(f"physics={physics!r}: expected one of {', '.join(PHYSICS)}")
    return Physics(physics)


class GaitReference(NamedTuple):
    """Output of the gait pattern generator for one 8 ms tick (thesis Fig. 3.1).

    Poses are desired poses in S_global (the plan's world frame, z up, ground at z = 0 under the
    start position); ``jaxwalk.gait.to_robot_frame`` gives the same structure in S_robot (thesis
    Sec. 6.2.1), which the balance controller and IK consume. Times are absolute [s] since the
    plan start.
    """

    t: Array  # s
    cob_pos: Array  # (3,) m, desired CoB (hip-centre frame of the walking module)
    cob_rpy: Array  # (3,) rad
    rf_pos: Array  # (3,) m, right sole
    rf_rpy: Array  # (3,)
    lf_pos: Array  # (3,) m, left sole
    lf_rpy: Array  # (3,)
    com_acc: Array  # (3,) m/s^2, LIPM (preview model) acceleration, for F_des = -m a (ROBOTIS §5.5)
    zmp_ref: Array  # (2,) m, ZMP reference
    zmp_model: Array  # (2,) m, ZMP of the cart-table model (eq. 2.3) for the current state
    step_index: Array  # int32, index of the current step in the plan
    moving_foot: Array  # int32: STANDING / RIGHT_SWING / LEFT_SWING for the current step
    next_moving_foot: Array  # int32, the same for the next step (ROBOTIS phase 4/8 force blends)
    step_start: Array  # s, start of the current step
    step_end: Array  # s, end of the current step (abs_step_time)
    ssp_start: Array  # s
    ssp_end: Array  # s
    next_ssp_start: Array  # s, ssp_start of the next step
    vs_normal: Array  # (3,) unit normal of the current Virtual Slope (thesis Sec. 3.5.2), same frame as the poses
    infeasible: Array  # bool: the plan or a swing trajectory could not be realised (thesis 3.4.2)
    # (3,) origin of S_robot (thesis 6.2.1: feet middle, CoB height without swap), same frame as the poses
    robot_pos: Array = None


class Measurements(NamedTuple):
    """Sensor readings of one tick, in the robot's own conventions.

    F/T in the ``*_foot_ft_link`` frame (x forward, y right, z down): a loaded foot reads a
    positive Fz, as THORMANG3's sensors do (ROBOTIS ground calibration default +210 N); after the
    walking module's Rx(pi) into the z-up robot frame it is negative (ROBOTIS target -m g / 2 per
    foot in DSP). The IMU is in
    ``imu_link`` (x backward, y right, z up); ``imu_quat`` (wxyz) rotates IMU axes to world axes.
    """

    t: Array  # s
    ft_r: Array  # (6,) Fx, Fy, Fz [N], Tx, Ty, Tz [N m], right foot
    ft_l: Array  # (6,) left foot
    imu_quat: Array  # (4,) wxyz
    imu_gyro: Array  # (3,) rad/s, IMU axes
    imu_acc: Array  # (3,) m/s^2, IMU axes (specific force: +g up at rest)
    joint_pos: Array  # (12,) rad, ROBOTIS order (jaxwalk.kinematics.LEG_JOINTS)
