"""NumPy runtime: no JAX import, stops, parity with the JAX controller, a short walk in MuJoCo C."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

from jaxwalk import export as ex
from jaxwalk import robot
from jaxwalk.balance.preprocess import body_roll_pitch_quat
from jaxwalk.gait import straight_walk
from jaxwalk.params import controller_preset, default_params
from jaxwalk.runtime import Runtime

N_STEPS = 3


def _walk_mujoco(rt, n_ticks):
    """Runtime + MuJoCo C (1 ms timestep, 8 substeps per tick); records readings and commands."""
    import mujoco

    m = robot.load_model("nominal")
    m.opt.timestep = 0.001
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("init").id)
    mujoco.mj_forward(m, d)
    sens, qs, pel, stats = [], [], [], []
    for k in range(n_ticks):
        t = k * 0.008
        sens.append(np.array(d.sensordata))
        q, st = rt.step(robot.true_measurements(sens[-1], t), t)
        qs.append(q)
        stats.append(st)
        d.ctrl[:12] = q
        for _ in range(8):
            mujoco.mj_step(m, d)
        pel.append(np.array(d.qpos[:7]))
    return np.array(sens), np.array(qs), np.array(pel), stats


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("exp")
    ex.export(default_params("robotis"), out, "jaxwalk", "robotis")
    rt = Runtime.from_file(out)
    rt.load_plan(straight_walk(n_steps=N_STEPS, length=0.1, step_time=1.0, dsp_ratio=0.2))
    return (rt,) + _walk_mujoco(rt, rt.n_ticks)


def _roll_pitch(quat):
    w, x, y, z = quat.T
    return np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)), np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))


def test_runtime_walks_in_mujoco_c(walk):
    rt, sens, qs, pel, stats = walk
    roll, pitch = _roll_pitch(pel[:, 3:7])
    assert np.min(pel[:, 2]) > 0.5 and np.max(np.abs(roll)) < 0.23 and np.max(np.abs(pitch)) < 0.23
    assert not any(s.stopped for s in stats) and stats[-1].step_index == N_STEPS + 1
    # the plan advances (N_STEPS - 1) * 0.1 m; the pelvis follows within a few cm
    assert pel[-1, 0] - pel[0, 0] == pytest.approx((N_STEPS - 1) * 0.1, abs=0.05)
    assert {s.phase for s in stats} >= {0, 1, 2, 3, 4, 5, 6, 7, 8}  # every ROBOTIS phase was visited


def test_runtime_equals_jax_controller_on_the_recorded_stream(walk):
    jax = pytest.importorskip("jax")
    jnp = jax.numpy
    from jaxwalk.balance import control_tick, init_state

    rt, sens, qs, pel, stats = walk
    ref = rt.ref_robot
    meas = robot.true_measurements(sens)._replace(t=ref.t)
    first = lambda tree: type(tree)(*[None if f is None else np.asarray(f)[0] for f in tree])  # noqa: E731
    st0 = init_state(rt.params, first(ref), first(meas))
    jax.clear_caches()  # traces made earlier in this process with x64 off must not be reused
    with jax.enable_x64(True):
        # float64 throughout: a float32 leaf cached by an earlier JAX run must not leak in
        to_j = lambda tree: jax.tree.map(  # noqa: E731
            lambda x: jnp.asarray(x, jnp.float64) if np.issubdtype(np.asarray(x).dtype, np.floating)
            else jnp.asarray(x), tree)

        @jax.jit
        def run(params, st, ref_s, meas_s):
            return jax.lax.scan(lambda s, x: control_tick(s, x[0], x[1], params, rt.kind)[:2], st, (ref_s, meas_s))[1]

        q_j = np.asarray(run(to_j(rt.params), to_j(st0), to_j(ref), to_j(meas)))
    assert q_j.dtype == np.float64
    assert np.max(np.abs(q_j - qs)) <= 1e-9
    assert np.ptp(qs, axis=0).min() > 0  # every joint moved


def test_importing_and_running_the_runtime_loads_no_jax(tmp_path):
    ex.export(default_params("thesis_start"), tmp_path, "jaxwalk", "thesis", force=True)  # ZMP P above its onset
    code = textwrap.dedent(f"""
        import sys, numpy as np
        import jaxwalk
        assert not [m for m in sys.modules if m == "jax" or m.startswith(("jax.", "jaxlib"))]
        from jaxwalk.runtime import Runtime
        from jaxwalk.gait import straight_walk
        from jaxwalk.balance.synthetic import measurement_stream
        rt = Runtime.from_file({str(tmp_path)!r})
        ref = rt.load_plan(straight_walk(n_steps=2))
        meas = measurement_stream(ref, seed=0)
        for k in range(300):
            q, st = rt.step(type(meas)(*[np.asarray(f)[k] for f in meas]), k * 0.008)
        assert q.shape == (12,) and np.all(np.isfinite(q)) and rt.kind == "thesis"
        bad = [m for m in sys.modules if m == "jax" or m.startswith(("jax.", "jaxlib"))]
        print("JAXMODULES", bad)
        sys.exit(1 if bad else 0)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "JAXMODULES []" in r.stdout


def _standing_meas(t, roll=0.0, pitch=0.0, jitter=True):
    q0 = robot.initial_pose_angles()
    fz = 0.5 * 42.533 * 9.8
    e = 1e-3 * np.sin(37.0 * t) if jitter else 0.0  # live sensors never repeat exactly
    ft = np.array([0.0, 0.0, fz + e, 0.0, 0.0, 0.0])
    return robot.Measurements(t=t, ft_r=ft, ft_l=ft.copy(), imu_quat=np.asarray(body_roll_pitch_quat(roll, pitch)),
                              imu_gyro=np.array([e, 0.0, 0.0]), imu_acc=np.array([0.0, 0.0, 9.8]), joint_pos=q0)


@pytest.fixture
def standing_rt():
    rt = Runtime(default_params("robotis"), "robotis")
    rt.load_plan(straight_walk(n_steps=2))
    for k in range(20):
        q, st = rt.step(_standing_meas(k * 0.008), k * 0.008)
        assert not st.stopped
    return rt, q


def test_fall_stop_holds_the_last_command(standing_rt):
    rt, q_last = standing_rt
    # 0.3 rad > 0.23 rad (Sec. 4.3.2); the detector sees the 40 Hz low-passed angle: 2-3 ticks
    for k in range(4):
        q, st = rt.step(_standing_meas(0.16 + 0.008 * k, pitch=0.3), 0.16 + 0.008 * k)
        if st.stopped:
            break
    assert st.stopped and st.fall and "fall" in st.reason and 1 <= k <= 2
    for j in range(5):  # latched, even when upright again
        t = 0.2 + 0.008 * j
        q2, st2 = rt.step(_standing_meas(t), t)
        assert st2.stopped and np.array_equal(q2, q)


def test_comm_breakdown_frozen_sensors_and_missing_ticks(standing_rt):
    rt, _ = standing_rt
    frozen = _standing_meas(0.2, jitter=False)
    stops = []
    for k in range(40):  # identical readings for 40 ticks = 0.32 s > freeze_time 0.2 s
        q, st = rt.step(frozen, 0.16 + 0.008 * k)
        stops.append(st.stopped)
    k_stop = stops.index(True)
    assert st.comm_break and "frozen" in st.reason and 0.2 / 0.008 - 1 <= k_stop <= 0.2 / 0.008 + 1
    rt2 = Runtime(default_params("robotis"), "robotis")
    rt2.load_plan(straight_walk(n_steps=2))
    rt2.step(_standing_meas(0.0), 0.0)
    q, st = rt2.step(_standing_meas(0.5), 0.5)  # the loop stalled for 0.5 s
    assert st.stopped and "no tick" in st.reason
    rt3 = Runtime(default_params("robotis"), "robotis")
    rt3.load_plan(straight_walk(n_steps=2))
    q, st = rt3.step(_standing_meas(0.0)._replace(ft_l=np.full(6, np.nan)), 0.0)
    assert st.stopped and "ft_l" in st.reason and np.array_equal(q, robot.initial_pose_angles())


def test_runtime_refuses_bad_inputs():
    with pytest.raises(ValueError, match="unknown controller kind"):
        Runtime(default_params("robotis"), "pid")
    p = default_params("robotis")
    with pytest.raises(ValueError, match="outside its safe range"):
        Runtime(p._replace(balance=p.balance._replace(foot_x_force_p_gain=1.0)))
    with pytest.raises(RuntimeError, match="no footstep plan"):
        Runtime(p).step(_standing_meas(0.0), 0.0)


@pytest.mark.parametrize("kind", ["robotis", "thesis"])
def test_huge_finite_readings_do_not_raise(kind):
    """The runtime's scalars are Python floats, whose ``**`` raises OverflowError where NumPy gives inf:
    finite but absurd readings must still give a finite command (the IK holds the last one)."""
    rt = Runtime(default_params(controller_preset(kind)), kind)
    rt.load_plan(straight_walk(n_steps=2))
    with np.errstate(all="ignore"):
        for k in range(12):
            t = k * 0.008
            m = _standing_meas(t)
            if k >= 6:
                # roll/pitch terms ~4e200: finite, their squares overflow
                m = m._replace(ft_r=np.full(6, 1e200), imu_quat=np.full(4, 1e100), imu_gyro=np.full(3, 1e300))
            q, st = rt.step(m, t)
            assert np.isfinite(q).all()


def test_the_runtime_walks_the_exported_stair_options(tmp_path):
    """Issue 22 item 5: an export that carries searched stair options (params.gait) makes the robot PC's
    reference the one the simulator tuned (NumPy GPG with those options); options given twice are refused."""
    import dataclasses

    from jaxwalk import scenarios as SC
    from jaxwalk.gait.generator import GaitConfig
    from jaxwalk.gait.numpy_generator import generate_numpy

    p = default_params("thesis_start")
    p = p._replace(gait=p.gait._replace(stair_lean=0.15, stair_cob_drop=0.04), thesis=p.thesis._replace(zmp_p=0.01))
    ex.export(p, tmp_path / "o", "jaxwalk", kind="thesis")
    rt = Runtime.from_file(tmp_path / "o")
    plan = SC.get("stairs_up_5cm").plan()
    want = generate_numpy(plan, dataclasses.replace(rt.gait_config, stair_lean=0.15, stair_cob_drop=0.04))
    got = rt.plan_reference(plan)
    for f in ("cob_pos", "cob_rpy", "rf_pos", "lf_pos"):
        np.testing.assert_array_equal(getattr(got, f), getattr(want, f), err_msg=f)
    assert np.max(np.abs(got.cob_rpy[:, 1] - generate_numpy(plan, rt.gait_config).cob_rpy[:, 1])) > 0.1
    with pytest.raises(ValueError, match=r"stair options twice"):
        Runtime(p, kind="thesis", gait_config=GaitConfig(variant="thesis", stair_lean=0.1))
