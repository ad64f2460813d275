"""The evolution strategies (evosax behind :class:`tuning.optimizers.EvosaxES`) minimise known functions
in the box, see only ranks, mask failed candidates, checkpoint exactly; the job names the kinds."""

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tuning import job as J
from tuning import objective as OBJ
from tuning import optimizers as OPT
from tuning import runner as RUN
from tuning.runner import generation_key

ROOT = Path(__file__).resolve().parents[1]


def _ranks(opt, fx):
    keys = np.asarray(fx, np.float64)[:, None]
    return OBJ.tied_ranks(keys) if opt.kind == "openai_es" else OBJ.ranks(keys)


def _minimise(opt, f, x0, gens, seed=0, transform=None):
    s = opt.init(x0)
    best = np.inf
    for g in range(gens):
        X, aux = opt.ask(s, generation_key(seed, g))
        assert np.all((X >= 0) & (X <= 1))
        fx = f(X)
        best = min(best, float(np.min(fx)))
        s = opt.tell(s, aux, _ranks(opt, transform(fx) if transform else fx))
    return s, best


def _ellipsoid(d, cond, rotate=False):
    """f(x) = sum_i cond^((i-1)/(d-1)) (R (x - t))_i^2, t drawn in [0.2, 0.8]^d, R a fixed rotation."""
    t = 0.2 + 0.6 * np.random.default_rng(1).random(d)
    scales = cond ** (np.arange(d) / (d - 1))
    R = np.linalg.qr(np.random.default_rng(0).normal(size=(d, d)))[0] if rotate else np.eye(d)
    return (lambda X: np.sum(scales * ((X - t) @ R.T) ** 2, axis=1)), t  # noqa: E731


def _same_state(a, b):
    la, lb = OPT.state_to_arrays(a), OPT.state_to_arrays(b)
    return len(la) == len(lb) and all(x.dtype == y.dtype and np.array_equal(x, y, equal_nan=True)
                                      for x, y in zip(la, lb))


# ------------------------------------------------------------------------------------------ convergence
# Generation budgets N: about 1.5x the most generations any of seeds 0-3 needed to reach the tolerance
# on the final centre (measured with evosax 0.3.2, x64 off: cmaes 334-359, sep_cmaes 681-724, snes
# 397-425, openai_es 77-82); the test runs seed 0.
@pytest.mark.parametrize("kind, d, cond, rotate, pop, sigma0, lr, gens, tol", [
    ("cmaes", 10, 1e4, True, 10, 0.3, 0.05, 540, 1e-8),  # non-separable: needs the full covariance
    ("sep_cmaes", 20, 1e4, False, 12, 0.3, 0.05, 1000, 1e-8),
    ("snes", 20, 1e4, False, 12, 0.3, 0.05, 600, 1e-8),
    ("openai_es", 5, 10.0, False, 20, 0.05, 0.01, 150, 1e-4),  # constant sigma, adam: a coarser tolerance
])
def test_each_strategy_minimises_a_shifted_ellipsoid(kind, d, cond, rotate, pop, sigma0, lr, gens, tol):
    f, t = _ellipsoid(d, cond, rotate)
    opt = OPT.EvosaxES(kind, d, pop, sigma0=sigma0, learning_rate=lr)
    x0 = np.full(d, 0.5)
    s, best = _minimise(opt, f, x0, gens)
    fc = f(opt.center(s)[None])[0]
    assert fc < tol, (kind, fc, f(x0[None])[0])


def test_cmaes_converges_on_an_ill_conditioned_quadratic():
    t = np.array([0.3, 0.7, 0.55, 0.2])
    scales = np.array([1.0, 10.0, 100.0, 1000.0])
    f = lambda X: np.sum(scales * (X - t) ** 2, axis=1)  # noqa: E731
    opt = OPT.EvosaxES("cmaes", 4, 10, sigma0=0.3)
    s, best = _minimise(opt, f, np.full(4, 0.5), 150)
    assert best < 1e-10
    assert np.allclose(s.mean, t, atol=1e-5)
    # the covariance learned the conditioning: the principal axis lengths follow 1/sqrt(scale)
    ratio = opt.summary(s)["axis_ratio"]
    assert 10.0 < ratio < 100.0, ratio


def test_cmaes_solves_rosenbrock_in_the_box():
    def f(X):  # z in [-2, 2]^2, minimum f = 0 at z = (1, 1), i.e. x = (0.75, 0.75)
        z = 4.0 * X - 2.0
        return 100.0 * (z[:, 1] - z[:, 0] ** 2) ** 2 + (1 - z[:, 0]) ** 2

    opt = OPT.EvosaxES("cmaes", 2, 10, sigma0=0.2)
    s, best = _minimise(opt, f, np.array([0.25, 0.6]), 250, seed=3)
    assert best < 1e-8
    assert np.allclose(s.mean, [0.75, 0.75], atol=1e-3)


@pytest.mark.parametrize("kind", OPT.ES_KINDS)
def test_optimum_on_the_boundary_stays_feasible(kind):
    f = lambda X: np.sum((X - np.array([1.2, -0.1])) ** 2, axis=1)  # noqa: E731  (optimum outside)
    opt = OPT.EvosaxES(kind, 2, 8, sigma0=0.3, learning_rate=0.05, boundary="clip")
    s, best = _minimise(opt, f, np.array([0.5, 0.5]), 80)
    assert np.isclose(best, 0.2 ** 2 + 0.1 ** 2, atol=1e-6)  # the nearest box point (1, 0)
    assert np.all((s.mean >= 0) & (s.mean <= 1))  # CMA: a convex combination of told points; else clipped
    assert np.allclose(opt.center(s), [1.0, 0.0], atol=1e-3)


def test_active_cmaes_fails_on_a_corner_optimum():
    """Why ``cmaes`` runs evosax's CMA-ES without negative weights: with them (evosax's default) and the
    repaired points told, the corner optimum above is not reached and the step size grows."""
    import jax.numpy as jnp
    from evosax.algorithms import CMA_ES

    f = lambda X: np.sum((X - np.array([1.2, -0.1])) ** 2, axis=1)  # noqa: E731
    runs = {}
    for active in (False, True):
        opt = OPT.EvosaxES("cmaes", 2, 8, sigma0=0.3, boundary="clip")
        if active:
            opt.es = CMA_ES(8, jnp.zeros(2), fitness_shaping_fn=OPT.masked_weights)
            assert opt.es.use_negative_weights and float(opt.es.default_params.weights.min()) < 0
            opt.params = opt.es.default_params.replace(std_init=jnp.asarray(0.3, jnp.float32),
                                                       std_min=OPT.STD_BOUNDS[0], std_max=OPT.STD_BOUNDS[1])
        s, _ = _minimise(opt, f, np.array([0.5, 0.5]), 200)
        runs[active] = (np.abs(opt.center(s) - [1.0, 0.0]).max(), opt.summary(s)["sigma"])
    assert runs[False][0] < 1e-6 and runs[False][1] < 1e-6, runs
    assert runs[True][0] > 1e-2 and runs[True][1] > 0.3, runs  # measured: 0.09 from the corner, sigma = 1


def test_only_ranks_matter_monotone_fitness_transforms_give_the_same_state():
    f = lambda X: np.sum((X - 0.4) ** 2, axis=1)  # noqa: E731
    for kind in OPT.ES_KINDS:
        s1, _ = _minimise(OPT.EvosaxES(kind, 3, 8), f, np.full(3, 0.6), 12)
        s2, _ = _minimise(OPT.EvosaxES(kind, 3, 8), f, np.full(3, 0.6), 12, transform=lambda v: np.exp(50 * v) - 7)
        s3, _ = _minimise(OPT.EvosaxES(kind, 3, 8), f, np.full(3, 0.6), 12, transform=lambda v: -v)
        assert _same_state(s1, s2), kind
        assert not _same_state(s1, s3), kind  # a reversed order does change it


def test_openai_es_improves_a_quadratic_and_uses_antithetic_pairs():
    t = np.array([0.2, 0.8, 0.6])
    f = lambda X: np.sum((X - t) ** 2, axis=1)  # noqa: E731
    opt = OPT.EvosaxES("openai_es", 3, 20, sigma0=0.05, learning_rate=0.02)
    x0 = np.array([0.7, 0.3, 0.2])
    X, _ = opt.ask(opt.init(x0), generation_key(0, 0))
    assert np.allclose(X[:10] - x0, -(X[10:] - x0), atol=1e-6)  # x0 +- sigma z (inside the box here)
    s, _ = _minimise(opt, f, x0, 120)
    f0, f1 = f(x0[None])[0], f(s.mean[None])[0]
    assert f1 < 0.01 * f0, (f0, f1)


def test_openai_es_gradient_estimate_points_downhill():
    # linear loss c.x: with ranks from c.x the ES step must move the mean along -c
    c = np.array([1.0, -2.0, 0.5])
    opt = OPT.EvosaxES("openai_es", 3, 200, sigma0=0.01, learning_rate=0.01)
    s0 = opt.init(np.full(3, 0.5))
    X, aux = opt.ask(s0, generation_key(5, 0))
    s1 = opt.tell(s0, aux, OBJ.tied_ranks((X @ c)[:, None]))
    step = np.asarray(s1.mean, np.float64) - np.asarray(s0.mean, np.float64)
    assert np.dot(step, c) < 0 and np.allclose(np.sign(step), -np.sign(c))


def test_samples_are_repaired_into_the_box_and_told_as_evaluated():
    opt = OPT.EvosaxES("cmaes", 3, 64, sigma0=1.0, boundary="reflect")
    s = opt.init(np.full(3, 0.9))
    X, (x_told, _) = opt.ask(s, generation_key(0, 0))
    assert X.dtype == np.float64 and np.all((X >= 0) & (X <= 1))
    assert np.array_equal(X, x_told.astype(np.float64))  # the told points are the evaluated ones
    assert X.max() - X.min() > 0.8  # sigma = 1: unrepaired samples would have left the box


# ------------------------------------------------------------------------------------------ failed candidates
def _one_generation(kind, P=10, d=4):
    opt = OPT.EvosaxES(kind, d, P, sigma0=0.2, learning_rate=0.05)
    s = opt.init(np.full(d, 0.5))
    X, aux = opt.ask(s, generation_key(7, 0))
    return opt, s, X, aux


def _moved(aux, rows, where):
    x, asked = aux
    x = x.copy()
    x[rows] = where
    return x, asked


@pytest.mark.parametrize("kind", OPT.ES_KINDS)
def test_failed_candidates_are_masked_out_of_the_update(kind):
    opt, s, X, aux = _one_generation(kind)
    fx = np.sum((X - 0.3) ** 2, axis=1)
    r = OBJ.tied_ranks(fx[:, None]) if kind == "openai_es" else OBJ.ranks(fx[:, None]).astype(np.float64)
    failed = [1, 4, 7]
    r_nan = r.copy()
    r_nan[failed] = np.nan
    r_inf = r.copy()
    r_inf[failed] = np.inf
    s_nan = opt.tell(s, aux, r_nan)
    assert all(np.all(np.isfinite(a)) for a in OPT.state_to_arrays(s_nan))
    assert _same_state(s_nan, opt.tell(s, aux, r_inf))  # NaN and inf both mark a failure
    # a failed candidate takes no part: moving its points (anywhere in the box) changes nothing ...
    for where in (0.0, 1.0):
        assert _same_state(s_nan, opt.tell(s, _moved(aux, failed, where), r_nan)), (kind, where)
    # ... and the valid ones are shaped by their order among the valid only (the search distribution;
    # evosax's best_fitness field keeps the smallest rank value told, which means nothing here)
    valid = [i for i in range(len(r)) if i not in failed]
    r_shift = r_nan.copy()
    r_shift[valid] = 100.0 + 3.0 * OBJ.ranks(r[valid][:, None])
    dist = lambda st: st.replace(best_fitness=np.float32(0))  # noqa: E731
    assert _same_state(dist(s_nan), dist(opt.tell(s, aux, r_shift)))
    # while the best valid candidate's point does count
    best = valid[int(np.argmin(r[valid]))]
    assert not _same_state(s_nan, opt.tell(s, _moved(aux, [best], 1.0), r_nan))


def test_evosax_default_shaping_would_let_failed_points_into_cmaes():
    """Why the adapter shapes fitness itself: evosax's default ranks NaN last, which gives a failed
    point a negative (active CMA) weight, so its position moves the covariance."""
    import jax.numpy as jnp
    from evosax.algorithms import CMA_ES

    es = CMA_ES(10, jnp.zeros(4))  # evosax's default weights_fitness_shaping_fn
    p = es.default_params
    st = es.init(np.zeros(2, np.uint32), np.full(4, 0.5, np.float32), p)
    pop, st = es.ask(np.asarray(generation_key(7, 0)), st, p)
    fit = np.arange(10, dtype=np.float32)
    fit[[1, 4, 7]] = np.nan
    moved = np.asarray(pop).copy()
    moved[[1, 4, 7]] = 1.0
    a, _ = es.tell(np.zeros(2, np.uint32), pop, fit, st, p)
    b, _ = es.tell(np.zeros(2, np.uint32), moved, fit, st, p)
    assert not np.array_equal(np.asarray(a.C), np.asarray(b.C))


@pytest.mark.parametrize("kind", OPT.ES_KINDS)
def test_a_generation_without_a_valid_candidate_leaves_the_state_unchanged(kind):
    opt, s, X, aux = _one_generation(kind)
    assert opt.tell(s, aux, np.full(len(X), np.nan)) is s
    with pytest.raises(ValueError, match="tell needs 10 ranks"):
        opt.tell(s, aux, np.arange(9.0))


# ------------------------------------------------------------------------------------------ checkpoints
@pytest.mark.parametrize("kind", OPT.ES_KINDS)
def test_checkpoint_round_trip_gives_the_identical_next_generation(kind, tmp_path):
    f = lambda X: np.sum((X - 0.3) ** 2, axis=1)  # noqa: E731
    opt = OPT.EvosaxES(kind, 3, 6, sigma0=0.2)
    s, _ = _minimise(opt, f, np.full(3, 0.5), 3)
    path = tmp_path / "checkpoint.npz"
    RUN.save_checkpoint(path, {"format": RUN.CHECKPOINT_FORMAT}, np.zeros(3), np.zeros(1), s)
    fresh = OPT.EvosaxES(kind, 3, 6, sigma0=0.2)  # as a resumed process builds it
    _, _, _, back = RUN.load_checkpoint(path, fresh.init(np.zeros(3)))
    assert _same_state(s, back)
    key = generation_key(0, 3)
    (X1, aux1), (X2, aux2) = opt.ask(s, key), fresh.ask(back, key)
    assert np.array_equal(X1, X2)
    r = _ranks(opt, f(X1))
    assert _same_state(opt.tell(s, aux1, r), fresh.tell(back, aux2, r))


def test_state_arrays_round_trip_exactly_and_refuse_a_foreign_state(tmp_path):
    for opt in [OPT.EvosaxES(k, 3, 6) for k in OPT.ES_KINDS] + [OPT.GradientDescent(3)]:
        s = opt.init(np.full(3, 0.5))
        if not isinstance(opt, OPT.GradientDescent):
            X, aux = opt.ask(s, generation_key(0, 0))
            s = opt.tell(s, aux, np.arange(6.0))
        back = OPT.state_from_arrays(opt.init(np.zeros(3)), OPT.state_to_arrays(s))
        assert _same_state(s, back)
    cma = OPT.EvosaxES("cmaes", 3, 6).init(np.zeros(3))
    with pytest.raises(ValueError, match="optimizer arrays"):
        OPT.state_from_arrays(cma, [np.zeros(3)])
    with pytest.raises(ValueError, match="float64 .* this optimizer's float32"):  # e.g. a format-1 (float64) state
        OPT.state_from_arrays(cma, [np.asarray(a, np.float64) for a in OPT.state_to_arrays(cma)])
    path = tmp_path / "old.npz"
    RUN.save_checkpoint(path, {"format": 1}, np.zeros(3), np.zeros(1), cma)
    with pytest.raises(RUN.ResumeError, match="checkpoint format 1, this runner resumes format 2"):
        RUN.load_checkpoint(path, cma)


_CHILD = """
import json, sys, numpy as np
from tuning import optimizers as OPT, objective as OBJ
from tuning.runner import generation_key
out = {}
for kind in OPT.ES_KINDS:
    opt = OPT.EvosaxES(kind, 3, 6, sigma0=0.2)
    s = opt.init(np.full(3, 0.5))
    for g in range(4):
        X, aux = opt.ask(s, generation_key(0, g))
        k = np.sum((X - 0.3) ** 2, axis=1)[:, None]
        s = opt.tell(s, aux, OBJ.tied_ranks(k) if kind == "openai_es" else OBJ.ranks(k))
    out[kind] = [a.tobytes().hex() for a in OPT.state_to_arrays(s)]
json.dump(out, sys.stdout)
"""


def test_another_process_computes_the_same_states_bit_for_bit():
    env = dict(os.environ, PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu")
    p = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    child = json.loads(p.stdout)
    f = lambda X: np.sum((X - 0.3) ** 2, axis=1)  # noqa: E731
    for kind in OPT.ES_KINDS:
        s, _ = _minimise(OPT.EvosaxES(kind, 3, 6, sigma0=0.2), f, np.full(3, 0.5), 4)
        assert child[kind] == [a.tobytes().hex() for a in OPT.state_to_arrays(s)], kind


@pytest.mark.parametrize("kind", ["sep_cmaes", "snes", "openai_es"])
def test_runner_resume_equals_the_uninterrupted_run_for_every_kind(kind, tmp_path):
    from tuning import evaluators as EV
    from tuning.space import SearchSpace

    job = J.replace(J.load(ROOT / "tuning" / "jobs" / "quickstart.toml"), optimizer={"kind": kind, "generations": 4})
    ev = EV.analytic_evaluator(SearchSpace.from_job(job))
    full = RUN.run(job, tmp_path / "full", evaluator=ev, progress="none", heldout=False)
    RUN.run(job, tmp_path / "part", evaluator=ev, stop_after=2, progress="none", heldout=False)
    res = RUN.run(job, tmp_path / "part", evaluator=ev, resume=True, progress="none", heldout=False)
    assert _same_state(res.state, full.state)
    assert np.array_equal(res.best_unit, full.best_unit) and res.best_generation == full.best_generation


# ------------------------------------------------------------------------------------------ kinds
BASE = """
name = "t"
controller = "robotis"
preset = "robotis"
[[search]]
path = "balance.foot_roll_gyro_p_gain"
lower = 0.0
upper = 1.0
[[scenarios]]
name = "stand"
[objective]
[[objective.terms]]
metric = "success_rate"
[optimizer]
kind = "{kind}"
"""


def test_job_and_make_accept_every_kind_and_refuse_an_unknown_one_in_one_line():
    assert J.OPTIMIZERS == OPT.KINDS
    for kind in OPT.KINDS:
        job = J.loads(BASE.format(kind=kind))
        opt = OPT.make(job, 1)
        assert isinstance(opt, OPT.GradientDescent) if kind == "gradient" else opt.kind == kind
    with pytest.raises(J.JobError) as e:
        J.loads(BASE.format(kind="nelder_mead"))
    problems = str(e.value).splitlines()[1:]
    assert len(problems) == 1 and "optimizer.kind = 'nelder_mead'" in problems[0]
    assert all(f"'{k}'" in problems[0] for k in OPT.KINDS)
    job = dataclasses.replace(J.loads(BASE.format(kind="cmaes")),
                              optimizer=dataclasses.replace(J.Optimizer(), kind="nelder_mead"))
    with pytest.raises(ValueError) as e:
        OPT.make(job, 1)
    msg = str(e.value)
    assert "\n" not in msg and "'nelder_mead'" in msg and all(f"'{k}'" in msg for k in OPT.KINDS)


def test_gradient_descent_refuses_non_finite_gradient():
    opt = OPT.GradientDescent(2)
    with pytest.raises(FloatingPointError, match="non-finite gradient"):
        opt.step(opt.init(np.full(2, 0.5)), np.array([np.nan, 1.0]))
