"""Sensor fault models (jaxwalk.sensors): statistics match parameters, determinism, latency,
breakdown, IMU hold/drift, encoders, calibration (thesis eq. 6.3-6.5), under jit + vmap."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest

from jaxwalk import sensors as S
from jaxwalk.robot import initial_state, load_model, true_measurements
from jaxwalk.types import Measurements

N = 2500  # ticks = 20 s
DT = S.DT
TRUE = Measurements(
    t=0.0, ft_r=np.array([5.0, -3.0, -200.0, 1.0, -2.0, 0.5], np.float32),
    ft_l=np.array([0.0, 0.0, -150.0, 0.0, 0.0, 0.0], np.float32),
    imu_quat=np.array([1.0, 0.0, 0.0, 0.0], np.float32), imu_gyro=np.array([0.1, -0.2, 0.05], np.float32),
    imu_acc=np.array([0.0, 0.0, 9.81], np.float32), joint_pos=np.linspace(-1, 1, 12).astype(np.float32),
)
Q0 = np.array([1.0, 0.0, 0.0, 0.0], np.float32)


def _rollout(params, key, true, sweep):
    """One rollout of N ticks; ``sweep`` adds a ramp to the true joint angles/F/T (values change
    every tick, for latency/freeze tests)."""
    st = S.sensor_init(params, key)

    def body(st, k):
        tr = true._replace(t=k * DT, ft_r=true.ft_r + sweep * k, ft_l=true.ft_l + sweep * k,
                           imu_gyro=true.imu_gyro + sweep * k, joint_pos=true.joint_pos + 1e-3 * sweep * k)
        return S.sensor_step(st, tr, params, k)

    return jax.lax.scan(body, st, jnp.arange(N))[1]


RUN = jax.jit(jax.vmap(_rollout, in_axes=(0, 0, None, None)))


BATCH = 8  # every call runs 8 rollouts (the last set repeated): one compilation for the whole file


def run(params_list, keys=None, true=TRUE, sweep=0.0):
    """Batched rollouts of up to BATCH parameter sets; returns the first ``len(params_list)`` (rollouts of a
    vmap are independent: the padding changes nothing in them)."""
    n = len(params_list)
    assert n <= BATCH
    if keys is None:
        keys = jax.random.split(jax.random.PRNGKey(0), n)
    keys = jnp.concatenate([jnp.asarray(keys), jnp.repeat(jnp.asarray(keys)[-1:], BATCH - n, axis=0)])
    batch = jax.tree.map(lambda *x: np.stack(x), *(list(params_list) + [params_list[-1]] * (BATCH - n)))
    out = RUN(batch, keys, jax.tree.map(jnp.asarray, true), jnp.float32(sweep))
    return jax.tree.map(lambda x: np.asarray(x)[:n], out)


def quiet(**kw):
    """All faults off, zero air wrench, no quantisation; overrides switch single faults on."""
    d = dict(enc_resolution=0.0)
    d.update(kw)
    return S.ideal_sensor_params(None, **d)


def runs_of(x):
    """(values, lengths) of the maximal constant runs of a 1-D array."""
    change = np.flatnonzero(np.diff(x) != 0) + 1
    starts = np.r_[0, change]
    lengths = np.diff(np.r_[starts, len(x)])
    return x[starts], lengths, starts


def test_ideal_passes_truth_through():
    out = run([quiet()])
    np.testing.assert_allclose(out.ft_r[0], np.broadcast_to(TRUE.ft_r, (N, 6)), atol=1e-4)
    np.testing.assert_allclose(out.imu_gyro[0], np.broadcast_to(TRUE.imu_gyro, (N, 3)), atol=1e-6)
    np.testing.assert_allclose(out.joint_pos[0], np.broadcast_to(TRUE.joint_pos, (N, 12)), atol=1e-7)
    np.testing.assert_allclose(out.t[0], np.arange(N) * DT, rtol=1e-6)


def test_white_noise_statistics():
    std = np.array([2.0, 2.0, 3.0, 0.3, 0.3, 0.1], np.float32)
    p = quiet(ft_noise_std=std, imu_gyro_noise=0.01, imu_acc_noise=0.05,
              imu_gyro_bias=[0.01, -0.02, 0.0], imu_acc_bias=[0.1, 0.0, -0.1])
    out = run([p, p], keys=jax.random.split(jax.random.PRNGKey(1), 2))
    err = out.ft_r - TRUE.ft_r  # (2, N, 6)
    np.testing.assert_allclose(err.std(axis=(0, 1)), std, rtol=0.05)
    assert np.all(np.abs(err.mean(axis=(0, 1))) < 4 * std / np.sqrt(2 * N))
    g = out.imu_gyro - TRUE.imu_gyro
    np.testing.assert_allclose(g.mean(axis=(0, 1)), [0.01, -0.02, 0.0], atol=4 * 0.01 / np.sqrt(2 * N))
    np.testing.assert_allclose(g.std(axis=(0, 1)), 0.01, rtol=0.05)
    a = out.imu_acc - TRUE.imu_acc
    np.testing.assert_allclose(a.mean(axis=(0, 1)), [0.1, 0.0, -0.1], atol=4 * 0.05 / np.sqrt(2 * N))
    # noise is independent between the feet and over time
    assert abs(np.corrcoef(err[0, :, 2], (out.ft_l - TRUE.ft_l)[0, :, 2])[0, 1]) < 0.06
    assert abs(np.corrcoef(err[0, 1:, 2], err[0, :-1, 2])[0, 1]) < 0.06


def test_burst_length_amplitude_and_rate():
    """'torque on' A/D bursts: lengths ~ U(d_min, d_max), offsets ~ U(-A, A), Poisson arrivals."""
    amp = np.array([20.0, 20.0, 50.0, 5.0, 5.0, 2.0], np.float32)
    rate, dmin, dmax = 1.0, 0.2, 1.0
    p = quiet(ft_burst_rate=rate, ft_burst_amp=amp, ft_burst_dur=[dmin, dmax])
    out = run([p] * 8, keys=jax.random.split(jax.random.PRNGKey(2), 8))
    lengths, amps, active = [], [], []
    for foot in (out.ft_r - TRUE.ft_r, out.ft_l - TRUE.ft_l):
        for b in range(8):
            e = foot[b]
            on = np.abs(e[:, 2]) > 1e-3
            assert np.all(np.abs(e) <= amp * (1 + 1e-5) + 1e-4)  # within the amplitude
            np.testing.assert_array_equal(on, np.abs(e[:, 0]) > 1e-4)  # all channels together
            active.append(on.mean())
            vals, lens, starts = runs_of(e[:, 2])
            inner = (starts > 0) & (starts + lens < N)  # complete bursts only
            lengths += list(lens[inner & (np.abs(vals) > 1e-3)])
            amps += list(vals[np.abs(vals) > 1e-3])
    lengths = np.array(lengths) * DT
    assert len(lengths) > 200
    assert lengths.min() >= dmin - 1e-6 and lengths.max() <= dmax + DT
    np.testing.assert_allclose(lengths.mean(), (dmin + dmax) / 2 + DT / 2, rtol=0.06)
    amps = np.abs(np.array(amps))
    assert amps.max() <= 50.0 and amps.max() > 45.0
    np.testing.assert_allclose(amps.mean(), 25.0, rtol=0.08)
    # renewal process: busy fraction = E[D] / (E[D] + 1/rate) (mean idle time 1/rate)
    ed = (dmin + dmax) / 2 + DT / 2
    np.testing.assert_allclose(np.mean(active), ed / (ed + 1 / rate + DT / 2), rtol=0.08)


def test_mean_shift_and_ripple():
    shift = np.array([8.0, 8.0, 20.0, 2.0, 2.0, 0.8], np.float32)
    ps = quiet(ft_shift_rate=0.5, ft_shift_amp=shift)
    ripple = np.array([1.0, 1.0, 3.0, 0.2, 0.2, 0.05], np.float32)
    pr = quiet(ft_ripple_amp=ripple, ft_ripple_freq=5.0)
    out = run([ps, ps, pr, pr], keys=jax.random.split(jax.random.PRNGKey(3), 4))
    e = out.ft_r - TRUE.ft_r
    n_changes = 0
    for b in (0, 1):
        vals, lens, _ = runs_of(e[b, :, 2])
        n_changes += len(vals) - 1
        assert np.all(np.abs(e[b]) <= shift + 1e-4)
    expected = 2 * 0.5 * N * DT  # 2 rollouts x rate x 20 s
    assert abs(n_changes - expected) < 4 * np.sqrt(expected)
    r = e[2, :, 2]
    np.testing.assert_allclose(np.abs(r).max(), 3.0, rtol=0.01)
    crossings = np.count_nonzero(np.diff(np.sign(r)) != 0)
    assert abs(crossings - 2 * 5.0 * N * DT) <= 2
    assert not np.allclose(e[2, :, 2] / 3.0, e[3, :, 2] / 3.0)  # random phase per rollout


def test_clipping_at_robotis_limits():
    true = TRUE._replace(ft_r=np.array([2500.0, -2500.0, -3000.0, 400.0, -400.0, 10.0], np.float32))
    out = run([quiet()], true=true)
    np.testing.assert_allclose(out.ft_r[0, -1], [2000.0, -2000.0, -2000.0, 300.0, -300.0, 10.0])


def test_same_key_same_trace_different_key_different():
    p = S.sensor_params(None)
    k = jax.random.PRNGKey(7)
    out = run([p, p, p], keys=jnp.stack([k, k, jax.random.PRNGKey(8)]))
    np.testing.assert_array_equal(out.ft_r[0], out.ft_r[1])
    np.testing.assert_array_equal(out.imu_quat[0], out.imu_quat[1])
    assert np.abs(out.ft_r[0] - out.ft_r[2]).max() > 1.0


def test_explicit_key_and_tick_dispatch():
    p = S.sensor_params(None)
    st = S.sensor_init(p, jax.random.PRNGKey(0))
    tr = jax.tree.map(jnp.asarray, TRUE)
    _, a = S.sensor_step(st, tr, p, 5)
    _, b = S.sensor_step(st, tr, p, jax.random.fold_in(st.key, 5))
    np.testing.assert_array_equal(a.ft_r, b.ft_r)
    _, c = S.sensor_step(st, tr, p)  # state's own tick (0)
    _, d = S.sensor_step(st, tr, p, 0)
    np.testing.assert_array_equal(c.ft_r, d.ft_r)
    with pytest.raises(ValueError, match="key_or_tick"):
        S.sensor_step(st, tr, p, jnp.zeros(3))


def test_latency_delays_each_group():
    base = quiet(ft_noise_std=np.full(6, 1.0, np.float32), imu_gyro_noise=0.01)
    lat = base._replace(latency=np.array([3, 1, 5], np.int32))
    out = run([base, lat], keys=jnp.stack([jax.random.PRNGKey(4)] * 2), sweep=0.1)
    for field, L in (("ft_r", 3), ("ft_l", 3), ("imu_gyro", 1), ("joint_pos", 5)):
        a, b = getattr(out, field)[0], getattr(out, field)[1]
        np.testing.assert_array_equal(b[L:], a[:-L])
        np.testing.assert_array_equal(b[:L], np.broadcast_to(a[0], b[:L].shape))


def test_communication_breakdown_freezes_right_leg():
    t_break = 5.0
    p = quiet(ft_noise_std=np.full(6, 1.0, np.float32), breakdown_time=t_break,
              breakdown_mask=[1.0, 0.0, 0.0])
    out = run([p], sweep=0.1)  # stays below the 2000 N clipping
    k0 = int(np.ceil(t_break / DT - 1e-6))
    fr, fl, q = out.ft_r[0], out.ft_l[0], out.joint_pos[0]
    np.testing.assert_array_equal(fr[k0:], np.broadcast_to(fr[k0 - 1], fr[k0:].shape))
    np.testing.assert_array_equal(q[k0:, :6], np.broadcast_to(q[k0 - 1, :6], q[k0:, :6].shape))
    assert np.all(np.diff(q[k0:, 6:], axis=0) > 0)  # left leg encoders still update
    assert np.mean(np.diff(fl[k0:, 2]) != 0) > 0.99  # left F/T still noisy
    assert np.mean(np.diff(fr[:k0, 2]) != 0) > 0.99  # right F/T noisy before the breakdown


def test_imu_update_rate_hold_and_drift():
    rate = 50.0  # Hz < 125 Hz control rate: 2.5 ticks per sample
    drift = np.array([1e-3, -2e-3, 0.0], np.float32)
    p = quiet(imu_rate=rate, imu_gyro_noise=0.01)
    pd = quiet(imu_drift_rate=drift)
    out = run([p, pd])
    vals, lens, _ = runs_of(out.imu_gyro[0, :, 0])
    np.testing.assert_allclose(len(vals), rate * N * DT, rtol=0.01)
    assert set(np.unique(lens[1:-1])) <= {2, 3}
    q = out.imu_quat[1, -1]
    angle = 2 * np.arcsin(np.linalg.norm(q[1:]))
    np.testing.assert_allclose(angle, np.linalg.norm(drift) * N * DT, rtol=1e-3)
    np.testing.assert_allclose(q[1:] / np.linalg.norm(q[1:]), drift / np.linalg.norm(drift), atol=1e-4)


def test_encoder_quantisation_and_offset():
    off = np.linspace(-0.01, 0.01, 12).astype(np.float32)
    p = S.ideal_sensor_params(None, enc_offset=off)
    with jax.enable_x64(True):
        st = S.sensor_init(p, jax.random.PRNGKey(0))
        q = jnp.asarray(np.linspace(-1.3, 1.7, 12), jnp.float64)
        tr = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), TRUE._replace(joint_pos=q))
        p64 = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64) if x.dtype.kind == "f" else x, p)
        _, out = S.sensor_step(st, tr, p64, 0)
        pulses = np.asarray(out.joint_pos) / S.ENCODER_RESOLUTION
        np.testing.assert_allclose(pulses, np.round(pulses), atol=1e-6)
        err = np.asarray(out.joint_pos) - (np.asarray(q) + off.astype(np.float64))
        assert np.all(np.abs(err) <= S.ENCODER_RESOLUTION / 2 + 1e-7)
    assert S.ENCODER_PULSES_PER_REV == 1_003_846


def test_air_wrench_matches_mujoco_hanging_foot():
    """eq. (6.3) air reading = the hanging foot's weight wrench: compare with MuJoCo C mj_inverse
    (robot held in the air at rest, qacc = 0)."""
    m = load_model("johnny5")
    d = mujoco.MjData(m)
    d.qpos[:], d.ctrl[:] = initial_state(m)
    d.qpos[2] += 0.5
    mujoco.mj_forward(m, d)
    d.qacc[:] = 0
    mujoco.mj_inverse(m, d)
    meas = true_measurements(d.sensordata)
    p = S.sensor_params(m)
    np.testing.assert_allclose(p.ft_air[0], meas.ft_r, atol=1e-4)
    np.testing.assert_allclose(p.ft_air[1], meas.ft_l, atol=1e-4)


def test_calibration_scale_eq_6_5():
    """With eq. (6.5), the scaled Fz of both feet on the ground sum to m_total g (ROBOTIS code
    mass), whatever the true mass; a ground-average error of e N changes the sum by m g e / W."""
    M, m_foot, g = 43.0, 1.689, 9.81
    air = S.ft_air_wrench(np.array([m_foot, m_foot]), np.zeros((2, 3)), g)
    gnd = np.zeros((2, 6))
    gnd[:, 2] = (M / 2 - m_foot) * g  # each sensor carries half the weight above it (Fz > 0 loaded)
    s = S.ft_calibration_scale(48.5, M * g)
    np.testing.assert_allclose(np.sum(s * (gnd - air)[:, 2]), 48.5 * S.G_ROBOTIS, rtol=1e-12)
    s2 = S.ft_calibration_scale(48.5, M * g, ground_error=-25.0)  # the ground average read 25 N low
    np.testing.assert_allclose(np.sum(s2 * (gnd - air)[:, 2]) - np.sum(s * (gnd - air)[:, 2]),
                               48.5 * 9.8 * 25.0 / (M * g - 25.0), rtol=1e-9)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="latency"):
        S.sensor_params(None, latency=[0, 8, 0])
    with pytest.raises(ValueError, match="ft_burst_dur"):
        S.sensor_params(None, ft_burst_dur=[1.0, 0.5])
    with pytest.raises(ValueError, match="unknown"):
        S.sensor_params(None, ft_nois=1.0)
    with pytest.raises(ValueError, match="imu_rate"):
        S.sensor_params(None, imu_rate=0.0)
