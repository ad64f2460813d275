"""JAX (jit, x64) vs NumPy parity of the whole control_tick over a 5 s sensor stream; jit/vmap/grad."""

import numpy as np
import pytest

from jaxwalk.balance import control_tick, init_state
from jaxwalk.balance.synthetic import measurement_stream, reference_stream, tick
from jaxwalk.params import as_arrays, default_params

jax = pytest.importorskip("jax")
jnp = jax.numpy

DURATION = 5.0


def _params(kind):
    p = default_params("thesis_start" if kind == "thesis" else kind)
    bp = p.balance._replace(foot_roll_gyro_d_gain=0.05, foot_pitch_angle_d_gain=0.1, foot_x_force_d_gain=0.01,
                            foot_z_force_p_gain=0.02, foot_roll_torque_d_gain=0.0002, foot_pitch_torque_d_gain=0.0001,
                            hip_roll_swap_angle_rad=0.01)
    jf = p.joint_feedback._replace(d=np.full(12, 0.02))
    p = p._replace(balance=bp, joint_feedback=jf)
    if kind == "thesis":  # the synthetic sensors are calibrated for m = 42.533 kg; thresholds stay
        p = p._replace(ft_calibration=default_params("robotis").ft_calibration,
                       thesis=p.thesis._replace(dsp_fz_d=1e-6, zmp_d=0.01, use_r_ft=1.0))
    return as_arrays(p)


@pytest.fixture(scope="module")
def streams():
    ref = reference_stream(DURATION, n_steps=4)
    meas = measurement_stream(ref, seed=1, push_time=2.2, landing_shift=-0.03)
    return ref, meas


def _numpy_run(ref, meas, p, kind):
    st = init_state(p, tick(ref, 0), tick(meas, 0))
    qs, diags = [], []
    for k in range(len(ref.t)):
        st, q, d = control_tick(st, tick(ref, k), tick(meas, k), p, kind)
        qs.append(q)
        diags.append(d)
    return np.array(qs), diags


def _jax_run(ref, meas, p, kind):
    to_j = lambda tree: jax.tree.map(jnp.asarray, tree)  # noqa: E731
    st0 = to_j(init_state(p, tick(ref, 0), tick(meas, 0)))

    @jax.jit
    def run(params, st, ref_s, meas_s):
        def body(s, xs):
            s, q, d = control_tick(s, xs[0], xs[1], params, kind)
            return s, (q, d.rf_adj, d.landing_status, d.dsp_active)
        return jax.lax.scan(body, st, (ref_s, meas_s))[1]

    return run(to_j(p), st0, to_j(ref), to_j(meas))


@pytest.mark.parametrize("kind", ["robotis", "thesis"])
def test_jax_numpy_parity(streams, kind):
    ref, meas = streams
    assert len(ref.t) * 0.008 >= 5.0
    p = _params(kind)
    q_np, diags = _numpy_run(ref, meas, p, kind)
    with jax.enable_x64(True):
        q_j, rf_j, status_j, dsp_j = _jax_run(ref, meas, p, kind)
        q_j = np.asarray(q_j)
    assert q_j.dtype == np.float64
    np.testing.assert_array_equal(np.asarray(status_j), np.array([d.landing_status for d in diags]))
    assert np.max(np.abs(q_j - q_np)) <= 1e-9
    np.testing.assert_allclose(np.asarray(rf_j), np.array([d.rf_adj for d in diags]), atol=1e-9, rtol=0)
    # every loop was excited: corrections move, and (thesis) landings and the DSP PD happened
    adj = np.array([d.rf_adj for d in diags])
    assert np.all(np.ptp(adj[:, :5], axis=0) > 0)
    if kind == "thesis":
        st = np.array([d.landing_status for d in diags])
        assert (st == 2).any() and np.asarray(dsp_j).any()
        assert all(d.zmp_ok for d in diags[:60])


def test_vmap_and_grad_over_gains(streams):
    ref, meas = streams
    n = 40
    ref_s = type(ref)(*[None if f is None else f[:n] for f in ref])
    meas_s = type(meas)(*[f[:n] for f in meas])
    p = _params("thesis")
    with jax.enable_x64(True):
        to_j = lambda tree: jax.tree.map(jnp.asarray, tree)  # noqa: E731
        st0, pj, rj, mj = to_j(init_state(p, tick(ref, 0), tick(meas, 0))), to_j(p), to_j(ref_s), to_j(meas_s)

        def loss(params):
            def body(s, xs):
                s, q, d = control_tick(s, xs[0], xs[1], params, "thesis")
                return s, q
            qs = jax.lax.scan(body, st0, (rj, mj))[1]
            return jnp.sum(qs ** 2)

        g = jax.jit(jax.grad(loss))(pj)
        leaves = jax.tree.leaves(g)
        assert all(np.all(np.isfinite(np.asarray(x))) for x in leaves)
        assert abs(float(g.balance.foot_roll_angle_p_gain)) > 0
        assert abs(float(g.balance.foot_roll_torque_p_gain)) > 0
        # vmap over three gain sets: each row equals its own unbatched run
        scales = jnp.asarray([0.0, 1.0, 2.0])
        batch = jax.vmap(lambda s: pj._replace(balance=pj.balance._replace(
            foot_roll_angle_p_gain=s * pj.balance.foot_roll_angle_p_gain)))(scales)
        vals = jax.jit(jax.vmap(loss))(batch)
        one = jax.jit(loss)(pj)
        np.testing.assert_allclose(float(vals[1]), float(one), rtol=1e-12)
        assert len(set(np.round(np.asarray(vals), 12))) == 3
