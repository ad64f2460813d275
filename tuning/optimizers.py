"""Optimizers over the normalised box [0, 1]^d, as pure ``ask`` / ``tell`` functions on pytree states.

The evolution strategies are evosax's (R. T. Lange, "evosax: JAX-based Evolution Strategies",
arXiv:2212.04180; ``evosax==0.3.2``), behind one adapter, :class:`EvosaxES`:

========== ====================================== ==========================================================
kind       evosax class                           what it is
========== ====================================== ==========================================================
cmaes      ``evosax.algorithms.CMA_ES``           (mu/mu_w, lambda)-CMA-ES, Hansen arXiv:1604.00772 eqs. (38)-
                                                  (58), Table 1, with positive recombination weights only
sep_cmaes  ``evosax.algorithms.Sep_CMA_ES``       diagonal CMA-ES, Ros & Hansen 2008 (O(d) per sample: many
                                                  dimensions)
snes       ``evosax.algorithms.SNES``             separable natural ES, Wierstra et al. 2014 (JMLR 15), per-
                                                  dimension step sizes (many dimensions)
openai_es  ``evosax.algorithms.Open_ES``          Salimans et al. 2017 (arXiv:1703.03864): antithetic pairs,
                                                  centred ranks, gradient ``1/(P sigma) sum_i u_i z_i`` fed to
                                                  ``optax.adam(learning_rate)``, constant ``sigma = sigma0``
========== ====================================== ==========================================================

What the adapter adds to evosax (which searches R^d, minimises raw fitness and keeps jax arrays):

* **Box.** Every sample is repaired into [0, 1]^d (:func:`tuning.space.repair`, ``reflect`` or
  ``clip``) and ``tell`` gives evosax the *repaired* points ("Lamarckian" repair), so every told
  point is one that was evaluated. CMA-ES's new mean is a convex combination of told points and stays
  in the box; SNES's and OpenAI-ES's means are clipped into it after each update. The step size is
  kept in [1e-12, 1] (1 = the box's width; an assumption, not from the papers): ``std_min`` /
  ``std_max`` of evosax's CMA-ES params, a clip after SNES's update.
* **No active CMA.** evosax's CMA-ES gives the worst half negative weights by default (Hansen
  2016 eq. (53)); with the repaired points told, that fails on an optimum in a corner of the box
  (2-D, P = 8, 200 generations: the centre stays 0.09 from the corner and the step size sits at its
  bound 1, ``test_active_cmaes_fails_on_a_corner_optimum``), so ``use_negative_weights = False``:
  positive weights on the best half only, which reaches the corner to 1e-6.
* **Ranks, not fitness.** ``tell`` receives the candidates' ranks (0 = best, :func:`tuning.objective.ranks`
  or ``tied_ranks`` for OpenAI-ES) and hands them to evosax as the fitness; every strategy here is
  rank based, so only the order matters.
* **Failed candidates are masked.** A rank that is NaN or +-inf marks a failed candidate (the runner
  sends NaN for an invalid objective key): its shaped fitness is exactly 0, so its point takes no
  part in the update, and the valid ones are shaped as if it did not exist (CMA-ES: recombination
  weight of its rank among the valid; SNES: those utilities re-centred to sum 0 over the valid;
  OpenAI-ES: centred ranks over the valid). evosax's own shaping ranks NaN last instead, which gives
  a failed point a negative CMA-ES weight (``test_tuning_optimizers`` shows the difference). A
  generation without a valid candidate leaves the state unchanged.
* **Exact state.** The state is evosax's state dataclass with NumPy leaves (float32 / int32, as
  evosax computes them with JAX's default x64 off), checkpointed leaf by leaf with
  :func:`state_to_arrays`; the strategies run on the CPU device whatever the default device is, so a
  resumed run repeats the uninterrupted one bit for bit. All randomness comes from the JAX key passed
  to ``ask`` (the runner derives it from ``(seed, generation)``). evosax's ``best_solution`` /
  ``best_fitness`` fields hold ranks here and mean nothing; the runner tracks the best candidate.

:class:`GradientDescent` (``kind = "gradient"``) is no ES: ``optax.adam`` on the gradient of a
differentiable loss, projected into the box.
"""

from __future__ import annotations

import contextlib
import functools
from typing import Any, NamedTuple

import numpy as np

from tuning.space import repair

Array = Any

ES_KINDS = ("cmaes", "sep_cmaes", "snes", "openai_es")
STD_BOUNDS = (1e-12, 1.0)  # step size in box widths (assumption: no search step beyond the box's width)


def _normal(key, shape) -> np.ndarray:
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return np.asarray(jax.random.normal(key, shape), np.float64)


def _to_numpy_tree(tree):
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return jax.tree_util.tree_map(lambda a: np.asarray(a), tree)


def _on_cpu():
    """Run the strategy on the CPU device (the same numbers on a GPU machine and a CPU one): this
    process's (under ``jax.distributed`` ``jax.devices("cpu")[0]`` is process 0's)."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    try:
        return jax.default_device(jax.local_devices(backend="cpu")[0])
    except RuntimeError:  # JAX_PLATFORMS without cpu
        return contextlib.nullcontext()


# ------------------------------------------------------------------------------------------ fitness shaping
def _valid_ranks(fitness):
    """(ok, r): r = 0-based rank among the finite entries (ties averaged), failed entries after them."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    import jax.numpy as jnp

    ok = jnp.isfinite(fitness)
    return ok, jax.scipy.stats.rankdata(jnp.where(ok, fitness, jnp.inf)) - 1.0


def masked_weights(population, fitness, state, params):
    """CMA-ES / Sep-CMA-ES: ``w_i = weights[rank of i among the valid]``, 0 for a failed candidate."""
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    ok, r = _valid_ranks(fitness)
    return jnp.where(ok, params.weights[r.astype(jnp.int32)], 0.0)


def masked_centred_utilities(population, fitness, state, params):
    """SNES: the utilities of the valid candidates' ranks, minus their mean over the valid (sum 0), 0
    for a failed one (evosax's utilities already sum to 0 when every candidate is valid)."""
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    ok, r = _valid_ranks(fitness)
    u = jnp.where(ok, params.weights[r.astype(jnp.int32)], 0.0)
    n = jnp.maximum(jnp.sum(ok), 1)
    return jnp.where(ok, u - jnp.sum(u) / n, 0.0)


def masked_centred_ranks(population, fitness, state, params):
    """OpenAI-ES: ``u_i = r_i / (n_valid - 1) - 1/2`` over the valid (best -1/2), 0 for a failed one."""
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    ok, r = _valid_ranks(fitness)
    n = jnp.sum(ok)
    return jnp.where(ok & (n > 1), r / jnp.maximum(n - 1, 1) - 0.5, 0.0)


# ------------------------------------------------------------------------------------------ evosax adapter
@functools.lru_cache(maxsize=None)
def _strategy(kind: str, dim: int, population: int, sigma0=None, learning_rate=None):
    """One evosax strategy object per configuration (``sigma0`` / ``learning_rate``: OpenAI-ES only,
    they are baked into its ``std_schedule`` / optax optimizer): its jitted ask/tell compile once."""
    import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
    import optax
    from evosax.algorithms import CMA_ES, SNES, Open_ES, Sep_CMA_ES

    sol = jnp.zeros(dim)
    if kind == "cmaes":
        es = CMA_ES(population, sol, fitness_shaping_fn=masked_weights)
        es.use_negative_weights = False  # positive weights only: active CMA fails with box repair (module doc)
        return es
    if kind == "sep_cmaes":
        return Sep_CMA_ES(population, sol, fitness_shaping_fn=masked_weights)
    if kind == "snes":
        return SNES(population, sol, fitness_shaping_fn=masked_centred_utilities)
    if kind == "openai_es":
        return Open_ES(population, sol, use_antithetic_sampling=True, optimizer=optax.adam(learning_rate),
                       std_schedule=optax.constant_schedule(sigma0), fitness_shaping_fn=masked_centred_ranks)
    raise ValueError(f"unknown evolution strategy {kind!r}; expected one of {list(ES_KINDS)}")


class EvosaxES:
    """An evosax strategy searching [0, 1]^d: ``init(x0)``, ``ask(state, key) -> (X, aux)``,
    ``tell(state, aux, ranks) -> state`` (module docstring: box, ranks, masking, exact state)."""

    def __init__(self, kind: str, dim: int, population: int, sigma0: float = 0.25, learning_rate: float = 0.05,
                 boundary: str = "reflect"):
        n, lam = int(dim), int(population)
        if kind not in ES_KINDS:
            raise ValueError(f"unknown evolution strategy {kind!r}; expected one of {list(ES_KINDS)}")
        if n < 1 or lam < 2:
            raise ValueError(f"{kind} needs dim >= 1 and population >= 2, got dim={n}, population={lam}")
        if kind == "openai_es" and lam % 2:
            raise ValueError(f"openai_es needs an even population (antithetic pairs), got {lam}")
        repair(np.zeros(1), boundary)  # refuses an unknown boundary mode now, not at the first ask
        import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

        self.kind, self.n, self.P, self.sigma0, self.boundary = kind, n, lam, float(sigma0), boundary
        es_args = (float(sigma0), float(learning_rate)) if kind == "openai_es" else ()
        self.es = _strategy(kind, n, lam, *es_args)
        p = self.es.default_params
        if kind in ("cmaes", "sep_cmaes", "snes"):
            p = p.replace(std_init=jnp.asarray(self.sigma0, jnp.float32))
        if kind in ("cmaes", "sep_cmaes"):
            p = p.replace(std_min=STD_BOUNDS[0], std_max=STD_BOUNDS[1])
        self.params = p
        self._key0 = np.zeros(2, np.uint32)  # evosax's init/tell take a key these strategies do not use

    # -------------------------------------------------------------------------------------- ask / tell
    def init(self, x0):
        x0 = np.asarray(x0, np.float32).reshape(self.n)
        with _on_cpu():
            return self._finish(self.es.init(self._key0, x0, self.params))

    def ask(self, state, key):
        """``(X (P, d) float64 in [0, 1]^d, aux)``: X = repair(evosax sample) (float32 values)."""
        with _on_cpu():
            pop, asked = self.es.ask(np.asarray(key), state, self.params)
        x = repair(np.asarray(pop, np.float32), self.boundary).astype(np.float32)
        return x.astype(np.float64), (x, _to_numpy_tree(asked))

    def tell(self, state, aux, ranks):
        """The state after the candidates' ranks (0 = best; NaN / inf = failed, masked out)."""
        x, asked = aux
        r = np.asarray(ranks, np.float32)
        if r.shape != (self.P,):
            raise ValueError(f"tell needs {self.P} ranks, got shape {r.shape}")
        if not np.any(np.isfinite(r)):
            return state  # every candidate failed: nothing to learn from
        with _on_cpu():
            new, _ = self.es.tell(self._key0, x, r, asked, self.params)
        return self._finish(new)

    def _finish(self, state):
        """NumPy leaves (exact checkpoints, no weak types); SNES / OpenAI-ES means and SNES steps bounded."""
        s = _to_numpy_tree(state)
        if self.kind in ("snes", "openai_es"):
            s = s.replace(mean=np.clip(s.mean, np.float32(0), np.float32(1)))
        if self.kind == "snes":
            s = s.replace(std=np.clip(s.std, np.float32(STD_BOUNDS[0]), np.float32(STD_BOUNDS[1])))
        return s

    def center(self, state) -> np.ndarray:
        return repair(np.asarray(state.mean, np.float64), self.boundary)

    def summary(self, state) -> dict:
        std = np.asarray(state.std, np.float64)
        out = {"sigma": float(std.max())} if std.ndim else {"sigma": float(std)}
        if std.ndim:
            out["sigma_min"] = float(std.min())
        if self.kind in ("cmaes", "sep_cmaes"):
            D = np.asarray(state.D, np.float64)
            out["axis_ratio"] = float(D.max() / D.min())
        return out


# ------------------------------------------------------------------------------------------ gradient
class GradState(NamedTuple):
    theta: np.ndarray
    opt_state: Any
    generation: np.ndarray


class GradientDescent:
    """Projected ``optax.adam`` on [0, 1]^d: ``theta <- clip(theta + adam(grad), 0, 1)``."""

    def __init__(self, dim: int, learning_rate: float = 0.05):
        import optax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

        self.n = int(dim)
        self.tx = optax.adam(learning_rate)

    def init(self, x0) -> GradState:
        import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

        theta = np.asarray(x0, np.float64).reshape(self.n)
        return GradState(theta, _to_numpy_tree(self.tx.init(jnp.asarray(theta, jnp.float32))),
                         np.asarray(0, np.int64))

    def step(self, state: GradState, grad) -> GradState:
        import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)
        import optax

        g = np.asarray(grad, np.float64)
        if not np.all(np.isfinite(g)):
            raise FloatingPointError(f"refusing a non-finite gradient {g}")
        updates, opt_state = self.tx.update(jnp.asarray(g, jnp.float32), state.opt_state)
        theta = np.asarray(optax.apply_updates(jnp.asarray(state.theta, jnp.float32), updates), np.float64)
        return GradState(np.clip(theta, 0.0, 1.0), _to_numpy_tree(opt_state),
                         np.asarray(int(state.generation) + 1, np.int64))

    def center(self, state: GradState) -> np.ndarray:
        return np.clip(state.theta, 0.0, 1.0)

    def summary(self, state: GradState) -> dict:
        return {}


KINDS = ES_KINDS + ("gradient",)  # tuning.job.OPTIMIZERS names the same kinds


def make(job, dim: int):
    """The optimizer a job names (``optimizer.kind``, one of :data:`KINDS`)."""
    o = job.optimizer
    if o.kind == "gradient":
        return GradientDescent(dim, o.learning_rate)
    if o.kind in ES_KINDS:
        return EvosaxES(o.kind, dim, o.population, o.sigma0, o.learning_rate, o.boundary)
    raise ValueError(f"unknown optimizer kind {o.kind!r}; expected one of {list(KINDS)}")


# ------------------------------------------------------------------------------------------ checkpoint io
def state_to_arrays(state) -> list:
    """Flatten a state pytree to its NumPy leaves (exact, dtype preserved)."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    return [np.asarray(a) for a in jax.tree_util.tree_leaves(state)]


def state_from_arrays(template, arrays) -> Any:
    """Rebuild a state with the structure of ``template`` from :func:`state_to_arrays` leaves."""
    import jax  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

    leaves, treedef = jax.tree_util.tree_flatten(template)
    if len(leaves) != len(arrays):
        raise ValueError(f"checkpoint has {len(arrays)} optimizer arrays, this optimizer {len(leaves)}")
    for i, (a, b) in enumerate(zip(leaves, arrays)):
        if np.shape(a) != np.shape(b) or np.asarray(a).dtype != np.asarray(b).dtype:
            raise ValueError(f"checkpoint optimizer array {i} is {np.asarray(b).dtype} {np.shape(b)}, this optimizer's "
                             f"{np.asarray(a).dtype} {np.shape(a)}")
    return jax.tree_util.tree_unflatten(treedef, [np.asarray(b) for b in arrays])
