"""The rubber sole (assets/thormang3/build_mjcf.py): the CoP moves continuously as the ankles tilt,
and the F/T sensor above it carries the sole's spring moment (MuJoCo C, quasi-static)."""

import mujoco
import numpy as np
import pytest

from jaxwalk import robot

AN_P = (4, 10)  # r/l ankle pitch in LEG_JOINTS order


def _tilt_steps(model, amp=0.08, levels=9, settle=1.5):
    """Tilt both ankle pitches in ``levels`` equal steps up to ``amp`` rad (the body leans back),
    letting each settle ``settle`` s; returns per level: (offset, CoP x of the right sole in its F/T
    frame [m], F/T torque y [N m], right sole pitch hinge angle [rad] or nan), averaged over the
    last 0.1 s of the level."""
    d = mujoco.MjData(model)
    q0, c0 = robot.initial_state(model)
    d.qpos[:], d.ctrl[:] = q0, c0
    for _ in range(int(1.0 / model.opt.timestep)):  # settle from the keyframe
        mujoco.mj_step(model, d)
    ft = model.sensor("r_foot_torque").adr[0]
    ff = model.sensor("r_foot_force").adr[0]
    jp = model.joint("r_sole_pitch").qposadr[0] if robot.sole_of(model) == "rubber" else None
    n, tail = int(settle / model.opt.timestep), int(0.1 / model.opt.timestep)
    out = []
    for a in np.linspace(0.0, amp, levels):
        for j in AN_P:
            d.ctrl[j] = c0[j] + a * robot.JOINT_SIGNS[j]
        acc = []
        for k in range(n):
            mujoco.mj_step(model, d)
            if k >= n - tail:
                f, t = d.sensordata[ff:ff + 3], d.sensordata[ft:ft + 3]
                # sensor frame x forward, y right, z down, FT_TO_SOLE above the sole: x_cop = (-t_y - f_x h) / f_z
                acc.append(((-t[1] - f[0] * robot.FT_TO_SOLE) / f[2], t[1], np.nan if jp is None else d.qpos[jp]))
        out.append((a, *np.mean(acc, axis=0)))
    return np.array(out)


@pytest.fixture(scope="module")
def ramps():
    return {s: _tilt_steps(robot.load_model("johnny5", sole=s)) for s in robot.SOLES}


def test_cop_moves_continuously_with_the_ankle_tilt(ramps):
    for sole, r in ramps.items():
        cop = r[:, 1]
        assert np.all(np.isfinite(cop)), sole
        span = cop.max() - cop.min()
        assert span > 0.03, (sole, span)  # the CoP travels several cm toward the toes
        steps = np.diff(cop) * np.sign(cop[-1] - cop[0])
        # continuous and monotonic: every 10 mrad step moves the settled CoP the same way, by < 1/4 of the span
        assert np.all(steps > 0) and steps.max() < 0.25 * span, (sole, steps, span)


def test_ft_torque_carries_the_sole_spring(ramps):
    """At rest the rubber sole's pitch hinge holds the moment the F/T sensor reads: tau = k theta,
    with k from the MJCF (tau_y in the z-down sensor frame is minus the moment about the foot's y)."""
    m = robot.load_model("johnny5")
    k = m.jnt_stiffness[m.joint("r_sole_pitch").id]
    r = ramps["rubber"][1:]
    theta, tau_y = r[:, 3], r[:, 2]
    assert np.abs(theta).max() > 1e-3  # a visible deflection (mrad)
    np.testing.assert_allclose(np.abs(k * theta), np.abs(tau_y), rtol=0.1)
    assert np.isnan(ramps["rigid"][:, 3]).all()  # the rigid sole has no hinge
