"""jaxwalk.calibrate (issue #21): a synthetic bag through the reader into the fit, the fit loss's forward-mode
derivative against central differences, recovery of 3 constants, and a job that names a calibrated model.

Cheap by design: one short squat log (tests/data/calib_squat.npz, written by
``experiments/calibrate_synthetic.py --fixture``: the hidden model differs from the base only in the three
constants fitted here), two 0.2 s windows, and one compiled program (the replay's residual and its
block-sparse Jacobian, ``Fitter(single_program=True)``) shared by the module's tests.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from jaxwalk import logs as L
from jaxwalk import model_file

ROOT = Path(__file__).resolve().parents[1]
FIXTURE = ROOT / "tests" / "data" / "calib_squat.npz"
FIT = ("servo_knee", "ft_scale", "gyro_bias")
WINDOW, SPAN = 0.2, (0.9, 1.35)  # s: two windows in the squat's descent (both feet loaded, knees moving)
# recovery tolerances: 10 % on the knee servo factor, 2 % on the F/T scale (relative), 1e-3 rad/s on the gyro bias
# (assumption: what a tuning could use). Loose because 0.4 s of log is short and the replay's start is not the
# log's exact state (the residual at the true constants is several noise scales: README, Calibration). The gyro's
# pitch-axis bias is NOT recovered: it absorbs the replay's pitch-rate error at a window's start (measured: +1.7e-3
# for the true -2e-3 rad/s), so only its roll and yaw axes are checked. Not the Fz offsets: on a short
# near-constant load they are confounded with the F/T scale (s F + o)
TOL = {"servo_knee": 0.10, "ft_scale": 0.02, "gyro_bias": 1e-3}
CHECKED = {"servo_knee": [0], "ft_scale": [0], "gyro_bias": [0, 2]}  # components asserted (gyro: roll, yaw)
RELATIVE = ("servo_knee", "ft_scale")
# reported not identified (1-sigma above Constant.tol): the gyro bias (~4e-3 rad/s against its 1e-3); the F/T scale
# since the covariance counts the residual's autocorrelation (1-sigma ~1.5 % against its 1 %, for an error of 1.5 %).
# The knee's 1-sigma (~1.2 %) still does not cover its error (~8 %): a bias of the replay's start, not noise (README)
NOT_IDENTIFIED = ("gyro_bias", "ft_scale")


@pytest.fixture(scope="module")
def log():
    return L.read_npz(FIXTURE)


@pytest.fixture(scope="module")
def bag_log(log, tmp_path_factory):
    path = L.write_bag(log, tmp_path_factory.mktemp("bag") / "squat.bag")
    return L.read_bag(path)


@pytest.fixture(scope="module")
def problem():
    from jaxwalk import calibrate as C

    return C.Problem()


@pytest.fixture(scope="module")
def windows(bag_log, problem):
    from jaxwalk import calibrate as C

    w, starts = C.make_windows(bag_log, problem.model, WINDOW, spans=[SPAN])
    assert len(starts) == 2
    return w


@pytest.fixture(scope="module")
def fitter(windows, problem):
    from jaxwalk import calibrate as C

    return C.Fitter(problem, FIT, int(windows.q.shape[0]), int(windows.q.shape[1]), single_program=True)


def test_synthetic_bag_round_trip_gives_the_same_fit_input(log, bag_log, problem):
    """The NPZ and its ROS 1 bag (rosbags) give the same windows: initial state, hold torques, targets."""
    from jaxwalk import calibrate as C

    assert len(bag_log) == len(log)
    a, sa = C.make_windows(log, problem.model, WINDOW, spans=[SPAN])
    b, sb = C.make_windows(bag_log, problem.model, WINDOW, spans=[SPAN])
    assert sa == sb
    for name in a._fields:
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=1e-5, atol=1e-4, err_msg=name)
    # the window's start: the logged joints, the soles on the floor, torques that carry the robot's weight
    np.testing.assert_allclose(a.qpos0[0, C.robot.leg_qpos_adr(problem.model)], log.q_present[sa[0]], atol=1e-6)
    assert np.all(np.abs(a.tau0[:, [3, 9]]) > 10.0)  # both knees hold the squatting robot (N m)


def test_fit_loss_derivative_matches_central_differences(fitter, windows, log):
    """d/dtheta of 0.5 |r|^2 from the forward-mode Jacobian (J^T r) against central differences of the loss,
    away from the optimum (the base values; the log's model differs in all three)."""
    from jaxwalk import calibrate as C

    start = C.base_values()
    theta = np.zeros(fitter.lay.n)
    r, J = fitter.jacobian(theta, None, start, windows, 1)
    grad = np.einsum("wn,wnp->p", r, J[..., :fitter.lay.n])
    h = 1e-2  # theta units (1 % of each factor's log scale): float32 residuals, large enough to clear rounding
    fd = np.zeros(fitter.lay.n)
    for i in range(fitter.lay.n):
        e = np.zeros(fitter.lay.n)
        e[i] = h
        lp = C._cost(fitter.residual(theta + e, None, start, windows, 1))
        lm = C._cost(fitter.residual(theta - e, None, start, windows, 1))
        fd[i] = (lp - lm) / (2 * h)
    rel = np.abs(grad - fd) / np.maximum(np.abs(fd), 1e-9)
    assert np.all(np.abs(grad) > 1.0), grad  # a real slope, not a flat direction
    print(f"forward mode {grad}, central differences {fd}, relative error {rel}")
    assert np.all(rel < 0.02), (grad, fd, rel)
    assert np.all(np.sign(grad) == np.sign(fd))


def test_three_constants_are_recovered_from_a_short_log(fitter, windows, problem, log):
    """Knee servo factor, F/T scale and gyro bias (roll, yaw axes) from 0.4 s of a synthetic squat (sensor noise,
    encoder rounding in the log; the fit's servo is continuous), starting from the base values."""
    from jaxwalk import calibrate as C

    truth = log.meta["origin"]["truth"]  # generate_log's meta, kept by the reader as the origin
    res = C.fit(problem, windows, FIT, fitter=fitter, iters=6)
    print(f"autocorrelation time {res.autocorr_ticks:.3g} ticks; values {res.values}; 1-sigma {res.sigma}")
    assert res.autocorr_ticks > 1.5  # the replay's error persists over the window: not white (README)
    for n in FIT:
        got, want = np.asarray(res.values[n], float)[CHECKED[n]], np.asarray(truth[n], float)[CHECKED[n]]
        scale = np.abs(want) if n in RELATIVE else 1.0
        assert np.all(np.abs(got - want) / scale < TOL[n]), (n, got, want)
        sig = np.asarray(res.sigma[n])[CHECKED[n]]
        assert np.all(np.isfinite(sig) & (sig > 0.0)), (n, sig)
        if n in NOT_IDENTIFIED:  # the fit says it does not know them to their Constant.tol
            assert not res.identified[n] and "above the threshold" in res.why[n], res.why.get(n)
            continue
        assert res.identified[n], (n, res.why.get(n))
        assert np.all(sig < TOL[n] * scale)  # a 1-sigma inside the tolerance
    assert res.cost_after < 0.5 * res.cost_before
    assert res.rms_after["q"] < res.rms_before["q"]


def test_autocorrelation_time_of_analytic_residuals():
    """The covariance's factor (calibrate.autocorrelation_time): white noise ~1, a constant offset over a window
    T ticks (one independent sample per window), an AR(1) series (1 + phi) / (1 - phi); channels weighted by
    their squared residual."""
    from jaxwalk import calibrate as C

    rng = np.random.default_rng(0)
    W, T = 40, 200
    white = rng.standard_normal((W, T, 3))
    assert 1.0 <= C.autocorrelation_time({"q": white}) < 1.1
    assert C.autocorrelation_time({"q": np.full((W, T, 1), 0.7)}) == pytest.approx(T)
    phi = 0.8
    ar = np.zeros((W, T + 500, 2))
    for t in range(1, T + 500):
        ar[:, t] = phi * ar[:, t - 1] + rng.standard_normal((W, 2))
    tau = C.autocorrelation_time({"q": ar[:, 500:]})
    assert tau == pytest.approx((1 + phi) / (1 - phi), rel=0.15), tau
    # two channels: the one with 3x the residual norm^2 counts 3x
    mix = C.autocorrelation_time({"a": white[:, :, :1] * np.sqrt(3.0), "b": np.ones((W, T, 1))})
    e_a, e_b = float(np.sum(3.0 * white[:, :, :1] ** 2)), float(W * T)
    assert mix == pytest.approx((C.autocorrelation_time({"a": white[:, :, :1]}) * e_a + T * e_b) / (e_a + e_b))


def test_a_jacobian_that_is_not_finite_falls_back_to_cmaes(fitter, windows, problem, monkeypatch):
    """Issue 21: CMA-ES is the fallback where the gradient is not finite. The knee factor's Jacobian column is
    made NaN (as a replay through a singular contact could give): the fit says so, fits the constants by CMA-ES
    from the start, lowers the cost, and reports no uncertainty (nothing identified) instead of a wrong one."""
    from jaxwalk import calibrate as C

    real = fitter.jacobian
    col = fitter.lay.slices[list(fitter.lay.names).index("servo_knee")]

    def broken(*a, **k):
        r, J = real(*a, **k)
        J = np.array(J)
        J[..., col] = np.nan
        return r, J

    monkeypatch.setattr(fitter, "jacobian", broken)
    with pytest.raises(C.JacobianNotFinite, match="servo_knee"):
        C.levenberg_marquardt(fitter, np.zeros(fitter.lay.n), np.zeros((fitter.n_windows, fitter.k)),
                              C.base_values(), windows, 1, iters=1)
    res = C.fit(problem, windows, FIT, fitter=fitter, iters=2, cmaes_generations=4)
    assert "CMA-ES fallback" in res.method and "servo_knee" in res.method
    assert res.cost_after < res.cost_before  # the derivative-free search still improved on the start
    assert all(np.all(np.isfinite(res.values[n])) for n in FIT)
    for n in FIT:
        assert not res.identified[n] and "no finite Jacobian" in res.why[n] and np.all(np.isnan(res.sigma[n]))


def _model_doc(**constants):
    return {"format": model_file.FORMAT, "base": {"variant": "johnny5", "sole": "rubber", "servo": "dynamixel_mid"},
            "fit": list(constants), "constants": constants}


def test_a_job_that_names_a_calibrated_model_loads_it_and_centres_its_worlds(tmp_path):
    import jax

    from jaxwalk import randomize as RZ
    from jaxwalk import robot, sim
    from tuning import job as J

    doc = _model_doc(servo_knee={"value": [0.8], "sigma": [0.01], "identified": True},
                     servo_hip={"value": [0.9], "sigma": [0.01], "identified": True},
                     servo_ankle={"value": [1.1], "sigma": [0.02], "identified": True},
                     trunk_mass={"value": [1.5], "sigma": [0.2], "identified": True},
                     sole_k={"value": [1.6], "sigma": [0.5], "identified": False})
    path = model_file.dump(doc, tmp_path / "model.yaml")
    base = (ROOT / "tuning" / "jobs" / "quickstart.toml").read_text()
    assert 'robot = "johnny5"' in base
    job0 = J.loads(base)
    named = lambda robot, extra="": base.replace('robot = "johnny5"', f'robot = "{robot}"{extra}')  # noqa: E731
    job = J.loads(named(path))
    assert job.robot == str(path) and job.servo == "dynamixel_mid" and job.sole == "rubber"
    assert job.robot_sha256 == model_file.sha256_file(path)
    assert job.fingerprint() != job0.fingerprint()
    assert "robot_sha256" not in job0.to_dict()  # a named variant's job keeps its fingerprint
    with pytest.raises(J.JobError, match="servo = 'spring'"):
        J.loads(named(path, '\nservo = "spring"'))
    with pytest.raises(J.JobError, match="robot = 'nowhere.yaml'"):
        J.loads(named("nowhere.yaml"))
    # the worlds: thesis model errors centred on the fitted values, the fitted spread where identified
    cal = model_file.load(path)
    model = robot.load_model("johnny5")
    thesis = RZ.level_spec(model_errors="thesis")
    (_, spec, _), = sim.calibrated_entries([("stand", thesis, 1)], cal, model)
    m0 = float(np.sum(model.body_mass))
    assert spec.model.mass_total == pytest.approx((m0 + 1.5 - math.sqrt(3) * 0.2, m0 + 1.5 + math.sqrt(3) * 0.2))
    assert spec.model.sole_stiffness_scale == pytest.approx((1.6 * 0.33, 1.6 * 3.0))  # not identified: prior spread
    draw = lambda s, n: jax.vmap(lambda k: RZ.sample_model_errors(s.model, k, model))(  # noqa: E731
        jax.random.split(jax.random.PRNGKey(0), n))
    w = draw(spec, 256)
    kp = np.asarray(w.kp_scale)
    assert np.mean(kp[:, 3]) == pytest.approx(0.8, rel=0.01) and np.mean(kp[:, 0]) == pytest.approx(0.9, rel=0.01)
    assert np.std(kp[:, 3]) / 0.8 == pytest.approx(0.02, rel=0.2)  # the widest group's fitted 1-sigma (ankle 2/1.1 %)
    mass = np.asarray(w.mass_total)
    assert np.mean(mass) == pytest.approx(m0 + 1.5, abs=0.05)
    assert np.std(mass) == pytest.approx(0.2, rel=0.15)
    # with model errors off the worlds sit on the fitted values
    (_, none, _), = sim.calibrated_entries([("stand", RZ.level_spec(), 1)], cal, model)
    RZ.check_spec(spec)
    w0 = draw(none, 4)
    np.testing.assert_allclose(np.asarray(w0.kp_scale)[:, 3], 0.8, rtol=1e-6)
    np.testing.assert_allclose(np.asarray(w0.mass_total), m0 + 1.5, rtol=1e-6)


def test_calibrate_cli_refuses_bad_input_in_one_line(tmp_path, capsys, log):
    from jaxwalk import cli

    good = L.write_npz(log, tmp_path / "squat.npz")
    cases = [(["--fit", "servo_kp,warp_drive"], "--fit 'warp_drive': unknown constant"),
             (["--fit", "servo_knee", "--window", "0.01"], "--window 0.01: must be >= 0.05 s"),
             (["--fit", "servo_knee", "--model", "marvin"], "--model 'marvin': expected johnny5, nominal"),
             (["--fit", "servo_knee", "--servo", "spring"], None)]
    for extra, msg in cases[:3]:
        rc = cli.main(["calibrate", str(good), "--out", str(tmp_path / "out"), *extra])
        err = capsys.readouterr().err.strip()
        assert rc == 2 and msg in err and len(err.splitlines()) == 1, err
    with pytest.raises(SystemExit):  # argparse: not a Dynamixel variant
        cli.main(["calibrate", str(good), "--out", str(tmp_path / "out"), *cases[3][0]])
    capsys.readouterr()
    bad = tmp_path / "bad.npz"
    np.savez(bad, **{k: v for k, v in np.load(good).items() if not k.startswith("gyro")})
    rc = cli.main(["calibrate", str(bad), "--fit", "servo_knee", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "bad.npz" in err and "gyro" in err and len(err.splitlines()) == 1, err
    (tmp_path / "done").mkdir()
    (tmp_path / "done" / "model.yaml").write_text("x: 1\n")
    rc = cli.main(["calibrate", str(good), "--fit", "servo_knee", "--out", str(tmp_path / "done")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "already holds a calibration" in err and "--overwrite" in err


def test_model_command_reads_a_calibrated_model(tmp_path, capsys):
    from jaxwalk import cli

    path = model_file.dump(_model_doc(trunk_mass={"value": [2.0], "sigma": [0.1], "identified": True}),
                           tmp_path / "model.yaml")
    rc = cli.main(["model", "--model", str(path), "--backend", "c", "--seconds", "0.3"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "trunk_mass" in out and "identified" in out
    assert "total mass        50.500 kg" in out  # johnny5's 48.5 kg + the fitted 2.0
    (tmp_path / "broken.yaml").write_text("format: something-else\n")
    rc = cli.main(["model", "--model", str(tmp_path / "broken.yaml"), "--backend", "c"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "broken.yaml" in err and "format must be" in err
