"""Runner end to end on the analytic evaluator: files, held-out report, resume bit for bit, seeds,
NaN candidates, bounds, the gradient mode and its checks, the CLI."""

import json
import re

import jax.numpy as jnp
import numpy as np
import pytest

from tuning import evaluators as EV
from tuning import job as J
from tuning import objective as OBJ
from tuning import optimizers as OPT
from tuning import runner as RUN
from tuning.space import SearchSpace

JOB = """
name = "tiny"
controller = "robotis"
preset = "robotis"
seed = {seed}
{servo}
[[search]]
path = "balance.foot_roll_gyro_p_gain"
lower = 0.0
upper = 1.0
{init}
[[search]]
path = "balance.foot_z_force_p_gain"
lower = 0.0001
upper = 0.1
scale = "log"
[[scenarios]]
name = "stand"
rollouts = 2
[[scenarios]]
# short_walk, not default_gait: the replay of the held-out picks after each run with a report
# (jaxwalk.sim.record_rollouts: 3 logged rollouts of the mix's longest plan) simulates 756 ticks, not 1656;
# the analytic evaluator sees only the scenario's index and count
name = "short_walk"
rollouts = 3
weight = 2.0
noise = "thesis"
[objective]
[[objective.terms]]
metric = "success_rate"
[[objective.terms]]
metric = "min_zmp_margin"
[[constraints]]
metric = "time_at_torque_limit"
max = 0.5
[optimizer]
kind = "{kind}"
generations = {gens}
population = {pop}
sigma0 = {sigma}
learning_rate = {lr}
boundary = "{boundary}"
[heldout]
rollouts = 3
seed = 99
"""


def make_job(seed=0, kind="cmaes", gens=3, pop=6, sigma=0.3, lr=0.05, boundary="reflect", init="", servo=None):
    return J.loads(JOB.format(seed=seed, kind=kind, gens=gens, pop=pop, sigma=sigma, lr=lr, boundary=boundary,
                              init=init, servo="" if servo is None else f'servo = "{servo}"'))


# The jobs whose runs end in the logged replay (record_rollouts: a real closed-loop compilation) name the
# servo of the gradient jobs (spring; the analytic evaluator ignores the servo): every such replay in this
# file, gradient mode included, is then one compiled program (the jit cache of the process)
@pytest.fixture(scope="module")
def job():
    return make_job(servo="spring")


@pytest.fixture(scope="module")
def evaluator(job):
    return EV.analytic_evaluator(SearchSpace.from_job(job))


@pytest.fixture(scope="module")
def full_run(job, evaluator, tmp_path_factory):
    out = tmp_path_factory.mktemp("full")
    return RUN.run(job, out, evaluator=evaluator, progress="none")


def _strip(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def _same_result(a, b):
    assert np.array_equal(a.best_unit, b.best_unit) and np.array_equal(a.best_key, b.best_key)
    assert a.best_generation == b.best_generation and a.generations_done == b.generations_done
    for x, y in zip(OPT.state_to_arrays(a.state), OPT.state_to_arrays(b.state)):
        assert x.dtype == y.dtype and np.array_equal(x, y)
    assert _strip(a.history) == _strip(b.history)


def test_end_to_end_files_report_and_export(full_run, job, evaluator, capsys):
    out = full_run.out_dir
    for f in ("job.json", "log.jsonl", "checkpoint.npz", "report.json", "export/jaxwalk_params.yaml"):
        assert (out / f).exists(), f
    log = [json.loads(x) for x in (out / "log.jsonl").read_text().splitlines()]
    assert [r["generation"] for r in log] == [0, 1, 2]
    # the best is the best generation-best of the log
    gen_best = [(-r["terms_best"]["success_rate"], -r["terms_best"]["min_zmp_margin"]) for r in log]
    assert full_run.best_generation == int(np.argmin([g[0] * 1e6 + g[1] for g in gen_best]))
    rep = json.loads((out / "report.json").read_text())
    rows = {r["name"]: r for r in rep["heldout"]["candidates"]}
    assert set(rows) == {"tuned", "final_centre", "preset:robotis", "preset:ppc", "preset:thor_mang",
                         "preset:zero", "preset:thesis_start"}
    assert rep["heldout"]["n_rollouts"] == 6
    # parity: re-evaluate the tuned and the ROBOTIS gains independently on the held-out rollouts
    space = SearchSpace.from_job(job)
    scen = job.scenarios.with_rollouts(3)
    key = RUN.generation_key(99, 0, RUN.HELDOUT_STREAM)
    fit = OBJ.evaluate(job, evaluator(space.params_batch(full_run.best_unit[None]), scen, key),
                       scen.rollout_weights())
    assert np.isclose(rows["tuned"]["terms"]["min_zmp_margin"], fit.terms[0, 1])
    sm = OBJ.success_means(job, evaluator(space.params_batch(full_run.best_unit[None]), scen, key), scen.rollout_weights())
    got = rows["tuned"]["terms_on_success"]["min_zmp_margin"]
    assert (got is None and np.isnan(sm[0, 1])) or np.isclose(got, sm[0, 1])
    assert rows["tuned"]["searched_values"] == pytest.approx(full_run.best_values, rel=1e-6)
    assert rows["preset:robotis"]["searched_values"]["balance.foot_z_force_p_gain"] == pytest.approx(0.001)
    assert {"best", "median", "worst"} <= set(rep["replay"]["picks"])
    assert rep["replay"]["picks"]["best"]["terms"]["min_zmp_margin"] >= rep["replay"]["picks"]["worst"]["terms"]["min_zmp_margin"]
    from jaxwalk import export

    loaded = export.load_params(out / "export" / "jaxwalk_params.yaml")
    assert float(loaded.balance.foot_roll_gyro_p_gain) == pytest.approx(full_run.best_values["balance.foot_roll_gyro_p_gain"], rel=1e-6)
    assert float(loaded.common.mass) == 42.533  # un-searched leaves exported exactly from the preset


def test_resume_after_stop_equals_uninterrupted_run(full_run, job, evaluator, tmp_path):
    part = RUN.run(job, tmp_path, evaluator=evaluator, stop_after=2, progress="none")
    assert part.generations_done == 2 and part.report is None and not (tmp_path / "report.json").exists()
    with open(tmp_path / "log.jsonl", "a") as f:
        f.write('{"generation": 2, "cut by kill -9')  # a torn line must be dropped
    res = RUN.run(job, tmp_path, evaluator=evaluator, resume=True, progress="none")
    _same_result(res, full_run)
    a = json.loads((tmp_path / "report.json").read_text())["heldout"]
    b = json.loads((full_run.out_dir / "report.json").read_text())["heldout"]
    assert a == b


def test_resume_after_a_crash_inside_a_generation(full_run, job, evaluator, tmp_path):
    calls = []

    def crashing(params, scen, key, differentiable=False):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt("killed during generation 2")
        return evaluator(params, scen, key)

    with pytest.raises(KeyboardInterrupt):
        RUN.run(job, tmp_path, evaluator=crashing, progress="none")
    assert len((tmp_path / "log.jsonl").read_text().splitlines()) == 2
    _same_result(RUN.run(job, tmp_path, evaluator=evaluator, resume=True, progress="none"), full_run)


def test_refusals_of_the_output_directory(full_run, evaluator):
    with pytest.raises(RUN.ResumeError, match="pass --resume"):
        RUN.run(make_job(servo="spring"), full_run.out_dir, evaluator=evaluator, progress="none")
    with pytest.raises(RUN.ResumeError, match="another configuration"):
        RUN.run(make_job(pop=8, servo="spring"), full_run.out_dir, evaluator=evaluator, resume=True, progress="none")


def test_same_seed_same_result_other_seed_differs(full_run, evaluator, tmp_path):
    again = RUN.run(make_job(servo="spring"), tmp_path / "a", evaluator=evaluator, progress="none", heldout=False)
    _same_result(again, full_run)
    other = RUN.run(make_job(seed=1, servo="spring"), tmp_path / "b", evaluator=evaluator, progress="none", heldout=False)
    assert not np.array_equal(other.best_unit, full_run.best_unit)


def test_nan_candidates_never_become_the_best_nor_poison_the_state(tmp_path):
    # start inside a region around the optimum (u = 0.3) where the "simulator" returns NaN + success
    job = make_job(gens=5, pop=8, sigma=0.1, init="init = 0.3", servo="spring")  # the replay of `job` (above)
    space = SearchSpace.from_job(job)
    in_region = lambda u: jnp.all(jnp.abs(u - 0.3) < 0.12, axis=-1)  # noqa: E731
    seen = []

    def ev(params, scen, key, differentiable=False):
        out = EV.analytic_evaluator(space, nan_if=in_region)(params, scen, key)
        seen.append(np.isnan(out.min_zmp_margin).any(axis=1))
        return out

    res = RUN.run(job, tmp_path, evaluator=ev, progress="none")
    assert sum(int(s.sum()) for s in seen) >= 5  # NaN candidates were evaluated
    u = res.best_unit
    assert not bool(in_region(jnp.asarray(u)))
    assert all(np.all(np.isfinite(a)) for a in OPT.state_to_arrays(res.state))
    assert np.all(np.isfinite(res.best_key))
    tuned = {r["name"]: r for r in res.report["heldout"]["candidates"]}["tuned"]
    assert all(np.isfinite(v) for v in tuned["terms"].values())


@pytest.mark.parametrize("kind,boundary", [("cmaes", "reflect"), ("cmaes", "clip"), ("openai_es", "reflect")])
def test_no_candidate_is_evaluated_outside_its_bounds(kind, boundary, tmp_path):
    job = make_job(kind=kind, gens=4, pop=10, sigma=1.0, boundary=boundary)
    space = SearchSpace.from_job(job)
    base = EV.analytic_evaluator(space)
    vals = []

    def ev(params, scen, key, differentiable=False):
        vals.append(np.asarray(space.values_of(params), np.float64))
        return base(params, scen, key)

    RUN.run(job, tmp_path, evaluator=ev, progress="none", heldout=False)
    v = np.concatenate(vals)
    assert v.shape == (40, 2)
    assert np.all(v >= space.lower) and np.all(v <= space.upper)
    u = space.to_unit(v)
    assert np.all(u.max(0) - u.min(0) > 0.8)  # sigma = 1: unrepaired samples would have left the box
    if boundary == "clip":
        assert np.any((u == 0.0) | (u == 1.0))  # projected onto the faces


def test_openai_es_run_improves(tmp_path):
    job = make_job(kind="openai_es", gens=25, pop=10, sigma=0.1, lr=0.05)
    res = RUN.run(job, tmp_path, evaluator=EV.analytic_evaluator(SearchSpace.from_job(job)), progress="none",
                  heldout=False)
    first, last = res.history[0]["terms_mean"]["min_zmp_margin"], res.history[-1]["terms_mean"]["min_zmp_margin"]
    assert last > first


def test_gradient_mode_converges_with_checked_gradients(tmp_path):
    job = make_job(kind="gradient", gens=40, lr=0.05)
    space = SearchSpace.from_job(job)
    res = RUN.run(job, tmp_path, evaluator=EV.analytic_evaluator(space), progress="none")
    assert all("fd_check" in r for r in res.history)
    assert np.allclose(OPT.GradientDescent(2).center(res.state), 0.3, atol=0.03)
    assert res.history[-1]["loss"] < res.history[0]["loss"]
    assert res.report is not None


def test_gradient_check_catches_a_wrong_gradient(tmp_path):
    job = make_job(kind="gradient", gens=3)
    space = SearchSpace.from_job(job)
    with pytest.raises(RUN.GradientCheckError, match="jax.grad .* vs finite difference"):
        RUN.run(job, tmp_path / "a", evaluator=EV.analytic_evaluator(space, grad_scale=1.3), progress="none")
    with pytest.raises(RUN.GradientError, match="not finite .* refusing to step"):
        RUN.run(job, tmp_path / "b", evaluator=EV.analytic_evaluator(space, grad_nan=True), progress="none")
    assert not (tmp_path / "b" / "checkpoint.npz").exists()  # nothing was stepped


def test_gradient_check_function_directly():
    f = lambda th: jnp.sum(th ** 3)  # noqa: E731
    th = jnp.array([0.2, 0.5, 0.7])
    info = RUN.gradient_check(f, th, 3 * np.asarray(th) ** 2, 1e-3, 0.02, 1e-6)
    assert info["directions"] == 3 and info["max_abs_error"] < 1e-3
    with pytest.raises(RUN.GradientCheckError, match="direction 1"):
        RUN.gradient_check(f, th, 3 * np.asarray(th) ** 2 * np.array([1.0, 1.1, 1.0]), 1e-3, 0.02, 1e-6)


def test_cli_tune_analytic_and_clear_sim_refusal(tmp_path, capsys):
    from pathlib import Path

    from jaxwalk import cli

    quick = Path(__file__).resolve().parents[1] / "tuning" / "jobs" / "quickstart.toml"
    # --no-replay: the logged re-run (a closed-loop compilation) is left for `jaxwalk replay DIR`
    assert cli.main(["tune", str(quick), "--out", str(tmp_path / "q"), "--evaluator", "analytic",
                     "--progress", "plain", "--no-replay"]) == 0
    out = capsys.readouterr().out
    n = J.load(quick).optimizer.generations
    assert f"generation {n}/{n}" in out and "preset:zero" in out and "held-out comparison" in out
    assert "re-simulating" not in out
    rep = json.loads((tmp_path / "q" / "report.json").read_text())
    assert rep["replay"]["method"].startswith("deferred: --no-replay") and set(rep["replay"]["picks"]) >= {"best", "worst"}
    assert (tmp_path / "q" / "replay" / "replay_request.json").exists()
    assert not (tmp_path / "q" / "replay" / "replay.rrd").exists()
    assert cli.main(["tune", str(quick), "--out", str(tmp_path / "q"), "--evaluator", "analytic", "--resume",
                     "--progress", "none"]) == 0
    assert "already finished" in capsys.readouterr().out
    try:
        EV.sim_evaluator(J.load(quick))
    except NotImplementedError as e:
        assert "jaxwalk.sim" in str(e) and "--evaluator analytic" in str(e)
        assert cli.main(["tune", str(quick), "--out", str(tmp_path / "s")]) == 2
        assert "jaxwalk tune:" in capsys.readouterr().err


def test_kill_9_then_resume_equals_uninterrupted(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text, n_sub = re.subn(r"(?m)^generations = \d+$", "generations = 80",
                          (root / "tuning" / "jobs" / "quickstart.toml").read_text())
    assert n_sub == 1
    jf = tmp_path / "long.toml"
    jf.write_text(text)
    out = tmp_path / "killed"
    env = dict(os.environ, PYTHONPATH=str(root), JAX_PLATFORMS="cpu")
    cmd = [sys.executable, "-m", "jaxwalk.cli", "tune", str(jf), "--out", str(out), "--evaluator", "analytic",
           "--progress", "none", "--no-replay"]  # the replay's compilation is not what this test is about
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    log = out / "log.jsonl"
    t0 = time.time()
    while time.time() - t0 < 120 and proc.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) >= 3:
            break
        time.sleep(0.005)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read().decode()[-2000:]
    n_done = len(log.read_text().splitlines())
    assert 3 <= n_done < 80
    assert subprocess.run(cmd + ["--resume"], env=env, capture_output=True).returncode == 0
    job = J.load(jf)
    ref = RUN.run(job, tmp_path / "ref", evaluator=EV.analytic_evaluator(SearchSpace.from_job(job)), progress="none",
                  replay=False)
    space = SearchSpace.from_job(job)
    template = OPT.make(job, space.d).init(space.initial_unit())
    meta, bu, bk, state = RUN.load_checkpoint(out / "checkpoint.npz", template)
    assert meta["generations_done"] == 80
    assert np.array_equal(bu, ref.best_unit) and np.array_equal(bk, ref.best_key)
    for a, b in zip(OPT.state_to_arrays(state), OPT.state_to_arrays(ref.state)):
        assert np.array_equal(a, b)
    killed = json.loads((out / "report.json").read_text())["heldout"]
    assert killed == ref.report["heldout"]


def test_sim_evaluator_binds_the_job_to_jaxwalk_sim_evaluate(monkeypatch, evaluator):
    import sys
    import types

    job = make_job()  # the default servo: jaxwalk.sim.evaluate is called without servo/sole keys

    calls = {}

    def evaluate(params, scenarios, key, *, controller, robot, differentiable=False, chunk=None):
        calls.update(controller=controller, robot=robot, differentiable=differentiable, P=params.common.mass.shape,
                     chunk=chunk)
        return evaluator(params, scenarios, key)

    monkeypatch.setitem(sys.modules, "jaxwalk.sim", types.SimpleNamespace(evaluate=evaluate))
    ev = EV.sim_evaluator(job)
    space = SearchSpace.from_job(job)
    out = ev(space.params_batch(np.full((4, 2), 0.5)), job.scenarios, RUN.generation_key(0, 0))
    # held-out batches run in calls of one generation's size (population x rollouts): one compiled program
    assert calls == {"controller": "robotis", "robot": "johnny5", "differentiable": False, "P": (4,),
                     "chunk": job.optimizer.population * job.scenarios.n_rollouts}
    assert np.shape(out.success) == (4, job.scenarios.n_rollouts)
    monkeypatch.setitem(sys.modules, "jaxwalk.sim", types.SimpleNamespace())
    with pytest.raises(NotImplementedError, match=r"jaxwalk\.sim has no evaluate\(\)"):
        EV.sim_evaluator(job)


def test_replay_is_deferred_without_rerun_and_rendered_later(tmp_path, monkeypatch):
    """A machine without rerun-sdk (the GPU box) leaves replay_request.json; ``jaxwalk replay DIR``
    re-simulates exactly the requested held-out rollouts of the exported gains and reports where
    the re-simulated success differs from the run's."""
    import importlib.util
    import types

    from jaxwalk import cli
    from jaxwalk import export as EX

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "rerun" else real_find_spec(n, *a))
    job = make_job(gens=1, pop=4)
    out = tmp_path / "run"
    RUN.run(job, out, evaluator=EV.analytic_evaluator(SearchSpace.from_job(job)), progress="none")
    rep = json.loads((out / "report.json").read_text())
    assert rep["replay"]["method"].startswith("deferred")
    req = json.loads((out / "replay" / "replay_request.json").read_text())
    assert set(req["rollouts"]) == {"best", "median", "worst"}
    assert not (out / "replay" / "replay.rrd").exists()

    seen = {}

    def fake_record(params, scenarios, key, rollouts, out_dir, *, controller, robot, return_outcome=False):
        seen.update(params=params, scenarios=scenarios, key=np.asarray(key), rollouts=rollouts, controller=controller)
        ok = np.array([not req["picks"][lab]["ok"] if lab == "worst" else req["picks"][lab]["ok"] for lab in rollouts])
        return out_dir / "replay.rrd", types.SimpleNamespace(success=ok)

    monkeypatch.setattr("jaxwalk.sim.record_rollouts", fake_record)
    assert cli.main(["replay", str(out)]) == 0
    assert seen["rollouts"] == req["rollouts"] and seen["controller"] == "robotis"
    assert seen["scenarios"] == job.scenarios.with_rollouts(job.heldout.rollouts)
    np.testing.assert_array_equal(seen["key"], np.asarray(RUN.generation_key(99, 0, RUN.HELDOUT_STREAM)))
    assert EX.params_equal(seen["params"], EX.load_params(out / "export"))
    assert float(seen["params"].balance.foot_roll_gyro_p_gain) == rep["exported"]["values"][
        "balance.foot_roll_gyro_p_gain"]  # the held-out winner among the searched candidates
    assert list(RUN.render_replay(out)["mismatch"]) == ["worst"]
    # without the request file, report.json + job.json name the same rollouts, key and mix
    first = dict(seen)
    (out / "replay" / "replay_request.json").unlink()
    assert list(RUN.render_replay(out)["mismatch"]) == ["worst"]
    assert seen["rollouts"] == first["rollouts"] and seen["scenarios"] == first["scenarios"]
    np.testing.assert_array_equal(seen["key"], first["key"])
    with pytest.raises(RUN.ResumeError, match="replay_request.json does not exist"):
        RUN.render_replay(tmp_path / "nothing")


def _timed_job(monkeypatch):
    """The wall-budget tests' job (8 generations x 4 candidates), its analytic evaluator, that evaluator
    on a fake clock (10 "seconds" per device call of 4 x 5 rollouts) and the clock's cell. The replay is
    deferred (rerun hidden): no simulation in these tests."""
    import importlib.util

    real_find_spec = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "rerun" else real_find_spec(n, *a))
    job = make_job(gens=8, pop=4)
    base = EV.analytic_evaluator(SearchSpace.from_job(job))
    now = [0.0]

    def slow(params, scenarios, key, differentiable=False):
        now[0] += 10.0 * -(-int(np.shape(params.common.mass)[0] * scenarios.n_rollouts) // (4 * 5))
        return base(params, scenarios, key)

    return job, base, slow, now


def test_max_wall_stops_in_time_for_the_heldout_comparison(tmp_path, capsys, monkeypatch):
    """With a wall-clock budget the runner stops before a generation that, with the held-out
    comparison, would not fit; it still writes the held-out report, says why, and --resume later
    continues the generations to the planned end with the same result as an uninterrupted run."""
    job, base, slow, now = _timed_job(monkeypatch)
    clock = lambda: now[0]  # noqa: E731
    calls = RUN._heldout_calls(job)  # 7 candidates x 2 x 3 held-out rollouts in chunks of 4 x 5
    assert calls == -(-7 * 6 // 20) == 3
    out = tmp_path / "run"
    res = RUN.run(job, out, evaluator=slow, progress="none", max_wall=70.0, clock=clock)
    # after g generations (10 s each), one more + 3 held-out calls (+10 % margin) = 41 s must fit
    # into 70 s: 20 + 41 fits, 30 + 41 does not, so it stops after 3 and ends at 30 + 30 s
    assert res.generations_done == 3 and res.report is not None
    assert now[0] == 60.0
    rep = json.loads((out / "report.json").read_text())
    assert rep["budget"]["generations_done"] == 3 and rep["budget"]["generations_planned"] == 8
    assert "max_wall 70" in rep["budget"]["reason"]
    assert rep["evaluations"] == {"candidates": 12, "rollouts": 60, "wall_s": 30.0}
    resumed = RUN.run(job, out, evaluator=slow, resume=True, progress="none", clock=clock)
    ref = RUN.run(job, tmp_path / "ref", evaluator=base, progress="none")
    _same_result(resumed, ref)
    assert json.loads((out / "report.json").read_text())["budget"]["reason"] is None
    from jaxwalk import cli

    assert cli.main(["tune", "x.toml", "--out", str(tmp_path / "o"), "--max-wall", "-5"]) == 2
    assert "--max-wall -5.0 must be a positive number" in capsys.readouterr().err


def test_max_wall_without_interim_heldout_spends_the_call_on_generations(tmp_path, monkeypatch):
    """``interim_heldout=False`` (a run split over GPU leases): a budget stop before the last planned
    generation leaves only the checkpoint (no report), the prediction reserves no held-out time until
    the last generation, and the call that finishes the generations writes the usual report, with the
    same result as an uninterrupted run."""
    job, base, slow, now = _timed_job(monkeypatch)
    clock = lambda: now[0]  # noqa: E731
    out = tmp_path / "run"
    res = RUN.run(job, out, evaluator=slow, progress="none", max_wall=70.0, clock=clock, interim_heldout=False)
    # one more generation (+10 %) = 11 s: 50 + 11 fits into 70 s, 60 + 11 does not -> 6 generations, no report
    assert res.generations_done == 6 and res.report is None and now[0] == 60.0
    assert (out / "checkpoint.npz").exists() and not (out / "report.json").exists()
    t1 = now[0]
    res2 = RUN.run(job, out, evaluator=slow, resume=True, progress="none", max_wall=70.0, clock=clock,
                   interim_heldout=False)
    # generation 7 (10 s), then the last: 10 + (10 x (1 + 3 held-out calls) + 1) = 51 <= 70 -> both + held-out
    assert res2.generations_done == 8 and res2.report is not None and now[0] - t1 == 50.0
    assert json.loads((out / "report.json").read_text())["budget"]["reason"] is None
    _same_result(res2, RUN.run(job, tmp_path / "ref", evaluator=base, progress="none"))


def test_max_wall_discounts_the_compile_time_of_the_first_generation(tmp_path, monkeypatch):
    """A first generation that spends 50 of its 60 s compiling (a cold GPU lease) must not read as a
    60 s generation: the prediction uses the walls less the compile time, so the call goes on."""
    job, base, _, now = _timed_job(monkeypatch)
    comp = [0.0]

    def slow(params, scenarios, key, differentiable=False):  # 60 s, of them 50 s compiling, then 10 s
        first = comp[0] == 0.0
        now[0] += 60.0 if first else 10.0
        comp[0] += 50.0 if first else 0.0
        return base(params, scenarios, key)

    res = RUN.run(job, tmp_path / "run", evaluator=slow, progress="none", max_wall=100.0, clock=lambda: now[0],
                  compile_clock=lambda: comp[0], interim_heldout=False)
    # generation walls less compile: 10 s each; 60 + 10 k + 11 > 100 first at k = 3 -> 4 generations
    # (without the discount: 60 + 66 > 100 -> it stopped after 1)
    assert res.generations_done == 4 and now[0] == 90.0
    assert [r["wall_s"] for r in res.history] == [60.0, 10.0, 10.0, 10.0]  # the log keeps the real walls


def test_compile_seconds_count_jax_compilation():
    import jax
    import jax.numpy as jnp

    c0 = RUN._compile_seconds()
    jax.jit(lambda x: jnp.cos(x) * 3.0 + x.sum())(jnp.ones(17)).block_until_ready()  # a fresh function
    assert RUN._compile_seconds() > c0
