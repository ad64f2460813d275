"""World randomisation (jaxwalk.randomize): bounds, replay from the record, model fields vs
MuJoCo C (mj_setConst, actuator forces), pushes, none spec, jit + vmap."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from mujoco import mjx

from jaxwalk import randomize as R
from jaxwalk import robot
from jaxwalk import sensors as S
from jaxwalk import terrain as T
from jaxwalk.robot import initial_state, load_model

B = 32


@pytest.fixture(scope="module")
def setup():
    m = load_model("johnny5")
    mx = mjx.put_model(m)
    spec = R.default_spec(R.thesis_terrains())
    worlds = R.sample_worlds(spec, jax.random.PRNGKey(0), mx, B)
    batched, in_axes = R.batch_models(mx, worlds)
    return m, mx, spec, jax.tree.map(np.asarray, worlds), batched, in_axes


def np_world(worlds, i):
    return jax.tree.map(lambda x: np.asarray(x)[i], worlds)


def test_sampled_parameters_within_bounds(setup):
    m, _, spec, w, _, _ = setup
    me, sp, tp, te, pu = w.model, w.sensor, w.terrain, w.terrain_error, w.pushes
    ms = spec.model
    assert np.all((me.mass_total >= 40.0) & (me.mass_total <= 48.5))
    for name, rng in (("link_mass_scale", ms.link_mass_scale), ("kp_scale", ms.kp_scale),
                      ("kv_scale", ms.kv_scale), ("torque_scale", ms.torque_scale)):
        v = getattr(me, name)
        assert np.all((v >= rng[0]) & (v <= rng[1])), name
    assert me.link_mass_scale.shape == (B, m.nbody - 2)
    assert np.all(np.abs(me.com_offset) <= np.array(ms.com_offset))
    assert np.all(np.abs(me.joint_offset) <= ms.joint_offset)
    assert np.all((me.friction >= ms.friction[0]) & (me.friction <= ms.friction[1]))
    np.testing.assert_array_equal(sp.enc_offset, me.joint_offset)  # one offset, both sides
    assert np.all((sp.latency >= 0) & (sp.latency <= spec.sensor.latency[1]))
    assert np.all(sp.ft_burst_amp[:, 2] <= 50.0) and np.all(sp.ft_burst_dur[:, 1] <= 1.0)
    assert np.all(np.abs(te.dz) <= 0.02) and np.all(np.abs(te.dx) <= 0.01)
    assert np.all(np.linalg.norm(pu.force, axis=-1) <= 60.0 + 1e-4) and np.all(pu.force[..., 2] == 0)
    assert set(np.unique(tp.kind)) <= {T.FLAT, T.STAIRS, T.PLATEAU, T.SLOPE}
    stairs = tp.kind == T.STAIRS
    assert np.all(np.min(np.abs(tp.rise[stairs][:, None] - np.array([0.05, 0.1, 0.15])), 1) < 1e-6)
    assert np.all((tp.n_steps >= 2) & (tp.n_steps <= 4))
    # eq. (6.5): the scale undoes the true weight so that the scaled ground sum is 48.5 * 9.8
    load = me.mass_total * 9.81
    assert np.all(np.abs(sp.ft_scale * load - 48.5 * 9.8) <= 25.0 * sp.ft_scale + 1e-3)
    for name in ("t", "duration", "height"):  # pushes within their ranges
        lo, hi = getattr(spec.pushes, name)
        v = getattr(pu, name)
        assert np.all((v >= lo) & (v <= hi)), name


def test_replay_from_record_and_key_dependence(setup):
    m, mx, spec, w, _, _ = setup
    one = R.sample_world(spec, jax.random.fold_in(jax.random.PRNGKey(0), 5), mx)
    jax.tree.map(lambda a, b: np.testing.assert_array_equal(np.asarray(a), b), one, np_world(w, 5))
    other = R.sample_worlds(spec, jax.random.PRNGKey(1), mx, 2)
    assert not np.allclose(np.asarray(other.model.mass_total), w.model.mass_total[:2])
    assert len(np.unique(w.model.mass_total)) == B


def test_model_fields_match_mujoco(setup):
    """The batched mjx fields equal the MuJoCo C model modified by apply_world, whose masses and
    body_subtreemass agree with MuJoCo's own mj_setConst."""
    _, _, _, w, batched, _ = setup
    for i in (0, 7):
        wi = np_world(w, i)
        mc = R.apply_world(load_model("johnny5"), wi)
        np.testing.assert_allclose(mc.body_mass.sum(), wi.model.mass_total, rtol=1e-6)
        for k in ("body_mass", "body_inertia", "body_ipos", "body_subtreemass", "actuator_gainprm",
                  "actuator_biasprm", "actuator_forcerange", "geom_friction", "geom_pos", "geom_size",
                  "geom_quat"):
            np.testing.assert_allclose(np.asarray(getattr(batched, k))[i], getattr(mc, k), rtol=2e-5,
                                       atol=1e-6, err_msg=k)
        sub = mc.body_subtreemass.copy()
        mujoco.mj_setConst(mc, mujoco.MjData(mc))
        np.testing.assert_allclose(sub, mc.body_subtreemass, rtol=1e-6)
        # inertia scales with each body's mass (radius of gyration kept)
        nom = load_model("johnny5")
        np.testing.assert_allclose(mc.body_inertia[1:] / nom.body_inertia[1:],
                                   np.broadcast_to((mc.body_mass[1:] / nom.body_mass[1:])[:, None], mc.body_inertia[1:].shape), rtol=1e-5)


def test_joint_offset_servo_semantics_in_mujoco():
    """Command c drives the true joint to c - o: the servo force vanishes at q = c - o and the
    stiffness/torque scaling shows in the actuator force (MuJoCo C mj_forward)."""
    m = load_model("johnny5")
    spec = R.none_spec()
    w = jax.tree.map(np.asarray, R.sample_world(spec, jax.random.PRNGKey(3), m))
    off = np.linspace(-0.01, 0.01, 12)
    kp_s = np.linspace(0.8, 1.2, 12)
    w = w._replace(model=w.model._replace(joint_offset=off, kp_scale=kp_s, torque_scale=np.full(12, 0.5)))
    R.apply_world(m, w)
    d = mujoco.MjData(m)
    q0, c = initial_state(m)
    d.qpos[:] = q0
    d.qpos[robot.leg_qpos_adr(m)] = c - off
    d.ctrl[:] = c
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.actuator_force, 0.0, atol=1e-9)
    d.qpos[robot.leg_qpos_adr(m)] = c - off - 1e-3
    mujoco.mj_forward(m, d)
    kp = load_model("johnny5").actuator_gainprm[:12, 0] * kp_s
    lim = 0.5 * load_model("johnny5").actuator_forcerange[:12, 1]
    np.testing.assert_allclose(d.actuator_force, np.minimum(kp * 1e-3, lim), rtol=1e-6)


def test_none_spec_keeps_the_nominal_world(setup):
    m, mx, _, _, _, _ = setup
    spec = R.none_spec()
    w = R.sample_worlds(spec, jax.random.PRNGKey(9), mx, 4)
    b, _ = R.batch_models(mx, w)
    for k in ("body_mass", "body_inertia", "body_ipos", "actuator_gainprm", "actuator_biasprm",
              "actuator_forcerange", "geom_friction", "geom_pos", "geom_size"):
        np.testing.assert_allclose(np.asarray(getattr(b, k)), np.broadcast_to(np.asarray(getattr(mx, k)),
                                   np.asarray(getattr(b, k)).shape), rtol=1e-6, atol=1e-7, err_msg=k)
    np.testing.assert_array_equal(np.asarray(w.pushes.force), 0.0)
    np.testing.assert_array_equal(np.asarray(w.sensor.latency), 0)
    assert np.all(np.isinf(np.asarray(w.sensor.breakdown_time)))
    # ideal sensors: a true reading comes out as the calibrated truth W - W_air (eq. 6.3, s = 1)
    sp = jax.tree.map(lambda x: x[0], w.sensor)
    st = S.sensor_init(sp, w.sensor_key[0])
    true = S._empty_measurements()._replace(ft_r=jnp.array([1.0, 2, -200, 3, 4, 5]), imu_gyro=jnp.ones(3))
    _, out = S.sensor_step(st, true, sp, 0)
    np.testing.assert_allclose(out.ft_r, true.ft_r - sp.ft_air[0], atol=1e-4)
    np.testing.assert_allclose(out.imu_gyro, 1.0)


def test_push_wrench_window_and_torque():
    p = R.Pushes(t=np.array([1.0, 3.0]), duration=np.array([0.2, 0.5]),
                 force=np.array([[30.0, -40.0, 0.0], [0.0, 10.0, 0.0]]), height=np.array([0.2, 0.0]))
    np.testing.assert_allclose(R.push_wrench(p, 0.99), 0.0)
    np.testing.assert_allclose(R.push_wrench(p, 1.1), [30, -40, 0, 0.2 * 40, 0.2 * 30, 0])
    np.testing.assert_allclose(R.push_wrench(p, 1.2), 0.0)  # window [t, t + duration)
    np.testing.assert_allclose(R.push_wrench(p, 3.4), [0, 10, 0, 0, 0, 0])
    x = R.xfrc_applied(jax.tree.map(jnp.asarray, p), jnp.float32(1.1), 16)
    assert x.shape == (16, 6)
    np.testing.assert_allclose(np.asarray(x[R.PELVIS_BODY]), R.push_wrench(p, 1.1), rtol=1e-6)
    assert float(jnp.abs(x).sum() - jnp.abs(x[1]).sum()) == 0.0


def test_batched_model_in_axes_under_jit_vmap(setup):
    """The in_axes tree vmaps a function of the batched model (one compiled function, B worlds),
    and the MJX kinematics places each world's terrain boxes."""
    _, mx, _, w, batched, in_axes = setup

    @jax.jit
    def f(mm, q):
        return jax.vmap(lambda mi, qi: (mi.body_mass.sum(), mjx.kinematics(mi, mjx.make_data(mi).replace(qpos=qi)).geom_xpos),
                        in_axes=(in_axes, None))(mm, q)

    mass, gx = f(batched, jnp.asarray(initial_state(load_model("johnny5"))[0], jnp.float32))
    np.testing.assert_allclose(np.asarray(mass), w.model.mass_total, rtol=1e-5)
    ids = T.terrain_geom_ids(mx)
    for i in (0, 3):
        tt = T.perturb(T.make_terrain(np_world(w, i).terrain), w.terrain_error.dz[i], w.terrain_error.dx[i])
        np.testing.assert_allclose(np.asarray(gx)[i, ids], tt.pos, atol=1e-5)
    ax = R.model_in_axes(mx)
    assert ax.geom_pos == 0 and ax.body_mass == 0 and ax.dof_damping == 0 and ax.jnt_stiffness == 0
    assert ax.dof_armature is None
    assert jax.tree.structure(ax) == jax.tree.structure(in_axes)


def test_ankle_stiffness_range_overrides_only_the_ankles(setup):
    """ModelSpec.ankle_kp_scale: ankle kp from its own range, ankle kv x sqrt(kp) (critical damping
    kept), every other draw bit-identical to the spec without it; the MuJoCo fields follow."""
    m, mx, spec, _, _, _ = setup
    wide = spec._replace(model=spec.model._replace(ankle_kp_scale=(0.2, 0.3)))
    a = jax.tree.map(np.asarray, R.sample_worlds(spec, jax.random.PRNGKey(4), mx, 8))
    b = jax.tree.map(np.asarray, R.sample_worlds(wide, jax.random.PRNGKey(4), mx, 8))
    ank = np.array(R.ANKLE_JOINTS)
    assert [m.actuator(int(i)).name[-4:] for i in ank] == ["an_p", "an_r"] * 2  # actuator order = LEG_JOINTS
    other = np.setdiff1d(np.arange(12), ank)
    np.testing.assert_array_equal(b.model.kp_scale[:, other], a.model.kp_scale[:, other])
    np.testing.assert_array_equal(b.model.kv_scale[:, other], a.model.kv_scale[:, other])
    assert np.all((b.model.kp_scale[:, ank] >= 0.2) & (b.model.kp_scale[:, ank] <= 0.3))
    np.testing.assert_allclose(b.model.kv_scale[:, ank], a.model.kv_scale[:, ank] * np.sqrt(b.model.kp_scale[:, ank]),
                               rtol=1e-6)
    for f in ("mass_total", "joint_offset", "torque_scale", "friction"):
        np.testing.assert_array_equal(getattr(b.model, f), getattr(a.model, f))
    jax.tree.map(np.testing.assert_array_equal, b.sensor, a.sensor)
    f = R.model_error_fields(m, R.world_at(b, 0).model)
    kp0 = m.actuator_gainprm[:12, 0]
    np.testing.assert_allclose(f["actuator_gainprm"][ank, 0], kp0[ank] * b.model.kp_scale[0, ank], rtol=1e-6)
    with pytest.raises(ValueError, match=r"ankle_kp_scale = \(0.0, 1.0\) must satisfy 0 < lo <= hi <= 4"):
        R.check_spec(spec._replace(model=spec.model._replace(ankle_kp_scale=(0.0, 1.0))))


def test_bad_spec_is_refused(setup):
    _, mx, _, _, _, _ = setup
    with pytest.raises(ValueError, match="latency"):
        R.sample_worlds(R.WorldSpec(sensor=R.SensorSpec(latency=(0, 9))), jax.random.PRNGKey(0), mx, 2)
    with pytest.raises(ValueError, match="lower bound"):
        R.sample_worlds(R.WorldSpec(model=R.ModelSpec(friction=(1.0, 0.5))), jax.random.PRNGKey(0), mx, 2)


def test_sole_stiffness_scale_acts_on_the_rubber_sole_only():
    """The rubber sole's pitch/roll stiffness and damping take the world's factor (log-uniform in
    ModelSpec.sole_stiffness_scale); the leg joints keep theirs; the rigid sole has none to scale."""
    m = load_model("johnny5")
    ws = jax.vmap(lambda k: R.sample_world(R.WorldSpec(), k, m))(jax.random.split(jax.random.PRNGKey(5), 64))
    sc = np.asarray(ws.model.sole_stiffness_scale)
    lo, hi = R.ModelSpec().sole_stiffness_scale
    assert np.all((sc >= lo) & (sc <= hi)) and sc.min() < 0.6 and sc.max() > 1.7
    jid, did = R.sole_dofs(m)
    assert [m.joint(j).name for j in jid] == list(robot.SOLE_JOINTS)
    w = jax.tree.map(lambda x: np.asarray(x)[0], ws)
    f = R.model_error_fields(m, w.model)
    np.testing.assert_allclose(f["jnt_stiffness"][jid], m.jnt_stiffness[jid] * sc[0], rtol=1e-6)
    np.testing.assert_allclose(f["dof_damping"][did], m.dof_damping[did] * sc[0], rtol=1e-6)
    legs = np.setdiff1d(np.arange(m.nv), did)
    np.testing.assert_array_equal(f["dof_damping"][legs], m.dof_damping[legs])
    rigid = load_model("johnny5", sole="rigid")
    assert R.sole_dofs(rigid)[0].size == 0
    np.testing.assert_array_equal(R.model_error_fields(rigid, w.model)["jnt_stiffness"], rigid.jnt_stiffness)
