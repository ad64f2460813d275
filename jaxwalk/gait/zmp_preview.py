"""ZMP preview control (thesis Sec. 2.2, eq. 2.5-2.12; Kajita et al. 2003; ROBOTIS_STACK §2.1).

Cart-table model per horizontal axis (eq. 2.5-2.7), state ``x_k = [x, xdot, xddot]``, jerk input
``u_k``::

    x_{k+1} = A x_k + B u_k,    p_k = C x_k,   C = [1, 0, -H_com/g]          (2.6, 2.7)

The integral-type preview servo (eq. 2.12) minimises eq. (2.8) on the incremental augmented
system ``X_k = [e_k, dx_k]`` (Katayama), with ``Q = diag(Q_e, Q_x)``::

    u_k = -gi * sum_{j<=k} e_j - gx . x_k - sum_{j=1..N} gp[j-1] * p_ref(k+j),  e_j = p_j - p_ref_j

Weightings: ``"kajita"`` ``Q_x = 0`` (Fig. 2.6) and ``"robotis"`` ``Q = diag(Q_e, Q_e, Q_e, 0)``
(the robotis_math quirk that reproduces the robot's hard-coded table, ROBOTIS_STACK §2.1).

Gains are computed on the host (NumPy) by a structure-preserving doubling solution of the DARE;
the per-tick law :func:`preview_step` is written against ``xp`` (NumPy on the robot, JAX in the
simulator); :func:`preview_scan` runs a whole reference under ``lax.scan``.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import numpy as np

from jaxwalk.xp import namespace


class PreviewGains(NamedTuple):
    """Preview-servo gains in the convention of eq. (2.12) plus the model (eq. 2.7)."""

    gi: float  # integral gain on the ZMP error sum
    gx: np.ndarray  # (3,) state feedback
    gp: np.ndarray  # (N,) preview gains, gp[j-1] = G_p(j)
    A: np.ndarray  # (3, 3)
    B: np.ndarray  # (3,)
    C: np.ndarray  # (3,)
    P: np.ndarray  # (4, 4) DARE solution of the augmented system
    h_com: float
    dt: float


def cart_table_model(h_com: float, dt: float = 0.008, g: float = 9.81):
    """Discrete cart-table model ``(A, B, C)`` of eq. (2.7)."""
    A = np.array([[1.0, dt, dt * dt / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt**3 / 6.0, dt * dt / 2.0, dt])
    C = np.array([1.0, 0.0, -h_com / g])
    return A, B, C


def augmented_system(h_com: float, dt: float = 0.008, g: float = 9.81):
    """Incremental augmented system ``X = [e, dx]`` (Katayama): ``(At, Bt, It, Ft)``."""
    A, B, C = cart_table_model(h_com, dt, g)
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.concatenate([[C @ B], B])[:, None]
    It = np.array([[1.0], [0.0], [0.0], [0.0]])
    Ft = np.vstack([C @ A, A])
    return At, Bt, It, Ft


def weighting_matrix(weighting: str, q_e: float) -> np.ndarray:
    """``Q`` on ``[e, dx, dxdot, dxddot]``: kajita ``diag(Q_e,0,0,0)``, robotis ``diag(Q_e,Q_e,Q_e,0)``."""
    if weighting == "kajita":
        return np.diag([q_e, 0.0, 0.0, 0.0])
    if weighting == "robotis":
        return np.diag([q_e, q_e, q_e, 0.0])
    raise ValueError(f"weighting={weighting!r}: must be 'kajita' or 'robotis'")


def solve_dare(A, B, Q, R, tol: float = 1e-13, max_iter: int = 200) -> np.ndarray:
    """Stabilising solution of ``P = A'PA - A'PB (R + B'PB)^-1 B'PA + Q`` (structure-preserving doubling)."""
    A = np.asarray(A, float)
    B = np.asarray(B, float).reshape(A.shape[0], -1)
    R = np.atleast_2d(np.asarray(R, float))
    n = A.shape[0]
    Ak, Gk, Hk = A.copy(), B @ np.linalg.solve(R, B.T), np.asarray(Q, float).copy()
    eye = np.eye(n)
    for _ in range(max_iter):
        W = np.linalg.inv(eye + Gk @ Hk)
        A1 = Ak @ W @ Ak
        G1 = Gk + Ak @ W @ Gk @ Ak.T
        H1 = Hk + Ak.T @ Hk @ W @ Ak
        done = np.linalg.norm(H1 - Hk) <= tol * max(1.0, np.linalg.norm(H1))
        Ak, Gk, Hk = A1, 0.5 * (G1 + G1.T), 0.5 * (H1 + H1.T)
        if done:
            return Hk
    raise RuntimeError(f"DARE doubling did not converge in {max_iter} iterations")


@functools.lru_cache(maxsize=64)
def _gains_cached(h_com, dt, horizon, weighting, q_e, r, g):
    At, Bt, It, Ft = augmented_system(h_com, dt, g)
    Q = weighting_matrix(weighting, q_e)
    P = solve_dare(At, Bt, Q, r)
    s = float(r + (Bt.T @ P @ Bt)[0, 0])
    gi = float((Bt.T @ P @ It)[0, 0] / s)
    gx = (Bt.T @ P @ Ft)[0] / s
    Ac = At - Bt @ (Bt.T @ P @ At) / s
    X = -Ac.T @ P @ It
    gp = np.empty(horizon)
    gp[0] = -gi
    for j in range(1, horizon):
        gp[j] = float((Bt.T @ X)[0, 0] / s)
        X = Ac.T @ X
    A, B, C = cart_table_model(h_com, dt, g)
    for a in (gx, gp, A, B, C, P):
        a.setflags(write=False)
    return PreviewGains(gi, gx, gp, A, B, C, P, float(h_com), float(dt))


def preview_gains(h_com, dt=0.008, horizon=200, weighting="kajita", q_e=1.0, r=1e-6, g=9.81) -> PreviewGains:
    """Preview-servo gains of eq. (2.12) for CoM height ``h_com`` [m] (host, NumPy, cached).

    Defaults: Ts = 8 ms, N = 200 (1.6 s), Q_e = 1, R = 1e-6 (Fig. 2.6); ROBOTIS uses h = 0.5 m, g = 9.8.
    """
    h_com, dt, r, q_e, g = float(h_com), float(dt), float(r), float(q_e), float(g)
    if not (h_com > 0):
        raise ValueError(f"h_com={h_com} m must be > 0")
    if not (dt > 0):
        raise ValueError(f"dt={dt} s must be > 0")
    if int(horizon) < 1:
        raise ValueError(f"horizon={horizon} samples must be >= 1")
    if not (r > 0) or not (q_e > 0):
        raise ValueError(f"need r > 0 and q_e > 0 (got r={r}, q_e={q_e})")
    weighting_matrix(weighting, q_e)  # validates the name
    return _gains_cached(h_com, dt, int(horizon), weighting, q_e, r, g)


# ------------------------------------------------------------------------ per-tick law (xp)
class PreviewState(NamedTuple):
    """Cart-table state per axis: ``x`` (..., 2, 3) = [[x, xd, xdd], [y, yd, ydd]], ``esum`` (..., 2)."""

    x: object
    esum: object


def preview_init(com_xy, xp=None) -> PreviewState:
    """Rest state at the horizontal CoM position ``com_xy`` (2,)."""
    xp = xp or namespace(com_xy)
    c = xp.asarray(com_xy)
    z = xp.zeros_like(c)
    return PreviewState(xp.stack([c, z, z], axis=-1), z)


def preview_step(state: PreviewState, p_ref_now, preview_term, gains: PreviewGains):
    """One tick of eq. (2.12) for x and y together.

    ``p_ref_now`` (2,) is p_ref(k); ``preview_term`` (2,) is ``sum_j gp[j-1] p_ref(k+j)`` (see
    :func:`preview_term`). Returns ``(new_state, (x_k (2,3), zmp_model_k (2,)))`` where the outputs
    belong to tick k (the state before the update).
    """
    A, B, C = gains.A, gains.B, gains.C
    x = state.x
    p = x @ C  # eq. (2.6) output for the current state
    esum = state.esum + (p - p_ref_now)
    u = -gains.gi * esum - x @ gains.gx - preview_term
    x_new = x @ A.T + u[..., None] * B
    return PreviewState(x_new, esum), (x, p)


def preview_term_window(gains: PreviewGains, p_ref_future):
    """``sum_{j=1..N} gp[j-1] p_ref(k+j)`` from the window ``p_ref_future`` (N, 2) = p_ref(k+1..k+N)."""
    xp = namespace(p_ref_future)
    return xp.asarray(gains.gp) @ p_ref_future


# ------------------------------------------------------------------------ whole reference (JAX)
def preview_scan(gains: PreviewGains, p_ref_ext, x0=None):
    """Run eq. (2.12) over a reference ``p_ref_ext`` (n + N, 2) sampled at ``gains.dt``.

    The last N samples are only previewed. Returns ``(x (n, 2, 3), zmp_model (n, 2))``: CoM
    position/velocity/acceleration and the cart-table ZMP (eq. 2.3) of ticks 0..n-1.
    """
    import jax  # JAX boundary: importing jaxwalk.gait loads no JAX (the NumPy runtime plans with it)
    import jax.numpy as jnp

    p_ref_ext = jnp.asarray(p_ref_ext)
    N = gains.gp.shape[0]
    n = p_ref_ext.shape[0] - N
    gp = jnp.asarray(gains.gp, p_ref_ext.dtype)
    # preview[k] = sum_j gp[j-1] p_ref[k+j]  (valid correlation, started at k+1)
    corr = jax.vmap(
        lambda a: jnp.correlate(a[1:], gp, mode="valid", precision=jax.lax.Precision.HIGHEST),
        in_axes=1, out_axes=1,
    )(p_ref_ext)[:n]
    st0 = preview_init(p_ref_ext[0] if x0 is None else jnp.asarray(x0, p_ref_ext.dtype))
    g = gains._replace(
        gx=jnp.asarray(gains.gx, p_ref_ext.dtype), A=jnp.asarray(gains.A, p_ref_ext.dtype),
        B=jnp.asarray(gains.B, p_ref_ext.dtype), C=jnp.asarray(gains.C, p_ref_ext.dtype), gp=gp, P=None,
    )

    def body(st, inp):
        pr, pv = inp
        return preview_step(st, pr, pv, g)

    _, (x, p) = jax.lax.scan(body, st0, (p_ref_ext[:n], corr))
    return x, p
