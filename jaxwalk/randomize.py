"""The worlds the gains must survive: model errors, pushes, terrain and sensor faults, sampled
per rollout from a key and recorded, so a failing rollout is replayed exactly from its record.

* :class:`WorldSpec` holds the distributions (uniform ``(lo, hi)`` ranges, probabilities):
  :func:`default_spec` reproduces the thesis' magnitudes, :func:`none_spec` has every fault off.
* :func:`sample_world` ``(spec, key, model) -> WorldParams``: one rollout's realised parameters
  (pure, vmappable over keys; :func:`sample_worlds` draws a batch). The :class:`WorldParams`
  record is the rollout's whole world: keep it with the rollout output.
* :func:`apply_world` ``(mjx.Model, WorldParams) -> mjx.Model`` writes the model errors and the
  true terrain into the model fields; :func:`batch_models` vmaps it and returns the ``in_axes``
  tree for ``jax.vmap(rollout, in_axes=(in_axes, ...))`` (MJX notes §C #9).
* :func:`xfrc_applied` gives the per-tick pelvis push wrench (thesis Sec. 6.4.3 push tests).

Model errors (thesis Sec. 6.1: the URDF gave about 40 kg where the robot weighs 48.5 kg; 6.3.1:
joint calibration offsets; Sec. 2: terrain known to the centimetre range):

* total mass: link masses are scaled, then the pelvis/upper-body mass takes the difference to
  ``mass_total`` (the unweighed cables sit in the torso); inertias scale with each body's mass;
  the pelvis CoM moves by ``com_offset``; ``body_subtreemass`` is refreshed. ``body_invweight0``
  and ``dof_invweight0`` (set by ``mj_setConst`` at qpos0; used only for the constraint
  regularisation, i.e. contact softness) are NOT refreshed: with mass changes of +-15 % they
  keep the nominal model's contact impedance, a second-order effect.
* joint calibration offsets ``o``: the controller reads ``q + o`` (sensor model) and its command
  ``c`` drives the true joint to ``c - o``: ``actuator_biasprm[0] = -kp o`` in the position servo
  ``tau = kp (c - o - q) - kv qdot``.
* servo stiffness/damping (``gainprm[0]``, ``biasprm[1:3]``) and torque limits
  (``actuator_forcerange``) scale per joint. ``ModelSpec.ankle_kp_scale`` (off by default) gives
  the four ankle servos their own, wider stiffness range, their damping scaled by its square root
  so a critically damped servo stays critically damped (the ankle stiffness is the least known
  servo parameter: ``experiments/rocking_study.py --stiffness``).
* sole, floor and terrain share the sampled friction (MuJoCo combines geom frictions with max,
  so all contact geoms are set).
* terrain: the plan sees :class:`~jaxwalk.terrain.TerrainParams`; physics gets it perturbed by
  ``TerrainError`` (per-box heights +-2 cm, x shift +-1 cm).
"""

from __future__ import annotations

from typing import Any, NamedTuple, Optional, Tuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk import sensors as S
from jaxwalk import terrain as T
from jaxwalk.robot import element_names
from jaxwalk.types import NOISE_LEVELS, Noise
from jaxwalk.xp import namespace

Array = Any
Range = Tuple[float, float]

MAX_PUSHES = 2
PELVIS_BODY = 1  # body id of pelvis_link (the free-joint body)
N_LEG_JOINTS = 12
ANKLE_JOINTS = (4, 5, 10, 11)  # r/l an_p, an_r in jaxwalk.kinematics.LEG_JOINTS order
ANKLE_KP_SCALE_MAX = 4.0
CONTACT_GEOM_PREFIXES = ("floor", "terrain_", "r_sole_", "l_sole_")


# ---------------------------------------------------------------------------- records

class ModelErrors(NamedTuple):
    mass_total: Array  # () kg, true total mass
    link_mass_scale: Array  # (nbody - 2,) mass factors of the bodies after the pelvis
    com_offset: Array  # (3,) m, pelvis CoM shift in the pelvis frame
    joint_offset: Array  # (12,) rad, encoder reading minus true angle
    kp_scale: Array  # (12,)
    kv_scale: Array  # (12,)
    torque_scale: Array  # (12,) factor on actuator_forcerange
    friction: Array  # () sliding friction of soles, floor, terrain
    sole_stiffness_scale: Array  # () factor on the rubber sole's pitch/roll stiffness and damping


class Pushes(NamedTuple):
    """Up to MAX_PUSHES horizontal pushes on the torso (force 0 = no push)."""

    t: Array  # (P,) s, start
    duration: Array  # (P,) s
    force: Array  # (P, 3) N, world frame
    height: Array  # (P,) m, application point above the pelvis CoM (adds r x F)


class TerrainError(NamedTuple):
    dz: Array  # (8,) m, true minus planned top height per box
    dx: Array  # () m, true minus planned x position of the whole terrain


class WorldParams(NamedTuple):
    """Everything random about one rollout (the replay record)."""

    key: Array  # the rollout's key (raw uint32 key data)
    sensor_key: Array  # key of sensor_init
    sensor: S.SensorParams
    model: ModelErrors
    terrain: T.TerrainParams  # what the footstep planner knows
    terrain_error: TerrainError  # physics = terrain perturbed by this
    pushes: Pushes


# ------------------------------------------------------------------------------ specs

class SensorSpec(NamedTuple):
    """F/T scales multiply the :func:`jaxwalk.sensors.sensor_params` defaults (50 N Fz bursts)."""

    ft_noise_scale: Range = (0.5, 1.5)
    ft_burst_rate: Range = (0.0, 0.4)  # 1/s per foot
    ft_burst_amp_scale: Range = (0.5, 1.0)  # x (20, 20, 50 N, 5, 5, 2 N m): "up to 50 N"
    ft_burst_dur: Range = (0.1, 1.0)  # s: "during almost 1 s" (Sec. 6.4.1)
    ft_shift_rate: Range = (0.0, 0.1)  # 1/s
    ft_shift_amp_scale: Range = (0.0, 1.0)  # x (8, 8, 20 N, 2, 2, 0.8 N m)
    ft_ripple_scale: Range = (0.0, 1.0)  # x (1, 1, 3 N, 0.2, 0.2, 0.05 N m)
    ft_ripple_freq: Range = (3.0, 10.0)  # Hz
    ft_calibrate: bool = True  # ROBOTIS air/ground calibration, eq. (6.3)-(6.5)
    ft_calib_mass: float = S.M_TOTAL_ROBOTIS  # m_total in eq. (6.5), kg
    ft_ground_error: Range = (-25.0, 25.0)  # N, error of the ground average (2 runs differ <= 50 N)
    ft_air_error: Tuple[float, ...] = (2.0, 2.0, 5.0, 0.5, 0.5, 0.2)  # max |air-average error|
    imu_rate: Range = (250.0, 250.0)  # Hz
    imu_noise_scale: Range = (0.5, 1.5)
    imu_gyro_bias: float = 0.005  # rad/s, max |bias| per axis
    imu_acc_bias: float = 0.05  # m/s^2
    imu_drift_rate: Tuple[float, float, float] = (1e-4, 1e-4, 5e-4)  # rad/s max |rate| r, p, y
    imu_drift_rw: float = 1e-4  # rad/sqrt(s)
    joint_offset_to_encoder: bool = True  # encoder reading = true + ModelErrors.joint_offset
    latency: Tuple[int, int] = (0, 1)  # ticks, inclusive, per group (F/T, IMU, encoders)
    breakdown_prob: float = 0.02  # per rollout (thesis 4.3.3: seen on the real robot)
    breakdown_time: Range = (1.0, 10.0)  # s
    breakdown_chain_probs: Tuple[float, float, float] = (0.5, 0.5, 0.0)  # right leg, left leg, IMU


class ModelSpec(NamedTuple):
    mass_total: Optional[Range] = (40.0, 48.5)  # kg (thesis 6.1); None keeps the model's
    link_mass_scale: Range = (0.9, 1.1)
    com_offset: Tuple[float, float, float] = (0.02, 0.01, 0.02)  # m, max |offset|
    joint_offset: float = 0.01  # rad, max |offset| (thesis 6.3.1: re-calibrated after walks)
    kp_scale: Range = (0.8, 1.2)
    kv_scale: Range = (0.8, 1.2)
    torque_scale: Range = (0.8, 1.1)
    friction: Range = (0.6, 1.2)
    # ankle (an_p, an_r) stiffness factor in place of kp_scale, kv x sqrt of it; None: kp_scale.
    # The Gazebo-derived 8000-10000 N m/rad rocks under Table E.7's torque gains, which the real
    # robot ran: its ankle is likely <= 1/4 as stiff (README, rocking finding).
    ankle_kp_scale: Optional[Range] = None
    # rubber sole stiffness factor (assumption, assets/thormang3/build_mjcf.py: 1e6 N/m per foot is a guess
    # within 3x either way); damping scales with it. No effect on the rigid sole.
    sole_stiffness_scale: Range = (0.33, 3.0)
    # a calibrated model's centres (jaxwalk.model_file.CalibratedModel.model_spec; None: the base model's): the
    # fitted servo-loop factor per leg joint, multiplying kp_scale and kv_scale, and the fitted pelvis CoM
    # shift [m] that com_offset's symmetric range is drawn about
    servo_scale: Optional[Tuple[float, ...]] = None
    com_offset_centre: Optional[Tuple[float, float, float]] = None


class TerrainSpec(NamedTuple):
    kind_probs: Tuple[float, ...] = (1.0, 0.0, 0.0, 0.0, 0.0)  # flat, stairs, plateau, slope, rough
    start_x: Range = (0.3, 0.5)
    rise_choices: Tuple[float, ...] = (0.05, 0.10, 0.15)  # thesis Sec. 7.4 / Fig. 3.8
    tread: Range = (0.25, 0.25)
    n_steps: Tuple[int, int] = (2, 4)  # inclusive
    top_length: Range = (0.5, 1.0)
    descend_prob: float = 0.0
    plateau_height: Range = (0.05, 0.05)  # thesis Fig. 7.4
    grade: Range = (0.05, 0.2)
    slope_length: Range = (0.75, 1.5)
    block_length: Range = (0.3, 0.4)
    block_width: Range = (0.2, 0.25)
    block_max_height: Range = (0.02, 0.05)
    n_rows: Tuple[int, int] = (4, 4)
    height_error: float = 0.02  # m, max |error| (thesis Sec. 2: "error in the centimeter range")
    x_error: float = 0.01  # m


class PushSpec(NamedTuple):
    """Thesis Sec. 6.4.2-6.4.3 pushes the standing robot by hand (no magnitude given): pushes of
    up to 60 N for 0.1-0.3 s (<= 18 N s, about 0.37 m/s on 48.5 kg) are an assumption."""

    prob: float = 0.5  # per push slot
    t: Range = (1.0, 8.0)  # s
    duration: Range = (0.1, 0.3)
    force: Range = (0.0, 60.0)  # N, horizontal, heading ~ U(0, 2 pi)
    height: Range = (0.0, 0.3)  # m above the pelvis CoM


class WorldSpec(NamedTuple):
    sensor: SensorSpec = SensorSpec()
    model: ModelSpec = ModelSpec()
    terrain: TerrainSpec = TerrainSpec()
    pushes: PushSpec = PushSpec()


def default_spec(terrain: TerrainSpec = TerrainSpec()) -> WorldSpec:
    """Thesis magnitudes for every fault and model error, on ``terrain``."""
    return WorldSpec(terrain=terrain)


def none_spec(terrain: TerrainSpec = TerrainSpec(height_error=0.0, x_error=0.0)) -> WorldSpec:
    """All faults off: nominal model, ideal sensors (encoders still quantise), no pushes, the
    terrain exactly as planned."""
    z = (0.0, 0.0)
    one = (1.0, 1.0)
    sensor = SensorSpec(
        ft_noise_scale=z, ft_burst_rate=z, ft_burst_amp_scale=z, ft_shift_rate=z,
        ft_shift_amp_scale=z, ft_ripple_scale=z, ft_calibrate=False, ft_ground_error=z,
        ft_air_error=(0.0,) * 6, imu_rate=(1.0 / S.DT,) * 2, imu_noise_scale=z, imu_gyro_bias=0.0,
        imu_acc_bias=0.0, imu_drift_rate=(0.0,) * 3, imu_drift_rw=0.0,
        joint_offset_to_encoder=True, latency=(0, 0), breakdown_prob=0.0)
    model = ModelSpec(mass_total=None, link_mass_scale=one, com_offset=(0.0,) * 3,
                      joint_offset=0.0, kp_scale=one, kv_scale=one, torque_scale=one, friction=one,
                      sole_stiffness_scale=one)
    return WorldSpec(sensor=sensor, model=model, terrain=terrain._replace(height_error=0.0, x_error=0.0),
                     pushes=PushSpec(prob=0.0))


def level_spec(sensor: Noise | str = Noise.NONE, model_errors: Noise | str = Noise.NONE,
               terrain_error: Noise | str = Noise.NONE, pushes: Noise | str = Noise.NONE,
               ankle_kp_scale: Optional[Range] = None) -> WorldSpec:
    """A WorldSpec with each distribution at a :class:`jaxwalk.types.Noise` level: ``"thesis"`` takes it from
    :func:`default_spec` (the thesis magnitudes), ``"none"`` from :func:`none_spec` (off).

    ``terrain_error`` decides only whether the physics sees the planned terrain perturbed (+-2 cm
    heights, +-1 cm position); the planned terrain is the scenario's. ``ankle_kp_scale = (lo, hi)``
    widens the ankle servos' stiffness range on top of ``model_errors``
    (:attr:`ModelSpec.ankle_kp_scale`)."""
    levels = dict(sensor=sensor, model_errors=model_errors, terrain_error=terrain_error, pushes=pushes)
    bad = {k: v for k, v in levels.items() if v not in NOISE_LEVELS}
    if bad:
        raise ValueError(f"levels {bad}: expected one of {NOISE_LEVELS}")
    thesis, none = default_spec(), none_spec()
    pick = lambda level: thesis if level == Noise.THESIS else none  # noqa: E731
    model = pick(model_errors).model
    if ankle_kp_scale is not None:
        model = model._replace(ankle_kp_scale=tuple(float(a) for a in ankle_kp_scale))
    return WorldSpec(sensor=pick(sensor).sensor, model=model, terrain=pick(terrain_error).terrain,
                     pushes=pick(pushes).pushes)


def thesis_terrains(**kw) -> TerrainSpec:
    """The thesis' test terrains mixed: stairs of 5/10/15 cm x 25 cm, the 5 cm plateau, slopes."""
    d = dict(kind_probs=(0.25, 0.35, 0.2, 0.2, 0.0))
    d.update(kw)
    return TerrainSpec(**d)


def check_spec(spec: WorldSpec) -> None:
    """Host-side validation: ranges ordered, probabilities in [0, 1], sizes within 8 boxes."""
    def walk(obj, prefix):
        for name, v in obj._asdict().items():
            path = f"{prefix}.{name}"
            if name in ("mass_total", "ankle_kp_scale", "servo_scale", "com_offset_centre") and v is None:
                continue
            if isinstance(v, tuple) and len(v) == 2 and all(isinstance(a, (int, float)) for a in v) \
                    and name not in ("latency",) and not name.endswith("_probs"):
                if v[0] > v[1]:
                    raise ValueError(f"{path} = {v}: lower bound above upper bound")
            if name.endswith("prob") and not 0.0 <= v <= 1.0:
                raise ValueError(f"{path} = {v} must lie in [0, 1]")
            if name.endswith("_probs") and (min(v) < 0 or sum(v) <= 0):
                raise ValueError(f"{path} = {v} must be >= 0 with a positive sum")

    for part in ("sensor", "model", "terrain", "pushes"):
        walk(getattr(spec, part), f"spec.{part}")
    s, t = spec.sensor, spec.terrain
    if not (0 <= s.latency[0] <= s.latency[1] < S.LATENCY_BUFFER):
        raise ValueError(f"spec.sensor.latency = {s.latency} must satisfy 0 <= lo <= hi <= "
                         f"{S.LATENCY_BUFFER - 1}")
    if not (1 <= t.n_steps[0] <= t.n_steps[1] <= T.N_BOXES):
        raise ValueError(f"spec.terrain.n_steps = {t.n_steps} must lie in [1, {T.N_BOXES}]")
    if not (1 <= t.n_rows[0] <= t.n_rows[1] <= T.N_BOXES // 2):
        raise ValueError(f"spec.terrain.n_rows = {t.n_rows} must lie in [1, {T.N_BOXES // 2}]")
    if len(t.kind_probs) != len(T.KINDS):
        raise ValueError(f"spec.terrain.kind_probs needs {len(T.KINDS)} entries {T.KINDS}")
    if abs(t.grade[1]) >= 1 or abs(t.grade[0]) >= 1:
        raise ValueError(f"spec.terrain.grade = {t.grade} must be < 1 in magnitude")
    if spec.model.mass_total is not None and spec.model.mass_total[0] <= 0:
        raise ValueError(f"spec.model.mass_total = {spec.model.mass_total} kg must be > 0")
    a = spec.model.ankle_kp_scale
    if a is not None and not (len(a) == 2 and 0.0 < a[0] <= a[1] <= ANKLE_KP_SCALE_MAX):
        raise ValueError(f"spec.model.ankle_kp_scale = {a} must satisfy 0 < lo <= hi <= {ANKLE_KP_SCALE_MAX}")


# ------------------------------------------------------------------------------ sampling

def _u(key, rng, shape=()):
    lo, hi = rng
    return jax.random.uniform(key, shape, minval=lo, maxval=hi)


def _sym(key, amax, shape=()):
    return jnp.asarray(amax) * jax.random.uniform(key, shape, minval=-1.0, maxval=1.0)


def _raw_key(key):
    if jnp.issubdtype(key.dtype, jax.dtypes.prng_key):
        return jax.random.key_data(key)
    return key


def sample_model_errors(spec: ModelSpec, key, model) -> ModelErrors:
    nb = np.shape(model.body_mass)[0]
    k = jax.random.split(key, 8)
    link = _u(k[0], spec.link_mass_scale, (nb - 2,))
    mass = (jnp.sum(jnp.asarray(model.body_mass)) if spec.mass_total is None
            else _u(k[1], spec.mass_total))
    kp = _u(k[4], spec.kp_scale, (N_LEG_JOINTS,))
    kv = _u(k[5], spec.kv_scale, (N_LEG_JOINTS,))
    if spec.ankle_kp_scale is not None:  # own stream (fold_in), so the other draws are unchanged
        ka = _u(jax.random.fold_in(key, 8), spec.ankle_kp_scale, (len(ANKLE_JOINTS),))
        idx = jnp.asarray(ANKLE_JOINTS)
        kp = kp.at[idx].set(ka)
        kv = kv.at[idx].multiply(jnp.sqrt(ka))
    if spec.servo_scale is not None:  # a calibrated model's per-joint centre (no draw: the streams stay)
        kp = kp * jnp.asarray(spec.servo_scale, kp.dtype)
        kv = kv * jnp.asarray(spec.servo_scale, kv.dtype)
    com = _sym(k[2], spec.com_offset, (3,))
    if spec.com_offset_centre is not None:
        com = com + jnp.asarray(spec.com_offset_centre, com.dtype)
    return ModelErrors(
        mass_total=mass, link_mass_scale=link, com_offset=com,
        joint_offset=_sym(k[3], spec.joint_offset, (N_LEG_JOINTS,)),
        kp_scale=kp, kv_scale=kv,
        torque_scale=_u(k[6], spec.torque_scale, (N_LEG_JOINTS,)),
        friction=_u(k[7], spec.friction),
        # own stream (fold_in), so the other draws are unchanged; log-uniform over the factor range
        sole_stiffness_scale=jnp.exp(_u(jax.random.fold_in(key, 9), tuple(np.log(spec.sole_stiffness_scale)))))


def sole_dofs(model) -> Tuple[np.ndarray, np.ndarray]:
    """(joint ids, dof addresses) of the rubber sole's hinges; empty for the rigid sole."""
    names = element_names(model, "jnt")
    jid = np.array([i for i, n in enumerate(names) if n.endswith(("_sole_pitch", "_sole_roll"))], int)
    return jid, (np.asarray(model.jnt_dofadr)[jid].astype(int) if jid.size else jid)


def sample_sensor_params(spec: SensorSpec, key, model, errors: ModelErrors) -> S.SensorParams:
    """Sensor parameters of one rollout; the F/T air wrench and the eq. (6.5) scale follow the
    rollout's true masses (``errors``)."""
    base = S.sensor_params()  # defaults (amplitude vectors)
    k = jax.random.split(key, 20)
    bm = jnp.asarray(model.body_mass)
    bm = bm * jnp.concatenate([jnp.ones(2, bm.dtype), errors.link_mass_scale.astype(bm.dtype)])
    air_true = S.ft_air_wrench(*S.foot_inertials(model, bm))
    g = -float(np.asarray(model.opt.gravity)[2]) if hasattr(model, "opt") else 9.81
    if spec.ft_calibrate:
        scale = S.ft_calibration_scale(spec.ft_calib_mass, errors.mass_total * g,
                                       _u(k[0], spec.ft_ground_error))
        air = air_true + _sym(k[1], spec.ft_air_error, (2, 6))
    else:
        scale, air = jnp.ones(()), air_true
    imu_noise = _u(k[2], spec.imu_noise_scale)
    lat = jax.random.randint(k[3], (3,), spec.latency[0], spec.latency[1] + 1)
    broken = jax.random.uniform(k[4]) < spec.breakdown_prob
    t_break = jnp.where(broken, _u(k[5], spec.breakdown_time), jnp.inf)
    chain = jax.random.choice(k[6], 3, p=jnp.asarray(spec.breakdown_chain_probs) /
                              max(sum(spec.breakdown_chain_probs), 1e-12))
    enc_offset = errors.joint_offset if spec.joint_offset_to_encoder else jnp.zeros(N_LEG_JOINTS)
    return S.SensorParams(
        dt=jnp.asarray(S.DT), ft_scale=jnp.asarray(scale), ft_air=air,
        ft_noise_std=base.ft_noise_std * _u(k[7], spec.ft_noise_scale),
        ft_burst_rate=_u(k[8], spec.ft_burst_rate),
        ft_burst_amp=base.ft_burst_amp * _u(k[9], spec.ft_burst_amp_scale),
        ft_burst_dur=jnp.asarray(spec.ft_burst_dur, jnp.float32),
        ft_shift_rate=_u(k[10], spec.ft_shift_rate),
        ft_shift_amp=base.ft_shift_amp * _u(k[11], spec.ft_shift_amp_scale),
        ft_ripple_amp=base.ft_ripple_amp * _u(k[12], spec.ft_ripple_scale),
        ft_ripple_freq=_u(k[13], spec.ft_ripple_freq), ft_limit=jnp.asarray(base.ft_limit),
        imu_rate=_u(k[14], spec.imu_rate), imu_quat_noise=base.imu_quat_noise * imu_noise,
        imu_gyro_noise=base.imu_gyro_noise * imu_noise, imu_acc_noise=base.imu_acc_noise * imu_noise,
        imu_gyro_bias=_sym(k[15], spec.imu_gyro_bias, (3,)),
        imu_acc_bias=_sym(k[16], spec.imu_acc_bias, (3,)),
        imu_drift_rate=_sym(k[17], spec.imu_drift_rate, (3,)),
        imu_drift_rw=jnp.asarray(spec.imu_drift_rw, jnp.float32),
        enc_resolution=jnp.asarray(S.ENCODER_RESOLUTION, jnp.float32), enc_offset=enc_offset,
        latency=lat.astype(jnp.int32), breakdown_time=t_break,
        breakdown_mask=jax.nn.one_hot(chain, 3) * broken)


def sample_terrain(spec: TerrainSpec, key) -> Tuple[T.TerrainParams, TerrainError]:
    k = jax.random.split(key, 16)
    p = jnp.asarray(spec.kind_probs, jnp.float32)
    kind = jax.random.choice(k[0], len(T.KINDS), p=p / jnp.sum(p))
    rise = jax.random.choice(k[1], jnp.asarray(spec.rise_choices, jnp.float32))
    rise = jnp.where(kind == T.PLATEAU, _u(k[2], spec.plateau_height), rise)
    bmax = _u(k[3], spec.block_max_height)
    tp = T.TerrainParams(
        kind=kind.astype(jnp.int32), start_x=_u(k[4], spec.start_x), rise=rise,
        tread=_u(k[5], spec.tread),
        n_steps=jax.random.randint(k[6], (), spec.n_steps[0], spec.n_steps[1] + 1),
        top_length=_u(k[7], spec.top_length),
        descend=(jax.random.uniform(k[8]) < spec.descend_prob).astype(jnp.float32),
        grade=_u(k[9], spec.grade), slope_length=_u(k[10], spec.slope_length),
        block_length=_u(k[11], spec.block_length), block_width=_u(k[12], spec.block_width),
        block_heights=T.rough_heights(k[13], bmax),
        n_rows=jax.random.randint(k[14], (), spec.n_rows[0], spec.n_rows[1] + 1))
    kd, kx = jax.random.split(k[15])
    err = TerrainError(dz=_sym(kd, spec.height_error, (T.N_BOXES,)), dx=_sym(kx, spec.x_error))
    return tp, err


def sample_pushes(spec: PushSpec, key) -> Pushes:
    k = jax.random.split(key, 6)
    P = MAX_PUSHES
    on = jax.random.uniform(k[0], (P,)) < spec.prob
    mag = _u(k[1], spec.force, (P,)) * on
    head = jax.random.uniform(k[2], (P,), minval=0.0, maxval=2 * jnp.pi)
    force = jnp.stack([mag * jnp.cos(head), mag * jnp.sin(head), jnp.zeros(P)], -1)
    return Pushes(t=_u(k[3], spec.t, (P,)), duration=_u(k[4], spec.duration, (P,)), force=force,
                  height=_u(k[5], spec.height, (P,)))


def sample_world(spec: WorldSpec, key, model) -> WorldParams:
    """One rollout's world from ``key`` (pure; vmap over keys). ``model`` (MjModel or mjx.Model,
    the nominal model the world applies to) gives the masses for the calibration and shapes.
    ``spec`` is static configuration (close over it; do not pass it as a traced argument)."""
    key = _raw_key(jnp.asarray(key) if not isinstance(key, jax.Array) else key)
    km, ks, kt, kp, kinit = jax.random.split(key, 5)
    errors = sample_model_errors(spec.model, km, model)
    sensor = sample_sensor_params(spec.sensor, ks, model, errors)
    tp, terr = sample_terrain(spec.terrain, kt)
    return WorldParams(key=key, sensor_key=kinit, sensor=sensor, model=errors, terrain=tp,
                       terrain_error=terr, pushes=sample_pushes(spec.pushes, kp))


def sample_worlds(spec: WorldSpec, key, model, n: int) -> WorldParams:
    """A batch of ``n`` worlds (leading axis n), world i from ``fold_in(key, i)``: world i of a
    batch of any size is the same, so it can be re-sampled alone for a replay."""
    check_spec(spec)
    keys = jax.vmap(lambda i: jax.random.fold_in(_raw_key(key), i))(jnp.arange(n))
    return jax.vmap(lambda k: sample_world(spec, k, model))(keys)


def world_at(worlds: WorldParams, i) -> WorldParams:
    """World ``i`` of a batch (the record of one rollout)."""
    return jax.tree.map(lambda x: x[i], worlds)


# ------------------------------------------------------------------------------ applying

def planned_terrain(world: WorldParams) -> T.Terrain:
    """The terrain the planner knows (footsteps, bypass points, foothold checks)."""
    return T.make_terrain(world.terrain)


def true_terrain(world: WorldParams) -> T.Terrain:
    """The terrain physics sees: planned boxes perturbed by the world's terrain error."""
    return T.perturb(T.make_terrain(world.terrain), world.terrain_error.dz, world.terrain_error.dx)


def _set(xp, a, idx, v):
    if xp is np:
        a = np.array(a)
        a[idx] = v
        return a
    return a.at[idx].set(v)


def _subtree_matrix(model) -> np.ndarray:
    parent = np.asarray(model.body_parentid)
    nb = parent.shape[0]
    A = np.zeros((nb, nb))
    for j in range(nb):
        i = j
        while True:
            A[i, j] = 1.0
            if i == 0:
                break
            i = parent[i]
    return A


def _contact_geom_ids(model) -> np.ndarray:
    names = element_names(model, "geom")
    return np.array([i for i, n in enumerate(names) if n.startswith(CONTACT_GEOM_PREFIXES)])


def model_error_fields(model, errors: ModelErrors) -> dict:
    """Model fields with the model errors written in (see the module docstring)."""
    xp = namespace(model.body_mass, *errors)
    bm = xp.asarray(model.body_mass)
    nb = bm.shape[0]
    scale = xp.concatenate([xp.ones(2), xp.asarray(errors.link_mass_scale)])
    m = bm * scale
    pelvis = errors.mass_total - (xp.sum(m) - m[PELVIS_BODY])
    m = _set(xp, m, PELVIS_BODY, pelvis)
    ratio = m / xp.where(bm > 0, bm, 1.0)
    dt = model.body_mass.dtype
    ipos = xp.asarray(model.body_ipos)
    ipos = _set(xp, ipos, PELVIS_BODY, ipos[PELVIS_BODY] + xp.asarray(errors.com_offset))
    A = _subtree_matrix(model)
    assert A.shape == (nb, nb)
    kp0 = xp.asarray(model.actuator_gainprm)[:N_LEG_JOINTS, 0]
    kp = kp0 * errors.kp_scale
    gain = _set(xp, xp.asarray(model.actuator_gainprm), (slice(0, N_LEG_JOINTS), 0), kp)
    bias = xp.asarray(model.actuator_biasprm)
    kv = bias[:N_LEG_JOINTS, 2] * errors.kv_scale
    bias = _set(xp, bias, (slice(0, N_LEG_JOINTS), 0), -kp * errors.joint_offset)
    bias = _set(xp, bias, (slice(0, N_LEG_JOINTS), 1), -kp)
    bias = _set(xp, bias, (slice(0, N_LEG_JOINTS), 2), kv)
    fr = xp.asarray(model.actuator_forcerange)
    fr = _set(xp, fr, slice(0, N_LEG_JOINTS), fr[:N_LEG_JOINTS] * xp.asarray(errors.torque_scale)[:, None])
    gid = _contact_geom_ids(model)
    fric = _set(xp, xp.asarray(model.geom_friction), (gid, 0), errors.friction)
    jid, did = sole_dofs(model)
    stiff, damp = xp.asarray(model.jnt_stiffness), xp.asarray(model.dof_damping)
    if jid.size:
        stiff = _set(xp, stiff, jid, stiff[jid] * errors.sole_stiffness_scale)
        damp = _set(xp, damp, did, damp[did] * errors.sole_stiffness_scale)
    out = dict(body_mass=m, body_inertia=xp.asarray(model.body_inertia) * ratio[:, None],
               body_ipos=ipos, body_subtreemass=xp.asarray(A) @ m, actuator_gainprm=gain,
               actuator_biasprm=bias, actuator_forcerange=fr, geom_friction=fric,
               jnt_stiffness=stiff, dof_damping=damp)
    return {k: (v.astype(getattr(model, k).dtype) if xp is not np else np.asarray(v, dt))
            for k, v in out.items()}


def world_fields(model, world: WorldParams) -> dict:
    """All model fields a world changes (model errors + true terrain)."""
    f = model_error_fields(model, world.model)
    f.update(T.terrain_fields(model, true_terrain(world)))
    return f


def apply_world(model, world: WorldParams):
    """``model`` with one world's errors and true terrain: a new mjx.Model (pure, vmappable with
    the model closed over), or an MjModel modified in place (MuJoCo C replays and checks).

    MuJoCo C bounds the world body's geoms at compile time, so on an MjModel the moved terrain
    boxes are not collided with: build it with ``jaxwalk.robot.load_model(variant,
    terrain=true_terrain(world))`` first (this call then rewrites the same terrain values).
    """
    f = world_fields(model, world)
    if isinstance(model.body_mass, np.ndarray):
        for k, v in f.items():
            getattr(model, k)[:] = v
        return model
    return model.tree_replace(f)


def batch_models(model, worlds: WorldParams):
    """``(batched mjx.Model, in_axes)`` for a batch of worlds: only the changed fields get a
    leading batch axis; use ``jax.vmap(f, in_axes=(in_axes, ...))(batched, ...)``."""
    fields = jax.vmap(lambda w: world_fields(model, w))(worlds)
    batched = model.tree_replace(fields)
    in_axes = jax.tree.map(lambda _: None, model).tree_replace({k: 0 for k in fields})
    return batched, in_axes


def model_in_axes(model):
    """The ``in_axes`` tree of :func:`batch_models` without building the batch."""
    keys = ("body_mass", "body_inertia", "body_ipos", "body_subtreemass", "actuator_gainprm",
            "actuator_biasprm", "actuator_forcerange", "geom_friction", "jnt_stiffness", "dof_damping",
            "geom_pos", "geom_size",
            "geom_quat", "geom_rbound", "geom_aabb")
    return jax.tree.map(lambda _: None, model).tree_replace({k: 0 for k in keys})


# ------------------------------------------------------------------------------ pushes

def push_wrench(pushes: Pushes, t):
    """(6,) world wrench (force, torque about the pelvis CoM) of the active pushes at time t."""
    xp = namespace(*pushes, t)
    active = (t >= pushes.t) & (t < pushes.t + pushes.duration)
    f = pushes.force * active[..., None]
    r = xp.stack([0.0 * pushes.height, 0.0 * pushes.height, pushes.height], -1)
    tau = xp.cross(r, f)
    return xp.concatenate([xp.sum(f, axis=-2), xp.sum(tau, axis=-2)], -1)


def xfrc_applied(pushes: Pushes, t, nbody: int, body: int = PELVIS_BODY):
    """``Data.xfrc_applied`` (nbody, 6) for tick time t: the push wrench on the pelvis body."""
    xp = namespace(*pushes, t)
    w = push_wrench(pushes, t)
    z = xp.zeros((nbody, 6), dtype=w.dtype)
    return _set(xp, z, body, w)
