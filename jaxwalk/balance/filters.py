"""Building blocks written once against the array namespace: low-pass filter, PD, profiles.

All functions take NumPy or JAX inputs (:mod:`jaxwalk.xp`) and are pure, branch-free on values
(``where`` only, with safe denominators so gradients stay finite).
"""

from __future__ import annotations

import math

import numpy as np

from jaxwalk.xp import fast_namespace

TWO_PI = 2.0 * math.pi
_FLOAT_SCALARS = (float, np.floating)


def lpf_alpha(cutoff_hz, dt):
    r"""Smoothing factor of the first-order low-pass filter, eq. (4.3):

    .. math::

        \alpha = \frac{2\pi f_c T_s}{1 + 2\pi f_c T_s}

    ``cutoff_hz`` :math:`f_c` [Hz], ``dt`` :math:`T_s` [s]; :math:`\alpha` dimensionless in (0, 1].
    :math:`f_c \le 0` gives :math:`\alpha = 1` (no filtering, ROBOTIS ``BalanceLowPassFilter``).
    """
    xp = fast_namespace(cutoff_hz, dt)
    fc = cutoff_hz if isinstance(cutoff_hz, _FLOAT_SCALARS) else xp.asarray(cutoff_hz)  # no 0-d array in NumPy
    w = TWO_PI * xp.maximum(fc, 0.0) * dt
    return xp.where(fc > 0.0, w / (1.0 + w), 1.0)


def lpf(y_prev, x, alpha):
    r"""One step of the discrete filter, eq. (4.2): the backward-difference form of
    :math:`x(t) = y(t) + \dot y(t) / \omega_c` (eq. 4.1, :math:`\omega_c = 2\pi f_c`),

    .. math::

        y_i = \alpha\, x_i + (1 - \alpha)\, y_{i-1}

    (``y`` in the unit of ``x``; :math:`\alpha` from :func:`lpf_alpha`)."""
    return alpha * x + (1.0 - alpha) * y_prev


def pd(err, err_prev, p, d):
    r"""ROBOTIS ``BalancePDController``, the D per sample (no :math:`1/T_s`):

    .. math::

        u_k = k_p\, e_k + k_d\, (e_k - e_{k-1})
    """
    return p * err + d * (err - err_prev)


def safe_div(num, den, eps=1e-12):
    """``num / den`` where ``|den| > eps``, else 0 (finite gradients on both branches)."""
    xp = fast_namespace(num, den)
    ok = xp.abs(den) > eps
    return xp.where(ok, num / xp.where(ok, den, 1.0), 0.0)


def min_jerk(s):
    """Rest-to-rest quintic ``10 s^3 - 15 s^4 + 6 s^5`` on ``clip(s, 0, 1)`` (FifthOrderPolynomial, Sec. 3.4.1)."""
    xp = fast_namespace(s)
    s = xp.clip(s, 0.0, 1.0)
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


def quintic_interval(t, t0, t1, x0, x1):
    """Rest-to-rest quintic from ``x0`` at ``t0`` to ``x1`` at ``t1``, clamped outside."""
    xp = fast_namespace(t, t0, t1, x0, x1)
    span = t1 - t0
    s = xp.where(span > 0.0, (t - t0) / xp.where(span > 0.0, span, 1.0), xp.where(t >= t1, 1.0, 0.0))
    return x0 + (x1 - x0) * min_jerk(s)


def wsigmoid_cycloid(time, period, time_shift, mag, mag_shift):
    """ROBOTIS ``wsigmoid`` with sigmoid_ratio = distortion_ratio = 1 (ROBOTIS_STACK §5.5).

    ``shift + mag/(2 pi) (tau - sin tau)``, ``tau = 2 pi (time - time_shift) / period``; held at
    ``shift + mag`` once ``time >= time_shift + period``; no clamp before ``time_shift``.
    """
    xp = fast_namespace(time, period, time_shift, mag, mag_shift)
    done = time >= time_shift + period
    per = xp.where(done | (period <= 0.0), 1.0, period)
    tau = TWO_PI * (time - time_shift) / per
    return xp.where(done, mag_shift + mag, mag_shift + mag / TWO_PI * (tau - xp.sin(tau)))


def _via_point_coeffs() -> np.ndarray:
    """Coefficients of ROBOTIS ``MinimumJerkViaPoint`` on the normalised window [0, 1], via 1 at 1/2.

    Rest at both ends, position 1 at the via time (its velocity/acceleration are free): a quintic
    ``sum c_k s^k`` plus ``pi (s - 1/2)^5 / 120`` after the via point (Flash & Hogan).
    """
    t0, tf, tv = 0.0, 1.0, 0.5
    row = lambda t: [t**5, t**4, t**3, t**2, t, 1.0]  # noqa: E731
    d1 = lambda t: [5 * t**4, 4 * t**3, 3 * t**2, 2 * t, 1.0, 0.0]  # noqa: E731
    d2 = lambda t: [20 * t**3, 12 * t**2, 6 * t, 2.0, 0.0, 0.0]  # noqa: E731
    a = np.array([row(t0) + [0.0], d1(t0) + [0.0], d2(t0) + [0.0],
                  row(tf) + [(tf - tv) ** 5 / 120.0], d1(tf) + [(tf - tv) ** 4 / 24.0],
                  d2(tf) + [(tf - tv) ** 3 / 6.0], row(tv) + [0.0]])
    b = np.array([0, 0, 0, 0, 0, 0, 1.0])
    return np.linalg.solve(a, b)


_VIA = tuple(_via_point_coeffs())  # NumPy float64 scalars (a tuple: cheap to index per tick)


def via_point_profile(s):
    """ROBOTIS balance-offset profile 0 -> 1 -> 0 on the normalised SSP window ``s`` (§1.3)."""
    xp = fast_namespace(s)
    s = xp.clip(s, 0.0, 1.0)
    c = _VIA
    poly = ((((c[0] * s + c[1]) * s + c[2]) * s + c[3]) * s + c[4]) * s + c[5]
    tail = xp.maximum(s - 0.5, 0.0) ** 5 / 120.0 * c[6]
    return poly + tail
