"""Evaluators: candidate parameters -> :class:`jaxwalk.metrics.Outcome`.

The runner calls an evaluator as ::

    evaluate(params_batch, scenarios, key) -> Outcome          # every field shaped (P, R)
    evaluate(params, scenarios, key, differentiable=True) -> scalar loss   # gradient mode

* ``params_batch``: :class:`jaxwalk.params.Params` with a leading candidate axis ``P`` on **every**
  leaf (NumPy arrays of the job's dtype; searched leaves vary, the others repeat the preset),
* ``scenarios``: :class:`tuning.scenarios.ScenarioSet` (hashable), ``R = scenarios.n_rollouts``
  rollouts per candidate laid out scenario-major (the library takes it as its rollout entries,
  :meth:`~tuning.scenarios.ScenarioSet.rollout_entries`),
* ``key``: a JAX PRNG key. The same key must give the same R worlds (terrain, model errors,
  faults) to every candidate of the call (common random numbers: candidates are compared on the
  same rollouts), and the same result when called again (the runner's resume relies on it).
* ``differentiable=True``: ``params`` has no candidate axis (leaves are JAX tracers) and the
  evaluator returns a scalar loss that ``jax.grad`` can differentiate (the push response: ``jaxwalk.sim.event_loss``).
* ``progress`` (optional keyword): ``progress(done, total)`` rollouts of the P*R, after each device
  call (the runner's held-out progress; an evaluator without the keyword is called without it).

:func:`sim_evaluator` binds ``jaxwalk.sim.evaluate`` (the closed-loop MJX rollouts of the library)
to a job; :func:`analytic_evaluator` is a cheap pure-JAX stand-in for tests and
``jaxwalk tune --evaluator analytic``.
"""

from __future__ import annotations

import importlib
from typing import Callable, Optional

import numpy as np

from jaxwalk import metrics as M
from jaxwalk.servo import DEFAULT_SERVO
from tuning.job import Job
from tuning.space import SearchSpace

SIM_CONTRACT = ("jaxwalk.sim.evaluate(params_batch, scenarios, key, *, controller, robot, differentiable=False, "
                "chunk=None) "
                "-> jaxwalk.metrics.Outcome of (P, R) arrays (or a scalar loss when differentiable=True); "
                "see tuning/evaluators.py")


def sim_evaluator(job: Job) -> Callable:
    """``jaxwalk.sim.evaluate`` bound to the job's controller, robot variant, servo model and sole.

    Raises ``NotImplementedError`` if the ``jaxwalk.sim`` module found has no ``evaluate`` (the contract).
    """
    # JAX boundary: importing tuning loads no JAX; jaxwalk.sim (JAX, MJX) is loaded when a job is
    # bound to it, and looked up in sys.modules at that moment (a test stands in for it there)
    sim = importlib.import_module("jaxwalk.sim")
    fn = getattr(sim, "evaluate", None)
    if not callable(fn):
        raise NotImplementedError(f"jaxwalk.sim has no evaluate(): the tuning runner needs {SIM_CONTRACT}. "
                                  "Use --evaluator analytic to exercise the tuning pipeline meanwhile.")

    chunk = job.generation_batch  # the held-out comparison runs in calls of this size and reuses its program

    # only what differs from jaxwalk.sim's defaults (evaluators written before the keys existed keep working)
    sv = {k: v for k, v, d in (("servo", job.servo, DEFAULT_SERVO), ("sole", job.sole, "rubber"),
                               ("physics", getattr(job, "physics", "jax"), "jax")) if v != d}
    if any(s.path.startswith("gait.") for s in job.search):  # the GPG's stair options per candidate
        sv["gait_from_params"] = True

    def evaluate(params, scenarios, key, differentiable: bool = False, progress=None):
        if differentiable:
            return fn(params, scenarios, key, controller=job.controller, robot=job.robot, differentiable=True, **sv)
        kw = {} if progress is None else {"progress": progress}  # (done, total) rollouts after each device call
        return fn(params, scenarios, key, controller=job.controller, robot=job.robot, chunk=chunk, **kw, **sv)

    return evaluate


def analytic_evaluator(space: SearchSpace, *, optimum=None, curvature=None, noise: float = 0.02,
                       fall_level: float = 0.35, scenario_difficulty: float = 0.05, horizon: float = 10.0,
                       nan_if: Optional[Callable] = None, grad_scale: float = 1.0, grad_nan: bool = False,
                       interaction: float = 0.0) -> Callable:
    """A noisy quadratic in the searched leaves mapped onto Outcome fields (pure JAX, cheap).

    With ``u`` the unit coordinates of a candidate, ``f(u) = sum_i c_i (u_i - t_i)^2`` (``t`` =
    ``optimum``, default 0.3 in every coordinate; ``c`` = ``curvature``, default 1) and per rollout
    ``e_r = f + noise N(0, 1) + scenario_difficulty * scenario_index`` (the noise comes from ``key``
    only: common random numbers); ``interaction`` > 0 scales ``f`` by ``1 + interaction z_r`` (``z_r``
    standard normal from ``key``: how much a gain error costs depends on the world, so two
    candidates' difference varies over the rollouts, as in the simulator; 0 (default): it does not,
    and every paired interval has zero width). A rollout falls when ``e_r >= fall_level``; the ZMP margin is
    ``0.09 - 0.2 e_r`` m, CoB RMS error ``0.005 + 0.05 |e_r|`` m, landing peak ``500 + 1500 |e_r|`` N,
    time at the torque limit ``0.5 max(e_r - 0.2, 0)`` s, etc. ``nan_if(u) -> (P,) bool`` marks
    candidates whose rollouts come back all-NaN *with success = True* (a broken simulator; the
    objective must still rank them last). The differentiable variant returns ``f(u)`` plus the
    mean noise; ``grad_scale`` != 1 or ``grad_nan`` corrupt its gradient (custom JVP) to exercise
    the gradient check and the non-finite refusal.
    """
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    import jax.numpy as jnp

    d = space.d
    t = np.full(d, 0.3) if optimum is None else np.asarray(optimum, np.float64)
    c = np.ones(d) if curvature is None else np.asarray(curvature, np.float64)
    lo, hi, lg = space.lower, space.upper, space.log

    def unit(v):
        safe_lo = np.where(lg, lo, 1.0)
        ratio = np.log(np.where(lg, hi / safe_lo, 2.0))
        vl = jnp.log(jnp.maximum(jnp.where(lg, v, 1.0), 1e-30) / safe_lo) / ratio
        return jnp.where(lg, vl, (v - lo) / (hi - lo))

    @jax.custom_jvp
    def quad(u):
        return jnp.sum(c * (u - t) ** 2, axis=-1)

    @quad.defjvp
    def _quad_jvp(primals, tangents):
        (u,), (du,) = primals, tangents
        g = 2.0 * c * (u - t) * (jnp.nan if grad_nan else grad_scale)
        return quad(u), jnp.sum(g * du, axis=-1)

    def evaluate(params, scenarios, key, differentiable: bool = False, progress=None):
        R = scenarios.n_rollouts
        sidx = jnp.asarray(scenarios.rollout_scenario(), jnp.float32)
        e = noise * jax.random.normal(key, (R,)) + scenario_difficulty * sidx
        u = unit(jnp.asarray(space.values_of(params), jnp.float32))
        if differentiable:
            if u.ndim != 1:
                raise ValueError(f"differentiable=True takes one parameter set (no candidate axis), got {u.shape}")
            return quad(u) + jnp.mean(e)
        if interaction:
            z = jax.random.normal(jax.random.fold_in(key, 1), (R,))
            f = quad(u)[:, None] * (1.0 + interaction * z[None, :]) + e[None, :]  # (P, R)
        else:
            f = quad(u)[:, None] + e[None, :]  # (P, R)
        success = f < fall_level
        duration = jnp.where(success, horizon, horizon * jnp.clip(1.0 - f, 0.05, 1.0))
        fields = dict(
            success=success, failure=jnp.where(success, M.FAIL_NONE, M.FAIL_FALL).astype(jnp.int32),
            fall_time=jnp.where(success, jnp.inf, duration), min_zmp_margin=0.09 - 0.2 * f,
            cob_rms_error=0.005 + 0.05 * jnp.abs(f), peak_landing_fz=500.0 + 1500.0 * jnp.abs(f),
            peak_torque=40.0 + 100.0 * jnp.abs(f), time_at_torque_limit=0.5 * jnp.maximum(f - 0.2, 0.0),
            distance=0.9 * duration / horizon, duration=duration, max_tilt=0.01 + 0.3 * jnp.abs(f),
            time_over_continuous=0.3 * jnp.maximum(f - 0.25, 0.0))
        # Outcome fields this stand-in does not model are 0
        out = M.Outcome(**{k: fields.get(k, jnp.zeros_like(f)) for k in M.Outcome._fields})
        if nan_if is not None:
            bad = jnp.asarray(nan_if(u))[:, None]
            out = out._replace(**{k: jnp.where(bad, jnp.nan, getattr(out, k)) for k in M.Outcome._fields
                                  if k not in ("success", "failure")},
                               success=out.success | bad, failure=jnp.where(bad, M.FAIL_NONE, out.failure))
        if progress is not None:
            progress(int(np.shape(out.success)[0]) * R, int(np.shape(out.success)[0]) * R)
        return jax.tree_util.tree_map(np.asarray, out)

    return evaluate


def make(name: str, job: Job, space: SearchSpace) -> Callable:
    """Evaluator by name: ``"sim"`` (:func:`sim_evaluator`) or ``"analytic"`` (:func:`analytic_evaluator`)."""
    if name == "sim":
        return sim_evaluator(job)
    if name == "analytic":
        return analytic_evaluator(space)
    raise ValueError(f"unknown evaluator {name!r}; expected 'sim' or 'analytic'")
