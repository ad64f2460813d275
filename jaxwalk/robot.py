"""THORMANG3 model: loading the MJCF variants, MJX conversion, sensor read-out, leg kinematics.

The kinematics (IK/FK, joint order, ROBOTIS constants) lives in :mod:`jaxwalk.kinematics` and is
re-exported here. MuJoCo's joint, actuator and ``jointpos`` sensor order of the leg joints is the
ROBOTIS order, so ``ctrl[0:12]`` and ``Measurements.joint_pos`` index ``LEG_JOINTS`` directly. In qpos the
rubber sole's two joints follow each leg (r leg, r sole, l leg, l sole): ``leg_qpos_adr(model)`` and
``leg_dof_adr(model)`` give the legs' addresses for either sole.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import mujoco
import numpy as np

from jaxwalk.kinematics import (  # noqa: F401  (re-exported public API)
    ANKLE_LENGTH,
    CALF_LENGTH,
    FT_TO_SOLE,
    HIP_CENTRE_BELOW_PELVIS,
    INITIAL_COB_HEIGHT,
    JOINT_LOWER,
    JOINT_SIGNS,
    JOINT_UPPER,
    LEG_JOINTS,
    LEG_SIDE_OFFSET,
    THIGH_LENGTH,
    initial_pose_angles,
    leg_fk,
    leg_ik,
    legs_fk,
    legs_ik,
    matrix_to_rpy,
    rpy_to_matrix,
    within_limits,
)
from jaxwalk.types import Measurements, Physics, check_physics
from jaxwalk.xp import namespace

VARIANTS = ("nominal", "johnny5")
ASSETS_DIR = Path(os.environ.get("JAXWALK_ASSETS", Path(__file__).resolve().parents[1] / "assets"))
# DYNAMIXEL PRO continuous torque ratings [N m], ROBOTIS order (H54-100 hip yaw, H54-200 others); the
# model's actuator forcerange is the peak torque (assets/thormang3/build_mjcf.py explains both).
CONTINUOUS_TORQUE = np.array([24.8, 44.7, 44.7, 44.7, 44.7, 44.7] * 2)
SOLES = ("rubber", "rigid")  # the foot's sole model (assets/thormang3/build_mjcf.py); rigid = the old sole
SOLE_JOINTS = ("r_sole_pitch", "r_sole_roll", "l_sole_pitch", "l_sole_roll")
# sensordata layout (assets/thormang3/build_mjcf.py writes the sensors in this order)
SENSOR_LAYOUT = {
    "r_foot_force": slice(0, 3), "r_foot_torque": slice(3, 6),
    "l_foot_force": slice(6, 9), "l_foot_torque": slice(9, 12),
    "imu_quat": slice(12, 16), "imu_gyro": slice(16, 19), "imu_acc": slice(19, 22),
    "joint_pos": slice(22, 34),
}


def model_path(variant: str = "johnny5") -> Path:
    if variant not in VARIANTS:
        raise ValueError(f"unknown model variant {variant!r}; expected one of {VARIANTS}")
    path = ASSETS_DIR / "thormang3" / f"thormang3_{variant}.xml"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run python assets/thormang3/build_mjcf.py")
    return path


def element_names(model, kind: str) -> list:
    """Names of the bodies/geoms/joints/... (``kind`` "body", "geom", "jnt", ...) of an MjModel or mjx.Model."""
    adr = np.asarray(getattr(model, f"name_{kind}adr"))
    raw = model.names if isinstance(model.names, (bytes, bytearray)) else bytes(np.asarray(model.names))
    return [raw[a:raw.index(b"\0", a)].decode() for a in adr]


def _joint_ids(model, joints) -> np.ndarray:
    names = element_names(model, "jnt")
    return np.array([names.index(j) for j in joints])


def leg_qpos_adr(model) -> np.ndarray:
    """qpos addresses of the 12 leg joints in ROBOTIS order (static int array; MjModel or mjx.Model)."""
    return np.asarray(model.jnt_qposadr)[_joint_ids(model, LEG_JOINTS)]


def leg_dof_adr(model) -> np.ndarray:
    """qvel addresses of the 12 leg joints in ROBOTIS order (static int array; MjModel or mjx.Model)."""
    return np.asarray(model.jnt_dofadr)[_joint_ids(model, LEG_JOINTS)]


# qpos columns of the legs by model size (nq): rubber sole r leg, r sole, l leg, l sole; rigid: legs only.
# load_model checks these against the compiled model.
_LEG_QPOS_BY_NQ = {23: np.r_[7:13, 15:21], 19: np.r_[7:19]}


def leg_qpos_cols(nq: int) -> np.ndarray:
    """Leg columns of a logged qpos (width ``nq``) in ROBOTIS order."""
    if nq not in _LEG_QPOS_BY_NQ:
        raise ValueError(f"qpos width {nq}: expected one of {sorted(_LEG_QPOS_BY_NQ)} (rubber / rigid sole)")
    return _LEG_QPOS_BY_NQ[nq]


def sole_of(model) -> str:
    """``"rubber"`` if the model has the rubber sole's joints, else ``"rigid"``."""
    return "rubber" if int(model.njnt) > 1 + len(LEG_JOINTS) else "rigid"


def _rigid_sole(xml: str) -> str:
    """The MJCF with the rubber sole's hinges removed (the sole plate welded to the foot) and the
    keyframe's qpos without their four coordinates."""
    xml, n = re.subn(r'\s*<joint name="[rl]_sole_(pitch|roll)"[^>]*/>', "", xml)
    assert n == 4, n
    m = re.search(r'(<key name="init" qpos=")([^"]*)(")', xml)
    q = m.group(2).split()
    assert len(q) == 23, len(q)
    q = q[:13] + q[15:21]
    return xml[:m.start(2)] + " ".join(q) + xml[m.end(2):]


def load_model(variant: str = "johnny5", terrain=None, sole: str = "rubber"):
    """The MuJoCo C model of a variant, with its sensor layout checked.

    ``sole``: ``"rubber"`` (the compliant sole of build_mjcf.py) or ``"rigid"`` (its hinges removed).

    ``terrain``: a :class:`jaxwalk.terrain.Terrain` (pos (8,3), size (8,3), quat (8,4)) compiled into
    the model. MuJoCo C bounds the world body's geoms once, at compile time, so boxes moved later
    in ``model.geom_pos`` are not found by its collision (0 contacts with a sole 5 mm inside a
    moved stair); MJX has no such cache and takes the batched fields directly.
    """
    if sole not in SOLES:
        raise ValueError(f"sole={sole!r}: expected one of {SOLES}")
    xml = model_path(variant).read_text()
    if sole == "rigid":
        xml = _rigid_sole(xml)
    if terrain is not None:
        pos, size, quat = (np.asarray(a, np.float64) for a in terrain)
        for k in range(pos.shape[0]):
            new = (f'name="terrain_{k}" class="terrain" pos="{" ".join(f"{v:.9g}" for v in pos[k])}" '
                   f'size="{" ".join(f"{max(v, 1e-6):.9g}" for v in size[k])}" '
                   f'quat="{" ".join(f"{v:.9g}" for v in quat[k])}"')
            xml, n = re.subn(rf'name="terrain_{k}" class="terrain" pos="[^"]*" size="[^"]*"', new, xml)
            assert n == 1, k
    model = mujoco.MjModel.from_xml_string(xml, assets=None)
    for name, sl in SENSOR_LAYOUT.items():
        if name == "joint_pos":
            adr = model.sensor(f"{LEG_JOINTS[0]}_pos").adr[0]
        else:
            adr = model.sensor(name).adr[0]
        assert adr == sl.start, (name, adr, sl)
    assert np.array_equal(leg_qpos_adr(model), leg_qpos_cols(model.nq)), (model.nq, leg_qpos_adr(model))
    assert tuple(model.actuator(i).name for i in range(12)) == LEG_JOINTS
    return model


def put_model(model, physics: str = "jax"):
    """``mjx.put_model`` of a MuJoCo model on this process's first device, with ``impl=physics``
    (``"jax"`` or ``"warp"``, :class:`jaxwalk.types.Physics`). MJX's default, ``jax.devices()[0]``, is
    process 0's device under ``jax.distributed``: another process could not use a model there.

    Warp: the solver's iteration caps (3 Newton / 6 line-search iterations, chosen: "The model, in
    numbers") are hit by design and MuJoCo Warp would print a warning every step, so their two
    ``warn_overflow`` bits are cleared; the capacity warnings (contacts, constraints) stay on.
    Randomised fields need no ``batch_sizes``: a field that ``jax.vmap`` batches reaches the Warp
    kernels with its batch axis through MJX's custom vmap rule (``mujoco/mjx/warp/ffi.py``).
    ``JAXWALK_WARP_GRAPH_MODE`` (NONE, WARP, WARP_STAGED, WARP_STAGED_EX) picks Warp's CUDA-graph capture,
    default MJX's (WARP); on an H100 NONE made a 4096 x 10 s generation 6x slower (README)."""
    import jax  # JAX boundary: jaxwalk.robot loads no JAX (replay, tuning and terrain import it)
    from mujoco import mjx

    physics = check_physics(physics)
    kw = {}
    gm = os.environ.get("JAXWALK_WARP_GRAPH_MODE")  # Warp's CUDA graph capture: NONE|WARP|WARP_STAGED|WARP_STAGED_EX
    if physics == Physics.WARP and gm:
        import warp as wp  # optional: only where Warp's graph mode is asked for

        if gm not in wp.JaxCallableGraphMode.__members__:
            raise ValueError(f"JAXWALK_WARP_GRAPH_MODE={gm!r}: expected one of {', '.join(wp.JaxCallableGraphMode.__members__)}")
        kw["graph_mode"] = wp.JaxCallableGraphMode[gm]
    mx = mjx.put_model(model, device=jax.local_devices()[0], impl=physics.value, **kw)
    if physics == Physics.WARP:
        # Warp only: mujoco_warp's OverflowType (imported only where the Warp backend is asked for)
        from mujoco.mjx.third_party.mujoco_warp._src.types import OverflowType

        o = mx.opt._impl
        quiet = int(o.warn_overflow) & ~int(OverflowType.ITERATIONS) & ~int(OverflowType.LS_ITERATIONS)
        mx = mx.replace(opt=mx.opt.replace(_impl=o.replace(warn_overflow=quiet)))
    return mx


def mass_above_ft(model) -> float:
    """Mass [kg] carried by the two F/T sensors: everything but the two foot links (with their soles)."""
    total = float(np.sum(model.body_mass))
    feet = sum(float(model.body_subtreemass[model.body(f"{s}_leg_foot_link").id]) for s in ("r", "l"))
    return total - feet


def initial_state(model):
    """(qpos, ctrl) of the ``init`` keyframe: ROBOTIS initial pose, soles on the floor."""
    key = model.key("init")
    return np.array(key.qpos), np.array(key.ctrl)


def true_measurements(sensordata, t=0.0) -> Measurements:
    """Noise-free sensor readings from ``sensordata`` (MjData or mjx.Data), robot conventions.

    MuJoCo's force/torque sensor reports the wrench the ankle exerts on the foot, in the z-down
    ``*_foot_ft_link`` frame: a loaded foot reads Fz ~ +m g / 2, as THORMANG3's ATI sensors do
    (ROBOTIS ``ft_calibration_data.yaml`` ground default Fz = +210 N, ROBOTIS_STACK §1.4, §5.7);
    the walking module's Rx(pi) turns that into -m g / 2 in the z-up robot frame.
    """
    xp = namespace(sensordata)
    s = xp.asarray(sensordata)
    L = SENSOR_LAYOUT
    ft_r = xp.concatenate([s[..., L["r_foot_force"]], s[..., L["r_foot_torque"]]], axis=-1)
    ft_l = xp.concatenate([s[..., L["l_foot_force"]], s[..., L["l_foot_torque"]]], axis=-1)
    return Measurements(
        t=t, ft_r=ft_r, ft_l=ft_l, imu_quat=s[..., L["imu_quat"]], imu_gyro=s[..., L["imu_gyro"]],
        imu_acc=s[..., L["imu_acc"]], joint_pos=s[..., L["joint_pos"]],
    )


# ---------------------------------------------------------------- facts and the standing check
def model_facts(model) -> dict:
    """Total mass, sizes, leg joints and sensors of a model (``jaxwalk model``)."""
    return {
        "total_mass_kg": float(mujoco.mj_getTotalmass(model)),
        "mass_above_ft_kg": mass_above_ft(model),
        "nq": int(model.nq), "nv": int(model.nv), "nu": int(model.nu),
        "timestep_s": float(model.opt.timestep),
        "leg_joints": list(LEG_JOINTS),
        "sensors": [model.sensor(i).name for i in range(model.nsensor)],
    }


def _stand_summary(pelvis_pos, pelvis_quat, sensordata, seconds: float, mass: float) -> dict:
    """Average the last 0.5 s of a standing log into the ``stand`` record."""
    m = true_measurements(np.asarray(sensordata))
    q = np.asarray(pelvis_quat)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))
    height = np.asarray(pelvis_pos)[..., 2]
    fell = bool(np.any(~np.isfinite(height)) or np.nanmin(height) < 0.5
                or np.nanmax(np.abs(roll)) > 0.23 or np.nanmax(np.abs(pitch)) > 0.23)
    tail = slice(-max(1, int(0.5 / 0.008)), None)
    return {
        "seconds": float(seconds),
        "pelvis_height_m": float(np.mean(height[tail])),
        "fz_left_N": float(np.mean(m.ft_l[tail, 2])),
        "fz_right_N": float(np.mean(m.ft_r[tail, 2])),
        "fz_expected_N": mass * 9.81 / 2.0,
        "roll_rad": float(np.mean(roll[tail])),
        "pitch_rad": float(np.mean(pitch[tail])),
        "fell": fell,
    }


def stand_check_c(model, seconds: float = 5.0) -> dict:
    """Hold the initial pose with the servos for ``seconds`` in MuJoCo C; log every 8 ms."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("init").id)
    n_sub = int(round(0.008 / model.opt.timestep))
    n = int(round(seconds / 0.008))
    pos, quat, sens = np.zeros((n, 3)), np.zeros((n, 4)), np.zeros((n, model.nsensordata))
    for k in range(n):
        for _ in range(n_sub):
            mujoco.mj_step(model, data)
        pos[k], quat[k], sens[k] = data.qpos[:3], data.qpos[3:7], data.sensordata
    return _stand_summary(pos, quat, sens, seconds, mass_above_ft(model))


def stand_check_mjx(model, seconds: float = 5.0) -> dict:
    """The same standing check in MJX (jit + lax.scan over 8 ms ticks of physics substeps)."""
    import jax  # JAX boundary: jaxwalk.robot loads no JAX (replay, tuning and terrain import it)
    from mujoco import mjx

    mx = mjx.put_model(model)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("init").id)
    dx = mjx.put_data(model, data)
    n_sub = int(round(0.008 / model.opt.timestep))
    n = int(round(seconds / 0.008))

    @jax.jit
    def run(dx):
        def tick(dx, _):
            dx = jax.lax.fori_loop(0, n_sub, lambda _, d: mjx.step(mx, d), dx)
            return dx, (dx.qpos[:3], dx.qpos[3:7], dx.sensordata)

        return jax.lax.scan(tick, dx, None, length=n)[1]

    pos, quat, sens = jax.device_get(run(dx))
    return _stand_summary(pos, quat, sens, seconds, mass_above_ft(model))
