"""Objective and constraints: :class:`jaxwalk.metrics.Outcome` of shape (P, R) -> an ordering of the P
candidates (host side, NumPy).

Per rollout (candidate p, rollout r):

1. Documented infinities are resolved first: ``min_zmp_margin = +inf`` (no SSP tick) becomes
   :data:`ZMP_MARGIN_CAP` (half the sole length: nothing was at risk), ``fall_time = +inf``
   (no failure) becomes the rollout's ``duration``.
2. A rollout is *ok* iff ``success`` is true and every float field is finite. A NaN/inf anywhere
   (diverged physics) makes it a failed rollout, whatever ``success`` says.
3. Term value: ``success_rate`` = ok (0/1), ``fall_rate`` = 1 - ok; ``fall_time``, ``duration`` and
   ``distance`` keep their (finite) value on failed rollouts (how long / far it walked); every
   other metric (ZMP margin, tracking, impact, torque, tilt, ...) takes the term's ``fail_value``
   on a failed rollout (default :data:`tuning.job.DEFAULT_FAIL_VALUE`: about the worst a walking
   rollout shows), so failing is never better than walking badly.

Per candidate: each term is the scenario-weighted mean over its R rollouts
(:meth:`tuning.scenarios.ScenarioSet.rollout_weights`). Constraints aggregate the same per-rollout
values (``mean``, ``max``, ``min`` or ``rate`` = weighted fraction of rollouts with value >
``threshold``); the violation is ``sum_c max(0, agg_c - max_c)`` (natural units).

Ordering (minimised, lexicographic over the key vector):

* ``lexicographic``: ``[violation, s_1 v_1, s_2 v_2, ...]`` with ``s = -1`` for a ``max`` goal and each
  ``s v`` rounded down to a multiple of its ``tolerance`` (values closer than that tie and the next
  term decides);
* ``weighted``: ``[violation, sum_i w_i s_i v_i / scale_i]``.

A candidate whose key is not finite is *invalid*: it ranks after every valid one and can never be
the best (:func:`ranks`); the optimizers only ever see ranks, so a NaN never enters their state.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxwalk import metrics as M
from tuning.job import DEFAULT_FAIL_VALUE, Job

ZMP_MARGIN_CAP = 0.11  # m, half the 0.22 m THORMANG3 sole length
MEASURED_ON_FAILURE = ("fall_time", "duration", "distance")
FLOAT_FIELDS = tuple(f for f in M.Outcome._fields if f not in ("success", "failure"))


class Fitness(NamedTuple):
    keys: np.ndarray  # (P, K) float64, minimised lexicographically; +inf rows for invalid candidates
    valid: np.ndarray  # (P,) bool
    violation: np.ndarray  # (P,) >= 0
    terms: np.ndarray  # (P, T) aggregated term values, natural units and sign
    constraints: np.ndarray  # (P, C) aggregated constraint values
    score: np.ndarray  # (P,) display scalar: the weighted loss, or the first term's value
    ok: np.ndarray  # (P, R) bool, rollout succeeded and finite
    per_rollout: np.ndarray  # (P, R, T) per-rollout term values after imputation


def rollout_values(outcome: M.Outcome) -> tuple:
    """``(ok (P,R) bool, values: dict field -> (P,R) float64)`` after steps 1-2 of the module doc."""
    f = {k: np.asarray(getattr(outcome, k), np.float64) for k in FLOAT_FIELDS}
    shape = np.broadcast_shapes(*(v.shape for v in f.values()), np.shape(outcome.success))
    f = {k: np.broadcast_to(v, shape) for k, v in f.items()}
    f["min_zmp_margin"] = np.where(f["min_zmp_margin"] == np.inf, ZMP_MARGIN_CAP, f["min_zmp_margin"])
    f["fall_time"] = np.where(f["fall_time"] == np.inf, f["duration"], f["fall_time"])
    finite = np.ones(shape, bool)
    for v in f.values():
        finite &= np.isfinite(v)
    succ = np.asarray(outcome.success)
    succ = np.broadcast_to(np.where(np.isnan(succ.astype(np.float64)), False, succ.astype(bool)), shape)
    return succ & finite, f


def _term_rollouts(metric: str, fail_value, ok, f) -> np.ndarray:
    if metric == "success_rate":
        return ok.astype(np.float64)
    if metric == "fall_rate":
        return 1.0 - ok.astype(np.float64)
    fv = DEFAULT_FAIL_VALUE.get(metric, np.nan) if fail_value is None else fail_value
    v = f[metric]
    keep = np.isfinite(v) if metric in MEASURED_ON_FAILURE else ok
    return np.where(keep, v, fv)


def success_means(job: Job, outcome: M.Outcome, weights: np.ndarray) -> np.ndarray:
    """(P, T) the terms measured on the successful rollouts only: weighted means of the raw values
    (weights renormalised over the ok rollouts), no fail value imputed; NaN where a candidate has
    no ok rollout. ``success_rate`` / ``fall_rate`` stay the all-rollout rates. For reading a
    held-out table: the imputed means mix "walks badly" with "falls"; these show how the walks went."""
    ok, f = rollout_values(outcome)
    w = np.broadcast_to(np.asarray(weights, np.float64), ok.shape) * ok
    tot = w.sum(axis=-1)
    out = []
    for t in job.objective.terms:
        if t.metric in ("success_rate", "fall_rate"):
            out.append(_aggregate(_term_rollouts(t.metric, None, ok, f), np.asarray(weights, np.float64), "mean"))
            continue
        v = np.where(ok, f[t.metric], 0.0)
        out.append(np.where(tot > 0, np.sum(v * w, axis=-1) / np.where(tot > 0, tot, 1.0), np.nan))
    return np.stack(out, axis=-1)


def _aggregate(v: np.ndarray, w: np.ndarray, how: str, threshold: float = 0.0) -> np.ndarray:
    if how == "mean":
        return np.sum(v * w, axis=-1)
    if how == "max":
        return np.max(v, axis=-1)
    if how == "min":
        return np.min(v, axis=-1)
    if how == "rate":
        return np.sum((v > threshold) * w, axis=-1)
    raise ValueError(f"unknown aggregate {how!r}")


def evaluate(job: Job, outcome: M.Outcome, weights: np.ndarray) -> Fitness:
    """Fitness of P candidates from their (P, R) outcome; ``weights`` (R,) sum to 1."""
    ok, f = rollout_values(outcome)
    w = np.asarray(weights, np.float64)
    if w.shape != ok.shape[-1:]:
        raise ValueError(f"outcome has {ok.shape[-1]} rollouts per candidate, the scenario mix {w.shape[0]}")
    terms = job.objective.terms
    per = np.stack([_term_rollouts(t.metric, t.fail_value, ok, f) for t in terms], axis=-1)  # (P, R, T)
    agg = np.stack([_aggregate(per[..., i], w, "mean") for i in range(len(terms))], axis=-1)  # (P, T)
    cons = [_aggregate(_term_rollouts(c.metric, None, ok, f), w, c.aggregate, c.threshold)
            for c in job.constraints]
    cons = np.stack(cons, axis=-1) if cons else np.zeros(ok.shape[:-1] + (0,))
    lim = np.array([c.max for c in job.constraints], np.float64)
    violation = np.sum(np.maximum(cons - lim, 0.0), axis=-1) if cons.shape[-1] else np.zeros(ok.shape[:-1])
    sgn = np.array([-1.0 if t.goal == "max" else 1.0 for t in terms])
    if job.objective.mode == "weighted":
        wt = np.array([t.weight / t.scale for t in terms])
        loss = np.sum(sgn * wt * agg, axis=-1)
        keys = np.stack([violation, loss], axis=-1)
        score = loss
    else:
        tol = np.array([t.tolerance for t in terms])
        signed = sgn * agg
        q = np.where(tol > 0, np.floor(signed / np.where(tol > 0, tol, 1.0)) * tol, signed)
        keys = np.concatenate([violation[..., None], q], axis=-1)
        score = agg[..., 0]
    valid = np.all(np.isfinite(keys), axis=-1)
    keys = np.where(valid[..., None], keys, np.inf)
    return Fitness(keys, valid, violation, agg, cons, score, ok, per)


def _invalid_last(keys) -> np.ndarray:
    """A row with any non-finite entry becomes all +inf (ranked after every valid row)."""
    keys = np.asarray(keys, np.float64)
    return np.where(np.all(np.isfinite(keys), axis=-1, keepdims=True), keys, np.inf)


def ranks(keys: np.ndarray) -> np.ndarray:
    """(P,) rank of every candidate (0 = best) by lexicographic order of its key row; invalid (+inf)
    rows last; exact ties broken by index (stable)."""
    keys = _invalid_last(keys)
    order = np.lexsort(keys.T[::-1])
    r = np.empty(len(order), np.int64)
    r[order] = np.arange(len(order))
    return r


def tied_ranks(keys: np.ndarray) -> np.ndarray:
    """Ranks where equal key rows share their average rank (for rank-based fitness shaping)."""
    keys = _invalid_last(keys)
    r = ranks(keys).astype(np.float64)
    order = np.argsort(r)
    out = r.copy()
    i = 0
    while i < len(order):
        j = i
        while j + 1 < len(order) and np.array_equal(keys[order[j + 1]], keys[order[i]]):
            j += 1
        out[order[i:j + 1]] = 0.5 * (i + j)
        i = j + 1
    return out


def better(a, b) -> bool:
    """True if key vector ``a`` is strictly better (lexicographically smaller) than ``b``."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    if not np.all(np.isfinite(a)):
        return False
    if not np.all(np.isfinite(b)):
        return True
    for x, y in zip(a, b):
        if x != y:
            return bool(x < y)
    return False


def rollout_order(job: Job, fit: Fitness, p: int) -> np.ndarray:
    """Rollout indices of candidate ``p`` from best to worst (same ordering rule, per rollout)."""
    terms = job.objective.terms
    sgn = np.array([-1.0 if t.goal == "max" else 1.0 for t in terms])
    v = sgn * fit.per_rollout[p]  # (R, T)
    if job.objective.mode == "weighted":
        v = np.sum(v * np.array([t.weight / t.scale for t in terms]), axis=-1, keepdims=True)
    v = np.where(np.isfinite(v), v, np.inf)
    return np.lexsort(v.T[::-1])
