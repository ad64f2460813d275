"""Objective: failures and NaN rank last, lexicographic / weighted orders match a direct computation."""

import numpy as np
import pytest

from jaxwalk import metrics as M
from tuning import job as J
from tuning import objective as OBJ

LEX = """
name = "o"
controller = "robotis"
preset = "robotis"
[[search]]
path = "balance.foot_roll_gyro_p_gain"
lower = 0.0
upper = 1.0
[[scenarios]]
name = "stand"
rollouts = 2
weight = 1.0
[[scenarios]]
name = "default_gait"
rollouts = 2
weight = 3.0
[objective]
mode = "{mode}"
[[objective.terms]]
metric = "success_rate"
weight = 10.0
[[objective.terms]]
metric = "min_zmp_margin"
weight = 1.0
scale = 0.01
{extra}
"""


def _outcome(success, margin, **kw):
    success = np.asarray(success, bool)
    P, R = success.shape
    f = {k: np.full((P, R), 0.01) for k in M.Outcome._fields}
    f.update(success=success, failure=np.where(success, 0, 1), fall_time=np.where(success, np.inf, 1.0),
             duration=np.full((P, R), 5.0), min_zmp_margin=np.asarray(margin, float))
    f.update({k: np.asarray(v, float) for k, v in kw.items()})
    return M.Outcome(**f)


def _job(mode="lexicographic", extra=""):
    return J.loads(LEX.format(mode=mode, extra=extra))


def test_weights_and_rollout_layout():
    job = _job()
    w = job.scenarios.rollout_weights()
    assert np.allclose(w, [0.125, 0.125, 0.375, 0.375]) and np.isclose(w.sum(), 1)
    assert list(job.scenarios.rollout_scenario()) == [0, 0, 1, 1]


def test_nan_rollout_is_a_failure_even_if_it_claims_success():
    job = _job()
    o = _outcome([[1, 1, 1, 1], [1, 1, 1, 1]], [[0.05] * 4, [0.05, 0.05, np.nan, 0.05]])
    fit = OBJ.evaluate(job, o, job.scenarios.rollout_weights())
    assert fit.ok[1].tolist() == [True, True, False, True]
    assert np.isclose(fit.terms[1, 0], 1 - 0.375)  # weighted success rate
    # the failed rollout's margin is the fail value, not NaN
    assert np.isclose(fit.terms[1, 1], 0.625 * 0.05 + 0.375 * J.DEFAULT_FAIL_VALUE["min_zmp_margin"])
    assert fit.valid.all() and OBJ.ranks(fit.keys).tolist() == [0, 1]


def test_success_means_ignore_failed_rollouts():
    """Held-out 'on success' terms: weights renormalised over ok rollouts, no fail value, NaN when none."""
    job = _job()
    w = job.scenarios.rollout_weights()  # 0.125, 0.125, 0.375, 0.375
    o = _outcome([[1, 0, 1, 0], [0, 0, 0, 0]], [[0.02, -5.0, 0.04, np.nan], [0.03] * 4])
    sm = OBJ.success_means(job, o, w)
    fit = OBJ.evaluate(job, o, w)
    assert np.isclose(sm[0, 0], fit.terms[0, 0]) and np.isclose(sm[0, 0], 0.5)  # rates stay all-rollout
    assert np.isclose(sm[0, 1], (0.125 * 0.02 + 0.375 * 0.04) / 0.5)  # = 0.035, the -5 and NaN are not in it
    assert np.isclose(sm[1, 0], 0.0) and np.isnan(sm[1, 1])
    assert not np.isclose(fit.terms[0, 1], sm[0, 1])  # the imputed mean differs


def test_documented_infinities_are_not_failures():
    job = _job()
    o = _outcome([[1, 1, 1, 1]], [[np.inf, np.inf, 0.02, 0.02]])  # no SSP tick while standing
    fit = OBJ.evaluate(job, o, job.scenarios.rollout_weights())
    assert fit.ok.all()
    assert np.isclose(fit.terms[0, 1], 0.25 * OBJ.ZMP_MARGIN_CAP + 0.75 * 0.02)


def test_lexicographic_order_matches_sorted_tuples():
    job = _job()
    rng = np.random.default_rng(0)
    succ = rng.uniform(size=(12, 4)) < 0.6
    margin = rng.uniform(-0.05, 0.09, (12, 4))
    fit = OBJ.evaluate(job, _outcome(succ, margin), job.scenarios.rollout_weights())
    w = job.scenarios.rollout_weights()
    sr = (succ * w).sum(1)
    mg = (np.where(succ, margin, J.DEFAULT_FAIL_VALUE["min_zmp_margin"]) * w).sum(1)
    expected = sorted(range(12), key=lambda i: (-sr[i], -mg[i], i))
    assert list(np.argsort(OBJ.ranks(fit.keys))) == expected


def test_weighted_order_and_tolerance_ties():
    job = _job("weighted")
    succ = np.array([[1, 1, 1, 1], [1, 1, 1, 0], [1, 1, 1, 1]], bool)
    margin = np.array([[0.01] * 4, [0.09] * 4, [0.02] * 4])
    fit = OBJ.evaluate(job, _outcome(succ, margin), job.scenarios.rollout_weights())
    loss = -10 * fit.terms[:, 0] - fit.terms[:, 1] / 0.01
    assert np.allclose(fit.score, loss)
    assert list(np.argsort(OBJ.ranks(fit.keys))) == list(np.argsort(loss))
    tol = _job(extra="").objective.terms  # tolerance: margins 1 mm apart tie, the next term decides
    job_t = J.loads(LEX.format(mode="lexicographic", extra="") .replace(
        'scale = 0.01', 'scale = 0.01\ntolerance = 0.01') + '[[objective.terms]]\nmetric = "cob_rms_error"\n')
    o = _outcome(np.ones((2, 4), bool), [[0.052] * 4, [0.057] * 4], cob_rms_error=[[0.01] * 4, [0.02] * 4])
    fit = OBJ.evaluate(job_t, o, job_t.scenarios.rollout_weights())
    assert OBJ.ranks(fit.keys).tolist() == [0, 1]  # same 1 cm bin, lower tracking error wins
    assert len(tol) == 2


def test_constraints_rank_infeasible_after_feasible():
    extra = '[[constraints]]\nmetric = "time_at_torque_limit"\naggregate = "rate"\nthreshold = 0.1\nmax = 0.2\n'
    job = _job(extra=extra)
    succ = np.ones((3, 4), bool)
    t_lim = np.array([[0.0, 0, 0, 0], [0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0, 0]])
    margin = np.array([[0.0] * 4, [0.09] * 4, [0.08] * 4])
    fit = OBJ.evaluate(job, _outcome(succ, margin, time_at_torque_limit=t_lim), job.scenarios.rollout_weights())
    assert np.allclose(fit.constraints[:, 0], [0.0, 1.0, 0.25])
    assert np.allclose(fit.violation, [0.0, 0.8, 0.05])
    assert OBJ.ranks(fit.keys).tolist() == [0, 2, 1]  # feasible first despite its worse margin


def test_invalid_candidates_rank_last_and_never_win():
    keys = np.array([[0.0, -1.0], [np.nan, -5.0], [0.0, -0.5], [0.0, -np.inf], [0.0, -0.7]])
    r = OBJ.ranks(keys)
    assert r[0] == 0 and set(r[[1, 3]]) == {3, 4}
    assert not OBJ.better(keys[1], keys[0]) and not OBJ.better(keys[3], keys[0])
    assert OBJ.better(keys[0], keys[3]) and OBJ.better(keys[0], keys[2]) and not OBJ.better(keys[0], keys[0])
    tr = OBJ.tied_ranks(keys)
    assert tr[1] == tr[3] == 3.5  # the failures share the last ranks


def test_metric_without_fail_value_needs_one():
    with pytest.raises(J.JobError, match=r"objective\.terms\[0\]\.metric = 'happiness'"):
        J.loads(LEX.format(mode="lexicographic", extra="").replace('metric = "success_rate"', 'metric = "happiness"'))


def test_every_float_outcome_field_is_a_term_with_a_fail_value():
    """A new Outcome metric is usable in a job without a hand-given fail value (time_tipping among them)."""
    assert set(OBJ.FLOAT_FIELDS) - set(OBJ.MEASURED_ON_FAILURE) <= set(J.DEFAULT_FAIL_VALUE)
    extra = '[[objective.terms]]\nmetric = "time_tipping"\ngoal = "min"\nweight = 1.0\nscale = 1.0\n'
    job = _job(mode="weighted", extra=extra)
    w = job.scenarios.rollout_weights()
    # equal margins: candidate 0 tips 2 s in every rollout, candidate 1 0.5 s but its last rollout falls
    o = _outcome([[1, 1, 1, 1], [1, 1, 1, 0]], [[0.01] * 4] * 2, time_tipping=[[2.0] * 4, [0.5, 0.5, 0.5, 0.3]])
    fit = OBJ.evaluate(job, o, w)
    assert np.isclose(fit.terms[0, 2], 2.0)
    assert np.isclose(fit.terms[1, 2], 0.625 * 0.5 + 0.375 * J.DEFAULT_FAIL_VALUE["time_tipping"])
