"""MJX's Warp backend (issue 20): ``physics = "warp"`` runs the same closed loop as ``"jax"`` (controller,
sensors and metrics JAX in the same jitted tick; only put_model / make_data / step change impl), the
randomised model fields reach Warp per world, and a Warp rollout agrees with the JAX one and with MuJoCo C.

One batch of three open-loop rollouts (default model: ``dynamixel_mid`` servo, rubber sole; float32, no
start-up) runs once per backend: ``default_gait`` and ``stairs_up_5cm`` in the nominal world, and
``default_gait`` in a world with the thesis model and terrain errors (mass, CoM, servo gains, torque
limits, friction, sole stiffness, box heights: every field of ``randomize.model_in_axes``). MuJoCo C
(float64, ``jaxwalk.plant_c``, the same servo per substep) is fed the JAX run's commands: the open loop's
commands depend on the state only a little (joint feedback), so each MJX backend is compared with C driven
by that backend's own commands: a check of the physics alone. Warp runs on its CPU device here.
"""

import numpy as np
import pytest

from jaxwalk import plant_c, randomize, robot
from jaxwalk import types as JT

N_TICKS = 350  # 2.8 s of plan: default_gait's first 2 steps; on stairs_up_5cm the first swing foot is on stair 1
SERVO = "dynamixel_mid"
# Tolerances, per rollout (default_gait, stairs_up_5cm, default_gait with errors), from the max |qpos| difference
# over the run [m / rad] measured on the 2-core Intel Xeon VM (warp-lang 1.18.0 on CPU, mujoco 3.17.0, float32):
#   Warp - JAX   1.4e-4, 2.5e-3, 5.5e-3        Warp - C   1.4e-4, 3.7e-3, 1.5e-2
#   JAX - C      2.1e-4, 6.5e-5, 7.0e-4        (C float64, driven by each backend's own commands)
# Each bound is the measured value x ~2-4: loose enough for float32 reordering, tight enough to fail on a world
# field Warp ignores (terrain boxes left where the MJCF has them gave 6.5e-2 on the stairs). Warp's distance
# to C on the stairs and the error world is 5-20x JAX's: not explained yet (README, "Physics backend").
QPOS_WARP_JAX = np.array([5e-4, 1e-2, 2e-2])
QPOS_WARP_C = np.array([5e-4, 1e-2, 4e-2])
QPOS_JAX_C = np.array([1e-3, 5e-4, 3e-3])
# N, RMS over ticks of the per-foot normal force (Warp reads it from cfrc_ext, JAX from its contact list; the
# motions differ by the qpos above too); measured 1.9, 10.1, 20.2 N against loads of 220-480 N
GRF_RMS_N = np.array([6.0, 30.0, 50.0])
PEAK_TOL = 0.05  # relative, the peak normal force on a foot over the run


def _warp_or_skip():
    from mujoco.mjx import warp as mjxw

    if not mjxw.WARP_INSTALLED:
        pytest.skip("warp-lang is not installed (pip install warp-lang==1.18.0): the Warp backend cannot run")
    import warp as wp

    try:
        wp.get_device("cpu")
    except Exception as e:  # noqa: BLE001  (any failure to bring up Warp's CPU device: say why and skip)
        pytest.skip(f"Warp has no CPU device here ({e}): the Warp backend cannot run on this machine")


@pytest.fixture(scope="module")
def runs():
    _warp_or_skip()
    import jax

    from jaxwalk import sim

    model = robot.load_model("johnny5")
    nominal = randomize.none_spec()
    errors = randomize.level_spec(model_errors="thesis", terrain_error="thesis")
    entries = [("default_gait", nominal, 1), ("stairs_up_5cm", nominal, 1), ("default_gait", errors, 1)]
    scen, _, names = sim.build_rollouts(entries, jax.random.PRNGKey(3), model)
    params = sim.broadcast_params(sim.default_params("open_loop"), len(names))
    keys = jax.random.split(jax.random.PRNGKey(0), len(names))
    res = {}
    for physics in JT.PHYSICS:
        cfg = sim.SimConfig(controller="open_loop", gait=sim.controller_gait("open_loop"), n_ticks=N_TICKS, log=True,
                            servo=SERVO, startup=0.0, physics=physics)
        mx = sim.put_model(model, physics)
        res[physics] = jax.device_get(sim.batched_rollout(cfg, mx)(params, scen, keys))
    scen = jax.device_get(scen)
    c_qpos = {physics: np.array([_c_run(scen, i, res[physics][1].q_cmd[i]) for i in range(len(names))])
              for physics in JT.PHYSICS}
    return dict(names=names, jax=res["jax"], warp=res["warp"], c_qpos=c_qpos, scen=scen)


def _c_run(scen, i, q_cmd):
    """qpos per tick of MuJoCo C (float64, jaxwalk.plant_c) in rollout i's world, driven by ``q_cmd``."""
    import mujoco

    world = randomize.world_at(scen.world, i)
    mc = robot.load_model("johnny5", terrain=randomize.true_terrain(world))
    randomize.apply_world(mc, world)
    plant = plant_c.Plant(mc, SERVO, errors=world.model)
    d = mujoco.MjData(mc)
    mujoco.mj_resetDataKeyframe(mc, d, 0)
    d.qpos[2] += float(scen.z0[i])
    plant.reset(d)
    q = []
    for k in range(q_cmd.shape[0]):
        plant.tick(d, q_cmd[k])
        q.append(np.array(d.qpos))
    return np.array(q)


def _max_diff(a, b):
    return np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64)).max(axis=(1, 2))  # per rollout


def test_warp_rollout_matches_jax_and_c(runs):
    (oj, lj), (ow, lw), qc = runs["jax"], runs["warp"], runs["c_qpos"]
    wj, wc, jc = _max_diff(lw.qpos, lj.qpos), _max_diff(lw.qpos, qc["warp"]), _max_diff(lj.qpos, qc["jax"])
    print("max |qpos| warp-jax", wj, "warp-C", wc, "jax-C", jc)
    assert np.all(wj < QPOS_WARP_JAX), wj
    assert np.all(wc < QPOS_WARP_C), wc
    assert np.all(jc < QPOS_JAX_C), jc
    assert np.all(oj.success) and np.all(ow.success)
    # not a trivial agreement: the robot walked (measured 0.034, 0.128, 0.067 m in 2.8 s), and the stairs rollout stands on stair 1 (5 cm)
    assert np.all(lw.qpos[:, -1, 0] - lw.qpos[:, 0, 0] > 0.02), lw.qpos[:, -1, 0]
    m = robot.load_model("johnny5")
    feet = [m.body(f"{s}_leg_foot_link").id for s in ("r", "l")]
    z = lw.xpos[runs["names"].index("stairs_up_5cm")][:, feet, 2]  # (ticks, 2) m
    assert z[-1].max() - z[0].max() > 0.04, z[-1] - z[0]


def test_warp_metrics_and_forces_match_jax(runs):
    """Per-foot normal force and the outcome fields built on it (Warp: cfrc_ext of the sole body; JAX: the
    contact list) agree within the stated tolerances; the model errors reached Warp per world."""
    (oj, lj), (ow, lw) = runs["jax"], runs["warp"]
    rms = np.sqrt(np.nanmean((lw.grf - lj.grf) ** 2, axis=(1, 2)))
    print("grf rms warp-jax [N]", rms, "peak", lj.grf.max(axis=(1, 2)), lw.grf.max(axis=(1, 2)))
    assert np.all(rms < GRF_RMS_N), rms
    np.testing.assert_allclose(lw.grf.max(axis=(1, 2)), lj.grf.max(axis=(1, 2)), rtol=PEAK_TOL)
    print("distance", oj.distance, ow.distance, "cob rms", oj.cob_rms_error, ow.cob_rms_error)
    np.testing.assert_allclose(ow.distance, oj.distance, atol=QPOS_WARP_JAX.max())
    np.testing.assert_allclose(ow.cob_rms_error, oj.cob_rms_error, atol=QPOS_WARP_JAX.max())
    # the world with model errors walks differently from the nominal one in both backends, by the same amount
    a, b = runs["names"].index("default_gait"), len(runs["names"]) - 1
    dj = np.abs(lj.qpos[b] - lj.qpos[a]).max()
    dw = np.abs(lw.qpos[b] - lw.qpos[a]).max()
    print("errors world vs nominal: jax", dj, "warp", dw)
    assert dj > 2 * QPOS_WARP_JAX[2] and abs(dw - dj) < QPOS_WARP_JAX[2], (dj, dw)


def test_unknown_physics_is_refused():
    from jaxwalk import sim

    with pytest.raises(ValueError, match=r"^physics='bullet': expected one of jax, warp$"):
        sim.SimConfig(physics="bullet")
    with pytest.raises(ValueError, match=r"^physics='bullet': expected one of jax, warp$"):
        robot.put_model(robot.load_model("johnny5"), "bullet")
    assert sim.SimConfig().physics == "jax" == JT.Physics.JAX


def test_gradients_refuse_warp():
    from jaxwalk import sim

    with pytest.raises(ValueError, match=r"gradient evaluation needs physics='jax'"):
        sim.evaluate(None, [], 0, controller="robotis", differentiable=True, servo="spring", physics="warp")
