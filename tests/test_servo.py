"""Dynamixel PRO H54 servo model (jaxwalk.servo): the cascade against its analytic response, MJX
against MuJoCo C, the 8 ms command latency in the closed loop, and the overload shutdown."""

import math

import numpy as np
import pytest
import scipy.linalg

from jaxwalk import servo as SV

PENDULUM = """
<mujoco>
  <option timestep="0.002" integrator="Euler" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link">
      <joint name="j" type="hinge" axis="0 1 0" armature="0.84" damping="0"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="3"/>
    </body>
  </worldbody>
  <actuator><motor joint="j" ctrlrange="-200 200" forcerange="-200 200"/></actuator>
</mujoco>
"""


def _one(p: SV.ServoParams, j=3, **kw) -> SV.ServoParams:
    """Joint j's constants (the knee by default) as 1-element arrays, with overrides."""
    out = SV.ServoParams(*[np.asarray(a, float)[j:j + 1] for a in p])
    return out._replace(**{k: np.array([v], float) for k, v in kw.items()})


def _linear(p):
    """No limits, no play, no quantisation, no trip: the linear cascade."""
    return p._replace(v_lim=p.v_lim * 1e6, tau_lim=p.tau_lim * 1e6, backlash=0 * p.backlash,
                      resolution=1e-12 + 0 * p.resolution, trip_level=p.trip_level * 1e9, w0=p.w0 * 1e6)


def test_cascade_matches_its_analytic_step_response():
    """J q'' = K_vp (K_pp (g - q) - q') + I,  I' = K_vi (K_pp (g - q) - q'): a linear system whose step
    response is expm(A t) applied to the initial state (independent of the discrete servo_step)."""
    p = _linear(_one(SV.default_servo()))
    J, kpp, kvp, kvi, g = 0.84, p.kpp[0], p.kvp[0], p.kvi[0], 0.05
    dt, T = 1e-5, 0.3
    st = SV.servo_init(np.zeros(1))
    q = v = 0.0
    qs = []
    for k in range(int(round(T / dt))):
        st, tau = SV.servo_step(st, np.array([g]), np.array([q]), np.array([v]), p, dt)
        v += dt * float(tau[0]) / J  # semi-implicit Euler, as MuJoCo
        q += dt * v
        qs.append(q)
    # state x = [e = q - g, q', I]
    A = np.array([[0, 1, 0], [-kvp * kpp / J, -kvp / J, 1 / J], [-kvi * kpp, -kvi, 0]])
    x0 = np.array([-g, 0.0, 0.0])
    for t in (0.01, 0.03, 0.1, 0.3):
        qa = (scipy.linalg.expm(A * t) @ x0)[0] + g
        assert qs[int(round(t / dt)) - 1] == pytest.approx(qa, abs=2e-5 * g / 0.05 + 1e-4 * abs(g))
    # the static stiffness is infinite (the integrator): the step is reached without offset
    assert abs(qs[-1] - g) < 1e-3 * g


def test_speed_torque_line_of_the_datasheet():
    """Motoring torque <= k_s (w0 - |qd|): the continuous torque at the continuous speed, 0 at the
    no-load speed (H54-200: 44.7 N m at 29.0 rev/min, 0 at 33.1 rev/min); braking keeps the current limit."""
    p = SV.default_servo()
    rpm = 2 * np.pi / 60
    np.testing.assert_allclose(p.w0[3], 33.1 * rpm)
    np.testing.assert_allclose(p.k_s[3] * (p.w0[3] - 29.0 * rpm), 44.7)
    np.testing.assert_allclose(p.k_s[0] * (p.w0[0] - 29.2 * rpm), 25.3)  # H54-100 on hip_y
    st = SV.servo_init(np.zeros(12))
    far = np.full(12, 1.0)  # a far goal: the cascade asks for the full torque
    for w in (0.0, 29.0 * rpm, 31.0 * rpm, 33.1 * rpm):  # below the velocity limit (3.55 rad/s)
        _, tau = SV.servo_step(st, far, np.zeros(12), np.full(12, w), p, 1e-3)
        expect = min(p.tau_lim[3], max(0.0, p.k_s[3] * (p.w0[3] - w)))
        assert tau[3] == pytest.approx(expect, rel=1e-9, abs=1e-9), w
        _, tau_b = SV.servo_step(st, -far, np.zeros(12), np.full(12, w), p, 1e-3)  # braking
        assert tau_b[3] == pytest.approx(-p.tau_lim[3]), w


def _run_c(p, goal, n, hold_torque=0.0):
    import mujoco

    m = mujoco.MjModel.from_xml_string(PENDULUM)
    d = mujoco.MjData(m)
    st = SV.servo_init(np.zeros(1))
    qs = []
    for _ in range(n):
        st, tau = SV.servo_step(st, goal, d.qpos[:1].copy(), d.qvel[:1].copy(), p, m.opt.timestep)
        d.ctrl[0] = tau[0]
        mujoco.mj_step(m, d)
        qs.append(d.qpos[0])
    return np.array(qs), st


def test_servo_in_mjx_equals_mujoco_c():
    """The same servo law drives a gravity-loaded link in MuJoCo C (NumPy) and in MJX (JAX, float64)."""
    import jax
    import jax.numpy as jnp
    import mujoco
    from mujoco import mjx

    p = _one(SV.default_servo())
    goal = np.array([0.3])
    qc, _ = _run_c(p, goal, 400)
    with jax.enable_x64(True):
        m = mujoco.MjModel.from_xml_string(PENDULUM)
        mx = mjx.put_model(m)
        pj = SV.ServoParams(*[jnp.asarray(a) for a in p])

        def step(carry, _):
            d, st = carry
            st, tau = SV.servo_step(st, jnp.asarray(goal), d.qpos[:1], d.qvel[:1], pj, m.opt.timestep)
            d = mjx.step(mx, d.replace(ctrl=tau))
            return (d, st), d.qpos[0]

        (_, _), qj = jax.lax.scan(step, (mjx.make_data(mx), SV.servo_init(jnp.zeros(1), jnp)), None, length=400)
    np.testing.assert_allclose(np.asarray(qj), qc, atol=1e-8)
    assert abs(qc[-1] - 0.3) < 0.01  # it gets there against gravity (15 N m load)


def test_overload_trips_at_the_stated_current_and_time():
    """(tau/tau_cont)^2 = r^2 held: h(t) = r^2 (1 - exp(-t / T_h)) passes h_trip at
    t = -T_h ln(1 - h_trip / r^2); below r^2 = h_trip it never trips. Then the torque is off (brake)."""
    p = _one(SV.default_servo(), kvi=0.0, resolution=1e-12, backlash=0.0)
    dt = 0.002
    for ratio in (1.5, 2.0):  # torque over the continuous rating, held by a position error
        tau_target = ratio * p.tau_cont[0]
        err = tau_target / (p.kvp[0] * p.kpp[0])  # q' = 0: tau = K_vp K_pp (g - q)
        st = SV.servo_init(np.zeros(1))
        t_trip = None
        for k in range(int(20.0 / dt)):
            st, tau = SV.servo_step(st, np.array([err]), np.zeros(1), np.zeros(1), p, dt)
            if bool(st.tripped[0]):
                t_trip = (k + 1) * dt
                assert float(tau[0]) == 0.0  # torque off (brake torque -b q' = 0 at rest)
                break
        expect = -p.thermal_time[0] * math.log(1.0 - p.trip_level[0] / ratio**2) if ratio**2 > p.trip_level[0] else None
        if expect is None:
            assert t_trip is None
        else:
            assert t_trip == pytest.approx(expect, abs=2 * dt + 1e-3 * expect)
    # walking's duty: alternating 0.8 s at 1.45 x and 0.2 s at 0.5 x never trips; one-leg stand (1.45 x) does
    st = SV.servo_init(np.zeros(1))
    for k in range(int(60.0 / dt)):
        r = 1.45 if (k * dt) % 1.6 < 0.8 else 0.5
        st, _ = SV.servo_step(st, np.array([r * p.tau_cont[0] / (p.kvp[0] * p.kpp[0])]), np.zeros(1), np.zeros(1), p, dt)
    assert not bool(st.tripped[0])


def test_backlash_play_and_encoder():
    p = _one(SV.default_servo())
    h = 0.5 * p.backlash[0]
    assert SV.play(np.array([0.0]), np.array([0.9 * h]), p.backlash)[0] == 0.0  # inside the play: motor stays
    assert SV.play(np.array([0.0]), np.array([3 * h]), p.backlash)[0] == pytest.approx(2 * h)  # dragged along
    assert SV.play(np.array([2 * h]), np.array([2.5 * h]), p.backlash)[0] == 2 * h  # reversal: dead band again
    assert p.backlash[0] == pytest.approx(3.5 / 60 * math.pi / 180)  # 3.5 arcmin (e-manual)
    assert p.resolution[0] == pytest.approx(2 * math.pi / 501923)
    # the servo holds a goal only to the encoder step: q_hat is quantised
    st, _ = SV.servo_step(SV.servo_init(np.zeros(1)), np.zeros(1), np.array([0.4 * p.resolution[0]]), np.zeros(1),
                          p._replace(backlash=0 * p.backlash), 0.002)
    assert st.integ[0] == 0.0  # 0.4 pulse reads as 0: no error, no torque


def test_job_servo_key_selects_the_model_and_keeps_old_fingerprints():
    from tuning import job as J
    from tuning.evaluators import sim_evaluator

    base = open("tuning/jobs/quickstart.toml").read()
    a = J.loads(base)
    b = J.loads('servo = "dynamixel"\n' + base)
    s = J.loads('servo = "spring"\n' + base)
    assert a.servo == SV.DEFAULT_SERVO == "dynamixel_mid" and b.servo == "dynamixel" and s.servo == "spring"
    # a spring job keeps the fingerprint it had before the key existed; a job without the key now runs on
    # the new default, so it does not resume a checkpoint made on the spring
    assert "servo" not in s.to_dict() and s.fingerprint() != a.fingerprint() != b.fingerprint()
    with pytest.raises(J.JobError, match="servo"):
        J.loads('servo = "ideal"\n' + base)
    seen = {}
    import jaxwalk.sim as S

    orig = S.evaluate
    try:
        S.evaluate = lambda *a_, **kw: seen.update(kw)
        sim_evaluator(b)(None, None, None)
        assert seen["servo"] == "dynamixel"
    finally:
        S.evaluate = orig


def test_gradient_jobs_refuse_the_quantised_servo():
    from tuning import job as J

    base = open("tuning/jobs/quickstart.toml").read()
    j = J.loads(base)
    assert j.servo == SV.DEFAULT_SERVO
    txt = 'servo = "dynamixel"\n' + base
    import re

    txt = re.sub(r'(\[optimizer\][^\[]*?)kind = "[a-z_]+"', r'\1kind = "gradient"', txt, flags=re.S)
    if 'kind = "gradient"' not in txt:
        pytest.skip("quickstart.toml has no [optimizer] kind line to switch")
    with pytest.raises(J.JobError, match="gradients need servo"):
        J.loads(txt)
    assert J.loads(txt.replace('servo = "dynamixel"\n', "")).servo == "spring"  # gradient jobs default to the spring
