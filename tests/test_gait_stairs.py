"""GPG stair options (thesis 7.3, 7.4, 8.2): posture, extra small step, swing height from the edge,
automatic step times, and what they do to the planned torques (NumPy + MuJoCo C)."""

import numpy as np
import pytest

from jaxwalk import gait, robot
from jaxwalk import scenarios as SC
from jaxwalk.gait import feasibility as F
from jaxwalk.gait import stair_options as SO
from jaxwalk.gait.generator import GaitConfig
from jaxwalk.gait.numpy_generator import generate_numpy


@pytest.fixture(scope="module")
def model():
    return robot.load_model("johnny5")


def test_options_off_are_bit_for_bit_and_act_on_stairs_only():
    walk = gait.straight_walk(n_steps=4, length=0.1)
    opts = GaitConfig(stair_lean=0.2, stair_lead_lean=-0.2, stair_cob_drop=0.05)
    a, b = generate_numpy(walk), generate_numpy(walk, opts)
    for f in a._fields:
        np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)), err_msg=f)
    st = SC.get("stairs_up_10cm").plan()
    a, b = generate_numpy(st), generate_numpy(st, opts)
    np.testing.assert_array_equal(a.rf_pos, b.rf_pos)
    assert np.max(np.abs(b.cob_rpy[:, 1] - a.cob_rpy[:, 1])) > 0.15
    assert np.min(b.cob_pos[:, 2] - a.cob_pos[:, 2]) < -0.04
    with pytest.raises(ValueError, match=r"stair_lean=0\.7 rad: \|lean\| must be <= 0\.5236 rad"):
        generate_numpy(st, GaitConfig(stair_lean=0.7))


def test_stair_steps_are_classified_by_the_support_foot():
    up = SC.get("stairs_up_10cm").plan()  # standing, (lead R, trail L) x 3, standing
    upper, lower = SO.support_levels(up)
    np.testing.assert_array_equal(upper, [0, 0, 1, 0, 1, 0, 1, 0])  # the trailing swings stand on the upper foot
    np.testing.assert_array_equal(lower, [0, 1, 0, 1, 0, 1, 0, 0])
    np.testing.assert_array_equal(SO.split_steps(up), [0, 1, 0, 1, 0, 1, 0, 0])
    down = gait.stairs(rise=0.10, n_steps=3, up=False)
    upper, lower = SO.support_levels(down)
    np.testing.assert_array_equal(upper, [0, 1, 0, 1, 0, 1, 0, 0])  # descending, the lead swing's support is upper
    assert not np.any(SO.support_levels(gait.straight_walk(n_steps=4))[0])


def test_lean_lowers_and_lower_cob_raises_the_support_knee_torque_on_15cm_stairs(model):
    """Thesis 7.4 on stairs_up_15cm, support knee RMS over the upper-support single supports:
    leaning forward moves the whole-body CoM toward the bent knee (the shorter lever of the ground force
    about it) -> less knee torque, paid at the ankle pitch; a lower CoB bends the support knee more ->
    more knee torque ("this would increase the torques in the knees because they are more bent")."""
    plan = SC.get("stairs_up_15cm").plan()
    upper = SO.support_levels(plan)[0] > 0

    def knee(**kw):
        rep = F.plan_torques(plan, GaitConfig(**kw), model=model)
        return F.support_torque(rep, "kn_p", upper), F.support_torque(rep, "an_p", upper)

    k0, a0 = knee()
    k_lean, a_lean = knee(stair_lean=0.15)
    k_drop, _ = knee(stair_cob_drop=0.03)
    assert k_lean < k0 - 2.0 and a_lean > a0  # ~83 -> ~80 N m; the ankle takes the moment
    assert k_drop > k0 + 2.0  # ~83 -> ~87 N m


def test_ten_cm_stairs_become_feasible_with_the_options(model):
    """stairs_up_10cm as planned is out of reach (thesis Fig. 7.2, "overstretched knees"); with the CoB
    lowered 4 cm while the feet are split, the lead swing leaning back 0.25 rad (its hip pitch is the
    next limit), swing height from the stair edge, a 1.5 cm vertical approach and step times from the
    joint speed limit, the open-loop plan passes every check."""
    plan = gait.stairs(rise=0.10, tread=0.25, n_steps=3, swing_height="edge")
    cfg = GaitConfig(stair_cob_drop=0.04, stair_lead_lean=-0.25, swing_cfg=gait.SwingConfig(dz_appro=0.015))
    a = SO.auto_step_times(plan, cfg, model)
    assert a.converged
    rep = F.check_torques(a.plan, report=a.report)
    assert np.all(rep.peak_speed <= 0.8 * rep.no_load_speed + 1e-9)
    assert np.all(a.plan.durations() >= plan.durations() - 1e-9) and np.max(a.plan.durations()[1:-1]) < 2.5


def test_auto_step_times_slow_big_steps_to_the_servo_speed(model):
    """Thesis 7.3: 0.25 m steps in 1 s are too fast for the joints; the automatic step time stretches
    the SSPs until every joint stays under 0.8 x the H54 no-load speed (3.47 rad/s)."""
    plan = gait.straight_walk(n_steps=6, length=0.25, step_time=1.0)
    before = F.plan_torques(plan, model=model)
    assert before.peak_speed.max() > 0.8 * 3.47
    a = SO.auto_step_times(plan, model=model)
    assert a.converged and a.report.peak_speed.max() <= 0.8 * 3.47 + 1e-9
    dur, dsp_time = a.plan.durations(), a.plan.dsp_ratio * a.plan.durations()
    assert np.max(dur) > 1.0
    np.testing.assert_allclose(dsp_time, plan.dsp_ratio * plan.durations())  # only the SSP grows


def test_extra_small_step_and_edge_swing_height():
    """Thesis 7.4: on 28 cm treads every climb stays at 25 cm with an additional 3 cm step per tread."""
    p = gait.stairs(rise=0.17, tread=0.28, n_steps=3, cob_height=0.58, extra_step="auto")
    info = gait.footsteps.swing_inputs(p)
    swing = p.moving_foot != 0
    length, rise = np.asarray(info["length"])[swing], (np.asarray(info["z1"]) - np.asarray(info["z0"]))[swing]
    np.testing.assert_allclose(np.sort(np.unique(np.round(length, 9))), [0.015, 0.03, 0.25])
    np.testing.assert_allclose(length[np.abs(rise) > 0.01], 0.25)
    x = np.asarray(p.rf)[:, 0]
    assert np.all(np.abs(x - 0.28 * np.round(x / 0.28)) <= 0.015 + 1e-9)  # sole (0.22 m) stays on its tread
    with pytest.raises(ValueError, match=r"^extra_step=0\.03 m must be <= 0\.01"):
        gait.stairs(rise=0.05, tread=0.25, extra_step=0.03)
    assert SO.auto_extra_step(0.25) == 0.0 and abs(SO.auto_extra_step(0.28) - 0.03) < 1e-12
    e = gait.stairs(rise=0.10, n_steps=2, swing_height="edge")
    np.testing.assert_allclose(e.swing_height[e.moving_foot != 0], 0.10 + 0.02)
    d = gait.stairs(rise=0.10, n_steps=2, up=False, swing_height="edge")
    np.testing.assert_allclose(d.swing_height[d.moving_foot != 0], 0.02)
    # off: today's plan, bit for bit
    a, b = gait.stairs(rise=0.1), gait.stairs(rise=0.1, extra_step=0.0, swing_height=0.1)
    for f in a._fields:
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


def test_check_reach_makes_the_generator_flag_out_of_reach_plans():
    plan = SC.get("stairs_up_10cm").plan()
    assert not generate_numpy(plan).infeasible[0]
    assert generate_numpy(plan, GaitConfig(check_reach=True)).infeasible[0]
    assert not generate_numpy(SC.get("stairs_up_5cm").plan(), GaitConfig(check_reach=True)).infeasible[0]


def test_stair_options_as_values_equal_the_static_options_and_batch_per_candidate():
    """Issue 22 item 3: the options a search gives each candidate (``params.gait``, traced under vmap)
    make the same reference as the static GaitConfig fields; zeros change nothing; one batch carries
    several option sets, each its own reference."""
    import jax
    import jax.numpy as jnp

    from jaxwalk.params import GaitOptions

    st = SC.get("stairs_up_10cm").plan()
    n = gait.plan_ticks(st, 0.008)
    vals = dict(stair_lean=0.15, stair_lead_lean=-0.25, stair_cob_drop=0.04)
    static = generate_numpy(st, GaitConfig(**vals))
    as_values = generate_numpy(st, GaitConfig(), options=GaitOptions(**vals))
    for f in static._fields:
        np.testing.assert_array_equal(np.asarray(getattr(static, f)), np.asarray(getattr(as_values, f)), err_msg=f)
    off, zeros = generate_numpy(st), generate_numpy(st, options=GaitOptions())
    for f in off._fields:
        np.testing.assert_array_equal(np.asarray(getattr(off, f)), np.asarray(getattr(zeros, f)), err_msg=f)
    with pytest.raises(ValueError, match=r"give each value once"):
        generate_numpy(st, GaitConfig(stair_lean=0.1), options=GaitOptions())
    # JAX, two candidates in one vmap: each matches its own static reference (float32 against float64)
    cand = GaitOptions(*(jnp.array([0.0, v], jnp.float32) for v in (0.15, -0.25, 0.04)))
    refs = jax.jit(jax.vmap(lambda o: gait.generate(st, GaitConfig(), n, options=o)))(cand)
    for i, want in enumerate((off, static)):
        for f in ("cob_pos", "cob_rpy", "rf_pos", "lf_pos"):
            np.testing.assert_allclose(np.asarray(getattr(refs, f))[i], np.asarray(getattr(want, f)), atol=2e-4,
                                       err_msg=f"candidate {i}: {f}")
    assert float(np.max(np.abs(np.asarray(refs.cob_rpy)[1, :, 1] - np.asarray(refs.cob_rpy)[0, :, 1]))) > 0.2
