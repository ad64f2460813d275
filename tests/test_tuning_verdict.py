"""The tuning run's held-out verdict, export choice and user-facing behaviour (issue 19 items 1, 2, 5, 6).

The quickstart job runs here with the analytic evaluator (``tuning.evaluators.analytic_evaluator``),
not the MJX closed loop: one real quickstart takes about 5 minutes on the 2-core CI machine, too
slow for every push. The README states the real quickstart's figures. The replay is deferred
(rerun-sdk hidden) so that no test here compiles the simulator.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from jaxwalk import export as EX
from tuning import evaluators as EV
from tuning import job as J
from tuning import runner as RUN
from tuning.space import SearchSpace

QUICK = Path(__file__).resolve().parents[1] / "tuning" / "jobs" / "quickstart.toml"


@pytest.fixture(autouse=True)
def no_rerun(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n, *a: None if n == "rerun" else real(n, *a))


# an optimum of the analytic stand-in away from the OPC point (unit coordinates: z-force P 0.001 mm/N at
# 0.29, cut-off 20 Hz at 0.47): a higher z-force P (0.006 mm/N at 0.71), a lower cut-off
AWAY = [0.7, 0.25]


def _quick(optimum=None, noise=0.02):
    job = J.load(QUICK)
    space = SearchSpace.from_job(job)
    optimum = space.initial_unit() if optimum is None else optimum
    return job, space, EV.analytic_evaluator(space, optimum=optimum, noise=noise, interaction=0.5)


def test_quickstart_verdict_beats_the_opc_defaults_with_an_interval(tmp_path, capsys):
    """The quickstart job file (analytic evaluator, optimum away from the OPC z-force P 0.001 and cut-off 20 Hz):
    the exported candidate beats preset:robotis by more than the held-out noise, and the report,
    the console and the export say the same."""
    job, space, ev = _quick(AWAY)
    res = RUN.run(job, tmp_path, evaluator=ev, progress="plain")
    out = capsys.readouterr().out
    rep = json.loads((tmp_path / "report.json").read_text())
    v = rep["verdict"]
    assert v["reference"] == "preset:robotis" and v["beats_reference"] is True
    assert v["exported"] in RUN.SEARCHED and v["exported"] == rep["exported"]["name"]
    term = v["improvement"][v["decided_by"]]
    assert term["improvement"] > 0 and term["ci95"][0] > term["tolerance"]  # beyond the held-out noise
    assert term["ci95"][0] < term["ci95"][1]  # a real interval, not a point
    assert f"verdict: {v['exported']} beats preset:robotis" in out and "95 % interval" in out
    # the exported file holds the exported candidate, exactly as evaluated
    got = EX.load(tmp_path / "export")
    for name, val in rep["exported"]["values"].items():
        assert float(getattr(got.params.balance, name.split(".")[1])) == val
    assert "beats preset:robotis" in got.provenance["notes"]
    assert EX.params_equal(RUN.run_params(tmp_path).params, got.params)
    # every held-out row carries its own bootstrap interval
    for row in rep["heldout"]["candidates"]:
        for metric, (lo, hi) in row["terms_ci95"].items():
            assert lo <= row["terms"][metric] + 1e-12 and row["terms"][metric] <= hi + 1e-12
    assert res.report["verdict"] == v


def test_quickstart_verdict_says_so_when_nothing_beats_the_preset(tmp_path, capsys):
    """The OPC gains are the stand-in's exact optimum (no additive noise, so no candidate can be
    lucky): nothing beats them; the report's verdict and the console say NO IMPROVEMENT, and the
    export says so in its notes."""
    job, space, ev = _quick(None, noise=0.0)  # the preset's own point is the optimum
    RUN.run(job, tmp_path, evaluator=ev, progress="none")
    out = capsys.readouterr().out
    v = json.loads((tmp_path / "report.json").read_text())["verdict"]
    assert v["beats_reference"] is False and v["statement"].startswith("NO IMPROVEMENT")
    assert "verdict: NO IMPROVEMENT: no searched candidate beats preset:robotis" in out
    assert "preset:robotis" in v["ranked_above_exported"] and "ranks above the exported" in out
    assert "NO IMPROVEMENT" in EX.load(tmp_path / "export").provenance["notes"]


def test_the_held_out_winner_is_exported_not_blindly_the_search_best(tmp_path):
    """The held-out comparison makes the search's best ('tuned') fall on half its rollouts: the
    final centre wins there and is what gets exported."""
    job = J.load(QUICK)
    space = SearchSpace.from_job(job)
    base = EV.analytic_evaluator(space, optimum=AWAY, interaction=0.5)
    n_heldout = 2 + len(job.heldout.baselines)

    def ev(params, scen, key, differentiable=False):
        out = base(params, scen, key)
        if np.shape(out.success)[0] == n_heldout:  # the held-out call: spoil row 0
            ok = out.success.copy()
            ok[0, ::2] = False
            out = out._replace(success=ok)
        return out

    res = RUN.run(job, tmp_path, evaluator=ev, progress="none")
    rep = res.report
    assert rep["exported"]["name"] == "final_centre" == rep["verdict"]["exported"]
    rows = {r["name"]: r for r in rep["heldout"]["candidates"]}
    assert rows["final_centre"]["rank"] < rows["tuned"]["rank"]
    centre = space.as_dict(space.to_values(np.asarray(rep["exported"]["unit"])))
    got = EX.load_params(tmp_path / "export")
    for name, val in centre.items():
        assert float(getattr(got.balance, name.split(".")[1])) == pytest.approx(val, rel=1e-6)
    assert rep["exported"]["values"] == rows["final_centre"]["searched_values"]
    assert rep["best"]["values"] == res.best_values  # the search's best is still reported as such


def test_progress_of_heldout_export_and_replay(tmp_path, capsys, monkeypatch):
    job, space, base = _quick(AWAY)
    calls = []
    c = job.generation_batch  # the sim evaluator's chunk
    R = job.scenarios.with_rollouts(job.heldout.rollouts).n_rollouts
    P = 2 + len(job.heldout.baselines)

    def ev(params, scen, key, differentiable=False, progress=None):  # a chunked evaluator, like jaxwalk.sim
        out = base(params, scen, key)
        n = int(np.shape(out.success)[0]) * scen.n_rollouts
        if progress is not None:
            for done in range(c, n + c, c):
                progress(min(done, n), n)
            calls.append(n)
        return out

    monkeypatch.undo()  # rerun-sdk visible again: the replay hook calls record_rollouts (replaced below)

    def record(params, scenarios, key, rollouts, out_dir, *, controller, robot, progress=None):
        for k, lab in enumerate(rollouts):
            progress(k + 1, len(rollouts), lab)
        return Path(out_dir) / "replay.rrd"

    monkeypatch.setattr("jaxwalk.sim.record_rollouts", record)
    RUN.run(job, tmp_path, evaluator=ev, progress="plain")
    out = capsys.readouterr().out
    assert P == 7 and calls == [P * R]  # only the held-out call passes progress: 7 candidates x R rollouts
    assert f"held-out comparison: 7 candidates x {R} rollouts" in out
    assert f"held-out comparison: {c // R}/7 candidates ({c}/{P * R} rollouts)" in out
    assert f"held-out comparison: 7/7 candidates ({P * R}/{P * R} rollouts)" in out
    assert "export 1/2: jaxwalk format" in out and "export 2/2: robotis format" in out
    assert "replay: rendered 1/3 (best)" in out and "replay: rendered 3/3 (worst)" in out
    lines = out.splitlines()
    assert lines.index(next(x for x in lines if x.startswith("held-out comparison: 7 candidates"))) < \
        lines.index(next(x for x in lines if x.startswith("export 1/2")))


def test_resume_of_a_finished_run_redoes_nothing_unless_asked(tmp_path, capsys):
    job, space, ev = _quick(AWAY)
    RUN.run(job, tmp_path, evaluator=ev, progress="none")
    before = (tmp_path / "report.json").read_text()
    export_before = {f: (tmp_path / "export" / f).read_text() for f in os.listdir(tmp_path / "export")}
    capsys.readouterr()

    def must_not_run(*a, **k):
        raise AssertionError("a finished run was evaluated again")

    res = RUN.run(job, tmp_path, evaluator=must_not_run, resume=True, progress="none")
    assert "already finished" in capsys.readouterr().out and res.report == json.loads(before)
    assert (tmp_path / "report.json").read_text() == before
    assert {f: (tmp_path / "export" / f).read_text() for f in os.listdir(tmp_path / "export")} == export_before
    seen = []

    def counting(params, scen, key, differentiable=False):
        seen.append(np.shape(params.common.mass)[0])
        return ev(params, scen, key)

    RUN.run(job, tmp_path, evaluator=counting, resume=True, redo_heldout=True, progress="plain")
    assert seen == [2 + len(job.heldout.baselines)]  # the held-out comparison only, no generation
    out = capsys.readouterr().out
    assert "replacing this run's earlier export" in out
    assert json.loads((tmp_path / "report.json").read_text())["heldout"] == json.loads(before)["heldout"]


def test_generation_numbers_and_group_readable_run_files(tmp_path, capsys):
    job, space, ev = _quick(AWAY)
    old = os.umask(0o022)
    try:
        res = RUN.run(job, tmp_path, evaluator=ev, progress="plain")
    finally:
        os.umask(old)
    out = capsys.readouterr().out
    rep = res.report
    n = job.optimizer.generations
    assert [h["generation"] for h in rep["history"]] == list(range(1, n + 1))
    assert all(f"generation {g}/{n}" in out for g in range(1, n + 1))
    log = [json.loads(x) for x in (tmp_path / "log.jsonl").read_text().splitlines()]
    assert rep["best"]["generation"] == res.best_generation + 1 and [r["generation"] for r in log] == list(range(n))
    for f in ("job.json", "log.jsonl", "checkpoint.npz", "report.json", "export", "export/jaxwalk_params.yaml",
              "replay/replay_request.json"):
        assert (tmp_path / f).stat().st_mode & 0o040, f"{f} is not group-readable"


def test_an_export_refused_for_stability_keeps_the_run_and_can_be_forced(tmp_path, capsys):
    """A winner above the torque-P stability onset: the run finishes, report.json says why nothing
    was exported, the console gives the command, and `jaxwalk export RUN_DIR --force` exports it."""
    from jaxwalk import cli

    old = "[[scenarios]]"  # the quickstart with an F/T torque P searched above the onset
    assert QUICK.read_text().count(old) == 1
    text = QUICK.read_text().replace(
        old, '[[search]]\npath = "balance.foot_roll_torque_p_gain"\nlower = 0.002\nupper = 0.01\n\n' + old)
    jf = tmp_path / "hot.toml"
    jf.write_text(text)
    job = J.load(jf)
    ev = EV.analytic_evaluator(SearchSpace.from_job(job), interaction=0.5)
    RUN.run(job, tmp_path / "run", evaluator=ev, progress="none")
    out = capsys.readouterr().out
    rep = json.loads((tmp_path / "run" / "report.json").read_text())
    assert set(rep["export"]["refused"]) == {"jaxwalk", "robotis"} and not (tmp_path / "run" / "export").exists()
    assert "foot_roll_torque_p_gain" in rep["export"]["refused"]["jaxwalk"]
    assert f"jaxwalk export {tmp_path / 'run'} --format jaxwalk --force" in out
    assert cli.main(["export", str(tmp_path / "run"), "--out", str(tmp_path / "x")]) == 2
    assert cli.main(["export", str(tmp_path / "run"), "--out", str(tmp_path / "x"), "--force"]) == 0
    got = EX.load(tmp_path / "x")
    want = rep["exported"]["values"]["balance.foot_roll_torque_p_gain"]
    assert float(got.params.balance.foot_roll_torque_p_gain) == want and got.kind == "robotis"


def test_verdict_decides_only_beyond_the_held_out_noise():
    """heldout_verdict on hand-made held-out outcomes (3 rows x 8 rollouts, all successful, every term
    but the CoB error the same for every row): a consistent CoB gain beats the reference, the same
    mean gain with a spread straddling zero does not, and the constant terms are flagged."""
    from jaxwalk import metrics as M
    from tuning import objective as OBJ

    job = J.load(QUICK)
    P_, R = 3, 8
    cob = np.empty((P_, R))
    cob[0] = 0.05  # reference
    cob[1] = 0.04 + np.linspace(-0.001, 0.001, R)  # 1 cm better on every world
    cob[2] = 0.04 + np.array([-0.05, 0.05] * 4)  # 1 cm better on average, +-5 cm from world to world
    z = np.zeros((P_, R))
    out = M.Outcome(**{k: z.copy() for k in M.Outcome._fields})._replace(
        success=np.ones((P_, R), bool), failure=np.zeros((P_, R), int), cob_rms_error=cob,
        min_zmp_margin=np.full((P_, R), np.inf), fall_time=np.full((P_, R), np.inf), duration=np.full((P_, R), 8.0))
    w = np.full(R, 1.0 / R)
    fit = OBJ.evaluate(job, out, w)
    boot = RUN.bootstrap_means(fit.per_rollout, w, np.zeros(R, int), seed=1)
    names = ["tuned", "final_centre", "preset:robotis"]
    fit = fit._replace(**{k: getattr(fit, k)[[1, 2, 0]] for k in ("keys", "valid", "violation", "terms", "constraints",
                                                                   "score", "ok", "per_rollout")})
    boot = boot[:, [1, 2, 0]]
    good = RUN.heldout_verdict(job, names, fit, boot, 0, 2, R)
    assert good["beats_reference"] and good["decided_by"] == "cob_rms_error"
    assert good["improvement"]["cob_rms_error"]["improvement"] == pytest.approx(0.01)
    noisy = RUN.heldout_verdict(job, names, fit, boot, 1, 2, R)
    assert not noisy["beats_reference"] and noisy["decided_by"] is None
    lo, hi = noisy["improvement"]["cob_rms_error"]["ci95"]
    assert lo < 0 < hi and noisy["statement"].startswith("NO IMPROVEMENT")
    assert good["constant_terms"] == [t.metric for t in job.objective.terms if t.metric != "cob_rms_error"]
