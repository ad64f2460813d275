"""The MuJoCo C plant of the leg servos (jaxwalk.plant_c): the same physics as the MJX rollout for the
Dynamixel servo, the old code path bit for bit for the spring, the same model conversion as
jaxwalk.sim.dynamixel_model, and the one-cycle goal latency and overload trip on the C side."""

import mujoco
import numpy as np
import pytest

from jaxwalk import plant_c, robot
from jaxwalk import servo as SV

N_TICKS = 25  # 0.2 s of default_gait (open loop, no start-up)
QPOS_ATOL = 2e-5  # rad / m; measured 3e-6 (MJX and C contact solvers, float64); no latency gives 3e-4..1e-3
TORQUE_ATOL = 0.5  # N m; measured 0.16 (an encoder pulse is K_pp K_vp x 1.25e-5 rad = 0.125 N m on the knee)


def _errors(xp=np, seed=1):
    """Servo errors of a world (ModelErrors fields the servo uses), away from 1 / 0."""
    rng = np.random.default_rng(seed)
    return dict(kp_scale=xp.asarray(rng.uniform(0.8, 1.2, 12)), kv_scale=xp.asarray(rng.uniform(0.8, 1.2, 12)),
                torque_scale=xp.asarray(rng.uniform(0.8, 1.1, 12)),
                joint_offset=xp.asarray(rng.uniform(-0.01, 0.01, 12)))


@pytest.mark.parametrize("variant", list(SV.VARIANTS))
def test_dynamixel_model_equals_sim(variant):
    """plant_c.dynamixel_model (MjModel, NumPy) = jaxwalk.sim.dynamixel_model (mjx.Model, float64)."""
    import types

    import jax

    from jaxwalk import sim

    model = robot.load_model("johnny5")
    errors = types.SimpleNamespace(**_errors())  # the ModelErrors fields both read
    with jax.enable_x64(True):
        sp_j, mx = sim.dynamixel_model(robot.put_model(model), errors, variant)
        sp_j, mx_fields = jax.device_get((sp_j, {k: getattr(mx, k) for k in (
            "actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange", "actuator_forcerange")}))
    sp_c = plant_c.dynamixel_model(model, errors, variant)
    for f in SV.ServoParams._fields:
        np.testing.assert_array_equal(getattr(sp_c, f), getattr(sp_j, f), err_msg=f)
    for k, v in mx_fields.items():
        np.testing.assert_array_equal(getattr(model, k), v, err_msg=k)
    assert not np.array_equal(sp_c.kpp, SV.default_servo(variant=variant).kpp)  # the errors did act
    assert plant_c.SERVOS == sim.SERVOS and plant_c.DT == sim.DT


def test_dynamixel_plant_matches_the_mjx_rollout():
    """jaxwalk.sim.rollout (MJX, float64, servo="dynamixel", rubber sole, servo errors on) and the C
    plant fed the rollout's own commands: qpos and actuator torques agree every tick."""
    import jax
    import jax.numpy as jnp

    from jaxwalk import randomize, sim

    model = robot.load_model("johnny5")
    with jax.enable_x64(True):
        mx = robot.put_model(model)
        scen = jax.tree.map(lambda x: x[0], sim.make_scenarios("default_gait", "none", 1, 0, model)[0])
        world = scen.world._replace(model=scen.world.model._replace(**_errors(jnp)))
        scen = scen._replace(world=world, tilt0=None)
        cfg = sim.SimConfig(controller="open_loop", gait=sim.controller_gait("open_loop"), n_ticks=N_TICKS, log=True,
                            servo="dynamixel", startup=0.0)
        params = jax.tree.map(lambda x: jnp.asarray(x, jnp.float64), sim.default_params("open_loop"))
        _, log = jax.jit(lambda p, s: sim.rollout(p, s, None, cfg, mx))(params, scen)
        log, world, z0 = jax.device_get((log, world, scen.z0))
    assert log.qpos.dtype == np.float64

    mc = robot.load_model("johnny5", terrain=randomize.true_terrain(world))
    randomize.apply_world(mc, world)
    plant = plant_c.Plant(mc, "dynamixel", errors=world.model)
    d = mujoco.MjData(mc)
    mujoco.mj_resetDataKeyframe(mc, d, 0)
    d.qpos[2] += float(z0)
    plant.reset(d)
    dq, dtau = [], []
    for k in range(N_TICKS):
        plant.tick(d, log.q_cmd[k])
        np.testing.assert_array_equal(d.actuator_force, d.ctrl)  # torque motors: force = ctrl = servo torque
        dq.append(np.abs(d.qpos - log.qpos[k]).max())
        dtau.append(np.abs(d.actuator_force - log.torque[k]).max())
    assert max(dq) < QPOS_ATOL, np.round(dq, 8)
    assert max(dtau) < TORQUE_ATOL, np.round(dtau, 3)
    # not a trivial agreement: the legs moved and the servos carried the robot
    assert np.abs(log.qpos[-1] - log.qpos[0])[robot.leg_qpos_adr(mc)].max() > 5e-3
    assert np.abs(log.torque).max() > 30.0 and not plant.tripped.any()


@pytest.mark.parametrize("timestep", [0.002, 0.001])
def test_spring_plant_is_the_old_code_path(timestep):
    """servo="spring": the model is untouched and the ticks are the experiments' old loop
    (``ctrl[:] = q_cmd``, 8 ms / dt ``mj_step``) bit for bit."""
    model = robot.load_model("johnny5")
    model.opt.timestep = timestep
    fields = {k: np.array(getattr(model, k)) for k in ("actuator_gainprm", "actuator_biasprm", "actuator_ctrlrange",
                                                        "actuator_forcerange")}
    plant = plant_c.Plant(model, "spring")
    for k, v in fields.items():
        np.testing.assert_array_equal(getattr(model, k), v)
    n_sub = int(round(0.008 / timestep))
    assert plant.n_substeps == n_sub
    old, new = mujoco.MjData(model), mujoco.MjData(model)
    for d in (old, new):
        mujoco.mj_resetDataKeyframe(model, d, 0)
        d.qpos[2] += 0.001
    mujoco.mj_forward(model, old)
    plant.reset(new)
    rng = np.random.default_rng(0)
    q0 = np.array(model.key_ctrl[0])
    for k in range(60):
        q = q0 + 0.02 * np.sin(0.1 * k + rng.uniform(0, 6, 12))
        old.ctrl[:] = q
        for _ in range(n_sub):
            mujoco.mj_step(model, old)
        plant.tick(new, q)
    for f in ("qpos", "qvel", "sensordata", "actuator_force"):
        np.testing.assert_array_equal(getattr(new, f), getattr(old, f), err_msg=f)
    assert not plant.tripped.any() and plant.state is None


@pytest.mark.parametrize("sole", robot.SOLES)
def test_dynamixel_plant_latency_and_trip(sole):
    """The goal of tick k is tick k-1's command (two runs differing only in the first command agree
    after tick 0, differ after tick 1); the legs' addresses follow the sole; a trip is reported."""
    runs = []
    for dq in (0.0, 0.02):
        m = robot.load_model("johnny5", sole=sole)
        plant = plant_c.Plant(m, "dynamixel_soft")
        np.testing.assert_array_equal(plant.q_adr, robot.leg_qpos_adr(m))
        np.testing.assert_array_equal(plant.v_adr, robot.leg_dof_adr(m))
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        plant.reset(d)
        q0 = np.array(m.key_ctrl[0])
        qs = []
        for k in range(3):
            plant.tick(d, q0 + (dq if k == 0 else 0.0))
            qs.append(np.array(d.qpos))
        runs.append(qs)
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert np.abs(runs[0][1] - runs[1][1]).max() > 1e-6
    # overload: a trip level every loaded servo passes at once; the tick reports it (torque off, brake)
    assert not plant.tripped.any() and plant.trip_tick is None
    plant.params = plant.params._replace(trip_level=0.0 * plant.params.trip_level + 1e-6)
    plant.tick(d, q0)
    assert plant.tripped.any() and plant.trip_tick == 3 and len(plant.tripped_joints()) == plant.tripped.sum()
    assert np.all(plant.state.integ[plant.tripped] == 0.0)
