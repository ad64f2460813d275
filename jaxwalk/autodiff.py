"""Reverse-mode derivatives through MJX's constraint solver (issue 21 item 5).

MJX's Newton solve (``mujoco/mjx/_src/solver.py``, ``solve``) iterates with ``jax.lax.while_loop``
(stop when ``solver_niter >= opt.iterations`` or the improvement / gradient falls below
``opt.tolerance``); reverse mode (``jax.grad``) cannot pass a ``while_loop``. Its line search already runs
as ``_while_loop_scan`` (a ``lax.scan`` of ``max_iter`` steps whose body is ``lax.cond(cond, body,
identity)``: once the condition fails the remaining steps are no-ops), which reverse mode passes. Inside
:func:`reverse_mode_solver` the solve's ``while_loop`` is that same construction with ``max_iter =
opt.iterations``: the loop stops at the same iteration for the same reason, so the physics is the
shipped physics (checked: ``tests/test_autodiff.py`` compares rollouts with and without it), and
``jax.grad`` differentiates the iterations that ran (unrolled differentiation of the 3-iteration
solve, not the implicit derivative of a converged solution: at the 3-iteration cap the solve is not
converged, and the derivative of what the simulator computes is the one the loss has).

Only the solver module's name ``jax`` is swapped, only while a function is traced inside the context;
every other ``while_loop`` (jaxwalk's, MJX's elsewhere) is untouched.
"""

from __future__ import annotations

import contextlib
import threading

import jax
from mujoco.mjx._src import solver  # MJX's constraint solver: its module-level name `jax` is what we swap

_LOCK = threading.Lock()


class _Lax:
    """``jax.lax`` with ``while_loop`` as the solver's scan (every other attribute is jax.lax's)."""

    def __init__(self, max_iter: int):
        self._max_iter = int(max_iter)

    def while_loop(self, cond_fun, body_fun, init_val):
        return solver._while_loop_scan(cond_fun, body_fun, init_val, self._max_iter)

    def __getattr__(self, name):
        return getattr(jax.lax, name)


class _Jax:
    """The ``jax`` module as the solver sees it inside :func:`reverse_mode_solver`."""

    def __init__(self, max_iter: int):
        self.lax = _Lax(max_iter)

    def __getattr__(self, name):
        return getattr(jax, name)


@contextlib.contextmanager
def reverse_mode_solver(iterations: int):
    """Trace MJX's constraint solve as a scan of ``iterations`` (the model's ``opt.iterations``) steps,
    so that ``jax.grad`` passes it. Use around the *tracing* of the function (a jit traced outside keeps
    the ``while_loop``)."""
    if int(iterations) < 1:
        raise ValueError(f"iterations={iterations}: the solver needs >= 1")
    with _LOCK:
        old = solver.jax
        solver.jax = _Jax(iterations)
        try:
            yield
        finally:
            solver.jax = old


__all__ = ["reverse_mode_solver"]
