"""Swing-foot trajectories (thesis Sec. 3.4, Appendix B/C), in NumPy float64 (the same xp code runs in JAX)."""

import numpy as np
import pytest

from jaxwalk.gait import swing as sw

CFG = sw.SwingConfig()
NOBP = (np.zeros((0, 2)), np.zeros((0,), bool))


def test_quintic_boundary_conditions_and_lemma1():
    rng = np.random.default_rng(0)
    for _ in range(20):
        p0, v0, a0, p1, v1, a1 = rng.normal(size=6)
        T = rng.uniform(0.2, 2.0)
        c = sw.quintic_coeffs(p0, v0, a0, p1, v1, a1, T)
        s0, s1 = sw.quintic_eval(c, 0.0), sw.quintic_eval(c, T)
        assert np.allclose(s0, (p0, v0, a0), atol=1e-9) and np.allclose(s1, (p1, v1, a1), atol=1e-9)
        # Lemma 1: zero boundary rates -> strictly monotone
        c = sw.quintic_coeffs(p0, 0.0, 0.0, p1, 0.0, 0.0, T)
        _, v, _ = sw.quintic_eval(c, np.linspace(0, T, 401)[1:-1])
        assert np.all(np.sign(v) == np.sign(p1 - p0))
    s = np.linspace(0, 1, 101)
    assert np.allclose(sw.min_jerk(s), 6 * s**5 - 15 * s**4 + 10 * s**3)  # (B.6)


def test_appendix_b_criteria_match_dense_sampling():
    rng = np.random.default_rng(1)
    agree = 0
    for _ in range(300):
        z_max = rng.uniform(0.05, 0.3)
        T = rng.uniform(0.01, 0.6)
        ok = bool(sw.phase3_decreasing(np.float64(z_max), np.float64(0.0), np.float64(T), CFG))
        c = sw.phase3_coeffs(np.float64(z_max), np.float64(0.0), np.float64(T), CFG)
        _, v, _ = sw.quintic_eval(c, np.linspace(0, T, 2001)[1:])
        assert ok == bool(np.all(v < 0))
        agree += ok
    assert 0 < agree < 300  # both outcomes were exercised


def _dense(p, n=4001):
    t = np.linspace(p.t_start, p.t_end, n)
    return t, sw.swing_z(t, p, CFG)


@pytest.mark.parametrize("z_end", [0.0, 0.05, -0.05, 0.15])
def test_vertical_landing_and_height_limits(z_end):
    p0 = np.array([0.0, -0.093, 0.0, 0.0, 0.0, 0.0])
    p1 = np.array([0.2, -0.08, z_end, 0.02, -0.05, 0.1])
    p = sw.plan_swing(0.1, 0.9, 0.0, z_end, np.hypot(0.2, 0.013), 0.1, *NOBP, CFG)
    assert bool(p.feasible)
    t, (z, zd, zdd) = _dense(p)
    pose = sw.improved_swing_pose(t, p, p0, p1, CFG)
    app = t >= p.t_appro
    # x, y and the angles are at the target during the approach (eq. 3.6), z descends vertically
    assert np.allclose(pose[app][:, [0, 1, 3, 4, 5]], p1[[0, 1, 3, 4, 5]], atol=1e-12)
    assert np.all(np.abs(zd[app]) <= CFG.v_max + 1e-9)  # (3.10)
    assert abs(zd[app][0] + CFG.v_max) < 1e-2 and abs(z[-1] - z_end) < 1e-9 and abs(zd[-1]) < 1e-6
    # strictly decreasing from t_max,end to the end (Appendix B), rising before t_max,start
    down = (t > p.t_me) & (t < p.t_end)
    assert np.all(zd[down] < 0) and np.all(zd[(t > p.t_start) & (t < p.t_ms)] > 0)
    # continuity of z and zdot across the phases
    assert np.max(np.abs(np.diff(z))) < 2e-3 and np.max(np.abs(np.diff(zd))) < 0.05
    # (3.13a-c) with (3.14), (3.15a)
    assert p.z_max - min(0.0, z_end) <= CFG.dz_max + 1e-12
    assert p.z_max - 0.0 >= 0.1 - 1e-12 and p.z_max - z_end >= 2 * CFG.dz_appro - 1e-12
    assert abs(z.max() - p.z_max) < 1e-9


def _passes_above(p, length, bypass):
    t = np.linspace(p.t_start, p.t_end, 20001)
    d = length * sw.horizontal_progress(t, p)
    z = sw.swing_z(t, p, CFG)[0]
    for db, zb in bypass:
        sel = d >= db - 1e-12
        assert z[np.argmax(sel)] >= zb - 1e-6, (db, zb)


@pytest.mark.parametrize("case", ["up", "down"])
def test_bypass_points_passed_above_15cm(case):
    # thesis Fig. 3.13: 15 cm stair, tread 0.25 m, toe/heel 0.11 m, margins 1 cm / 2 cm
    if case == "up":
        z_end, bp = 0.15, np.array([[0.005, 0.17], [0.245, 0.17]])
    else:
        z_end, bp = -0.15, np.array([[0.245, 0.02], [0.0, 0.0]])
    valid = np.array([True, case == "up"])
    nominal = sw.plan_swing(0.1, 0.9, 0.0, z_end, 0.25, 0.1, *NOBP, CFG)
    p = sw.plan_swing(0.1, 0.9, 0.0, z_end, 0.25, 0.1, bp, valid, CFG)
    assert bool(p.feasible)
    _passes_above(p, 0.25, bp[valid])
    if case == "up":  # the toe point near the start needs Algorithm 1's phase-1 branch
        assert p.t_xy > nominal.t_xy and p.t_ms < nominal.t_ms
        with pytest.raises(AssertionError):
            _passes_above(nominal, 0.25, bp[:1])


def test_infeasible_trajectories_are_flagged():
    # rise beyond dZ_max (3.13a): z_max = 0.28 + 0.06 > 0 + 0.30
    assert not bool(sw.plan_swing(0.1, 0.9, 0.0, 0.28, 0.2, 0.1, *NOBP, CFG).feasible)
    # SSP shorter than dT_appro
    assert not bool(sw.plan_swing(0.1, 0.2, 0.0, 0.0, 0.2, 0.1, *NOBP, CFG).feasible)
    # bypass point above the approach point at the landing spot
    bp, v = np.array([[0.2, 0.05]]), np.array([True])
    assert not bool(sw.plan_swing(0.1, 0.9, 0.0, 0.0, 0.2, 0.1, bp, v, CFG).feasible)
    # the same point masked as padding is ignored
    assert bool(sw.plan_swing(0.1, 0.9, 0.0, 0.0, 0.2, 0.1, bp, ~v, CFG).feasible)
    # a bypass point too high for dZ_max
    bp = np.array([[0.1, 0.35]])
    assert not bool(sw.plan_swing(0.1, 0.9, 0.0, 0.0, 0.2, 0.1, bp, v, CFG).feasible)


def test_robotis_swing_and_jax_parity():
    import jax.numpy as jnp

    t = np.linspace(0.0, 1.0, 501)
    p0, p1 = np.array([0, -0.093, 0, 0, 0, 3.1]), np.array([0.2, -0.093, 0.05, 0, 0, -3.1])
    pose = sw.robotis_swing_pose(t, 0.1, 0.9, p0, p1, 0.1)
    assert np.allclose(pose[0], p0) and np.allclose(pose[-1], p1 + [0, 0, 0, 0, 0, 2 * np.pi])
    mid = np.argmin(np.abs(t - 0.5))
    assert pose[mid, 2] == pytest.approx(0.025 + 0.1, abs=1e-6)  # ground quintic half-way + dZ_foot (3.3-3.5)
    assert np.all(np.abs(np.diff(pose[:, 5])) < 0.01)  # yaw wrapped the short way
    bp, v = np.array([[0.005, 0.17], [0.245, 0.17]]), np.array([True, True])
    pn = sw.plan_swing(0.1, 0.9, 0.0, 0.15, 0.25, 0.1, bp, v, CFG)
    pj = sw.plan_swing(jnp.float32(0.1), jnp.float32(0.9), jnp.float32(0.0), jnp.float32(0.15), jnp.float32(0.25),
                       jnp.float32(0.1), jnp.asarray(bp, jnp.float32), jnp.asarray(v), CFG)
    for a, b in zip(pn, pj):
        assert np.allclose(np.asarray(b), a, atol=2e-3)


def test_per_step_approach_distance():
    """A plan's ``approach`` (dZ_appro per step) in (3.9), (3.10), (3.15a); NaN keeps the SwingConfig's."""
    from jaxwalk import gait

    z_end, dz = 0.10, 0.015
    p = sw.plan_swing(0.1, 1.5, 0.0, z_end, 0.25, 0.12, *NOBP, CFG, dz_appro=dz)
    assert bool(p.feasible)
    assert p.z_max == pytest.approx(max(0.0 + 0.12, z_end + 2 * dz), abs=1e-12)  # (3.14), (3.15a)
    t = np.linspace(p.t_start, p.t_end, 8001)
    z, zd, _ = sw.swing_z(t, p, CFG)
    za, zda, _ = sw.swing_z(np.asarray(p.t_appro), p, CFG)
    assert za == pytest.approx(z_end + dz, abs=1e-9)  # (3.9): z_appro = z_end + dZ_appro
    assert zda == pytest.approx(-2 * dz / CFG.dt_appro, abs=1e-9)  # (3.10): V_max = 2 dZ_appro / dT_appro
    # phase 3 arrives there with the same state (continuity, eq. 3.11)
    zb, zdb, _ = sw.swing_z(np.asarray(p.t_appro - 1e-7), p, CFG)
    assert zb == pytest.approx(za, abs=1e-7) and zdb == pytest.approx(zda, abs=1e-5)
    assert np.all(zd[t > p.t_me] <= 1e-12) and abs(z[-1] - z_end) < 1e-9
    # the default plan (NaN) is the SwingConfig's value, bit for bit
    ref = sw.plan_swing(0.1, 1.5, 0.0, z_end, 0.25, 0.12, *NOBP, CFG)
    same = sw.plan_swing(0.1, 1.5, 0.0, z_end, 0.25, 0.12, *NOBP, CFG, dz_appro=CFG.dz_appro)
    assert all(np.array_equal(a, b) for a, b in zip(ref[:-1], same[:-1]))
    assert ref.z_max == pytest.approx(z_end + 2 * CFG.dz_appro)  # 16 cm on 10 cm stairs (the lead hip's limit)
    # the builder: every swing carries it, standing steps NaN; the thesis default plan carries NaN only
    st = gait.stairs(rise=0.10, swing_height="edge", approach=dz, validate=False)
    swing = np.asarray(st.moving_foot) != 0
    assert np.all(st.approach[swing] == dz) and np.all(np.isnan(st.approach[~swing]))
    assert np.all(np.isnan(gait.stairs(rise=0.05).approach))
    with pytest.raises(ValueError, match=r"approach=0\.0 m"):
        gait.stairs(rise=0.10, approach=0.0)
    bad = st._replace(approach=np.where(swing, -0.01, np.nan))
    with pytest.raises(ValueError, match=r"step 1: approach_not_positive \(value -0\.01\)"):
        gait.validate_plan(bad)
