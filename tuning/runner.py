"""The tuning runner: ``jaxwalk tune JOB.toml --out DIR [--resume]``.

One generation ``g`` = ask the optimizer for P candidates in [0, 1]^d, map them to Params (never
outside the declared bounds: checked before every evaluation), evaluate them on the job's
scenario mix, order them (:mod:`tuning.objective`: failures and NaN last), tell the optimizer the
ranks (an invalid candidate's rank as NaN: :mod:`tuning.optimizers` masks it out), append one
JSON line to ``DIR/log.jsonl`` and write ``DIR/checkpoint.npz`` atomically (temp file +
``os.replace``). Every generation's key is ``fold_in(fold_in(key(seed), 0), g)`` and the optimizer
state round-trips exactly, so ``--resume`` after a kill continues from the last completed generation
and ends bit for bit where an uninterrupted run ends.

After the last generation: the best candidate (best key over every evaluated candidate), the
optimizer's final centre and the baseline presets are evaluated on the same fresh held-out
rollouts (``heldout.seed``, another key stream), ``DIR/report.json`` is written and a table
printed. The searched candidate that ranks first *on the held-out worlds* (not blindly the
search's best) is exported to ``DIR/export/``, and the report's top-level ``verdict`` says whether
it beats the reference baseline (the job's preset), on which term, by how much, with a 95 %
paired bootstrap interval over the held-out rollouts (:func:`heldout_verdict`); when nothing beats
the preset the console says so too. The best, median and worst held-out rollouts of the exported
candidate are handed to the replay hook (``DIR/replay/``). ``--resume`` on a finished run says so
and re-does nothing (``redo_heldout`` redoes the held-out comparison, export and replay).

Generations are numbered from 1 on the console and in ``report.json``; ``log.jsonl`` and the
checkpoint keep the 0-based index ``g`` (the key stream and resume use it).

Files in DIR (group-readable under the usual umask): ``job.json`` (the validated job),
``log.jsonl``, ``checkpoint.npz``, ``report.json``, ``export/``, ``replay/``.

Several processes (``jax.distributed``, :mod:`jaxwalk.distributed`, ``docs/scaling.md``): every
process runs the same generations (the same seed: the same candidates; the rollouts sharded over
every process's devices, the outcomes gathered to all), and only process 0 reads and writes DIR: on
``--resume`` it sends the others its checkpoint and log; the logged replay is deferred to
``jaxwalk replay DIR`` (``replay_request.json``).
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import io
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, NamedTuple, Optional

import numpy as np
import yaml

from jaxwalk import export as EX
from jaxwalk import params as JP
from jaxwalk.distributed import barrier
from jaxwalk.servo import DEFAULT_SERVO
from tuning import evaluators as EV
from tuning import objective as OBJ
from tuning import optimizers as OPT
from tuning import scenarios as MIX
from tuning.job import Job, JobError, load, parse_path, with_physics
from tuning.space import Dim, SearchSpace

CHECKPOINT_FORMAT = 2  # 2: evosax optimizer states (format 1 held the hand-written CMA-ES / OpenAI-ES states)
TRAIN_STREAM, FD_STREAM, HELDOUT_STREAM = 0, 1, 2
N_BOOT = 2000  # bootstrap resamples of the held-out rollouts (verdict and intervals)
SEARCHED = ("tuned", "final_centre")  # the held-out rows that come from the search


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
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return jax.random.fold_in(jax.random.fold_in(jax.random.PRNGKey(int(seed)), stream), int(generation))


# ------------------------------------------------------------------------------------------ files
def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _atomic_write_bytes(path: Path, write: Callable):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes it 0600: run files would not be group-readable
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
    if meta.get("format") != CHECKPOINT_FORMAT:
        raise ResumeError(f"{path} is checkpoint format {meta.get('format')!r}, this runner resumes format "
                          f"{CHECKPOINT_FORMAT} only (its optimizer state is evosax's since format 2): "
                          "run the job again into another --out")
    return meta, best_unit, best_key, OPT.state_from_arrays(template, opt)


def _read_log(path: Path) -> list:
    return _parse_log(path.read_text()) if path.exists() else []


def _parse_log(text: str) -> list:
    out = []
    for line in text.splitlines():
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


# ------------------------------------------------------------------------------------------ processes
def _processes() -> tuple:
    """``(writer, multi)``: whether this process writes the run directory (process 0; the only one
    with several ``jax.distributed`` processes) and whether there are several."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return jax.process_index() == 0, jax.process_count() > 1


def _from_process_0(code: int, blobs: list) -> tuple:
    """Several processes: process 0 (the only one that reads the run directory) sends the others
    ``code`` and the byte strings ``blobs`` (its checkpoint, log, report); returns them on every
    process. ``code`` < 0: process 0 refused the directory, the others raise :class:`ResumeError`."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    from jax.experimental import (
        multihost_utils as mh,  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    )

    w = jax.process_index() == 0
    barrier("run_dir")
    head = np.array([code] + [len(b) if w else 0 for b in blobs], np.int32)
    head = np.asarray(mh.broadcast_one_to_all(head if w else np.zeros_like(head)))
    code, sizes = int(head[0]), [int(n) for n in head[1:]]
    if code < 0:
        raise ResumeError("process 0 refused the run directory (its message says why)")
    if sum(sizes):
        buf = np.frombuffer(b"".join(blobs), np.uint8) if w else np.zeros(sum(sizes), np.uint8)
        data = bytes(np.asarray(mh.broadcast_one_to_all(buf), np.uint8))
        ends = np.cumsum(sizes)
        blobs = [data[e - n:e] for n, e in zip(sizes, ends)]
    return code, blobs


def _same_job(fp: str) -> None:
    """Several processes: every one must run the same job (else their candidates differ and the
    shared generation means nothing); refused on every process alike, naming the first that differs."""
    from jax.experimental import (
        multihost_utils as mh,  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    )

    barrier("job")
    fps = np.asarray(mh.process_allgather(np.frombuffer(bytes.fromhex(fp), np.uint8)))
    hexes = [bytes(np.asarray(r, np.uint8)).hex() for r in fps]
    other = [i for i, h in enumerate(hexes) if h != hexes[0]]
    if other:
        raise JobError(f"process {other[0]} runs another job than process 0 (fingerprint {hexes[other[0]][:12]} != "
                       f"{hexes[0][:12]}): give every process the same job file")


def _agree(flag: bool) -> bool:
    """Process 0's ``flag`` on every process (a decision that must not differ between them)."""
    from jax.experimental import (
        multihost_utils as mh,  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    )

    barrier("agree")
    return bool(np.asarray(mh.broadcast_one_to_all(np.array(int(flag), np.int32))))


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
                # optional: rich (without it the progress is plain lines)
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
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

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
def export_best(job: Job, params: JP.Params, space: SearchSpace, out_dir: Path, held_out_score=None,
                notes: Optional[str] = None, overwrite: bool = False, say: Callable = print) -> dict:
    """Write the exported candidate into ``out_dir`` with :func:`jaxwalk.export.export`.

    The ``jaxwalk`` format (every leaf, units, provenance) and, for the ``robotis`` controller, the
    ROBOTIS YAML files. A format the exporter refuses (a value outside its export range, a gain above
    its stability onset: no ``force`` here) is skipped and its reason goes in ``refused``;
    ``stability`` lists the onset warnings. ``overwrite``: replace this run's earlier export (a
    finish after ``--resume``). Fallback when ``jaxwalk.export`` is missing: ``params.yaml``.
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
                "notes": notes or (f"tuning job {job.name} ({job.optimizer.kind}), preset {job.preset}, "
                                   f"searched {', '.join(space.names)}")}
        info = {"method": "jaxwalk.export.export", "files": [], "refused": {},
                "stability": ex.stability_warnings(params, job.controller)}
        fmts = ("jaxwalk", "robotis") if job.controller == "robotis" else ("jaxwalk",)
        for w in info["stability"]:
            say(f"export: {w}")
        for k, fmt in enumerate(fmts):
            say(f"export {k + 1}/{len(fmts)}: {fmt} format -> {out_dir}")
            try:
                info["files"] += [str(p) for p in ex.export(params, out_dir, fmt=fmt, kind=job.controller,
                                                            provenance=prov, overwrite=overwrite)]
            except ValueError as err:  # ExportError: the format cannot carry these parameters
                info["refused"][fmt] = " ".join(str(err).split())
                say(f"export {k + 1}/{len(fmts)}: {fmt} refused, not written: {info['refused'][fmt]}")
                stale = [n for n in ex.FORMAT_FILES[fmt] if overwrite and (out_dir / n).exists()
                         and not any(Path(f).name == n for f in info["files"])]
                for n in stale:  # this run's earlier export of that format no longer describes the run
                    os.unlink(out_dir / n)
                if stale:
                    say(f"export: removed this run's earlier {fmt} files {', '.join(stale)} from {out_dir}")
        return info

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


def _replay_request(picks: dict, key, scenarios: list, controller: str, robot: str, servo: str = "spring",
                    sole: str = "rigid", physics: str = "jax") -> dict:
    """What a replay needs: the picked held-out rollouts, the worlds' key, the mix (described)."""
    req = {"rollouts": {k: v["rollout"] for k, v in picks.items()}, "picks": picks,
           "key": np.asarray(key).tolist(), "scenarios": scenarios, "controller": controller, "robot": robot}
    if servo != "spring":
        req["servo"] = servo
    if sole != "rigid":
        req["sole"] = sole
    if physics != "jax":
        req["physics"] = physics
    return req


def _accepts(fn: Callable, name: str) -> bool:
    """Whether ``fn`` takes the keyword ``name`` (evaluators and hooks written before it existed do not)."""
    try:
        ps = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name or p.kind is p.VAR_KEYWORD for p in ps)


def _optional(module: str, name: str):
    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name != module:
            raise
        return None
    fn = getattr(mod, name, None)
    return fn if callable(fn) else None


def replay_rollouts(job: Job, params: JP.Params, scenarios: MIX.ScenarioSet, key, picks: dict, out_dir: Path,
                    say: Callable = print, defer: Optional[str] = None) -> dict:
    """REPLAY HOOK: rerun recordings of the chosen held-out rollouts of the tuned gains.

    Calls ``record_rollouts(params, scenarios, key, rollouts, out_dir, *, controller, robot)`` from
    :mod:`jaxwalk.sim` (or :mod:`jaxwalk.replay`) when it exists: ``rollouts`` = {"best": r,
    "median": r, "worst": r}, indices into the held-out batch that ``evaluate(..., scenarios, key)``
    simulated; it should rerun them with the log on and write ``.rrd`` files with
    :func:`jaxwalk.replay.write_rrd`. Until then writes ``replay_request.json`` with everything
    needed to regenerate them (TODO(replay): wire once jaxwalk.sim.record_rollouts exists).
    ``defer``: a reason to write only the request (``jaxwalk replay DIR`` renders it later).
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    request = _replay_request(picks, key, MIX.describe(scenarios), job.controller, job.robot, job.servo, job.sole,
                              job.physics)
    if defer is not None:
        atomic_write_text(out_dir / "replay_request.json", json.dumps(request, indent=2))
        return {"method": f"deferred: {defer}; `jaxwalk replay {out_dir.parent}` re-simulates the picks and writes "
                          "replay/replay.rrd"}
    if importlib.util.find_spec("rerun") is None:
        # a GPU box without rerun-sdk (its wheel is ~170 MB): skip the logged re-run here (a second
        # compilation) and leave the request; `jaxwalk replay DIR` renders it where rerun is installed
        atomic_write_text(out_dir / "replay_request.json", json.dumps(request, indent=2))
        return {"method": "deferred: rerun-sdk is not installed here; `jaxwalk replay "
                          f"{out_dir.parent}` re-simulates the picks and writes replay/replay.rrd"}
    for module in ("jaxwalk.sim", "jaxwalk.replay"):
        fn = _optional(module, "record_rollouts")
        if fn is not None:
            say(f"replay: re-simulating {len(request['rollouts'])} held-out rollouts "
                f"({', '.join(request['rollouts'])}) with the log on")
            kw = {"progress": lambda k, n, lab: say(f"replay: rendered {k}/{n} ({lab})")} \
                if _accepts(fn, "progress") else {}
            kw.update({k: v for k, v, d in (("servo", job.servo, DEFAULT_SERVO), ("sole", job.sole, "rubber"),
                                            ("physics", job.physics, "jax")) if v != d})
            res = fn(params, scenarios, key, request["rollouts"], out_dir, controller=job.controller, robot=job.robot,
                     **kw)
            return {"method": f"{module}.record_rollouts", "result": str(res)}
    atomic_write_text(out_dir / "replay_request.json", json.dumps(request, indent=2))
    return {"method": "HOOK: no record_rollouts in jaxwalk.sim / jaxwalk.replay yet; wrote replay_request.json"}


# ------------------------------------------------------------------------------------------ helpers
def _stack_params(items) -> JP.Params:
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return jax.tree_util.tree_map(lambda *a: np.concatenate(a, axis=0), *items)


def _preset_batch(preset: str, dtype) -> JP.Params:
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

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


_COMPILE_S = [0.0, False]  # seconds JAX spent tracing, lowering and compiling in this process; listener on


def _compile_seconds() -> float:
    """Cumulative JAX compile time of this process (``jax.monitoring`` duration events
    ``/jax/core/compile/*``: trace, lowering, backend compile or cache retrieval)."""
    if not _COMPILE_S[1]:
        from jax import monitoring  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

        def listen(name, secs, **_):
            if name.startswith("/jax/core/compile/"):
                _COMPILE_S[0] += secs

        monitoring.register_event_duration_secs_listener(listen)
        _COMPILE_S[1] = True
    return _COMPILE_S[0]


def run(job: Job, out_dir, *, evaluator: Optional[Callable] = None, resume: bool = False,
        stop_after: Optional[int] = None, progress: str = "auto", heldout: bool = True,
        max_wall: Optional[float] = None, clock: Callable[[], float] = time.perf_counter,
        redo_heldout: bool = False, interim_heldout: bool = True,
        compile_clock: Optional[Callable[[], float]] = None, replay: bool = True) -> RunResult:
    """Run (or resume) a tuning job; see the module docstring.

    ``evaluator``: the evaluation function (contract in :mod:`tuning.evaluators`); default
    :func:`tuning.evaluators.sim_evaluator` (job). ``stop_after``: stop once that many generations
    are complete, without the held-out evaluation (what a kill leaves behind; resume later).
    ``progress``: ``"auto"`` (rich bar on a terminal, else plain lines), ``"rich"``, ``"plain"``, ``"none"``.
    ``max_wall``: wall-clock budget [s] of this call, generations and held-out comparison together.
    Before each generation the runner predicts the time of one more generation plus the held-out
    comparison (from this call's generation wall times less the JAX compile time spent in them,
    ``compile_clock``: cumulative compile seconds, default the process's ``jax.monitoring`` compile
    events when ``clock`` is the real clock, else none; a first generation that compiles for minutes
    no longer reads as a slow generation); when
    that would not fit it stops, evaluates the best so far on the held-out rollouts as usual and
    says so in ``report.json["budget"]`` (a later ``--resume`` continues the generations).
    ``interim_heldout=False`` (a run split over several calls, e.g. GPU leases): a budget stop before
    the planned last generation leaves the checkpoint only, without the held-out comparison, and the
    prediction reserves the held-out time only before the last generation, so that call's time goes
    to generations; the call that completes the generations does the held-out comparison.
    ``resume`` of a finished run (every generation done, a report not cut short by the budget)
    prints "already finished" and returns that report without evaluating anything, unless
    ``redo_heldout``: then the held-out comparison, export and replay are done again. ``replay=False``
    (``jaxwalk tune --no-replay``): the logged re-run of the held-out picks is left as ``replay_request.json``
    (``jaxwalk replay DIR`` renders it later), which saves its closed-loop compilation.
    """
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    out = Path(out_dir)
    writer, multi = _processes()
    if writer:
        out.mkdir(parents=True, exist_ok=True)
    ckpt, log_path = out / "checkpoint.npz", out / "log.jsonl"
    space = SearchSpace.from_job(job)
    opt = OPT.make(job, space.d)
    scen = job.scenarios
    weights = scen.rollout_weights()
    if evaluator is None:
        evaluator = EV.sim_evaluator(job)
    state = opt.init(space.initial_unit())
    start, history = 0, []
    best = {"unit": space.initial_unit(), "key": np.full(1, np.inf), "generation": -1, "score": float("nan"),
            "terms": {}}
    fp = job.fingerprint()
    if multi:
        _same_job(fp)
    # process 0 alone reads and writes the run directory; with several processes it sends the others
    # what it read (code 0: a fresh run, 1: resume, 2: resume of a finished run, nothing to do)
    code, blobs = 0, [b"", b"", b""]
    if writer:
        try:
            if ckpt.exists() and not resume:
                raise ResumeError(f"{out} already holds a tuning run (checkpoint.npz): pass --resume to continue it "
                                  f"or choose another --out")
            if resume and ckpt.exists():
                blobs[0] = ckpt.read_bytes()
                meta = load_checkpoint(io.BytesIO(blobs[0]), state)[0]
                if meta.get("fingerprint") != fp:
                    raise ResumeError(f"{ckpt} belongs to job {meta.get('job')!r} with another configuration "
                                      f"(fingerprint {meta.get('fingerprint', '?')[:12]} != {fp[:12]}): cannot resume "
                                      "it with this job file")
                blobs[1] = log_path.read_bytes() if log_path.exists() else b""
                code = 1
                if int(meta["generations_done"]) >= job.optimizer.generations and not redo_heldout \
                        and _finished_report(out, job) is not None:
                    code, blobs[2] = 2, (out / "report.json").read_bytes()
        except ResumeError:
            if multi:
                _from_process_0(-1, blobs)
            raise
    if multi:
        code, blobs = _from_process_0(code, blobs)
    if code:
        meta, bu, bk, state = load_checkpoint(io.BytesIO(blobs[0]), state)
        start = int(meta["generations_done"])
        best = {"unit": bu, "key": bk, "generation": int(meta["best_generation"]), "score": meta["best_score"],
                "terms": meta["best_terms"]}
        history = [r for r in _parse_log(blobs[1].decode()) if r.get("generation", 1 << 60) < start]
        if code == 2:
            print(f"{job.name!r} in {out} is already finished ({start}/{job.optimizer.generations} generations, "
                  f"{out / 'report.json'}): nothing re-done (--redo-heldout redoes the held-out comparison, "
                  "export and replay)", flush=True)
            res = RunResult(job, out, start, bu, space.as_dict(space.to_values(bu)), bk, int(meta["best_generation"]),
                            history, state, json.loads(blobs[2]))
            return res
        if writer:
            atomic_write_text(log_path, "".join(json.dumps(r) + "\n" for r in history))
        print(f"resuming {job.name!r} from {out} after generation {start}/{job.optimizer.generations}", flush=True)
    else:
        if resume:
            print(f"--resume: no checkpoint in {out}, starting {job.name!r} from generation 0", flush=True)
        if writer:
            atomic_write_text(out / "job.json", json.dumps(job.to_dict(), indent=2))
            atomic_write_text(log_path, "")
    total = job.optimizer.generations
    end = total if stop_after is None else min(total, int(stop_after))
    bar = _Progress(progress, total, start, f"tune {job.name}")
    if compile_clock is None:  # a test's fake clock does not see real compile seconds
        compile_clock = _compile_seconds if clock is time.perf_counter else (lambda: 0.0)
    t_call, gen_walls, budget_stop = clock(), [], None
    try:
        for g in range(start, end):
            if max_wall is not None and gen_walls:
                typ = gen_walls[-1] if len(gen_walls) == 1 else float(np.median(gen_walls[1:]))  # compile-free walls
                ho = _heldout_calls(job) if (interim_heldout or g + 1 == end) else 0
                need = typ * (1 + ho) + 0.1 * typ
                over = clock() - t_call + need > max_wall
                if over if not multi else _agree(over):  # process 0's clock decides for every process
                    what = "one more generation plus the held-out comparison" if ho else "one more generation"
                    budget_stop = {"reason": f"max_wall {max_wall:g} s: {what} would take ~{need:.0f} s with "
                                             f"{clock() - t_call:.0f} s used",
                                   "generations_planned": total, "generations_done": g}
                    print(f"stopping after generation {g}/{total}: {budget_stop['reason']}", flush=True)
                    break
            t0, c0 = clock(), compile_clock()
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
                state = opt.tell(state, aux, np.where(fit.valid, r, np.nan))  # NaN: masked out of the update
                extra = {}
            gb = int(np.argmin(OBJ.ranks(fit.keys)))
            if fit.valid[gb] and (best["generation"] < 0 or OBJ.better(fit.keys[gb], best["key"])):
                best = {"unit": np.asarray(X[gb], np.float64), "key": fit.keys[gb].copy(), "generation": g,
                        "score": float(fit.score[gb]), "terms": _term_dict(job, fit.terms[gb])}
            wall = clock() - t0
            gen_walls.append(max(wall - (compile_clock() - c0), 0.0))
            rec = _generation_record(job, g, fit, gb, best, space, opt, state, wall)
            rec.update(extra)
            history.append(rec)
            if writer:
                _append_log(log_path, rec)
                meta = {"format": CHECKPOINT_FORMAT, "job": job.name, "fingerprint": fp, "generations_done": g + 1,
                        "best_generation": best["generation"], "best_score": best["score"],
                        "best_terms": best["terms"]}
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
    if budget_stop is not None and not interim_heldout:
        print(f"checkpoint after generation {done}/{total}; the held-out comparison waits for the last "
              "generation (--resume continues)", flush=True)
        return res
    report = _finish(job, space, opt, state, evaluator, res, out, budget=budget_stop, progress=progress, replay=replay)
    return res._replace(report=report)


def _finished_report(out: Path, job: Job) -> Optional[dict]:
    """The report of a finished run in ``out`` (all generations, not cut by the budget), else None."""
    try:
        rep = json.loads((out / "report.json").read_text())
    except (OSError, json.JSONDecodeError):
        return None
    b = rep.get("budget") or {}
    if b.get("reason") is None and rep.get("generations") == job.optimizer.generations:
        return rep
    return None


def _gradient_generation(job, space, opt, state, evaluator, key, g):
    """One projected-adam step on the differentiable loss ``evaluator(params, scenarios, key,
    differentiable=True)``; the generation's single candidate is the pre-step theta."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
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
                            "check the push-response loss jaxwalk.sim.event_loss, or use optimizer.kind = 'cmaes')")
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


def bootstrap_means(per: np.ndarray, weights: np.ndarray, sidx: np.ndarray, n_boot: int = N_BOOT,
                    seed: int = 0) -> np.ndarray:
    """(n_boot, P, T) scenario-weighted term means of P candidates over the held-out rollouts resampled
    with replacement within each scenario. Every candidate gets the same resample (paired: they
    ran on the same worlds), so differences between rows keep their common-random-number pairing.
    ``per``: (P, R, T) per-rollout term values (failed rollouts at their fail value)."""
    rng = np.random.default_rng(seed)
    per, w = np.asarray(per, np.float64), np.asarray(weights, np.float64)
    out = np.zeros((n_boot, per.shape[0], per.shape[2]))
    for sc in np.unique(sidx):
        idx = np.flatnonzero(sidx == sc)
        pick = idx[rng.integers(0, len(idx), size=(n_boot, len(idx)))]  # (B, n_s)
        out += w[idx].sum() * per[:, pick, :].mean(axis=2).transpose(1, 0, 2)
    return out


def _improvement(job: Job, a, b) -> np.ndarray:
    """How much better ``a`` is than ``b`` (term means, (..., T)): per term goal-signed (positive =
    better), or one weighted-objective column in weighted mode."""
    terms = job.objective.terms
    d = np.array([1.0 if t.goal == "max" else -1.0 for t in terms]) * (np.asarray(a) - np.asarray(b))
    if job.objective.mode == "weighted":
        return np.sum(d * np.array([t.weight / t.scale for t in terms]), axis=-1, keepdims=True)
    return d


def _num(x) -> Optional[float]:
    return float(x) if x is not None and np.isfinite(x) else None


def heldout_verdict(job: Job, names: list, fit, boot: np.ndarray, exp_i: int, ref_i: int, n_rollouts: int,
                    min_per_scenario: int = 1 << 30) -> dict:
    """Does the exported candidate ``exp_i`` beat the reference baseline ``ref_i`` on the held-out worlds?

    Constraints first (the violation, without interval); then the objective: lexicographically, a
    term decides only when the 95 % paired bootstrap interval of the improvement lies beyond its
    tolerance (above it: better; below minus it: worse); a term whose interval straddles that band
    is a tie within the held-out noise and the next term is looked at. Weighted mode: the weighted
    objective alone. No decision: the candidate does not beat the reference.
    """
    terms = job.objective.terms
    lex = job.objective.mode != "weighted"
    labels = [t.metric for t in terms] if lex else ["weighted objective"]
    tols = [t.tolerance for t in terms] if lex else [0.0]
    point = _improvement(job, fit.terms[exp_i], fit.terms[ref_i])
    dist = _improvement(job, boot[:, exp_i], boot[:, ref_i])
    lo, hi = np.percentile(dist, [2.5, 97.5], axis=0)
    diff = {lab: {"improvement": _num(p), "ci95": [_num(a), _num(b)], "tolerance": tol}
            for lab, p, a, b, tol in zip(labels, point, lo, hi, tols)}
    ve, vr = float(fit.violation[exp_i]), float(fit.violation[ref_i])
    decided, beats = None, False
    if not fit.valid[exp_i]:
        decided = "validity (non-finite outcome)"
    elif ve != vr:
        decided, beats = "constraints", ve < vr
    else:
        for k, lab in enumerate(labels):
            if lo[k] > tols[k]:
                decided, beats = lab, True
                break
            if hi[k] < -tols[k]:
                decided = lab
                break
    exp, ref = names[exp_i], names[ref_i]
    how = f"paired bootstrap over the {n_rollouts} held-out rollouts, {boot.shape[0]} resamples"
    if min_per_scenario < 10:
        how += f"; only {min_per_scenario} rollouts per scenario: a rough interval"
    if decided in labels:
        k = labels.index(decided)
        by = (f"{decided} {'better' if beats else 'worse'} by {abs(point[k]):.4g} (95 % interval of the improvement "
              f"{lo[k]:+.4g} .. {hi[k]:+.4g}; {how})")
    elif decided == "constraints":
        by = f"{'better' if beats else 'worse'} on the constraints (violation {ve:.4g} against {vr:.4g})"
    elif decided is not None:
        by = decided
    else:
        by = (f"within the held-out noise on every term ({'; '.join(f'{lab} {point[k]:+.4g} [{lo[k]:+.4g} .. {hi[k]:+.4g}]' for k, lab in enumerate(labels))}; {how})")
    statement = (f"{exp} beats {ref} on the held-out worlds: {by}" if beats else
                 f"NO IMPROVEMENT: no searched candidate beats {ref} on the held-out worlds; the best of them, "
                 f"{exp}, is {by}")
    ranks = [int(r) for r in OBJ.ranks(fit.keys)]
    winner = names[int(np.argmin(ranks))]
    above = [names[i] for i in np.argsort(ranks) if ranks[i] < ranks[exp_i] and names[i] not in SEARCHED]
    const = [t.metric for i, t in enumerate(terms) if np.ptp(fit.terms[:, i]) == 0.0]
    ok_vals = [fit.per_rollout[..., i][fit.ok] for i in range(len(terms))]
    const_ok = [t.metric for i, t in enumerate(terms) if t.metric not in const + ["success_rate", "fall_rate"]
                and ok_vals[i].size and np.ptp(ok_vals[i]) == 0.0]
    return {"exported": exp, "reference": ref, "beats_reference": bool(beats), "decided_by": decided,
            "improvement": diff, "method": how + "; an improvement > 0 favours the exported candidate",
            "held_out_winner": winner, "ranked_above_exported": above, "constant_terms": const,
            "constant_on_success": const_ok, "statement": statement}


def _reference_row(job: Job, names: list) -> Optional[int]:
    """The baseline the verdict compares with: the job's preset when it is a held-out baseline, else the first one."""
    want = f"preset:{job.preset}"
    if want in names:
        return names.index(want)
    rest = [i for i, n in enumerate(names) if n not in SEARCHED]
    return rest[0] if rest else None


def _finish(job, space, opt, state, evaluator, res: RunResult, out: Path, budget: Optional[dict] = None,
            progress: str = "auto", replay: bool = True) -> dict:
    """Held-out comparison (with intervals and the verdict), report.json, printed table, export of
    the held-out winner among the searched candidates, and the replay hook."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    say = (lambda m: None) if progress == "none" else (lambda m: print(m, flush=True))  # noqa: E731
    h = job.heldout
    scen_h = job.scenarios.with_rollouts(h.rollouts)
    key_h = generation_key(h.seed, 0, HELDOUT_STREAM)
    dt = space.dtype
    names = list(SEARCHED) + [f"preset:{b}" for b in h.baselines]
    units = [np.asarray(res.best_unit, np.float64), np.asarray(opt.center(state), np.float64)]
    cand = _stack_params([space.params_batch(np.stack(units))] + [_preset_batch(b, dt) for b in h.baselines])
    space.check_inside(jax.tree_util.tree_map(lambda a: a[:2], cand))
    R = scen_h.n_rollouts
    say(f"held-out comparison: {len(names)} candidates x {R} rollouts (the same worlds for every candidate)")
    if _accepts(evaluator, "progress"):
        tick = lambda done, total: say(f"held-out comparison: {done // R}/{len(names)} candidates "  # noqa: E731
                                       f"({done}/{total} rollouts)")
        outcome = evaluator(cand, scen_h, key_h, progress=tick)
    else:
        outcome = evaluator(cand, scen_h, key_h)
        say(f"held-out comparison: {len(names)}/{len(names)} candidates")
    fit = OBJ.evaluate(job, outcome, scen_h.rollout_weights())
    on_success = OBJ.success_means(job, outcome, scen_h.rollout_weights())
    rk = OBJ.ranks(fit.keys)
    sidx = scen_h.rollout_scenario()
    boot = bootstrap_means(fit.per_rollout, scen_h.rollout_weights(), sidx, seed=h.seed)
    ci = np.percentile(boot, [2.5, 97.5], axis=0)  # (2, P, T)
    rows = []
    for i, n in enumerate(names):
        per_s = {e.name: float(np.mean(fit.ok[i, sidx == s])) for s, e in enumerate(scen_h.entries)}
        vals = space.as_dict(space.values_of(jax.tree_util.tree_map(lambda a: a[i:i + 1], cand))[0])
        rows.append({"name": n, "rank": int(rk[i]), "valid": bool(fit.valid[i]), "score": float(fit.score[i]),
                     "terms": _term_dict(job, fit.terms[i]),
                     "terms_ci95": {t.metric: [_num(ci[0, i, k]), _num(ci[1, i, k])]
                                    for k, t in enumerate(job.objective.terms)},
                     "terms_on_success": {k: (v if np.isfinite(v) else None)
                                          for k, v in _term_dict(job, on_success[i]).items()},
                     "constraints": {f"{c.aggregate}({c.metric})<={c.max}": float(v)
                                     for c, v in zip(job.constraints, fit.constraints[i])},
                     "violation": float(fit.violation[i]), "success_by_scenario": per_s, "searched_values": vals})
    exp_i = int(min(range(len(SEARCHED)), key=lambda i: rk[i]))  # the held-out winner among the searched rows
    ref_i = _reference_row(job, names)
    verdict = (heldout_verdict(job, names, fit, boot, exp_i, ref_i, R, h.rollouts) if ref_i is not None else
               {"exported": names[exp_i], "reference": None, "beats_reference": None,
                "statement": f"{names[exp_i]} exported; no baseline was evaluated on the held-out worlds"})
    order = OBJ.rollout_order(job, fit, exp_i)
    picks = {}
    for label, r in (("best", order[0]), ("median", order[len(order) // 2]), ("worst", order[-1])):
        s = int(sidx[r])
        picks[label] = {"rollout": int(r), "scenario": scen_h.entries[s].name,
                        "seed_index": int(r - np.flatnonzero(sidx == s)[0]), "ok": bool(fit.ok[exp_i, r]),
                        "terms": _term_dict(job, fit.per_rollout[exp_i, r])}
    exported = {"name": names[exp_i], "unit": [float(x) for x in units[exp_i]], "values": rows[exp_i]["searched_values"],
                "held_out_score": float(fit.score[exp_i]),
                "search_generation": res.best_generation + 1 if exp_i == 0 else None}
    tuned = space.params_export(units[exp_i])
    writer, multi = _processes()
    old_export = (out / "export").exists()
    if old_export and writer:
        say(f"export: replacing this run's earlier export in {out / 'export'}")
    if writer:
        export_info = export_best(job, tuned, space, out / "export", held_out_score=float(fit.score[exp_i]),
                                  notes=f"tuning job {job.name} ({job.optimizer.kind}), preset {job.preset}, "
                                        f"searched {', '.join(space.names)}; exported: {names[exp_i]}, the held-out "
                                        f"winner among the searched candidates. {verdict['statement']}",
                                  overwrite=old_export, say=say)
    else:
        export_info = {"method": "written by process 0 (the only process that writes)", "files": []}
    n_cand = int(sum(r["n_candidates"] for r in res.history))
    report = {
        "job": job.name, "fingerprint": job.fingerprint(), "controller": job.controller, "preset": job.preset,
        "verdict": verdict,
        "optimizer": job.optimizer.kind, "generations": res.generations_done,
        "generation_numbers": "from 1, as on the console (log.jsonl keeps the 0-based index)",
        "budget": budget or {"reason": None, "generations_planned": job.optimizer.generations,
                             "generations_done": res.generations_done},
        "evaluations": {"candidates": n_cand, "rollouts": n_cand * job.scenarios.n_rollouts,
                        "wall_s": float(sum(r["wall_s"] for r in res.history))},
        "best": {"generation": res.best_generation + 1, "values": res.best_values,
                 "train_key": [float(x) for x in res.best_key]},
        "exported": exported,
        "heldout": {"seed": h.seed, "rollouts_per_scenario": h.rollouts, "n_rollouts": scen_h.n_rollouts,
                    "scenarios": MIX.describe(scen_h), "bootstrap_resamples": N_BOOT, "candidates": rows},
        "replay": {"picks": picks, "method": "pending"}, "export": export_info,
        "history": [{"generation": r["generation"] + 1, **{k: r[k] for k in ("score_best", "score_mean", "n_valid")}}
                    for r in res.history],
    }
    if writer:  # the comparison is kept if the replay fails
        atomic_write_text(out / "report.json", json.dumps(report, indent=2))
    print(format_table(job, rows))
    print(f"verdict: {verdict['statement']}", flush=True)
    if verdict.get("ranked_above_exported"):
        print(f"note: {', '.join(verdict['ranked_above_exported'])} ranks above the exported {verdict['exported']} on "
              "the held-out worlds", flush=True)
    if verdict.get("constant_terms"):
        print(f"note: {', '.join(verdict['constant_terms'])}: the same held-out value for every candidate, it "
              "ranks nothing here", flush=True)
    if verdict.get("constant_on_success"):
        print(f"note: {', '.join(verdict['constant_on_success'])}: the same value on every successful held-out "
              "rollout, it only counts failures here", flush=True)
    for fmt, why in export_info.get("refused", {}).items():
        print(f"export: {fmt} not written ({why}); to export anyway: jaxwalk export {out} --format {fmt} --force "
              f"--out DIR", flush=True)
    if writer:
        # several processes: the logged re-run would be process 0's alone while the others wait at exit
        replay_info = replay_rollouts(job, tuned, scen_h, key_h, picks, out / "replay", say=say,
                                      defer="a multi-process run (jax.distributed)" if multi
                                      else None if replay else "--no-replay")
    else:
        replay_info = {"method": "written by process 0 (the only process that writes)"}
    report["replay"] = {"picks": picks, **replay_info}
    if writer:
        atomic_write_text(out / "report.json", json.dumps(report, indent=2))
    print(f"report: {out / 'report.json'}   export: {out / 'export'}   replay: {out / 'replay'}", flush=True)
    return report


def _space_from_job_json(jd: dict) -> SearchSpace:
    """The search space of a run from its ``job.json`` (``Job.to_dict``)."""
    dims = []
    for sp in jd["search"]:
        leaf, index = parse_path(sp["path"])
        dims.append(Dim(sp["path"], leaf, index, float(sp["lower"]), float(sp["upper"]), sp.get("scale") == "log",
                        sp.get("init")))
    return SearchSpace(dims, JP.default_params(jd["preset"]), jd.get("dtype", "float32"))


def run_params(run_dir):
    """The exported candidate of a finished tuning run, exactly as it was evaluated, rebuilt from
    ``report.json`` (its unit coordinates) and ``job.json``: a :class:`jaxwalk.export.Exported` with
    format ``"run"``. For ``jaxwalk export RUN_DIR`` (e.g. ``--force`` past a refusal) and the replay."""
    run_dir = Path(run_dir)
    try:
        rep = json.loads((run_dir / "report.json").read_text())
        jd = json.loads((run_dir / "job.json").read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise ResumeError(f"{run_dir}: cannot read report.json / job.json ({e})") from None
    exp = rep.get("exported")
    if not isinstance(exp, dict) or "unit" not in exp:
        raise ResumeError(f"{run_dir}/report.json names no exported candidate (an older run?): export "
                          f"{run_dir / 'export'} instead")
    space = _space_from_job_json(jd)
    params = space.params_export(np.asarray(exp["unit"], np.float64))
    verdict = (rep.get("verdict") or {}).get("statement", "")
    prov = {"job": jd["name"], "held_out_score": exp.get("held_out_score"),
            "notes": f"tuning run {run_dir}: {exp['name']}, the held-out winner among the searched candidates. {verdict}"}
    return EX.Exported(params, jd["controller"], "run", prov)


def render_replay(run_dir) -> dict:
    """``jaxwalk replay DIR``: write ``DIR/replay/replay.rrd`` from a deferred ``replay_request.json``
    (or, without it, from ``report.json`` and ``job.json``, which name the same rollouts).

    Re-simulates the requested held-out rollouts of the exported tuned gains (``DIR/export``) on
    this machine and writes the recording. The rollouts are the same worlds (every random draw
    comes from the world record), but another backend (CPU here, GPU in the run) rounds
    differently; where a re-simulated rollout's success differs from the run's held-out result the
    returned ``mismatch`` says so (and the recording carries the re-simulated outcome).
    """
    from jaxwalk import sim  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    run_dir = Path(run_dir)
    req_path = run_dir / "replay" / "replay_request.json"
    if req_path.exists():
        req = json.loads(req_path.read_text())
    elif (run_dir / "report.json").exists() and (run_dir / "job.json").exists():
        # the request restated from the report (the picks, the held-out mix) and the job (robot)
        rep, jd = json.loads((run_dir / "report.json").read_text()), json.loads((run_dir / "job.json").read_text())
        req = _replay_request(rep["replay"]["picks"], generation_key(rep["heldout"]["seed"], 0, HELDOUT_STREAM),
                              rep["heldout"]["scenarios"], rep["controller"], jd["robot"], jd.get("servo", "spring"),
                              jd.get("sole", "rigid"), jd.get("physics", "jax"))
    else:
        raise ResumeError(f"{req_path} does not exist and {run_dir} holds no report.json + job.json: nothing to "
                          "render (was the run finished?)")
    if (run_dir / "export" / EX.JAXWALK_FILE).exists():
        params = EX.load_params(run_dir / "export")
    else:  # the export was refused (export range, stability onset): the candidate from the report
        params = run_params(run_dir).params
    entries = tuple(MIX.entry_from_dict(e) for e in req["scenarios"])
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    key = jnp.asarray(np.asarray(req["key"], np.uint32))
    print(f"replay: re-simulating {len(req['rollouts'])} held-out rollouts ({', '.join(req['rollouts'])}) of {run_dir}",
          flush=True)
    kw = {"progress": lambda k, n, lab: print(f"replay: rendered {k}/{n} ({lab})", flush=True)} \
        if _accepts(sim.record_rollouts, "progress") else {}
    # requests name their servo unless it was the spring, and their sole unless it was the rigid one (older runs)
    sv = (("servo", req.get("servo", "spring"), DEFAULT_SERVO), ("sole", req.get("sole", "rigid"), "rubber"),
          ("physics", req.get("physics", "jax"), "jax"))
    kw.update({k: v for k, v, d in sv if v != d})
    path, out = sim.record_rollouts(params, MIX.ScenarioSet(entries), key, req["rollouts"], run_dir / "replay",
                                    controller=req["controller"], robot=req["robot"], return_outcome=True, **kw)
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
    max_wall = getattr(args, "max_wall", None)
    if getattr(args, "redo_heldout", False) and not args.resume:
        print("jaxwalk tune: --redo-heldout redoes a finished run's held-out comparison: give --resume too",
              file=sys.stderr)
        return 2
    if max_wall is not None and not (math.isfinite(max_wall) and max_wall > 0):
        print(f"jaxwalk tune: --max-wall {max_wall} must be a positive number of seconds", file=sys.stderr)
        return 2
    try:
        job = load(args.job)
        if getattr(args, "physics", None) is not None:  # --physics overrides the job's (one-line error if unknown)
            job = with_physics(job, args.physics)
        space = SearchSpace.from_job(job)
        evaluator = EV.make(args.evaluator, job, space)
        run(job, args.out, evaluator=evaluator, resume=args.resume, progress=args.progress, max_wall=max_wall,
            redo_heldout=getattr(args, "redo_heldout", False),
            interim_heldout=not getattr(args, "no_interim_heldout", False), replay=not getattr(args, "no_replay", False))
    except (JobError, ResumeError, NotImplementedError, GradientError, GradientCheckError) as e:
        print(f"jaxwalk tune: {e}", file=sys.stderr)
        return 2
    return 0
