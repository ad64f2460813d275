"""Leg kinematics: IK/FK round trip, parity with MuJoCo's kinematics of the MJCF, initial pose."""

import mujoco
import numpy as np
import pytest

from jaxwalk import kinematics as K
from jaxwalk import robot


def _random_reachable_q(rng, n):
    """Random joint angles inside the limits with a bent knee (away from the singular straight leg)."""
    out = []
    while len(out) < n:
        q = rng.uniform(K.JOINT_LOWER * 0.5, K.JOINT_UPPER * 0.5, size=12)
        q[3] = -rng.uniform(0.2, 1.8)  # right knee flexes negative
        q[9] = rng.uniform(0.2, 1.8)  # left knee positive
        _, rr, _, lr = K.legs_fk(q)
        # keep walking-like poses: sole within 60 deg of level, below the hip
        if all(abs(r[2, 2]) > 0.5 for r in (rr, lr)):
            out.append(q)
    return np.array(out)


def test_fk_ik_round_trip_numpy():
    rng = np.random.default_rng(0)
    q = _random_reachable_q(rng, 500)
    rp, rr, lp, lr = K.legs_fk(q)
    q2, ok = K.legs_ik(rp, K.matrix_to_rpy(rr), lp, K.matrix_to_rpy(lr))
    assert ok.all()
    rp2, rr2, lp2, lr2 = K.legs_fk(q2)
    assert np.abs(rp2 - rp).max() < 1e-6 and np.abs(lp2 - lp).max() < 1e-6
    assert np.abs(K.matrix_to_rpy(rr2) - K.matrix_to_rpy(rr)).max() < 1e-6
    assert np.abs(K.matrix_to_rpy(lr2) - K.matrix_to_rpy(lr)).max() < 1e-6
    # the joint angles themselves come back (unique solution with the knee bent forward)
    assert np.abs(q2 - q).max() < 1e-6


def test_fk_ik_round_trip_jax_jit_vmap():
    import jax
    import jax.numpy as jnp

    rng = np.random.default_rng(1)
    q = _random_reachable_q(rng, 64)
    rp, rr, lp, lr = K.legs_fk(q)
    ik = jax.jit(jax.vmap(lambda a, b, c, d, e, f: K.legs_ik(a, b, c, d, e, f)))
    cob = rng.normal(0, 0.02, (64, 3))
    cob_rpy = rng.normal(0, 0.05, (64, 3))
    # express the feet in a frame where the CoB is displaced and tilted: IK must undo it
    rc = K.rpy_to_matrix(cob_rpy)
    rpw = cob + np.einsum("nij,nj->ni", rc, rp)
    lpw = cob + np.einsum("nij,nj->ni", rc, lp)
    q2, ok = ik(jnp.asarray(rpw, jnp.float32), jnp.asarray(K.matrix_to_rpy(rc @ rr), jnp.float32),
                jnp.asarray(lpw, jnp.float32), jnp.asarray(K.matrix_to_rpy(rc @ lr), jnp.float32),
                jnp.asarray(cob, jnp.float32), jnp.asarray(cob_rpy, jnp.float32))
    assert bool(ok.all())
    assert np.abs(np.asarray(q2) - q).max() < 2e-4  # float32


def test_unreachable_is_flagged_not_nan():
    import jax
    import jax.numpy as jnp

    y = K.LEG_SIDE_OFFSET / 2
    far = np.array([0.0, -y, -0.80])  # hip-to-sole > 0.7145 m
    q, ok = K.legs_ik(far, np.zeros(3), np.array([0.0, y, -0.6]), np.zeros(3))
    assert not ok[0] and ok[1]
    assert np.isfinite(q).all()
    # the clipped solution is the straight leg pointing at the target
    assert abs(q[3]) < 1e-3
    # under jit too, and the gradient stays finite
    f = jax.jit(lambda z: K.legs_ik(jnp.array([0.0, -y, z]), jnp.zeros(3), jnp.array([0.0, y, -0.6]), jnp.zeros(3)))
    qj, okj = f(-0.9)
    assert not bool(okj[0]) and bool(jnp.isfinite(qj).all())
    g = jax.grad(lambda z: jnp.sum(f(z)[0]))(-0.62)
    assert np.isfinite(float(g))


def test_initial_pose_reproduces_robotis_ini_pose():
    # ROBOTIS ini_pose.yaml via_pose (cob_x_offset -0.010) and tar_pose (-0.015), ROBOTIS_STACK §3.3, degrees
    expected = {
        -0.010: (31.870072, -61.517503, -29.647430),
        -0.015: (32.40283362, -61.47222691, -29.06939329),
        0.0: (30.7769, -61.5537, -30.7769),
    }
    for off, (hp, kn, an) in expected.items():
        q = np.degrees(robot.initial_pose_angles(cob_x_offset=off))
        tol = 1e-4 if off == 0.0 else 3e-6
        np.testing.assert_allclose(q[[2, 3, 4]], [hp, kn, an], atol=tol)
        np.testing.assert_allclose(q[[8, 9, 10]], [-hp, -kn, -an], atol=tol)
        np.testing.assert_allclose(q[[0, 1, 5, 6, 7, 11]], 0.0, atol=1e-9)
    with pytest.raises(ValueError, match="cob_height"):
        robot.initial_pose_angles(cob_height=0.8)


@pytest.mark.parametrize("variant", robot.VARIANTS)
def test_fk_matches_mujoco_kinematics(variant):
    model = robot.load_model(variant)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(2)
    cob = model.site("cob").id
    for q in _random_reachable_q(rng, 20):
        data.qpos[:] = model.qpos0
        data.qpos[3:7] = [0.9, 0.1, -0.2, 0.3] / np.linalg.norm([0.9, 0.1, -0.2, 0.3])
        data.qpos[robot.leg_qpos_adr(model)] = q
        mujoco.mj_kinematics(model, data)
        r_cob = data.site_xmat[cob].reshape(3, 3)
        p_cob = data.site_xpos[cob]
        rp, rr, lp, lr = K.legs_fk(q)
        for side, p, r in (("r", rp, rr), ("l", lp, lr)):
            s = model.site(f"{side}_sole").id
            p_mj = r_cob.T @ (data.site_xpos[s] - p_cob)
            r_mj = r_cob.T @ data.site_xmat[s].reshape(3, 3)
            assert np.abs(p_mj - p).max() < 1e-6
            assert np.abs(r_mj - r).max() < 1e-6


def test_npfast_helpers_match_numpy():
    """jaxwalk.xp.npfast (the runtime's light NumPy namespace) gives NumPy's values, shapes and dtypes."""
    from jaxwalk.xp import component, components, entry, npfast

    rng = np.random.default_rng(3)
    a, b = rng.normal(size=3), rng.normal(size=3)
    s, t = np.float64(0.3), np.float64(-1.2)
    m = rng.normal(size=(3, 3))
    cases = [
        (npfast.stack([s, t, 0.5]), np.stack([s, t, 0.5])),
        (npfast.stack([a, b]), np.stack([a, b])),
        (npfast.stack([a, b], axis=1), np.stack([a, b], axis=1)),
        (npfast.stack([a, b], axis=-1), np.stack([a, b], axis=-1)),
        (npfast.stack([m, m], axis=-1), np.stack([m, m], axis=-1)),
        (npfast.stack([s < t, s > t]), np.stack([s < t, s > t])),
        (npfast.where(s > t, a, b), np.where(s > t, a, b)),
        (npfast.where(s < t, a, b), np.where(s < t, a, b)),
        (npfast.where(s < t, a, 0.0), np.where(s < t, a, 0.0)),  # broadcast: NumPy's own path
        (npfast.where(a > 0, a, b), np.where(a > 0, a, b)),
        (npfast.clip(a, -0.5, 0.5), np.clip(a, -0.5, 0.5)),
        (npfast.clip(m, -np.abs(a), np.abs(a)), np.clip(m, -np.abs(a), np.abs(a))),
        (npfast.cross(a, b), np.cross(a, b)),
        (npfast.cross(m, m[::-1]), np.cross(m, m[::-1])),
        (npfast.any(a > 1.0), np.any(a > 1.0)),
        (npfast.all(m > -5.0, axis=-1), np.all(m > -5.0, axis=-1)),
        (npfast.sum(m), np.sum(m)),
        (npfast.swapaxes(m, -1, -2), np.swapaxes(m, -1, -2)),
        (np.array(components(a, 3)), np.array([a[..., i] for i in range(3)])),
        (np.array(components(m, 3)), np.array([m[..., i] for i in range(3)])),
        (entry(m, 2, 1), m[..., 2, 1]),
        (component(m, 1), m[..., 1]),
    ]
    for got, want in cases:
        np.testing.assert_array_equal(got, want)
        assert np.shape(got) == np.shape(want)
        assert np.asarray(got).dtype == np.asarray(want).dtype
    for x in (-2.0, 0.1, 2.0, np.nan):  # scalar clip, NaN propagates like np.clip
        np.testing.assert_array_equal(npfast.clip(np.float64(x), -1.0, 1.0), np.clip(np.float64(x), -1.0, 1.0))
    # scalar where selects x or y itself (the value NumPy would give)
    assert npfast.where(s > t, s, t) == np.where(s > t, s, t)
    assert npfast.where(s < t, s, t) == np.where(s < t, s, t)
    assert npfast.float64 is np.float64 and npfast.linalg is np.linalg


def test_rotation_components_match_matrix_algebra():
    """The component rotation maths (the NumPy runtime's scalar path, Python floats) against NumPy
    matrix products of the elementary rotations, single and batched, and under jit (float64)."""
    import jax
    import jax.numpy as jnp

    rng = np.random.default_rng(4)
    rpy = rng.uniform(-1.2, 1.2, size=(8, 3))
    a, b, v = rng.normal(size=(3, 3)), rng.normal(size=(3, 3)), rng.normal(size=3)
    ref = np.array([K.rot_z(y) @ K.rot_y(p) @ K.rot_x(r) for r, p, y in rpy])  # R = Rz Ry Rx (ZYX)
    one = K.rpy_to_matrix_c(rpy[0])
    assert all(type(x) is float for x in one)  # the scalar path
    np.testing.assert_allclose(np.reshape(one, (3, 3)), ref[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.reshape(K.rpy_to_matrix_c(tuple(rpy[0].tolist())), (3, 3)), ref[0], atol=1e-15)
    np.testing.assert_allclose(K.matrix_of(K.rpy_to_matrix_c(rpy)), ref, rtol=0, atol=1e-15)  # (8, 3) batch
    np.testing.assert_allclose(K.rpy_to_matrix(rpy), ref, rtol=0, atol=1e-15)
    ma, mb = K.matrix_components(a), K.matrix_components(b)
    assert K.matrix_components(ma) is ma and np.array_equal(K.matrix_of(ma), a)
    np.testing.assert_allclose(np.reshape(K.matmul_c(ma, mb), (3, 3)), a @ b, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(np.reshape(K.matmul_tn_c(ma, mb), (3, 3)), a.T @ b, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(K.matvec_t_c(ma, tuple(v)), a.T @ v, rtol=1e-14, atol=1e-14)
    back = np.array([K.matrix_to_rpy_c(K.matrix_components(r)) for r in ref])
    np.testing.assert_allclose(back, rpy, rtol=0, atol=1e-12)  # |pitch| < pi/2: unique angles
    with jax.enable_x64(True):
        f = jax.jit(lambda x: K.matrix_to_rpy(K.matrix_of(K.matmul_c(K.rpy_to_matrix_c(x), K.rpy_to_matrix_c(-x)))))
        got = np.asarray(f(jnp.asarray(rpy)))
    want = K.matrix_to_rpy(ref @ np.array([K.rot_z(-y) @ K.rot_y(-p) @ K.rot_x(-r) for r, p, y in rpy]))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_legs_ik_scalar_path_matches_batched_path():
    """legs_ik_rel_c on one pose (Python floats) equals the batched NumPy arrays path, its rotations are
    R_cob^T R_f, and an unreachable leg is flagged (a bool, usable with logical_not)."""
    from jaxwalk.xp import logical_not

    rng = np.random.default_rng(5)
    q = _random_reachable_q(rng, 6)
    rp, rr, lp, lr = K.legs_fk(q)
    cob, cob_rpy = rng.normal(0, 0.02, (6, 3)), rng.normal(0, 0.05, (6, 3))
    rc = K.rpy_to_matrix(cob_rpy)
    rpw, lpw = cob + np.einsum("nij,nj->ni", rc, rp), cob + np.einsum("nij,nj->ni", rc, lp)
    rrpy, lrpy = K.matrix_to_rpy(rc @ rr), K.matrix_to_rpy(rc @ lr)
    q_b, ok_b, (rel_rb, rel_lb) = K.legs_ik_rel(rpw, rrpy, lpw, lrpy, cob, cob_rpy)
    assert q_b.shape == (6, 12) and ok_b.shape == (6, 2) and ok_b.all()
    np.testing.assert_allclose(q_b, q, rtol=0, atol=1e-9)
    for i in range(6):
        q1, (ok_r, ok_l), (rel_r, rel_l) = K.legs_ik_rel_c(rpw[i], rrpy[i], lpw[i], lrpy[i], cob[i], cob_rpy[i])
        np.testing.assert_allclose(q1, q_b[i], rtol=0, atol=1e-13)
        np.testing.assert_allclose(K.matrix_of(rel_r), rc[i].T @ K.rpy_to_matrix(rrpy[i]), rtol=0, atol=1e-14)
        np.testing.assert_allclose(K.matrix_of(rel_l), rel_lb[i], rtol=0, atol=1e-14)
        assert ok_r and ok_l
    y = K.LEG_SIDE_OFFSET / 2
    _, (ok_r, ok_l), _ = K.legs_ik_rel_c(np.array([0.0, -y, -0.8]), np.zeros(3), np.array([0.0, y, -0.6]),
                                         np.zeros(3))
    assert not ok_r and ok_l and logical_not(ok_r) and not logical_not(ok_l)


def test_runtime_scalar_kinds():
    """jaxwalk.xp scalar helpers: components/component give Python scalars for float64, bool and int
    arrays; logical_not keeps a Python bool a bool (``~True`` would be -2); python_scalars and as_int32."""
    from typing import NamedTuple

    from jaxwalk.xp import as_int32, component, components, cos_sin_components, logical_not, python_scalars

    b, i32 = np.array([True, False]), np.array([3, -1], dtype=np.int32)
    assert components(b, 2) == (True, False) and all(type(x) is bool for x in components(b, 2))
    assert components(i32, 2) == (3, -1) and all(type(x) is int for x in components(i32, 2))
    assert type(component(np.array([0.5, 1.5]), 1)) is float and component(i32, 0) == 3
    f32 = components(np.array([0.1, 0.2], dtype=np.float32), 2)
    assert all(type(x) is np.float32 for x in f32)  # float32 keeps its precision
    assert logical_not(True) is False and logical_not(False) is True
    assert logical_not(np.True_) is np.False_ and np.array_equal(logical_not(b), ~b)
    assert as_int32(True) == 1 and type(as_int32(4)) is int and as_int32(np.int64(7)).dtype == np.int32
    (c0, c1, c2), (s0, s1, s2) = cos_sin_components((0.3, np.float64(-1.0), 2.0), 3)
    np.testing.assert_allclose([c0, c1, c2, s0, s1, s2], [*np.cos([0.3, -1.0, 2.0]), *np.sin([0.3, -1.0, 2.0])])
    with np.errstate(invalid="ignore"):  # math.cos raises on inf: NumPy's nan instead
        (ci, _, _), _ = cos_sin_components((np.inf, 0.0, 0.0), 3)
    assert np.isnan(ci)

    class S(NamedTuple):
        a: object
        b: object
        c: object

    s = python_scalars(S(np.zeros((), bool), (np.float64(2.5), np.zeros(2)), np.zeros((), np.int32)))
    assert type(s) is S and s.a is False and s.b[0] == 2.5 and type(s.b[0]) is float and type(s.c) is int
    assert type(s.b[1]) is np.ndarray and s.b[1].shape == (2,)
