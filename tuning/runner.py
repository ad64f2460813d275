"""The tuning runner: ``jaxwalk tune JOB.toml --out DIR [--resume]``.

One generation ``g`` = ask the optimizer for P candidates in [0, 1]^d, map them to Params (never
outside the declared bounds: checked before every evaluation), evaluate them on the job's
scenario mix, order them (:mod:`tuning.objective`: failures and NaN last), tell the optimizer the
ranks, append one JSON line to ``DIR/log.jsonl`` and write ``DIR/checkpoint.npz`` atomically
(temp file + ``os.replace``). Every generation's key is ``fold_in(fold_in(key(seed), 0), g)`` and
the optimizer state round-trips exactly, so ``--resume`` after a kill continues from the last
completed generation and ends bit for bit where an uninterrupted run ends.

After the last generation: the best candidate (best key over every evaluated candidate), the
optimizer's final centre and the baseline presets are evaluated on the same fresh held-out
rollouts (``heldout.seed``, another key stream), ``DIR/report.json`` is written and a table
printed, the best parameters are exported to ``DIR/export/`` and the best, median and worst
held-out rollouts of the tuned gains are handed to the replay hook (``DIR/replay/``).

Files in DIR: ``job.json`` (the validated job), ``log.jsonl``, ``checkpoint.npz``, ``report.json``,
``export/``, ``replay/``.
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional

import numpy as np

from jaxwalk import params as JP
from tuning import objective as OBJ
from tuning import optimizers as OPT
from tuning import scenarios as SC
from tuning.job import Job
from tuning.space import SearchSpace

CHECKPOINT_FORMAT = 1
TRAIN_STREAM, FD_STREAM, HELDOUT_STREAM = 0, 1, 2


class GradientError(FloatingPointError):
    """The differentiable loss or its gradient is not finite: the gradient mode refuses to step."""


class GradientCheckError(AssertionError):
    """``jax.grad`` disagrees with central finite differences."""


class ResumeError(RuntimeError):
    """The output directory cannot be (re)used as asked."""


class RunResult(NamedTuple):
    job: Job
    out_dir: Path
    generations_done: int
    best_unit: np.ndarray  # (d,) unit coordinates of the best candidate
    best_values: dict  # searched path -> value
    best_key: np.ndarray  # its objective key vector
    best_generation: int
    history: list  # the log records
    state: Any  # final optimizer state
    report: Optional[dict]  # None when stopped early (stop_after)


# ------------------------------------------------------------------------------------------ keys
def generation_key(seed: int, generation: int, stream: int = TRAIN_STREAM):
    """Key of one generation: ``fold_in(fold_in(PRNGKey(seed), stream), generation)``."""
    import jax

    return jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(int(seed)), stream), int(generation))


# ------------------------------------------------------------------------------------------ files
def _atomic_write_bytes(path: Path, write: Callable):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path: Path, text: str):
    _atomic_write_bytes(path, lambda f: f.write(text.encode()))


def save_checkpoint(path: Path, meta: dict, best_unit, best_key, state) -> None:
    """``checkpoint.npz``: JSON meta, the best candidate and the optimizer state leaves (exact)."""
    arrays = {"meta": np.array(json.dumps(meta)), "best_unit": np.asarray(best_unit, np.float64),
              "best_key": np.asarray(best_key, np.float64)}
    for i, a in enumerate(OPT.state_to_arrays(state)):
        arrays[f"opt_{i:03d}"] = a
    _atomic_write_bytes(path, lambda f: np.savez(f, **arrays))


def load_checkpoint(path: Path, template) -> tuple:
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        opt = [z[k] for k in sorted(k for k in z.files if k.startswith("opt_"))]
        best_unit, best_key = z["best_unit"].copy(), z["best_key"].copy()
    return meta, best_unit, best_key, OPT.state_from_arrays(template, opt)


def _read_log(path: Path) -> list:
    if not path.exists():
        return []
    out = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:  # a line cut by a kill: dropped, its generation is redone
                break
    return out


def _append_log(path: Path, record: dict):
    with open(path, "a") as f:
        f.write(json.dumps(record) + "\n")
        f.flush()
        os.fsync(f.fileno())


# ------------------------------------------------------------------------------------------ progress
class _Progress:
    """rich progress bar when available and wanted, else one plain line per generation."""

    def __init__(self, mode: str, total: int, start: int, name: str):
        self.bar = None
        self.mode = mode
        if mode == "auto":
            mode = "rich" if sys.stdout.isatty() else "plain"
        if mode == "rich":
            try:
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

                self.bar = Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                                    TextColumn("{task.fields[info]}"), TimeElapsedColumn())
                self.bar.start()
                self.task = self.bar.add_task(name, total=total, completed=start, info="")
            except ImportError:
                mode = "plain"
        self.mode, self.total = mode, total

    def update(self, rec: dict):
        info = (f"best {rec['score_best']:.4g}  mean {rec['score_mean']:.4g}  best so far {rec['best_so_far']['score']:.4g}"
                f"  valid {rec['n_valid']}/{rec['n_candidates']}")
        if self.bar is not None:
            self.bar.update(self.task, completed=rec["generation"] + 1, info=info)
        elif self.mode == "plain":
            print(f"generation {rec['generation'] + 1}/{self.total}  {info}  ({rec['wall_s']:.1f} s)", flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.stop()


# ------------------------------------------------------------------------------------------ gradient
def gradient_check(loss_fn: Callable, theta, grad, eps: float, rtol: float, atol: float, key=None,
                   max_directions: int = 8) -> dict:
    """Compare ``grad . v`` with ``(L(theta + eps v) - L(theta - eps v)) / (2 eps)``.

    Directions: the coordinate axes when d <= ``max_directions``, else that many random unit vectors.
    ``theta`` must keep ``theta +- eps v`` inside [0, 1]^d. The tolerance adds the round-off of
    the difference quotient, ``10 max|L| eps_mach / eps``. Raises :class:`GradientCheckError`.
    """
    import jax.numpy as jnp

    theta = jnp.asarray(theta)
    d = theta.shape[0]
    g = np.asarray(grad, np.float64)
    if d <= max_directions:
        V = np.eye(d)
    else:
        V = OPT._normal(key, (max_directions, d))
        V /= np.linalg.norm(V, axis=1, keepdims=True)
    emach = float(jnp.finfo(theta.dtype).eps)
    rows = []
    for v in V:
        vv = jnp.asarray(v, theta.dtype)
        lp, lm = float(loss_fn(theta + eps * vv)), float(loss_fn(theta - eps * vv))
        fd = (lp - lm) / (2 * eps)
        an = float(g @ v)
        tol = rtol * max(abs(fd), abs(an)) + atol + 10 * max(abs(lp), abs(lm)) * emach / eps
        rows.append({"fd": fd, "grad": an, "tol": tol, "ok": bool(abs(fd - an) <= tol)})
    if not all(r["ok"] for r in rows):
        bad = [f"direction {i}: jax.grad {r['grad']:.6g} vs finite difference {r['fd']:.6g} (tol {r['tol']:.3g})"
               for i, r in enumerate(rows) if not r["ok"]]
        raise GradientCheckError("gradient check failed: " + "; ".join(bad))
    return {"max_abs_error": max(abs(r["fd"] - r["grad"]) for r in rows), "directions": len(rows)}


# ------------------------------------------------------------------------------------------ export / replay hooks
def export_best(job: Job, params: JP.Params, space: SearchSpace, out_dir: Path, held_out_score=None) -> dict:
    """Write the tuned parameter set into ``out_dir`` with :func:`jaxwalk.export.export`.

    Always the ``jaxwalk`` format (every leaf, units, provenance); for the ``robotis`` controller
    also the ROBOTIS YAML files, unless the exporter refuses them (its reason goes in the report).
    Fallback when ``jaxwalk.export`` is missing: ``params.yaml`` with every leaf by path.
    """
    out_dir = Path(out_dir)
    try:
        ex = importlib.import_module("jaxwalk.export")
    except ModuleNotFoundError as e:
        if e.name != "jaxwalk.export":
            raise
        ex = None
    if ex is not None and callable(getattr(ex, "export", None)):
        prov = {"job": job.name, "held_out_score": held_out_score,
                "notes": f"tuning job {job.name} ({job.optimizer.kind}), preset {job.preset}, "
                         f"searched {', '.join(space.names)}"}
        info = {"method": "jaxwalk.export.export", "files": [], "refused": {}}
        fmts = ("jaxwalk", "robotis") if job.controller == "robotis" else ("jaxwalk",)
        for fmt in fmts:
            try:
                info["files"] += [str(p) for p in ex.export(params, out_dir, fmt=fmt, kind=job.controller,
                                                            provenance=prov)]
            except ValueError as err:  # ExportError: the format cannot carry these parameters
                if fmt == "jaxwalk":
                    raise
                info["refused"][fmt] = str(err)
        return info
    import yaml

    out_dir.mkdir(parents=True, exist_ok=True)
    leaves = {}
    for path, v in JP.leaf_paths(params):
        a = np.asarray(v, np.float64)
        leaves[".".join(path)] = a.tolist() if a.ndim else float(a)
    doc = {"job": job.name, "controller": job.controller, "preset": job.preset, "robot": job.robot,
           "searched": list(space.names), "leaves": leaves}
    atomic_write_text(out_dir / "params.yaml", "# TODO(export): jaxwalk.export unavailable, plain fallback\n"
                      + yaml.safe_dump(doc, sort_keys=False))
    return {"method": "plain YAML fallback (jaxwalk.export unavailable)", "files": [str(out_dir / "params.yaml")]}


def _replay_request(picks: dict, key, scenarios: list, controller: str, robot: str) -> dict:
    """What a replay needs: the picked held-out rollouts, the worlds' key, the mix (described)."""
    return {"rollouts": {k: v["rollout"] for k, v in picks.items()}, "picks": picks,
            "key": np.asarray(key).tolist(), "scenarios": scenarios, "controller": controller, "robot": robot}


def _optional(module: str, name: str):
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        return None
    fn = getattr(mod, name, None)
    return fn if callable(fn) else None


def replay_rollouts(job: Job, params: JP.Params, scenarios: SC.ScenarioSet, key, picks: dict, out_dir: Path) -> dict:
    """REPLAY HOOK: rerun recordings of the chosen held-out rollouts of the tuned gains.

    Calls ``record_rollouts(params, scenarios, key, rollouts, out_dir, *, controller, robot)`` from
    :mod:`jaxwalk.sim` (or :mod:`jaxwalk.replay`) when it exists: ``rollouts`` = {"best": r,
    "median": r, "worst": r}, indices into the held-out batch that ``evaluate(..., scenarios, key)``
    simulated; it should rerun them with the log on and write ``.rrd`` files with
    :func:`jaxwalk.replay.write_rrd`. Until then writes ``replay_request.json`` with everything
    needed to regenerate them (TODO(replay): wire once jaxwalk.sim.record_rollouts exists).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    request = _replay_request(picks, key, SC.describe(scenarios), job.controller, job.robot)
    if importlib.util.find_spec("rerun") is None:
        # a GPU box without rerun-sdk (its wheel is ~170 MB): skip the logged re-run here (a second
        # compilation) and leave the request; `jaxwalk replay DIR` renders it where rerun is installed
        atomic_write_text(out_dir / "replay_request.json", json.dumps(request, indent=2))
        return {"method": "deferred: rerun-sdk is not installed here; `jaxwalk replay "
                          f"{out_dir.parent}` re-simulates the picks and writes replay/replay.rrd"}
    for module in ("jaxwalk.sim", "jaxwalk.replay"):
        fn = _optional(module, "record_rollouts")
        if fn is not None:
            res = fn(params, scenarios, key, request["rollouts"], out_dir, controller=job.controller, robot=job.robot)
            return {"method": f"{module}.record_rollouts", "result": str(res)}
    atomic_write_text(out_dir / "replay_request.json", json.dumps(request, indent=2))
    return {"method": "HOOK: no record_rollouts in jaxwalk.sim / jaxwalk.replay yet; wrote replay_request.json"}


# ------------------------------------------------------------------------------------------ helpers
def _stack_params(items) -> JP.Params:
    import jax

    return jax.tree_util.tree_map(lambda *a: np.concatenate(a, axis=0), *items)


def _preset_batch(preset: str, dtype) -> JP.Params:
    import jax

    return jax.tree_util.tree_map(lambda a: np.asarray(a, dtype)[None], JP.as_arrays(JP.default_params(preset)))


def _term_dict(job: Job, row) -> dict:
    return {t.metric: float(v) for t, v in zip(job.objective.terms, row)}


def _generation_record(job, g, fit, gen_best, best, space, opt, state, wall) -> dict:
    v = fit.valid
    mean = lambda a: float(np.mean(a[v])) if np.any(v) else float("nan")  # noqa: E731
    return {
        "generation": g, "wall_s": wall, "n_candidates": int(len(v)), "n_valid": int(np.sum(v)),
        "rollouts_ok": float(np.mean(fit.ok)),
        "score_best": float(fit.score[gen_best]) if v[gen_best] else float("nan"), "score_mean": mean(fit.score),
        "terms_best": _term_dict(job, fit.terms[gen_best]),
        "terms_mean": {t.metric: mean(fit.terms[:, i]) for i, t in enumerate(job.objective.terms)},
        "violation_best": float(fit.violation[gen_best]),
        "best_so_far": {"generation": best["generation"], "score": best["score"], "terms": best["terms"],
                        "values": space.as_dict(space.to_values(best["unit"]))},
        "optimizer": opt.summary(state),
    }


# ------------------------------------------------------------------------------------------ run
def _heldout_calls(job: Job) -> int:
    """Device calls of the held-out comparison (the sim evaluator runs it in chunks of
    :attr:`Job.generation_batch`)."""
    n = (2 + len(job.heldout.baselines)) * job.scenarios.with_rollouts(job.heldout.rollouts).n_rollouts
    return -(-n // job.generation_batch)


def run(job: Job, out_dir, *, evaluator: Optional[Callable] = None, resume: bool = False,
        stop_after: Optional[int] = None, progress: str = "auto", heldout: bool = True,
        max_wall: Optional[float] = None, clock: Callable[[], float] = time.perf_counter) -> RunResult:
    """Run (or resume) a tuning job; see the module docstring.

    ``evaluator``: the evaluation function (contract in :mod:`tuning.evaluators`); default
    :func:`tuning.evaluators.sim_evaluator` (job). ``stop_after``: stop once that many generations
    are complete, without the held-out evaluation (what a kill leaves behind; resume later).
    ``progress``: ``"auto"`` (rich bar on a terminal, else plain lines), ``"rich"``, ``"plain"``, ``"none"``.
    ``max_wall``: wall-clock budget [s] of this call, generations and held-out comparison together.
    Before each generation the runner predicts the time of one more generation plus the held-out
    comparison (from the last generation's wall time, without the first one's compilation); when
    that would not fit it stops, evaluates the best so far on the held-out rollouts as usual and
    says so in ``report.json["budget"]`` (a later ``--resume`` continues the generations).
    """
    import jax

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ckpt, log_path = out / "checkpoint.npz", out / "log.jsonl"
    space = SearchSpace.from_job(job)
    opt = OPT.make(job, space.d)
    scen = job.scenarios
    weights = scen.rollout_weights()
    if evaluator is None:
        from tuning.evaluators import sim_evaluator

        evaluator = sim_evaluator(job)
    state = opt.init(space.initial_unit())
    start, history = 0, []
    best = {"unit": space.initial_unit(), "key": np.full(1, np.inf), "generation": -1, "score": float("nan"),
            "terms": {}}
    fp = job.fingerprint()
    if ckpt.exists() and not resume:
        raise ResumeError(f"{out} already holds a tuning run (checkpoint.npz): pass --resume to continue it "
                          f"or choose another --out")
    if resume and ckpt.exists():
        meta, bu, bk, state = load_checkpoint(ckpt, state)
        if meta.get("fingerprint") != fp:
            raise ResumeError(f"{ckpt} belongs to job {meta.get('job')!r} with another configuration "
                              f"(fingerprint {meta.get('fingerprint', '?')[:12]} != {fp[:12]}): cannot resume it "
                              "with this job file")
        start = int(meta["generations_done"])
        best = {"unit": bu, "key": bk, "generation": int(meta["best_generation"]), "score": meta["best_score"],
                "terms": meta["best_terms"]}
        history = [r for r in _read_log(log_path) if r.get("generation", 1 << 60) < start]
        atomic_write_text(log_path, "".join(json.dumps(r) + "\n" for r in history))
        print(f"resuming {job.name!r} from {out} after generation {start}/{job.optimizer.generations}", flush=True)
    else:
        if resume:
            print(f"--resume: no checkpoint in {out}, starting {job.name!r} from generation 0", flush=True)
        atomic_write_text(out / "job.json", json.dumps(job.to_dict(), indent=2))
        atomic_write_text(log_path, "")
    total = job.optimizer.generations
    end = total if stop_after is None else min(total, int(stop_after))
    bar = _Progress(progress, total, start, f"tune {job.name}")
    t_call, gen_walls, budget_stop = clock(), [], None
    try:
        for g in range(start, end):
            if max_wall is not None and gen_walls:
                typ = gen_walls[-1] if len(gen_walls) == 1 else float(np.median(gen_walls[1:]))
                need = typ * (1 + _heldout_calls(job)) + 0.1 * typ
                if clock() - t_call + need > max_wall:
                    budget_stop = {"reason": f"max_wall {max_wall:g} s: one more generation plus the held-out "
                                             f"comparison would take ~{need:.0f} s with {clock() - t_call:.0f} s used",
                                   "generations_planned": total, "generations_done": g}
                    print(f"stopping after generation {g}/{total}: {budget_stop['reason']}", flush=True)
                    break
            t0 = clock()
            key = generation_key(job.seed, g)
            if job.optimizer.kind == "gradient":
                fit, unit, extra = _gradient_generation(job, space, opt, state, evaluator, key, g)
                state = extra.pop("state")
                X = unit[None]
            else:
                k_ask, k_eval = jax.random.split(key)
                X, aux = opt.ask(state, k_ask)
                params = space.params_batch(X)
                space.check_inside(params)
                outcome = evaluator(params, scen, k_eval)
                fit = OBJ.evaluate(job, outcome, weights)
                r = OBJ.tied_ranks(fit.keys) if job.optimizer.kind == "openai_es" else OBJ.ranks(fit.keys)
                state = opt.tell(state, aux, r)
                extra = {}
            gb = int(np.argmin(OBJ.ranks(fit.keys)))
            if fit.valid[gb] and (best["generation"] < 0 or OBJ.better(fit.keys[gb], best["key"])):
                best = {"unit": np.asarray(X[gb], np.float64), "key": fit.keys[gb].copy(), "generation": g,
                        "score": float(fit.score[gb]), "terms": _term_dict(job, fit.terms[gb])}
            gen_walls.append(clock() - t0)
            rec = _generation_record(job, g, fit, gb, best, space, opt, state, gen_walls[-1])
            rec.update(extra)
            _append_log(log_path, rec)
            history.append(rec)
            meta = {"format": CHECKPOINT_FORMAT, "job": job.name, "fingerprint": fp, "generations_done": g + 1,
                    "best_generation": best["generation"], "best_score": best["score"], "best_terms": best["terms"]}
            save_checkpoint(ckpt, meta, best["unit"], best["key"], state)
            bar.update(rec)
    finally:
        bar.close()
    done = max(start, end) if budget_stop is None else budget_stop["generations_done"]
    if best["generation"] < 0:
        print("warning: no valid candidate in any generation (every fitness failed/non-finite); "
              "the best is the start point", flush=True)
    res = RunResult(job, out, done, best["unit"], space.as_dict(space.to_values(best["unit"])), best["key"],
                    best["generation"], history, state, None)
    if (done < total and budget_stop is None) or not heldout or done == 0:
        return res
    report = _finish(job, space, opt, state, evaluator, res, out, budget=budget_stop)
    return res._replace(report=report)


def _gradient_generation(job, space, opt, state, evaluator, key, g):
    """One projected-adam step on the differentiable loss ``evaluator(params, scenarios, key,
    differentiable=True)``; the generation's single candidate is the pre-step theta."""
    import jax
    import jax.numpy as jnp

    o = job.optimizer
    theta = opt.center(state)
    space.check_inside(space.params_batch(theta[None]))
    loss_fn = lambda th: evaluator(space.params_single(th), job.scenarios, key, differentiable=True)  # noqa: E731
    vg = jax.value_and_grad(loss_fn)
    th = jnp.asarray(theta, jnp.float32)
    loss, grad = vg(th)
    loss, grad = float(loss), np.asarray(grad, np.float64)
    if not (np.isfinite(loss) and np.all(np.isfinite(grad))):
        bad = [n for n, gi in zip(space.names, grad) if not np.isfinite(gi)]
        raise GradientError(f"generation {g}: the differentiable loss is {loss!r} and its gradient is not finite "
                            f"for {bad or 'the loss itself'}: refusing to step (the optimizer state is unchanged; "
                            "check the short-horizon objective, or use optimizer.kind = 'cmaes')")
    extra = {"loss": loss, "grad_norm": float(np.linalg.norm(grad))}
    if o.fd_check_every and g % o.fd_check_every == 0:
        tc = np.clip(theta, o.fd_epsilon, 1.0 - o.fd_epsilon)
        gc = grad if np.array_equal(tc, theta) else np.asarray(vg(jnp.asarray(tc, jnp.float32))[1], np.float64)
        extra["fd_check"] = gradient_check(loss_fn, jnp.asarray(tc, jnp.float32), gc, o.fd_epsilon, o.fd_rtol,
                                           o.fd_atol, key=generation_key(job.seed, g, FD_STREAM))
    new_state = opt.step(state, grad)
    # the candidate (pre-step theta) is also scored by the job's objective on the full rollouts, so the
    # best is chosen by the same rule as for the evolution strategies, not by the surrogate loss
    outcome = evaluator(space.params_batch(theta[None]), job.scenarios, jax.random.fold_in(key, 1))
    fit = OBJ.evaluate(job, outcome, job.scenarios.rollout_weights())
    extra["state"] = new_state
    return fit, theta, extra


def _finish(job, space, opt, state, evaluator, res: RunResult, out: Path, budget: Optional[dict] = None) -> dict:
    """Held-out comparison, report.json, printed table, export and replay hook."""
    import jax

    h = job.heldout
    scen_h = job.scenarios.with_rollouts(h.rollouts)
    key_h = generation_key(h.seed, 0, HELDOUT_STREAM)
    dt = space.dtype
    names = ["tuned", "final_centre"] + [f"preset:{b}" for b in h.baselines]
    cand = _stack_params([space.params_batch(np.stack([res.best_unit, opt.center(state)]))]
                         + [_preset_batch(b, dt) for b in h.baselines])
    space.check_inside(jax.tree_util.tree_map(lambda a: a[:2], cand))
    outcome = evaluator(cand, scen_h, key_h)
    fit = OBJ.evaluate(job, outcome, scen_h.rollout_weights())
    on_success = OBJ.success_means(job, outcome, scen_h.rollout_weights())
    rk = OBJ.ranks(fit.keys)
    sidx = scen_h.rollout_scenario()
    rows = []
    for i, n in enumerate(names):
        per_s = {e.name: float(np.mean(fit.ok[i, sidx == s])) for s, e in enumerate(scen_h.entries)}
        vals = space.as_dict(space.values_of(jax.tree_util.tree_map(lambda a: a[i:i + 1], cand))[0])
        rows.append({"name": n, "rank": int(rk[i]), "valid": bool(fit.valid[i]), "score": float(fit.score[i]),
                     "terms": _term_dict(job, fit.terms[i]),
                     "terms_on_success": {k: (v if np.isfinite(v) else None)
                                          for k, v in _term_dict(job, on_success[i]).items()},
                     "constraints": {f"{c.aggregate}({c.metric})<={c.max}": float(v)
                                     for c, v in zip(job.constraints, fit.constraints[i])},
                     "violation": float(fit.violation[i]), "success_by_scenario": per_s, "searched_values": vals})
    order = OBJ.rollout_order(job, fit, 0)
    picks = {}
    for label, r in (("best", order[0]), ("median", order[len(order) // 2]), ("worst", order[-1])):
        s = int(sidx[r])
        picks[label] = {"rollout": int(r), "scenario": scen_h.entries[s].name,
                        "seed_index": int(r - np.flatnonzero(sidx == s)[0]), "ok": bool(fit.ok[0, r]),
                        "terms": _term_dict(job, fit.per_rollout[0, r])}
    tuned = space.params_export(res.best_unit)
    export_info = export_best(job, tuned, space, out / "export", held_out_score=float(fit.score[0]))
    replay_info = replay_rollouts(job, tuned, scen_h, key_h, picks, out / "replay")
    n_cand = int(sum(r["n_candidates"] for r in res.history))
    report = {
        "job": job.name, "fingerprint": job.fingerprint(), "controller": job.controller, "preset": job.preset,
        "optimizer": job.optimizer.kind, "generations": res.generations_done,
        "budget": budget or {"reason": None, "generations_planned": job.optimizer.generations,
                             "generations_done": res.generations_done},
        "evaluations": {"candidates": n_cand, "rollouts": n_cand * job.scenarios.n_rollouts,
                        "wall_s": float(sum(r["wall_s"] for r in res.history))},
        "best": {"generation": res.best_generation, "values": res.best_values,
                 "train_key": [float(x) for x in res.best_key]},
        "heldout": {"seed": h.seed, "rollouts_per_scenario": h.rollouts, "n_rollouts": scen_h.n_rollouts,
                    "scenarios": SC.describe(scen_h), "candidates": rows},
        "replay": {"picks": picks, **replay_info}, "export": export_info,
        "history": [{k: r[k] for k in ("generation", "score_best", "score_mean", "n_valid")} for r in res.history],
    }
    atomic_write_text(out / "report.json", json.dumps(report, indent=2))
    print(format_table(job, rows))
    print(f"report: {out / 'report.json'}   export: {out / 'export'}   replay: {out / 'replay'}", flush=True)
    return report


def render_replay(run_dir) -> dict:
    """``jaxwalk replay DIR``: write ``DIR/replay/replay.rrd`` from a deferred ``replay_request.json``
    (or, without it, from ``report.json`` and ``job.json``, which name the same rollouts).

    Re-simulates the requested held-out rollouts of the exported tuned gains (``DIR/export``) on
    this machine and writes the recording. The rollouts are the same worlds (every random draw
    comes from the world record), but another backend (CPU here, GPU in the run) rounds
    differently; where a re-simulated rollout's success differs from the run's held-out result the
    returned ``mismatch`` says so (and the recording carries the re-simulated outcome).
    """
    from jaxwalk import export as EX
    from jaxwalk import sim

    run_dir = Path(run_dir)
    req_path = run_dir / "replay" / "replay_request.json"
    if req_path.exists():
        req = json.loads(req_path.read_text())
    elif (run_dir / "report.json").exists() and (run_dir / "job.json").exists():
        # the request restated from the report (the picks, the held-out mix) and the job (robot)
        rep, jd = json.loads((run_dir / "report.json").read_text()), json.loads((run_dir / "job.json").read_text())
        req = _replay_request(rep["replay"]["picks"], generation_key(rep["heldout"]["seed"], 0, HELDOUT_STREAM),
                              rep["heldout"]["scenarios"], rep["controller"], jd["robot"])
    else:
        raise ResumeError(f"{req_path} does not exist and {run_dir} holds no report.json + job.json: nothing to "
                          "render (was the run finished?)")
    params = EX.load_params(run_dir / "export")
    entries = tuple(SC.entry_from_dict(e) for e in req["scenarios"])
    import jax.numpy as jnp

    key = jnp.asarray(np.asarray(req["key"], np.uint32))
    path, out = sim.record_rollouts(params, SC.ScenarioSet(entries), key, req["rollouts"], run_dir / "replay",
                                    controller=req["controller"], robot=req["robot"], return_outcome=True)
    ok = np.asarray(out.success, bool)
    mismatch = {lab: {"run": bool(req["picks"][lab]["ok"]), "replay": bool(ok[j])}
                for j, lab in enumerate(req["rollouts"]) if bool(ok[j]) != bool(req["picks"][lab]["ok"])}
    return {"path": str(path), "mismatch": mismatch}


def format_table(job: Job, rows: list) -> str:
    """Plain-text table of the held-out comparison (one row per candidate, sorted by rank)."""
    terms = [t.metric for t in job.objective.terms]
    head = f"{'candidate':20} {'rank':>4} " + " ".join(f"{t[:16]:>16}" for t in terms) + f" {'violation':>10}"
    lines = [f"held-out comparison ({job.name}, same rollouts for every row)", head, "-" * len(head)]
    for r in sorted(rows, key=lambda r: r["rank"]):
        lines.append(f"{r['name']:20} {r['rank']:4d} " + " ".join(f"{r['terms'][t]:16.5g}" for t in terms)
                     + f" {r['violation']:10.4g}" + ("" if r["valid"] else "  (invalid: non-finite)"))
    lines.append("the same terms on the successful rollouts only (no fail values):")
    for r in sorted(rows, key=lambda r: r["rank"]):
        so = r.get("terms_on_success", {})
        lines.append(f"{r['name']:20} {'':4} " + " ".join(
            f"{so[t]:16.5g}" if so.get(t) is not None else f"{'-':>16}" for t in terms))
    lines.append("searched leaves: " + "; ".join(
        f"{n}: tuned {rows[0]['searched_values'][n]:.5g}" for n in rows[0]["searched_values"]))
    return "\n".join(lines)


def main_tune(args) -> int:
    """``jaxwalk tune JOB.toml --out DIR [--resume] [--evaluator sim|analytic] [--progress ...]``."""
    from tuning import evaluators as EV
    from tuning.job import JobError, load

    max_wall = getattr(args, "max_wall", None)
    if max_wall is not None and not (math.isfinite(max_wall) and max_wall > 0):
        print(f"jaxwalk tune: --max-wall {max_wall} must be a positive number of seconds", file=sys.stderr)
        return 2
    try:
        job = load(args.job)
        space = SearchSpace.from_job(job)
        evaluator = EV.make(args.evaluator, job, space)
        run(job, args.out, evaluator=evaluator, resume=args.resume, progress=args.progress, max_wall=max_wall)
    except (JobError, ResumeError, NotImplementedError, GradientError, GradientCheckError) as e:
        print(f"jaxwalk tune: {e}", file=sys.stderr)
        return 2
    return 0
