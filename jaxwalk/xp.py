"""Array-namespace dispatch: one source of truth for maths that runs under JAX and NumPy.

Controller and kinematics maths is written once against an array namespace ``xp``. Under
``jax.jit``/``vmap``/``grad`` the inputs are JAX arrays or tracers and ``xp`` is ``jax.numpy``;
in :mod:`jaxwalk.runtime` on the robot's PC the inputs are NumPy arrays and ``xp`` is NumPy, and
JAX is never imported. Shared code must only use the common subset of both namespaces (no
``.at[]`` updates, no in-place mutation, ``xp.where`` instead of Python branches on values).
"""

from __future__ import annotations

import math
import sys
import types
from typing import Any

import numpy as np


def is_jax(x: Any) -> bool:
    """True for JAX arrays and tracers, without importing JAX."""
    if "jax" not in sys.modules:
        return False
    return type(x).__module__.split(".")[0] in ("jax", "jaxlib")


def namespace(*arrays: Any):
    """``jax.numpy`` if any argument (or pytree leaf of a tuple/list/dict) is a JAX array, else NumPy."""
    if "jax" not in sys.modules:  # fast path (NumPy runtime): no JAX array can exist
        return np
    stack = list(arrays)
    while stack:
        a = stack.pop()
        if isinstance(a, (tuple, list)):
            stack.extend(a)
        elif isinstance(a, dict):
            stack.extend(a.values())
        elif hasattr(a, "__dataclass_fields__"):
            stack.extend(getattr(a, f) for f in a.__dataclass_fields__)
        elif is_jax(a):
            import jax.numpy as jnp  # JAX boundary: a JAX array exists, so JAX is loaded; the NumPy runtime never gets here

            return jnp
    return np


# ---------------------------------------------------------------- light NumPy namespace for the runtime
# The NumPy runtime evaluates the controller on (3,)-sized arrays and scalars, where NumPy's fixed
# per-call cost (np.stack ~7 us, np.where ~3 us, np.cross ~30 us) dominates. `fast_namespace`
# returns jax.numpy unchanged for JAX inputs and, for NumPy inputs, `npfast`: the NumPy module with
# a few functions replaced by cheaper implementations of the same result (same values, shapes and,
# except where noted, dtypes). Shared maths uses it exactly as it uses numpy. Float scalars (NumPy
# float64 or Python float) go through :mod:`math` in the unary/binary functions below, where a NumPy
# ufunc costs ~0.3-1.3 us per scalar call; the result is then a Python float (same float64 value up
# to libm rounding).
_ndarray = np.ndarray
_SCALAR_BOOL = (bool, np.bool_)
_F64 = np.dtype(np.float64)
_F64S = np.float64
_NPBOOL, _NP_TRUE, _NP_FALSE = np.bool_, np.True_, np.False_
_mcos, _msin, _matan2 = math.cos, math.sin, math.atan2
_BOOL = np.dtype(bool)
# dtypes whose 1-D arrays `components` gives as Python scalars (float, bool, int)
_PY_DTYPES = frozenset([_F64, _BOOL] + [np.dtype(t) for t in (np.int8, np.int16, np.int32, np.int64)])
_count_nonzero = np.count_nonzero


def _stack(arrays, axis=0):
    """np.stack for equal-shape inputs: np.array of the list (C, no per-element Python wrapper)."""
    if axis == 0:
        return np.array(arrays)
    a0 = arrays[0]
    t0 = type(a0)
    if t0 is float or t0 is _F64S or t0 is int or t0 is bool:  # np.ndim(float) costs ~1.5 us
        nd = 0
    else:
        nd = a0.ndim if isinstance(a0, (_ndarray, np.generic)) else np.ndim(a0)
    if nd == 0 and axis == -1:
        return np.array(arrays)
    if nd == 1 and axis in (1, -1):
        return np.array(arrays).T
    return np.stack(arrays, axis=axis)


def _where(cond, x, y):
    """np.where; a scalar condition selects ``x`` or ``y`` itself when both are scalars or when both
    are arrays of one shape and dtype (no broadcast needed). Scalars keep their own type there
    (``where(c, 0, 1.5)`` may return the int 0), which arithmetic does not see."""
    if type(cond) in _SCALAR_BOOL:
        tx, ty = type(x), type(y)
        if tx is _ndarray or ty is _ndarray:
            if tx is ty and x.shape == y.shape and x.dtype == y.dtype:
                return x if cond else y
        else:
            return x if cond else y
    return np.where(cond, x, y)


def _clip(x, lo, hi):
    """``minimum(maximum(x, lo), hi)`` (np.clip for lo <= hi; NaN propagates as in np.clip)."""
    if type(x) is _ndarray or type(lo) is _ndarray or type(hi) is _ndarray:
        return np.minimum(np.maximum(x, lo), hi)
    m = lo if x < lo else x
    return hi if m > hi else m


def _cross(a, b):
    """np.cross of two (3,) vectors written out; other shapes go to np.cross."""
    if type(a) is _ndarray and type(b) is _ndarray and a.shape == (3,) and b.shape == (3,):
        a0, a1, a2 = a[0], a[1], a[2]
        b0, b1, b2 = b[0], b[1], b[2]
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    return np.cross(a, b)


def _any(a, axis=None):
    """np.any; for a whole bool array ``count_nonzero`` (~0.5 us against ~1.9 us), a bool scalar as is."""
    t = type(a)
    if axis is None:
        if t is _ndarray and a.dtype is _BOOL:
            return _NP_TRUE if _count_nonzero(a) else _NP_FALSE
        if t is _NPBOOL:
            return a
        if t is bool:
            return _NP_TRUE if a else _NP_FALSE
    return np.any(a, axis=axis)


def _all(a, axis=None):
    """np.all; for a whole bool array ``count_nonzero`` (~0.5 us against ~1.9 us), a bool scalar as is."""
    t = type(a)
    if axis is None:
        if t is _ndarray and a.dtype is _BOOL:
            return _NP_TRUE if _count_nonzero(a) == a.size else _NP_FALSE
        if t is _NPBOOL:
            return a
        if t is bool:
            return _NP_TRUE if a else _NP_FALSE
    return np.all(a, axis=axis)


def _sum(a, axis=None):
    return a.sum() if axis is None and type(a) is _ndarray else np.sum(a, axis=axis)


def _swapaxes(a, axis1, axis2):
    return a.swapaxes(axis1, axis2) if type(a) is _ndarray else np.swapaxes(a, axis1, axis2)


def _scalar_math(np_f, m_f, lo=-math.inf, hi=math.inf):
    """``np_f`` with a :mod:`math` fast path for a float scalar inside ``[lo, hi]`` (the domain where
    ``m_f`` does not raise; NaN, inf and out-of-domain values go to NumPy, which returns nan)."""
    def f(x, *args, **kw):
        t = type(x)
        if (t is float or t is _F64S) and lo <= x <= hi and not args and not kw:
            return m_f(x)
        return np_f(x, *args, **kw)

    f.__name__, f.__doc__ = np_f.__name__, f"np.{np_f.__name__}; a Python float for a float scalar (math)."
    return f


def _arctan2(y, x):
    """np.arctan2; ``math.atan2`` (a Python float, ~10x cheaper) for two float scalars."""
    ty, tx = type(y), type(x)
    if (ty is float or ty is _F64S) and (tx is float or tx is _F64S):
        return _matan2(y, x)
    return np.arctan2(y, x)


def _minimum(a, b):
    """np.minimum; for two float scalars written out (NaN propagates as in NumPy)."""
    ta, tb = type(a), type(b)
    if (ta is float or ta is _F64S) and (tb is float or tb is _F64S):
        return a if a <= b else (b if b < a else a + b)
    return np.minimum(a, b)


def _maximum(a, b):
    """np.maximum; for two float scalars written out (NaN propagates as in NumPy)."""
    ta, tb = type(a), type(b)
    if (ta is float or ta is _F64S) and (tb is float or tb is _F64S):
        return a if a >= b else (b if b > a else a + b)
    return np.maximum(a, b)


def _abs(x):
    t = type(x)
    return abs(x) if t is float or t is _F64S else np.abs(x)


npfast = types.ModuleType("jaxwalk.xp.npfast", "NumPy with call-overhead-light stack/where/clip/cross/any/all/sum "
                          "and math-module scalar paths for arctan2/sqrt/sin/cos/arcsin/arccos/abs/minimum/maximum")
npfast.__dict__.update({k: v for k, v in np.__dict__.items() if not k.startswith("__")})
npfast.__getattr__ = lambda name: getattr(np, name)  # lazily loaded NumPy attributes (PEP 562)
npfast.stack, npfast.where, npfast.clip, npfast.cross = _stack, _where, _clip, _cross
npfast.any, npfast.all, npfast.sum, npfast.swapaxes = _any, _all, _sum, _swapaxes
npfast.arctan2, npfast.abs, npfast.minimum, npfast.maximum = _arctan2, _abs, _minimum, _maximum
npfast.sqrt = _scalar_math(np.sqrt, math.sqrt, 0.0)
npfast.sin, npfast.cos = _scalar_math(np.sin, math.sin, -1e300, 1e300), _scalar_math(np.cos, math.cos, -1e300, 1e300)
npfast.arcsin = _scalar_math(np.arcsin, math.asin, -1.0, 1.0)
npfast.arccos = _scalar_math(np.arccos, math.acos, -1.0, 1.0)


def fast_namespace(*arrays: Any):
    """:func:`namespace`, with :data:`npfast` in place of NumPy (the controller's NumPy runtime)."""
    if "jax" not in sys.modules:
        return npfast
    xp = namespace(*arrays)
    return npfast if xp is np else xp


def components(x, n: int):
    """``(x[..., 0], ..., x[..., n-1])``; for a 1-D NumPy array ``x[i]`` (NumPy scalars, whose
    arithmetic is ~10x cheaper than on the 0-d arrays ``x[..., i]`` gives), as Python floats for
    float64 (the same IEEE values, ~3x cheaper again) and Python bools/ints for bool and integer
    arrays (a NumPy bool scalar combined with a Python bool by ``&``/``|`` costs ~1.2 us against
    ~0.02 us for two of one kind, so the runtime keeps one kind: Python's); a tuple is taken as
    components already. Use :func:`logical_not`, never ``~``, on such a bool (``~True == -2``).
    Python floats raise on a division by zero
    and on ``**`` overflow where NumPy returns inf: guard divisions with ``where`` (as JAX code
    must anyway, for its gradients)."""
    tx = type(x)
    if tx is tuple:  # already components (the ``*_c`` functions of jaxwalk.balance)
        return x if len(x) == n else x[:n]
    if tx is _ndarray and x.ndim == 1:
        if x.dtype in _PY_DTYPES:  # Python float / bool / int
            v = x.tolist()
            return tuple(v) if len(v) == n else tuple(v[:n])
        if n == 3:
            return x[0], x[1], x[2]
        if n == 2:
            return x[0], x[1]
        return tuple([x[i] for i in range(n)])
    return tuple([x[..., i] for i in range(n)])


def cos_sin_components(x, n: int):
    """``(cos x[..., 0..n-1], sin x[..., 0..n-1])``; for a 1-D float64 NumPy array computed with
    :mod:`math` on Python floats (same IEEE float64 values up to libm rounding, ~10x cheaper); a
    tuple is taken as the components already (see :func:`components`)."""
    tx = type(x)
    if tx is tuple:
        if n == 3:
            a, b, c = x[0], x[1], x[2]
            ta, tb, tc = type(a), type(b), type(c)
            if (ta is float or ta is _F64S) and (tb is float or tb is _F64S) and (tc is float or tc is _F64S):
                try:
                    return (_mcos(a), _mcos(b), _mcos(c)), (_msin(a), _msin(b), _msin(c))
                except ValueError:  # inf
                    pass
        xp = fast_namespace(*x)
        return tuple([xp.cos(a) for a in x[:n]]), tuple([xp.sin(a) for a in x[:n]])
    if tx is _ndarray and x.ndim == 1 and x.dtype == _F64:
        try:
            if n == 3:
                a, b, c = x.tolist()
                return (_mcos(a), _mcos(b), _mcos(c)), (_msin(a), _msin(b), _msin(c))
            v = x.tolist()
            return tuple([_mcos(a) for a in v]), tuple([_msin(a) for a in v])
        except ValueError:  # inf: NumPy gives nan (with a warning)
            pass
    xp = fast_namespace(x)
    return components(xp.cos(x), n), components(xp.sin(x), n)


def logical_not(x):
    """``~x`` for booleans; for a NumPy/Python bool scalar without the ufunc (~0.8 us -> ~0.05 us),
    of the same kind (``not x`` for a Python bool: ``~True`` is the int -2)."""
    t = type(x)
    if t is bool:
        return not x
    if t is _NPBOOL:
        return _NP_FALSE if x else _NP_TRUE
    return ~x


def as_int32(x):
    """``xp.int32(x)``: an int32 array/scalar; for a Python int or bool (the runtime's scalars, see
    :func:`components`) the Python int itself (comparisons then give Python bools)."""
    t = type(x)
    if t is int or t is bool:
        return int(x)
    xp = fast_namespace(x)
    return xp.int32(x)


def python_scalars(tree):
    """``tree`` (nested NamedTuples / tuples) with every 0-d float64, bool or integer NumPy array or
    scalar replaced by the Python scalar of the same value (the NumPy runtime's scalar kinds, see
    :func:`components`); other leaves unchanged. NumPy only (JAX trees are returned as they are)."""
    t = type(tree)
    if t is _ndarray:
        return tree.item() if tree.ndim == 0 and tree.dtype in _PY_DTYPES else tree
    if isinstance(tree, np.generic):
        return tree.item() if tree.dtype in _PY_DTYPES else tree
    if isinstance(tree, tuple):
        vals = [python_scalars(v) for v in tree]
        return t(*vals) if hasattr(tree, "_fields") else t(vals)
    return tree


def entry(m, i: int, j: int):
    """``m[..., i, j]`` (``m[i, j]``, a NumPy scalar, for a 2-D NumPy array; a Python float for
    float64, see :func:`components`)."""
    if type(m) is _ndarray and m.ndim == 2:
        return m.item(i, j) if (m.dtype is _F64 or m.dtype == _F64) else m[i, j]
    return m[..., i, j]


def component(x, i: int):
    """``x[..., i]`` (for a 1-D NumPy array ``x[i]``: a Python float/bool/int for float64, bool and
    integer arrays as in :func:`components`, else a NumPy scalar)."""
    if type(x) is _ndarray and x.ndim == 1:
        return x.item(i) if x.dtype in _PY_DTYPES else x[i]
    return x[..., i]


def stack_rows(rows):
    """``xp.stack([xp.stack(row) for row in rows])``: a (n, m, ...) array from n rows of m scalars (or
    equal-shape arrays); one ``np.array`` call for NumPy inputs."""
    xp = fast_namespace(rows)
    if xp is npfast:
        return np.array(rows)
    return xp.stack([xp.stack(list(r)) for r in rows])


def row_components(m, n: int):
    """``(components(m[..., 0, :], n), components(m[..., 1, :], n), ...)``; for a 2-D float64 NumPy
    array one ``tolist`` (rows of Python floats)."""
    if type(m) is _ndarray and m.ndim == 2 and m.dtype == _F64 and m.shape[1] == n:
        return tuple([tuple(r) for r in m.tolist()])
    return tuple([components(m[..., i, :], n) for i in range(m.shape[-2])])


def stack_as(values, dtype, axis=-1):
    """``xp.asarray(xp.stack(values, axis), dtype=dtype)``; one ``np.array(values, dtype)`` call for
    NumPy scalars (the JAX expression is unchanged)."""
    xp = fast_namespace(values)
    if xp is npfast and axis in (0, -1):
        v0 = values[0]
        if type(v0) is not _ndarray or v0.ndim == 0:
            return np.array(values, dtype=dtype)
    return xp.asarray(xp.stack(values, axis=axis), dtype=dtype)
