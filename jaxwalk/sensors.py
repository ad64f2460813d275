"""Sensor fault models: F/T (thesis Sec. 6.4.1, Fig. 6.10, eq. 6.3-6.5), IMU, encoders, latency,
communication breakdown (thesis Sec. 4.3.3). JAX only (the NumPy runtime reads real sensors).

One pure per-tick function maps the true readings of the simulator
(:func:`jaxwalk.robot.true_measurements`) to what the controller receives::

    state = sensor_init(params, key)
    state, measured = sensor_step(state, true, params, tick)      # inside lax.scan, 8 ms ticks

Every random draw of tick ``k`` comes from ``fold_in(state.key, k)`` (or from a key passed
instead of the tick), so a rollout is replayed exactly from its ``(params, key)`` record; every
parameter is an array leaf of :class:`SensorParams`, so ``jax.vmap`` mixes thousands of sensor
worlds in one batch. All shapes are fixed (latency through a ring buffer of ``LATENCY_BUFFER``
ticks).

Pipeline of one tick (each stage off when its parameters are zero):

1. F/T, per foot and channel, in the ``*_foot_ft_link`` frame (z down, loaded foot Fz > 0):
   ``W_meas = clip(s * (W_true - W_air) + n + b + d + r)``. ``W_air`` is the air reading
   subtracted by the calibration (eq. 6.3: the hanging foot's weight plus the air-calibration
   error), ``s`` the shared scale of eq. 6.5 (:func:`ft_calibration_scale`); ``n`` white noise;
   ``b`` "torque on" A/D bursts (Poisson arrivals, a constant offset up to ``ft_burst_amp`` for
   ``U(ft_burst_dur)`` s: thesis "up to 50 N during almost 1 s"); ``d`` sudden mean shifts
   (Poisson arrivals, each replaces the offset by ``U(-ft_shift_amp, ft_shift_amp)``: "the mean
   value of the signals sometimes suddenly changed"); ``r`` power-supply ripple
   ``A sin(2 pi f t + phi)`` ("smaller and regular oscillations ... due to the capacitors of
   the power supply"). Clipping at ``|F| <= 2000 N``, ``|T| <= 300 N m`` as ROBOTIS ``process()``.
2. IMU: sample-and-hold at ``imu_rate``; orientation ``q = q_drift * q_true * q_noise`` with a
   slow world-frame drift (constant rate + random walk); gyro/accelerometer bias + white noise.
3. Encoders: ``round((q_true + offset) / res) * res``, DYNAMIXEL PRO H54 ``2 pi / 1,003,846`` rad
   (the calibration offsets of thesis Sec. 6.3.1: the reading is offset from the true angle).
4. Latency: F/T, IMU and encoder values reach the controller ``latency[i]`` ticks late.
5. Breakdown (thesis Sec. 4.3.3): from ``breakdown_time`` on, the chains in ``breakdown_mask``
   (right leg = F/T right + right-leg encoders, left leg, IMU) keep their last value.

Magnitudes not given by the thesis (channels other than Fz, ripple, IMU) are stated as
assumptions in :func:`sensor_params`.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk.robot import element_names
from jaxwalk.rotation import quat_from_rotvec, quat_mul, quat_normalize
from jaxwalk.types import Measurements

Array = Any

DT = 0.008  # s, control tick (ROBOTIS TIME_UNIT)
LATENCY_BUFFER = 8  # ring-buffer slots: latencies 0..7 ticks (0..56 ms)
ENCODER_PULSES_PER_REV = 1_003_846  # DYNAMIXEL PRO H54 (H54-100/200-S500-R)
ENCODER_RESOLUTION = 2.0 * math.pi / ENCODER_PULSES_PER_REV  # rad/pulse, 6.26e-6
FT_FORCE_LIMIT = 2000.0  # N, ROBOTIS process() clipping (ROBOTIS_STACK §1.5)
FT_TORQUE_LIMIT = 300.0  # N m
G_ROBOTIS = 9.8  # m/s^2, the g of the ROBOTIS calibration code (eq. 6.5, ROBOTIS_STACK §5.7)
M_TOTAL_ROBOTIS = 48.5  # kg, m_total of eq. 6.5 as set on Johnny #5 (thesis Sec. 6.4.1)
FOOT_BODIES = ("r_leg_foot_link", "l_leg_foot_link")
# Measurement chains for the breakdown mask (thesis 4.3.3: encoders + F/T of one leg share a bus).
RIGHT_LEG, LEFT_LEG, IMU = 0, 1, 2


class SensorParams(NamedTuple):
    """Parameters of one rollout's sensors (every leaf an array; vmap over a leading axis).

    F/T arrays of shape (6,) are per channel (Fx, Fy, Fz [N], Tx, Ty, Tz [N m]) and shared by
    both feet; (2, 6) arrays are [right, left].
    """

    dt: Array  # () s, control tick
    ft_scale: Array  # () shared calibration scale (eq. 6.5 estimate over truth), 1 = perfect
    ft_air: Array  # (2, 6) air wrench subtracted by the calibration (eq. 6.3)
    ft_noise_std: Array  # (6,) white-noise std per tick
    ft_burst_rate: Array  # () 1/s, burst arrival rate per foot ("torque on" A/D disturbances)
    ft_burst_amp: Array  # (6,) max |burst offset|; offsets ~ U(-amp, amp)
    ft_burst_dur: Array  # (2,) s, burst duration ~ U(min, max)
    ft_shift_rate: Array  # () 1/s, arrival rate of sudden mean shifts per foot
    ft_shift_amp: Array  # (6,) max |mean shift|; shift ~ U(-amp, amp)
    ft_ripple_amp: Array  # (6,) power-supply ripple amplitude
    ft_ripple_freq: Array  # () Hz
    ft_limit: Array  # (2,) clipping |F| [N], |T| [N m]
    imu_rate: Array  # () Hz, IMU update rate (sample and hold)
    imu_quat_noise: Array  # () rad, std of the orientation noise (rotation vector per axis)
    imu_gyro_noise: Array  # () rad/s
    imu_acc_noise: Array  # () m/s^2
    imu_gyro_bias: Array  # (3,) rad/s
    imu_acc_bias: Array  # (3,) m/s^2
    imu_drift_rate: Array  # (3,) rad/s, constant orientation drift (world-frame rotation vector)
    imu_drift_rw: Array  # () rad/sqrt(s), orientation random walk
    enc_resolution: Array  # () rad per pulse (0 = no quantisation)
    enc_offset: Array  # (12,) rad, joint calibration offsets (reading = true + offset)
    latency: Array  # (3,) int32 ticks [F/T, IMU, encoders], each < LATENCY_BUFFER
    breakdown_time: Array  # () s, communication breakdown time (inf = never)
    breakdown_mask: Array  # (3,) 0/1 [right leg, left leg, IMU] chains frozen at breakdown


class FTFaultState(NamedTuple):
    remaining: Array  # (2,) int32 ticks left of the current burst per foot
    burst: Array  # (2, 6) offset of the current burst
    shift: Array  # (2, 6) current mean shift
    phase: Array  # (2, 6) rad, ripple phase


class SensorState(NamedTuple):
    key: Array  # base key of the per-tick draws
    tick: Array  # int32, ticks done
    ft: FTFaultState
    imu_phase: Array  # () fraction of an IMU period since the last sample (>= 1: sample now)
    imu_held: Array  # (10,) last IMU sample: quat (4), gyro (3), acc (3)
    drift: Array  # (3,) rad, accumulated orientation drift (rotation vector, world frame)
    buffer: Measurements  # ring buffer, leaves (LATENCY_BUFFER, ...)
    last: Measurements  # last output (held after a breakdown)


# ------------------------------------------------------------------------------ parameters

def ft_air_wrench(foot_mass, foot_com, g: float = 9.81):
    """Reading of a hanging, level foot's F/T sensor (true_measurements convention), (..., 6).

    The air reading of eq. 6.3: the sensor carries the foot below it. The reading is the wrench
    the ankle exerts on the foot in the ``*_foot_ft_link`` frame (the foot frame turned by
    Rx(pi): x forward, y right, z down; a loaded foot reads Fz > 0). The foot's weight is
    ``W = (0, 0, +m g)`` there, acting at ``c_s = (c_x, -c_y, -c_z)``; at rest the ankle holds
    ``-W`` with torque ``-(c_s x W) = (c_y m g, c_x m g, 0)``. ``foot_com`` is the foot link's CoM
    in its own frame (MuJoCo ``body_ipos``), (..., 3). Checked against MuJoCo's mj_inverse in
    tests/test_sensors.py.
    """
    xp = jnp if isinstance(foot_mass, jax.Array) or isinstance(foot_com, jax.Array) else np
    m = xp.asarray(foot_mass)
    c = xp.asarray(foot_com)
    G = m * g
    z = xp.zeros_like(G)
    return xp.stack([z, z, -G, c[..., 1] * G, c[..., 0] * G, z], axis=-1)


def ft_calibration_scale(m_total_code, true_load, ground_error=0.0, g: float = G_ROBOTIS):
    """Shared scale of eq. (6.5) relative to a perfect calibration.

    ``alpha = m_total g / (F~gnd_l + F~gnd_r - F~air_l - F~air_r)``. The true denominator (what
    the sensors would read with no disturbance) is ``true_load`` [N], the true weight change
    between air and ground: the robot's weight m_true g. ``ground_error`` [N] is the error of the
    averaged ground readings (A/D disturbances during the 2 s average; thesis Sec. 7.1: two
    calibrations in a row differ by up to 50 N). Returns ``s`` with ``W_scaled = s (W - W_air)``.
    """
    return m_total_code * g / (true_load + ground_error)


def sensor_params(model=None, **overrides) -> SensorParams:
    """Default sensor parameters: the magnitudes of thesis Sec. 6.4.1 ("torque on" mode).

    Thesis figures: bursts up to 50 N on Fz lasting up to about 1 s (Sec. 6.4.1, Fig. 6.10);
    calibration repeatability 50 N (Sec. 7.1: here a perfect calibration, ``ft_scale = 1``; the
    randomisation spec samples the error). Assumptions where the thesis gives no number: white
    noise 3 N on Fz, 2 N on Fx/Fy, 0.3 N m on Tx/Ty, 0.1 N m on Tz; bursts/shifts on the other
    channels with 40 % of the Fz amplitude (Fx, Fy) and 5 N m (Tx, Ty, i.e. 50 N at 0.1 m),
    2 N m (Tz); one burst per foot every 5 s on average; a mean shift every 20 s up to 20 N;
    ripple 3 N at 5 Hz. IMU (MicroStrain 3DM-GX3/GX4 data-sheet order): 250 Hz, 0.002 rad
    orientation noise, 0.002 rad/s gyro and 0.02 m/s^2 accelerometer noise, no bias, no drift
    by default. Encoders 2 pi / 1,003,846 rad. No latency, no breakdown.

    ``model`` (MjModel or mjx.Model) gives the feet masses/CoMs for the air wrench (eq. 6.3);
    without a model the air wrench is 0 (the raw reading of a zeroed sensor).
    """
    f = np.float32
    if model is not None:
        air = ft_air_wrench(*foot_inertials(model, np.asarray(model.body_mass)))
    else:
        air = np.zeros((2, 6))
    amp = np.array([20.0, 20.0, 50.0, 5.0, 5.0, 2.0])
    p = dict(
        dt=DT, ft_scale=1.0, ft_air=air,
        ft_noise_std=[2.0, 2.0, 3.0, 0.3, 0.3, 0.1],
        ft_burst_rate=0.2, ft_burst_amp=amp, ft_burst_dur=[0.1, 1.0],
        ft_shift_rate=0.05, ft_shift_amp=0.4 * amp,
        ft_ripple_amp=[1.0, 1.0, 3.0, 0.2, 0.2, 0.05], ft_ripple_freq=5.0,
        ft_limit=[FT_FORCE_LIMIT, FT_TORQUE_LIMIT],
        imu_rate=250.0, imu_quat_noise=0.002, imu_gyro_noise=0.002, imu_acc_noise=0.02,
        imu_gyro_bias=np.zeros(3), imu_acc_bias=np.zeros(3), imu_drift_rate=np.zeros(3),
        imu_drift_rw=0.0, enc_resolution=ENCODER_RESOLUTION, enc_offset=np.zeros(12),
        latency=[0, 0, 0], breakdown_time=np.inf, breakdown_mask=[0.0, 0.0, 0.0],
    )
    unknown = set(overrides) - set(SensorParams._fields)
    if unknown:
        raise ValueError(f"unknown sensor parameters {sorted(unknown)}")
    p.update(overrides)
    out = {k: np.asarray(v, dtype=np.int32 if k == "latency" else f) for k, v in p.items()}
    params = SensorParams(**out)
    check_sensor_params(params)
    return params


def ideal_sensor_params(model=None, **overrides) -> SensorParams:
    """All faults off: exact calibration, no noise/bursts/shifts/ripple/bias/drift/latency,
    no breakdown, IMU at every tick. Encoders still quantise unless ``enc_resolution=0``."""
    z6 = np.zeros(6)
    p = dict(ft_noise_std=z6, ft_burst_rate=0.0, ft_burst_amp=z6, ft_shift_rate=0.0,
             ft_shift_amp=z6, ft_ripple_amp=z6, imu_quat_noise=0.0, imu_gyro_noise=0.0,
             imu_acc_noise=0.0, imu_rate=1.0 / DT)
    p.update(overrides)
    return sensor_params(model, **p)


def check_sensor_params(p: SensorParams) -> None:
    """Host-side validation of concrete parameters (any leading batch axes); clear errors."""
    def arr(name):
        return np.asarray(getattr(p, name))

    shapes = dict(dt=(), ft_scale=(), ft_air=(2, 6), ft_noise_std=(6,), ft_burst_rate=(),
                  ft_burst_amp=(6,), ft_burst_dur=(2,), ft_shift_rate=(), ft_shift_amp=(6,),
                  ft_ripple_amp=(6,), ft_ripple_freq=(), ft_limit=(2,), imu_rate=(),
                  imu_quat_noise=(), imu_gyro_noise=(), imu_acc_noise=(), imu_gyro_bias=(3,),
                  imu_acc_bias=(3,), imu_drift_rate=(3,), imu_drift_rw=(), enc_resolution=(),
                  enc_offset=(12,), latency=(3,), breakdown_time=(), breakdown_mask=(3,))
    for name, shp in shapes.items():
        a = arr(name)
        if a.shape[a.ndim - len(shp):] != shp:
            raise ValueError(f"SensorParams.{name} has shape {a.shape}, expected (..., {shp})")
    for name in ("ft_noise_std", "ft_burst_rate", "ft_burst_amp", "ft_shift_rate", "ft_shift_amp",
                 "ft_ripple_amp", "imu_quat_noise", "imu_gyro_noise", "imu_acc_noise",
                 "imu_drift_rw", "enc_resolution"):
        if np.any(arr(name) < 0):
            raise ValueError(f"SensorParams.{name} = {arr(name)} must be >= 0")
    if np.any(arr("dt") <= 0):
        raise ValueError(f"SensorParams.dt = {arr('dt')} must be > 0")
    if np.any(arr("ft_scale") <= 0):
        raise ValueError(f"SensorParams.ft_scale = {arr('ft_scale')} must be > 0")
    dur = arr("ft_burst_dur")
    if np.any(dur[..., 0] < 0) or np.any(dur[..., 1] < dur[..., 0]):
        raise ValueError(f"SensorParams.ft_burst_dur = {dur} must satisfy 0 <= min <= max")
    if np.any(arr("imu_rate") <= 0):
        raise ValueError(f"SensorParams.imu_rate = {arr('imu_rate')} Hz must be > 0")
    lat = arr("latency")
    if np.any(lat < 0) or np.any(lat >= LATENCY_BUFFER):
        raise ValueError(f"SensorParams.latency = {lat} ticks must lie in [0, {LATENCY_BUFFER - 1}]")
    if np.any(arr("ft_limit") <= 0):
        raise ValueError(f"SensorParams.ft_limit = {arr('ft_limit')} must be > 0")


# ------------------------------------------------------------------------------ the model

def _empty_measurements(lead=()):
    z = lambda *s: jnp.zeros(lead + s, jnp.float32)  # noqa: E731
    return Measurements(t=z(), ft_r=z(6), ft_l=z(6), imu_quat=z(4).at[..., 0].set(1.0),
                        imu_gyro=z(3), imu_acc=z(3), joint_pos=z(12))


def sensor_init(params: SensorParams, key) -> SensorState:
    """Initial sensor state of one rollout; ``key`` (a jax.random key) drives all later draws."""
    kp, key = jax.random.split(key)
    phase = jax.random.uniform(kp, (2, 6), minval=0.0, maxval=2 * jnp.pi)
    ft = FTFaultState(remaining=jnp.zeros(2, jnp.int32), burst=jnp.zeros((2, 6)),
                      shift=jnp.zeros((2, 6)), phase=phase)
    return SensorState(key=key, tick=jnp.zeros((), jnp.int32), ft=ft,
                       imu_phase=jnp.ones(()), imu_held=jnp.zeros(10).at[0].set(1.0),
                       drift=jnp.zeros(3), buffer=_empty_measurements((LATENCY_BUFFER,)),
                       last=_empty_measurements())


def _tick_key(state: SensorState, key_or_tick):
    if key_or_tick is None:
        return jax.random.fold_in(state.key, state.tick)
    k = jnp.asarray(key_or_tick) if not isinstance(key_or_tick, jax.Array) else key_or_tick
    if jnp.issubdtype(k.dtype, jax.dtypes.prng_key) or (k.shape == (2,) and k.dtype == jnp.uint32):
        return k
    if k.ndim == 0 and jnp.issubdtype(k.dtype, jnp.integer):
        return jax.random.fold_in(state.key, k)
    raise ValueError(f"key_or_tick must be a scalar integer tick or a jax.random key, got "
                     f"shape {k.shape} dtype {k.dtype}")


def ft_fault_step(st: FTFaultState, t, params: SensorParams, key):
    """One tick of the additive F/T disturbance process: returns (state, (2, 6) disturbance).

    Bursts and mean shifts are Poisson processes discretised per tick (probability
    ``1 - exp(-rate dt)``); a new burst starts only when none is active, and lasts
    ``ceil(U(d_min, d_max) / dt)`` ticks (at least one).
    """
    p, dt = params, params.dt
    kn, kb, kd, ka, ks, kv = jax.random.split(key, 6)
    noise = p.ft_noise_std * jax.random.normal(kn, (2, 6))
    start = (st.remaining == 0) & (jax.random.uniform(kb, (2,)) < -jnp.expm1(-p.ft_burst_rate * dt))
    dur = jax.random.uniform(kd, (2,), minval=p.ft_burst_dur[0], maxval=p.ft_burst_dur[1])
    nticks = jnp.maximum(jnp.ceil(dur / dt - 1e-4), 1).astype(jnp.int32)
    amp = p.ft_burst_amp * jax.random.uniform(ka, (2, 6), minval=-1.0, maxval=1.0)
    remaining = jnp.where(start, nticks, st.remaining)
    burst = jnp.where(start[:, None], amp, st.burst)
    active = remaining > 0
    shifted = jax.random.uniform(ks, (2,)) < -jnp.expm1(-p.ft_shift_rate * dt)
    shift_new = p.ft_shift_amp * jax.random.uniform(kv, (2, 6), minval=-1.0, maxval=1.0)
    shift = jnp.where(shifted[:, None], shift_new, st.shift)
    ripple = p.ft_ripple_amp * jnp.sin(2 * jnp.pi * p.ft_ripple_freq * t + st.phase)
    dist = noise + jnp.where(active[:, None], burst, 0.0) + shift + ripple
    new = FTFaultState(remaining=jnp.maximum(remaining - 1, 0), burst=burst, shift=shift,
                       phase=st.phase)
    return new, dist


def quantize(q, resolution):
    """Encoder quantisation to whole pulses; ``resolution = 0`` passes ``q`` through."""
    res = jnp.where(resolution > 0, resolution, 1.0)
    return jnp.where(resolution > 0, jnp.round(q / res) * res, q)


def sensor_step(state: SensorState, true: Measurements, params: SensorParams, key_or_tick=None):
    """One 8 ms tick: ``(state, true Measurements) -> (state, measured Measurements)``.

    ``key_or_tick``: an integer tick (draws from ``fold_in(state.key, tick)``), a jax.random key
    used as is, or None (the state's own tick counter). Pure, fixed shapes, jit/vmap/scan-safe.
    """
    p = params
    dtype = jnp.result_type(true.ft_r, jnp.float32)
    k = _tick_key(state, key_or_tick)
    k_ft, k_q, k_g, k_a, k_d = jax.random.split(k, 5)
    t = jnp.asarray(true.t, dtype)
    first = state.tick == 0

    # 1. F/T: eq. (6.3) calibration, A/D faults, clipping
    ft_st, dist = ft_fault_step(state.ft, t, p, k_ft)
    w = p.ft_scale * (jnp.stack([true.ft_r, true.ft_l]) - p.ft_air) + dist
    lim = jnp.concatenate([jnp.broadcast_to(p.ft_limit[0], (3,)), jnp.broadcast_to(p.ft_limit[1], (3,))])
    w = jnp.clip(w, -lim, lim).astype(dtype)

    # 2. IMU: drift, noise, bias, sample and hold
    drift = state.drift + p.imu_drift_rate * p.dt + p.imu_drift_rw * jnp.sqrt(p.dt) * jax.random.normal(k_d, (3,))
    q_noise = quat_from_rotvec(p.imu_quat_noise * jax.random.normal(k_q, (3,)))
    quat = quat_mul(quat_mul(quat_from_rotvec(drift), true.imu_quat), q_noise)
    quat = quat_normalize(quat)
    gyro = true.imu_gyro + p.imu_gyro_bias + p.imu_gyro_noise * jax.random.normal(k_g, (3,))
    acc = true.imu_acc + p.imu_acc_bias + p.imu_acc_noise * jax.random.normal(k_a, (3,))
    phase = state.imu_phase
    sample = (phase >= 1.0 - 1e-6) | first
    imu = jnp.where(sample, jnp.concatenate([quat, gyro, acc]), state.imu_held).astype(dtype)
    phase = jnp.where(sample, phase - jnp.floor(phase + 1e-6), phase) + p.dt * p.imu_rate

    # 3. encoders
    q_read = quantize(true.joint_pos + p.enc_offset, p.enc_resolution).astype(dtype)

    now = Measurements(t=t, ft_r=w[0], ft_l=w[1], imu_quat=imu[:4], imu_gyro=imu[4:7],
                       imu_acc=imu[7:], joint_pos=q_read)

    # 4. latency: write slot tick % B, read tick - latency (the buffer starts full of tick 0)
    B = LATENCY_BUFFER
    buf = jax.tree.map(lambda b, x: jnp.where(first, jnp.broadcast_to(x, b.shape).astype(b.dtype), b),
                       state.buffer, now)
    slot = state.tick % B
    buf = jax.tree.map(lambda b, x: b.at[slot].set(x.astype(b.dtype)), buf, now)
    i_ft, i_imu, i_q = [(state.tick - p.latency[i]) % B for i in range(3)]
    out = Measurements(t=t, ft_r=buf.ft_r[i_ft], ft_l=buf.ft_l[i_ft], imu_quat=buf.imu_quat[i_imu],
                       imu_gyro=buf.imu_gyro[i_imu], imu_acc=buf.imu_acc[i_imu],
                       joint_pos=buf.joint_pos[i_q])

    # 5. communication breakdown: the masked chains hold their last received value
    broken = (t >= p.breakdown_time) & ~first
    fr, fl, fi = [broken & (p.breakdown_mask[i] > 0) for i in range(3)]
    last = state.last
    jmask = jnp.concatenate([jnp.broadcast_to(fr, (6,)), jnp.broadcast_to(fl, (6,))])
    out = Measurements(
        t=t,
        ft_r=jnp.where(fr, last.ft_r, out.ft_r), ft_l=jnp.where(fl, last.ft_l, out.ft_l),
        imu_quat=jnp.where(fi, last.imu_quat, out.imu_quat),
        imu_gyro=jnp.where(fi, last.imu_gyro, out.imu_gyro),
        imu_acc=jnp.where(fi, last.imu_acc, out.imu_acc),
        joint_pos=jnp.where(jmask, last.joint_pos, out.joint_pos),
    )
    out = jax.tree.map(lambda x: x.astype(dtype), out)
    new = SensorState(key=state.key, tick=state.tick + 1, ft=ft_st, imu_phase=phase,
                      imu_held=imu, drift=drift, buffer=buf,
                      last=jax.tree.map(lambda a, b: b.astype(a.dtype), state.last, out))
    return new, out


# ------------------------------------------------------------------------------- helpers

def foot_inertials(model, body_mass):
    """(mass (2,), CoM (2, 3) in the foot frame) of what each F/T sensor carries: the foot link
    and, with the rubber sole, its sole plate (at rest: the plate's hinges at 0). ``body_mass``
    (nbody,) may carry a rollout's mass errors (NumPy or JAX)."""
    xp = jnp if isinstance(body_mass, jax.Array) else np
    bm, ipos, bpos = body_mass, np.asarray(model.body_ipos), np.asarray(model.body_pos)
    names = element_names(model, "body")
    ms, cs = [], []
    for side, foot in zip("rl", FOOT_BODIES):
        ids = [names.index(foot)] + ([names.index(f"{side}_sole_plate")] if f"{side}_sole_plate" in names else [])
        pos = [ipos[ids[0]]] + [bpos[i] + ipos[i] for i in ids[1:]]  # plate: child of the foot, unrotated
        m = [bm[i] for i in ids]
        mt = sum(m)
        ms.append(mt)
        cs.append(sum(mi * xp.asarray(p) for mi, p in zip(m, pos)) / mt)
    return xp.stack(ms), xp.stack(cs)


def _body_id(model, name: str) -> int:
    names = element_names(model, "body")
    if name not in names:
        raise ValueError(f"body {name!r} not in the model (bodies: {names})")
    return names.index(name)
