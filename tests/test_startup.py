"""Where the robot puts its CoB for a given YAML, and how the gains come on (ROBOTIS_STACK §1.0, §6.3).

* one CoB offset: the balance controller's manual adjustment (``cob_x/y_offset_m``); the GPG adds none;
* SetBalanceParam's 2 s quintic blend from the module's start values, in the controller, the
  simulator and the NumPy runtime alike.
"""

import numpy as np
import pytest

import jaxwalk.gait as G
from jaxwalk.balance import init_state, step
from jaxwalk.balance.startup import (
    MODULE_START_COB_X,
    UPDATING_DURATION,
    blend_factor,
    module_start_balance,
    startup_params,
)
from jaxwalk.balance.synthetic import measurement_stream, reference_stream, tick
from jaxwalk.params import BalanceParam, controller_preset, default_params

DT = 0.008


def _robotis_quintic(tf):
    """ROBOTIS ``setBalanceParamServiceCallback``: the 6x6 boundary system solved for the blend gain."""
    A = np.array([[0, 0, 0, 0, 0, 1], [0, 0, 0, 0, 1, 0], [0, 0, 0, 2, 0, 0],
                  [tf**5, tf**4, tf**3, tf**2, tf, 1], [5 * tf**4, 4 * tf**3, 3 * tf**2, 2 * tf, 1, 0],
                  [20 * tf**3, 12 * tf**2, 6 * tf, 2, 0, 0]], float)
    c = np.linalg.solve(A, np.array([0, 0, 0, 1.0, 0, 0]))
    return lambda ts: np.polyval(c, ts)


def test_gpg_plans_the_com_and_the_controller_adds_the_one_offset():
    """Same YAML, same CoB as the robot: CoB_cmd = CoM_plan + cob_offset (-0.015 m), not -0.025 m."""
    import jax

    cfg = G.GaitConfig(variant="thesis").resolved()
    plan = G.straight_walk(3, start_end_time=0.8)
    ref = jax.tree.map(np.asarray, G.generate(plan, cfg))
    # the GPG's CoB is the preview CoM itself: the cart-table ZMP (eq. 2.3) of cob_pos is zmp_model
    np.testing.assert_allclose(ref.zmp_model, ref.cob_pos[:, :2] - cfg.h_com / cfg.g * ref.com_acc[:, :2], atol=2e-4)
    # every controller adds the YAML offset once, in S_robot (the open loop too: the module with all
    # gains at 0 still applies cob_adj, ROBOTIS_STACK §5.2)
    r = reference_stream(0.1)
    m = measurement_stream(r, noise_f=0, noise_t=0, imu_noise=0, roll_amp=0, pitch_amp=0)
    for kind in ("open_loop", "robotis", "thesis"):
        p = default_params(controller_preset(kind))
        p = p._replace(balance=p.balance._replace(cob_x_offset_m=-0.015, cob_y_offset_m=0.004),
                       thesis=p.thesis._replace(zmp_p=0.0))  # no ZMP correction on the CoB
        st = init_state(p, tick(r, 0), tick(m, 0)).balance
        _, out, d = step(st, tick(r, 0), tick(m, 0), p, kind)
        np.testing.assert_allclose(np.asarray(out.cob_pos) - tick(r, 0).cob_pos, [-0.015, 0.004, 0.0], atol=1e-12,
                                   err_msg=kind)
        np.testing.assert_allclose(np.asarray(d.cob_adj)[:2], [-0.015, 0.004], atol=1e-12, err_msg=kind)


def test_blend_is_the_robotis_quintic():
    """s(t) equals the ROBOTIS polynomial evaluated after the 8 ms increment, tick by tick."""
    q = _robotis_quintic(UPDATING_DURATION)
    n = int(round(UPDATING_DURATION / DT))
    ts = -UPDATING_DURATION + DT * np.arange(n)  # plan times of the start-up ticks
    s = np.array([float(blend_factor(t, UPDATING_DURATION, DT)) for t in ts])
    sys_time = DT * (np.arange(n) + 1)  # balance_update_sys_time_ after its increment
    np.testing.assert_allclose(s[:-1], q(sys_time[:-1]), atol=1e-12)
    assert s[-1] == 1.0 and float(blend_factor(0.0, UPDATING_DURATION, DT)) == 1.0  # done: desired set
    assert np.all(np.diff(s) > 0) and s[0] == pytest.approx(q(DT), abs=1e-15)
    assert float(blend_factor(-1.0, 0.0, DT)) == 1.0  # updating_duration <= 0: at once


def test_startup_params_from_the_module_state_to_the_yaml():
    p = default_params("robotis")
    p0 = startup_params(p, 0.0)
    start = module_start_balance()
    assert p0.balance == start and start.cob_x_offset_m == MODULE_START_COB_X == -0.010
    assert start.foot_roll_torque_p_gain == 0.0 and start.roll_gyro_cut_off_frequency == 1.0
    assert not np.any(p0.joint_feedback.p) and p0.common == p.common and p0.saturation == p.saturation
    p1 = startup_params(p, 1.0)
    assert p1.balance == p.balance  # bit for bit at the end of the blend
    np.testing.assert_array_equal(p1.joint_feedback.p, p.joint_feedback.p)
    half = startup_params(p, 0.5).balance
    for k in BalanceParam._fields:
        assert getattr(half, k) == pytest.approx(0.5 * (getattr(p.balance, k) + getattr(start, k)))
    th = default_params("thesis_start")
    assert startup_params(th, 0.0).thesis.zmp_p == 0.0 and startup_params(th, 0.0).thesis.landing_threshold == -150.0


def test_runtime_blends_the_cob_offset_in_while_standing():
    """NumPy runtime from t = -2 s: the CoB command moves from -0.010 m to -0.015 m along the quintic,
    with no step, and the walk's first tick uses the YAML exactly."""
    from jaxwalk.runtime import Runtime

    p = default_params("robotis")
    z = default_params("zero")  # only the offset acts: the CoB offset is the IK's input, read back by FK
    p = z._replace(balance=z.balance._replace(cob_x_offset_m=p.balance.cob_x_offset_m))
    rt = Runtime(p, "robotis", safety=False)
    rt.load_plan(G.straight_walk(2, start_end_time=0.8))
    r = reference_stream(0.1)
    m = tick(measurement_stream(r, noise_f=0, noise_t=0, imu_noise=0, roll_amp=0, pitch_amp=0), 0)
    from jaxwalk.kinematics import legs_fk

    xs, ts = [], -UPDATING_DURATION + DT * np.arange(int(round(UPDATING_DURATION / DT)) + 2)
    for t in ts:
        q, _ = rt.step(m, t)
        rf, _, lf, _ = legs_fk(q)  # soles relative to the CoB
        xs.append(-0.5 * (rf[0] + lf[0]))  # CoB x relative to the feet middle
    xs = np.array(xs) - xs[-1]  # relative to the walk's CoB command (offset -0.015 m)
    s = np.array([float(blend_factor(t, UPDATING_DURATION, DT)) for t in ts])
    np.testing.assert_allclose(xs, (1.0 - s) * (MODULE_START_COB_X - p.balance.cob_x_offset_m), atol=2e-5)
    assert np.max(np.abs(np.diff(xs))) < 6e-5  # 5 mm over 2 s: no step
    with pytest.raises(ValueError, match="startup=-1"):
        Runtime(p, "robotis", startup=-1.0)
