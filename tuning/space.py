"""Search space: the normalised box [0, 1]^d <-> the searched leaves of :class:`jaxwalk.params.Params`.

Coordinate ``u_i`` of dimension ``i`` with bounds ``[lo, hi]`` maps to the leaf value

* linear: ``v = lo + u (hi - lo)``,
* log:    ``v = lo (hi / lo)^u``  (``lo > 0``),

and back. Every decoded value is clipped into ``[lo, hi]`` *after* the cast to the evaluation
dtype (the float32 nearest to a float64 bound may lie outside it: the bounds are first rounded
inward), so no candidate can be evaluated outside its declared bounds. Optimizers work in
``u``-space; :func:`repair` maps their samples into the box (reflection or clipping).

:meth:`SearchSpace.params_batch` builds the Params handed to the evaluator with a leading
candidate axis ``P`` on **every** leaf (searched leaves take the candidates' values, the others the
preset's broadcast), so the evaluator can ``jax.vmap`` over axis 0 of the whole tree.
"""

from __future__ import annotations

from typing import NamedTuple, Optional, Tuple

import numpy as np

from jaxwalk import params as JP
from jaxwalk.xp import namespace
from tuning.job import Job, parse_path


class Dim(NamedTuple):
    name: str  # as in the job: "balance.foot_roll_gyro_p_gain", "joint_feedback.p[3]"
    leaf: Tuple[str, str]  # (group, field)
    index: Optional[int]  # element of an array leaf
    lower: float
    upper: float
    log: bool
    init: Optional[float]


def repair(u, mode: str = "reflect"):
    """Map points into [0, 1]^d: ``reflect`` mirrors at the faces (period 2), ``clip`` projects."""
    xp = namespace(u)
    if mode == "clip":
        return xp.clip(u, 0.0, 1.0)
    if mode != "reflect":
        raise ValueError(f"unknown boundary mode {mode!r}; expected 'reflect' or 'clip'")
    w = xp.mod(u, 2.0)
    return xp.clip(xp.where(w > 1.0, 2.0 - w, w), 0.0, 1.0)


def _inward(lo: float, hi: float, dtype) -> Tuple[np.generic, np.generic]:
    """The dtype values nearest to [lo, hi] that lie inside it."""
    a, b = dtype(lo), dtype(hi)
    if float(a) < lo:
        a = np.nextafter(a, dtype(np.inf))
    if float(b) > hi:
        b = np.nextafter(b, dtype(-np.inf))
    return a, b


class SearchSpace:
    """The searched dimensions of a job and the preset their un-searched neighbours come from."""

    def __init__(self, dims, base: JP.Params, dtype: str = "float32"):
        self.dims = tuple(dims)
        self.base = JP.as_arrays(base, np.float64)
        self.dtype = np.dtype(dtype)
        t = self.dtype.type
        self.lower = np.array([d.lower for d in self.dims], np.float64)
        self.upper = np.array([d.upper for d in self.dims], np.float64)
        self.log = np.array([d.log for d in self.dims], bool)
        inw = [_inward(d.lower, d.upper, t) for d in self.dims]
        self.lower_eval = np.array([a for a, _ in inw], self.dtype)
        self.upper_eval = np.array([b for _, b in inw], self.dtype)

    @classmethod
    def from_job(cls, job: Job) -> "SearchSpace":
        dims = []
        for s in job.search:
            leaf, index = parse_path(s.path)
            dims.append(Dim(s.path, leaf, index, s.lower, s.upper, s.scale == "log", s.init))
        return cls(dims, JP.default_params(job.preset), job.dtype)

    @property
    def d(self) -> int:
        return len(self.dims)

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(d.name for d in self.dims)

    # -------------------------------------------------------------------------- u <-> values
    def to_values(self, u):
        """(..., d) unit coordinates -> (..., d) leaf values (float64 for NumPy, traced dtype for JAX)."""
        xp = namespace(u)
        lo, hi = xp.asarray(self.lower), xp.asarray(self.upper)
        if xp is np:
            u = np.asarray(u, np.float64)
        else:
            lo, hi = lo.astype(u.dtype), hi.astype(u.dtype)
        lin = lo + u * (hi - lo)
        # the log branch is evaluated for every dim: keep it finite (and its gradient) on linear dims
        safe_lo = xp.where(xp.asarray(self.log), lo, 1.0)
        safe_hi = xp.where(xp.asarray(self.log), hi, 2.0)
        lg = safe_lo * (safe_hi / safe_lo) ** u
        return xp.where(xp.asarray(self.log), lg, lin)

    def to_unit(self, values):
        """(..., d) leaf values -> unit coordinates (inverse of :meth:`to_values`)."""
        v = np.asarray(values, np.float64)
        lin = (v - self.lower) / (self.upper - self.lower)
        with np.errstate(divide="ignore", invalid="ignore"):
            lg = np.log(np.maximum(v, 1e-300) / self.lower) / np.log(self.upper / self.lower)
        return np.where(self.log, lg, lin)

    def eval_values(self, u):
        """Leaf values in the evaluation dtype, clipped into the (inward-rounded) bounds."""
        xp = namespace(u)
        v = self.to_values(u)
        if xp is np:
            return np.clip(v.astype(self.dtype), self.lower_eval, self.upper_eval)
        return xp.clip(v, xp.asarray(self.lower_eval, v.dtype), xp.asarray(self.upper_eval, v.dtype))

    def initial_unit(self) -> np.ndarray:
        """Start point: each dimension's ``init``, else the preset value clipped into the bounds."""
        vals = []
        for d in self.dims:
            v = d.init
            if v is None:
                leaf = np.asarray(getattr(getattr(self.base, d.leaf[0]), d.leaf[1]))
                v = float(leaf if d.index is None else leaf[d.index])
            vals.append(min(max(v, d.lower), d.upper))
        return np.clip(self.to_unit(np.array(vals)), 0.0, 1.0)

    # -------------------------------------------------------------------------- Params
    def params_batch(self, u) -> JP.Params:
        """(P, d) unit coordinates -> Params with a leading axis P on every leaf (NumPy, self.dtype)."""
        u = np.atleast_2d(np.asarray(u, np.float64))
        if u.shape[-1] != self.d:
            raise ValueError(f"candidates have {u.shape[-1]} coordinates, the search space has {self.d}")
        vals = self.eval_values(u)
        P = u.shape[0]
        groups = {}
        for g in JP.Params._fields:
            sub = getattr(self.base, g)
            groups[g] = {f: np.broadcast_to(np.asarray(getattr(sub, f), self.dtype),
                                            (P,) + np.shape(getattr(sub, f))).copy() for f in sub._fields}
        for i, d in enumerate(self.dims):
            leaf = groups[d.leaf[0]][d.leaf[1]]
            if d.index is None:
                leaf[:] = vals[:, i]
            else:
                leaf[:, d.index] = vals[:, i]
        return JP.Params(**{g: type(getattr(self.base, g))(**groups[g]) for g in JP.Params._fields})

    def params_export(self, u) -> JP.Params:
        """One Params for export: the preset's exact float64 leaves, the searched leaves set to the
        values that were evaluated (``eval_values`` in the job dtype, then widened to float64)."""
        vals = np.asarray(self.eval_values(np.asarray(u, np.float64)[None]), np.float64)[0]
        groups = {g: {f: np.array(getattr(getattr(self.base, g), f), np.float64)
                      for f in getattr(self.base, g)._fields} for g in JP.Params._fields}
        for i, d in enumerate(self.dims):
            if d.index is None:
                groups[d.leaf[0]][d.leaf[1]] = np.array(vals[i])
            else:
                groups[d.leaf[0]][d.leaf[1]][d.index] = vals[i]
        return JP.Params(**{g: type(getattr(self.base, g))(**groups[g]) for g in JP.Params._fields})

    def params_single(self, u) -> JP.Params:
        """(d,) unit coordinates (JAX, traceable: for ``jax.grad``) -> one Params (no candidate axis)."""
        import jax.numpy as jnp  # JAX boundary: importing tuning loads no JAX (tuning/__init__.py)

        vals = self.eval_values(u)
        dt = vals.dtype
        groups = {g: {f: jnp.asarray(getattr(getattr(self.base, g), f), dt)
                      for f in getattr(self.base, g)._fields} for g in JP.Params._fields}
        for i, d in enumerate(self.dims):
            cur = groups[d.leaf[0]][d.leaf[1]]
            groups[d.leaf[0]][d.leaf[1]] = vals[i] if d.index is None else cur.at[d.index].set(vals[i])
        return JP.Params(**{g: type(getattr(self.base, g))(**groups[g]) for g in JP.Params._fields})

    def values_of(self, params: JP.Params):
        """The searched leaf values of a Params (batched: (P, d); single: (d,)). NumPy or JAX."""
        cols = []
        for d in self.dims:
            leaf = getattr(getattr(params, d.leaf[0]), d.leaf[1])
            cols.append(leaf if d.index is None else leaf[..., d.index])
        xp = namespace(*cols)
        return xp.stack([xp.asarray(c) for c in cols], axis=-1)

    def check_inside(self, params: JP.Params) -> None:
        """Raise if any searched leaf of a batch lies outside its declared bounds (or is not finite)."""
        v = np.asarray(self.values_of(params), np.float64)
        bad = ~np.isfinite(v) | (v < self.lower) | (v > self.upper)
        if np.any(bad):
            p, i = np.argwhere(bad)[0]
            d = self.dims[i]
            raise AssertionError(f"candidate {p}: {d.name} = {float(v[p, i])!r} lies outside its bounds "
                                 f"[{d.lower}, {d.upper}]")

    def as_dict(self, values) -> dict:
        return {d.name: float(v) for d, v in zip(self.dims, np.asarray(values, np.float64))}

    def preset_values(self, preset: str) -> dict:
        """The searched leaves' values in a preset (for the comparison table)."""
        p = JP.as_arrays(JP.default_params(preset), np.float64)
        return self.as_dict(self.values_of(p))
