"""Closed loop in MJX (CPU, small batches): progress, fall detection, masking, batching (sharding: test_sharding.py)."""

from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk import replay, sensors, sim
from jaxwalk.metrics import FAIL_DIVERGED, FAIL_FALL, FAIL_NONE, TIP_MARGIN

ROOT = Path(__file__).resolve().parents[1]
TICKS = 100  # 0.8 s: enough for the masking/batching checks


@pytest.fixture(scope="module")
def short():
    """Robotis controller, thesis faults, 'short_walk' cut to TICKS, batch of 4 (one compiled program)."""
    model, mx = sim._model("johnny5")
    scen, _, _ = sim.make_scenarios("short_walk", "thesis", 4, seed=3, model=model)
    # startup 0: the gains on at t = 0 (updating_duration 0) keeps these masking checks at TICKS ticks
    # the log on (the latency test reads it; the outcomes do not depend on it): one program for every test here
    cfg = sim.SimConfig(controller="robotis", gait=sim.controller_gait("robotis"), n_ticks=TICKS, startup=0.0, log=True)
    fn = sim.batched_rollout(cfg, mx)
    keys = jax.random.split(jax.random.PRNGKey(0), 4)
    return dict(model=model, mx=mx, scen=scen, cfg=cfg, fn=fn, keys=keys)


def test_open_loop_short_walk_makes_progress():
    out, log, info = sim.simulate("short_walk", controller="open_loop", noise="none", batch=1, log=True)
    assert bool(out.success[0]) and int(out.failure[0]) == FAIL_NONE
    planned = 0.3  # 4 steps of 0.1 m: the feet end (n - 1) * 0.1 m ahead
    assert abs(float(out.distance[0]) - planned) < 0.05
    assert float(out.max_tilt[0]) < 0.1
    # the true CoB follows the plan and the support-foot CoP stays inside the sole in SSP
    assert float(out.cob_rms_error[0]) < 0.02
    assert float(out.min_zmp_margin[0]) > -1e-3
    assert np.all(log.alive[0])
    # the log's CoB path ends where the reference does
    np.testing.assert_allclose(log.cob[0, -1, :2], log.ref.cob_pos[0, -1, :2], atol=0.03)
    # F/T with ideal sensors: the reading is the raw wrench minus the air wrench (eq. 6.3) of the
    # same sample, and it equals the sole's contact normal force, an independent computation from
    # the contacts (the sample of tick k+1 and grf of row k share a forward pass); the raw
    # sensor-site force is lower by the foot's weight, which the calibration removes
    air = np.asarray(sensors.sensor_params(sim._model("johnny5")[0]).ft_air)
    np.testing.assert_allclose(log.ft_meas[0], log.ft_true[0] - air, atol=1e-3)
    loaded = log.grf[0, :-1] > 100.0
    assert loaded[:, 0].sum() > 100 and loaded[:, 1].sum() > 100
    err_meas = np.abs(log.ft_meas[0, 1:, :, 2] - log.grf[0, :-1])[loaded]
    err_raw = np.abs(log.ft_true[0, 1:, :, 2] - log.grf[0, :-1])[loaded]
    assert np.median(err_meas) < 1.0 and np.percentile(err_meas, 95) < 5.0
    assert np.median(err_raw) == pytest.approx(-air[0, 2], abs=1.0)
    # ZMP margin and time tipping, recomputed in NumPy from the log's CoP and foot poses
    margin, edge = replay.support_margin(log, sim._model("johnny5")[0])
    tipping = margin[0] < TIP_MARGIN
    assert tipping.sum() > 0  # the open-loop support foot rolls onto its inner edge in SSP (README)
    # mostly a side edge; on the default model (Dynamixel servo, rubber sole) also the toe or heel at times
    # (the old spring / rigid-sole model tipped on side edges only)
    assert np.isin(edge[0][tipping], (0, 1)).all() and np.mean(edge[0][tipping] == 1) > 0.5
    assert abs(float(out.time_tipping[0]) / sim.DT - tipping.sum()) <= 2
    assert float(out.min_zmp_margin[0]) == pytest.approx(float(margin[0].min()), abs=1e-4)


def test_command_latency_in_the_closed_loop(short):
    """The ROBOTIS framework sync-writes last cycle's goal: two rollouts of the same world whose first commands
    differ (another CoB x offset) have the same physics after tick 0 and differ from tick 1 on (the Dynamixel
    servo models; the default one here)."""
    assert short["cfg"].servo != "spring"
    pb = sim.broadcast_params(sim.default_params("robotis"), 4)
    off = np.array(pb.balance.cob_x_offset_m)
    off[1] = off[0] + 0.035
    pb = pb._replace(balance=pb.balance._replace(cob_x_offset_m=jnp.asarray(off)))
    same = jax.tree.map(lambda x: jnp.broadcast_to(x[:1], x.shape), short["scen"])  # world 0 in every row
    _, log = jax.device_get(short["fn"](pb, same, short["keys"]))
    assert np.abs(log.q_cmd[0, 0] - log.q_cmd[1, 0]).max() > 1e-3  # the commands differ at tick 0
    np.testing.assert_array_equal(log.qpos[0, 0], log.qpos[1, 0])  # ... the bus still carried the keyframe goal
    assert np.abs(log.qpos[0, 1] - log.qpos[1, 1]).max() > 1e-6


def test_still_stand_tracks_the_cob_the_robot_commands():
    """robotis at the OPC YAML, no faults, standing: the CoB sits where the robot commands it (plan CoM +
    cob_x_offset_m, blended in over the 2 s start-up), so the tracking error is the servos' few mm, not the
    15 mm of a manual offset counted as error (or counted twice)."""
    # the same call as tests/test_replay.py::test_real_rollout: one compiled program for both (keep them equal)
    out, log, info = sim.simulate("stand", controller="robotis", noise="none", batch=1, log=True, n_ticks=250)
    assert info["startup"] == 2.0 and bool(out.success[0])
    assert float(out.duration[0]) == pytest.approx(250 * sim.DT, abs=1e-4)  # plan time; the start-up not counted
    assert log.t.shape == (1, 250) and float(log.t[0, 0]) == pytest.approx(sim.DT)  # the log: plan ticks only
    assert float(log.diag.cob_adj[0, 0, 0]) == pytest.approx(-0.015, abs=1e-7)  # blend finished at t = 0
    assert float(out.cob_rms_error[0]) < 0.006
    # the true CoB stands 15 mm (the YAML offset) behind the plan's CoM, within the servo sag
    dx = float(np.mean(log.cob[0, -50:, 0] - log.ref.cob_pos[0, -50:, 0]))
    assert -0.015 - 0.008 < dx < -0.015 + 0.008


def test_nan_rollout_is_masked_and_neighbours_keep_their_bits(short):
    params = sim.default_params("robotis")
    pb = sim.broadcast_params(params, 4)
    # rollout 2 gets other gains (vmap over gain sets); rollout 1 gets a NaN servo gain (diverges)
    gyro = np.array(pb.balance.foot_roll_gyro_p_gain)
    gyro[2] = 0.5
    pb = pb._replace(balance=pb.balance._replace(foot_roll_gyro_p_gain=jnp.asarray(gyro)))
    me = short["scen"].world.model
    kp = np.array(me.kp_scale)
    kp[1, 3] = np.nan
    scen = short["scen"]._replace(world=short["scen"].world._replace(model=me._replace(kp_scale=jnp.asarray(kp))))
    out, _ = jax.device_get(short["fn"](pb, scen, short["keys"]))
    clean, _ = jax.device_get(short["fn"](pb, short["scen"], short["keys"]))
    assert int(out.failure[1]) == FAIL_DIVERGED and not bool(out.success[1])
    assert bool(clean.success[1])
    # the NaN rollout changes nothing in the others: bit-identical to the batch without it
    for f in out._fields:
        np.testing.assert_array_equal(np.asarray(getattr(out, f))[[0, 2, 3]],
                                      np.asarray(getattr(clean, f))[[0, 2, 3]], err_msg=f)
    assert float(out.fall_time[1]) == pytest.approx(sim.DT)
    for i in (0, 2, 3):
        assert bool(out.success[i]) and np.isfinite(out.cob_rms_error[i])
    # each rollout runs its own gain set: the batch with rollout i's gains in every row gives rollout i
    # bit for bit (the same program; a batch of 1 would be another compilation and XLA's other vectorisation,
    # ~1e-3 apart: tests/test_sharding.py checks one-at-a-time runs bit for bit)
    for i in (0, 2):
        own = jax.tree.map(lambda x: jnp.broadcast_to(x[i], x.shape), pb)
        alone, _ = jax.device_get(short["fn"](own, short["scen"], short["keys"]))
        for f in out._fields:
            np.testing.assert_array_equal(np.asarray(getattr(alone, f))[i], np.asarray(getattr(clean, f))[i],
                                          err_msg=f)
    # the two gain sets really differ in what they do
    assert abs(float(out.max_tilt[0]) - float(out.max_tilt[2])) > 0 or \
        abs(float(out.cob_rms_error[0]) - float(out.cob_rms_error[2])) > 0


def test_tilted_start_triggers_fall_detection(short):
    pb = sim.broadcast_params(sim.default_params("robotis"), 4)
    tilt = np.zeros((4, 2), np.float32)
    tilt[0, 1] = 0.6  # rad > fall_tilt 0.5; the other rollouts start upright
    scen = short["scen"]._replace(tilt0=jnp.asarray(tilt))
    out, _ = jax.device_get(short["fn"](pb, scen, short["keys"]))
    assert int(out.failure[0]) == FAIL_FALL and not bool(out.success[0])
    assert float(out.fall_time[0]) == pytest.approx(sim.DT)
    assert float(out.duration[0]) == 0.0
    assert np.all(np.asarray(out.failure[1:]) != FAIL_FALL)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="unknown scenario 'nope'"):
        sim.simulate("nope")
    with pytest.raises(ValueError, match="noise='loud'"):
        sim.make_scenarios("stand", "loud", 1, 0)
    with pytest.raises(ValueError, match="controller='pid'"):
        sim.SimConfig(controller="pid")
    with pytest.raises(ValueError, match="batch=0"):
        sim.make_scenarios("stand", "none", 0, 0)


def test_contact_pair_budget_covers_every_scenario():
    """Every planned foothold lies on at most max_geom_pairs / 8 terrain boxes (nested stairs:
    a sole sphere can touch several), so MJX's pair limit never drops a supporting contact."""
    from jaxwalk import robot
    from jaxwalk import scenarios as SC
    from jaxwalk import terrain as T

    model = robot.load_model("johnny5")
    i = [model.numeric(k).name for k in range(model.nnumeric)].index("max_geom_pairs")
    per_sphere = int(model.numeric_data[model.numeric_adr[i]]) // 8
    for name, s in SC.SCENARIOS.items():
        ter = T.make_terrain(s.terrain())
        pos, size = np.asarray(ter.pos), np.asarray(ter.size)
        plan = s.plan()
        for f in (np.asarray(plan.rf), np.asarray(plan.lf)):
            for x, y in f[:, :2]:
                for dx in (-0.11, 0.11):
                    inside = (np.abs(x + dx - pos[:, 0]) <= size[:, 0] + 0.01) & \
                             (np.abs(y - pos[:, 1]) <= size[:, 1]) & (pos[:, 2] > -5)
                    assert inside.sum() <= per_sphere, (name, x, y, int(inside.sum()))


def test_evaluate_in_fixed_chunks_equals_one_call(monkeypatch):
    """``evaluate(chunk=c)``: every device call has exactly c rollouts (one compiled shape; the
    last call padded), and the (P, R) result is the one-call result, candidate by candidate."""
    from jaxwalk import params as JP
    from tuning.scenarios import ScenarioEntry, ScenarioSet

    shapes = []

    def fake_batched_rollout(cfg, mx):
        def fn(p, s, key):
            shapes.append(int(s.z0.shape[0]))
            # a value that identifies (candidate, rollout): mass of the candidate, world of the rollout
            ident = p.common.mass * 1000.0 + s.world.model.link_mass_scale[:, 0]
            return {"ident": ident, "z0": s.z0}, None
        return fn

    monkeypatch.setattr(sim, "batched_rollout", fake_batched_rollout)
    scen = ScenarioSet((ScenarioEntry("short_walk", rollouts=3, model_errors="thesis"),
                        ScenarioEntry("stand", rollouts=2, model_errors="thesis")))
    base = JP.as_arrays(JP.default_params("robotis"))
    P = 3
    pb = jax.tree.map(lambda a: np.stack([np.asarray(a, np.float32)] * P), base)
    pb = pb._replace(common=pb.common._replace(mass=np.array([40.0, 45.0, 50.0], np.float32)))
    key = jax.random.PRNGKey(5)
    one = sim.evaluate(pb, scen, key, controller="robotis")
    assert shapes == [P * 5]
    shapes.clear()
    parts = sim.evaluate(pb, scen, key, controller="robotis", chunk=4)  # 15 rollouts -> 4 calls of 4
    assert shapes == [4, 4, 4, 4]
    for k in one:
        assert parts[k].shape == (P, 5)
        np.testing.assert_array_equal(parts[k], one[k])
    # each candidate's row carries its own parameters, the same worlds in every row (common random numbers)
    np.testing.assert_array_equal(np.floor(one["ident"] / 1000.0), np.array([[40.0], [45.0], [50.0]]) * np.ones((1, 5)))
    np.testing.assert_array_equal(one["z0"][0], one["z0"][2])
    with pytest.raises(ValueError, match="chunk=0"):
        sim.evaluate(pb, scen, key, controller="robotis", chunk=0)


def test_simulate_takes_a_gait_config_or_a_variant_not_both():
    from jaxwalk.gait import GaitConfig

    with pytest.raises(ValueError, match="gait_variant or gait_config, not both"):
        sim.simulate("default_gait", gait_variant="thesis", gait_config=GaitConfig())


def test_a_rollouts_world_does_not_depend_on_the_batch_size():
    """make_scenarios: rollout i of a scenario mix gets the world of fold_in(PRNGKey(seed), i) (its
    docstring), so a batch of 6 is the first 6 rollouts of a batch of 12, world for world (before, the
    worlds were drawn in scenario-major order and moved with the batch size)."""
    names = ["short_walk", "stand"]
    model = sim._model("johnny5")[0]
    a, _, na = sim.make_scenarios(names, "thesis", 6, 0, model)
    b, _, nb = sim.make_scenarios(names, "thesis", 12, 0, model)
    assert na == nb[:6] == ["short_walk", "stand"] * 3
    for x, y in zip(jax.tree.leaves(a.world), jax.tree.leaves(b.world)):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y)[:6])
    one, _, _ = sim.make_scenarios("stand", "thesis", 4, 0, model)  # rollout 1 of the mix is world 1
    w1 = jax.tree.map(lambda x: np.asarray(x)[1], one.world.sensor)
    for x, y in zip(jax.tree.leaves(w1), jax.tree.leaves(jax.tree.map(lambda x: np.asarray(x)[1], b.world.sensor))):
        np.testing.assert_array_equal(x, y)


def test_each_candidate_walks_the_reference_of_its_own_stair_options():
    """Issue 22 item 3: with SimConfig.gait_from_params a rollout's reference (``sim.reference``, the one
    ``sim.rollout`` walks) takes the stair options from its params.gait, so one batch carries several
    option sets: options 0 give the static thesis GPG's reference, lean 0.2 rad + CoB drop 4 cm the
    static GPG with those options (float32 against float64); without the flag params.gait is ignored."""
    import dataclasses

    from jaxwalk import scenarios as SC
    from jaxwalk.gait.numpy_generator import generate_numpy

    n = 340  # 2.72 s: the CoB drop starts at tick 219, the lean on the first upper-support step at 331
    plan = SC.get("stairs_up_5cm").plan()
    scen = sim.RolloutInputs(plan=jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * 2), plan), world=None, z0=None)
    pb = sim.broadcast_params(sim.default_params("thesis"), 2)
    pb = pb._replace(gait=pb.gait._replace(stair_lean=jnp.array([0.0, 0.2]), stair_cob_drop=jnp.array([0.0, 0.04])))
    g = sim.controller_gait("thesis")
    static = [generate_numpy(plan, gc, n) for gc in (g, dataclasses.replace(g, stair_lean=0.2, stair_cob_drop=0.04))]
    for flag, wants in ((True, static), (False, static[:1] * 2)):
        cfg = sim.SimConfig(controller="thesis", gait=g, n_ticks=n, gait_from_params=flag)
        ref = jax.device_get(jax.jit(jax.vmap(lambda p, s: sim.reference(p, s, cfg)))(pb, scen))
        for i, want in enumerate(wants):
            for f in ("cob_pos", "cob_rpy", "rf_pos", "lf_pos"):
                np.testing.assert_allclose(getattr(ref, f)[i], getattr(want, f), atol=2e-4,
                                           err_msg=f"gait_from_params={flag}, rollout {i}: {f}")
    assert float(static[0].cob_pos[n - 1, 2] - static[1].cob_pos[n - 1, 2]) > 0.02
    assert float(np.max(static[1].cob_rpy[:, 1] - static[0].cob_rpy[:, 1])) > 0.01


def test_params_with_stair_options_switch_their_reference_on():
    """A run of parameters that carry stair options (an export of a stairs_gait_options search, its
    replay, `jaxwalk simulate --params`) takes them: sim.uses_gait_params decides, host-side."""
    p = sim.default_params("thesis")
    assert not sim.uses_gait_params(p) and not sim.uses_gait_params(sim.broadcast_params(p, 3))
    q = p._replace(gait=p.gait._replace(stair_cob_drop=0.02))
    assert sim.uses_gait_params(q)
    b = sim.broadcast_params(p, 3)
    assert sim.uses_gait_params(b._replace(gait=b.gait._replace(stair_lean=jnp.array([0.0, 0.0, 0.1]))))
