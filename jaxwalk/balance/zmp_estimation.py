r"""Estimation of the real/virtual ZMP from the F/T sensors (thesis Sec. 4.2.5, App. D).

Forces/torques are the filtered, scaled wrenches the ankle exerts on each foot, expressed in
``S_i*`` (origin at the sole point of foot i, axes of S_robot; eq. 4.20): :math:`\mathbf F_i` [N],
:math:`\boldsymbol\tau_i` [N m], z up, so a loaded foot has :math:`F_{z,i} < 0`. The ZMP
:math:`\hat{\mathbf p}_i` [m] relative to ``S_i*`` lies on the Zero-Moment Line (eq. 4.22, whose first
two rows are eq. 4.23) and on the Virtual Slope (eq. 4.24):

.. math::

    \hat{\mathbf p}_i \times \mathbf F_i = \boldsymbol\tau_i
    \;\Rightarrow\;
    \begin{cases}
      F_{z,i}\, \hat p_{y,i} - F_{y,i}\, \hat p_{z,i} = \tau_{x,i} \\
      F_{x,i}\, \hat p_{z,i} - F_{z,i}\, \hat p_{x,i} = \tau_{y,i}
    \end{cases},
    \qquad
    k_x \hat p_{x,i} + k_y \hat p_{y,i} + k_z \hat p_{z,i} = c_0

together (eq. 4.26-4.27, 4.29-4.30):

.. math::

    \mathcal F_i\, \hat{\mathbf p}_i = \mathcal V_i, \qquad
    \mathcal F_i = \begin{pmatrix} 0 & F_{z,i} & -F_{y,i} \\ -F_{z,i} & 0 & F_{x,i} \\ k_x & k_y & k_z \end{pmatrix},
    \qquad
    \mathcal V_i = \begin{pmatrix} \tau_{x,i} \\ \tau_{y,i} \\ c_0 \end{pmatrix},
    \qquad
    \det \mathcal F_i = F_{z,i}\, (\mathbf F_i \cdot \mathbf n), \quad \mathbf n = (k_x, k_y, k_z)

and in S_robot (eq. 4.28) :math:`\mathbf p^{est} = \mathbf r_{robot \to i} + \mathcal F_i^{-1} \mathcal V_i`.

As implemented: :math:`\mathbf n` is the normal of the current Virtual Slope (``ref.vs_normal``, any
length and sign), the general form of eq. (4.24) rather than the straight-walk
:math:`k_y = 0, k_z = -1` of eq. (4.25); :math:`c_0 = 0` (the slope through the foot's origin, as the
thesis' slope between two footsteps); :math:`\mathbf r_{robot \to i}` are the *desired* foot positions,
as in the thesis. Where :math:`|F_z| \le` ``FZ_TOL`` or :math:`|\mathbf F \cdot \mathbf n| \le`
``REL_TOL`` :math:`|\mathbf F| |\mathbf n|` (unloaded, or force parallel to the slope) the estimate is
invalid (``ok`` false, :math:`\hat{\mathbf p} = 0`).
"""

from __future__ import annotations

import numpy as np

from jaxwalk.xp import components, fast_namespace, is_jax, logical_not

REL_TOL = 1e-6  # |F.n| / (|F| |n|) below this: force parallel to the slope (eq. 4.29)
FZ_TOL = 1e-6  # N, |Fz| below this: the foot carries no load


def _solve_vs_c(f, k, tx, ty, c0, nnorm, xp):
    r"""Eq. (4.26) solved by the adjugate on components: ``f = (Fx, Fy, Fz)`` [N], ``k = (kx, ky, kz)``,
    ``nnorm = |k|``, ``tx, ty`` [N m], ``c0``.

    .. math::

        \hat{\mathbf p} = \frac{\operatorname{adj}(\mathcal F)\, \mathcal V}{\det \mathcal F}, \qquad
        \det \mathcal F = F_z\, (F_x k_x + F_y k_y + F_z k_z) \quad \text{(eq. 4.29)},

        \hat p_x = \frac{-F_x k_y \tau_x - (F_z k_z + F_y k_y)\, \tau_y + F_z F_x c_0}{\det \mathcal F}, \quad
        \hat p_y = \frac{(F_z k_z + F_x k_x)\, \tau_x + F_y k_x \tau_y + F_y F_z c_0}{\det \mathcal F}, \quad
        \hat p_z = \frac{-F_z k_y \tau_x + F_z k_x \tau_y + F_z^2 c_0}{\det \mathcal F}

    Returns ``(px, py, pz, ok)`` [m]; ``ok`` false (and 0) as the module docstring says. Element-wise
    only, so (..., ) arrays (JAX) and Python floats (the NumPy runtime, :func:`jaxwalk.xp.components`)
    take the same IEEE operations."""
    fx, fy, fz = f
    kx, ky, kz = k
    fn = fx * kx + fy * ky + fz * kz
    det = fz * fn  # eq. (4.29)
    fnorm = xp.sqrt(fx * fx + fy * fy + fz * fz)
    ok = (xp.abs(fz) > FZ_TOL) & (xp.abs(fn) > REL_TOL * fnorm * nnorm)
    d = xp.where(ok, det, 1.0)
    # adj(F) V / det F, with adj(F) = cofactor(F)^T of F = [[0, fz, -fy], [-fz, 0, fx], [kx, ky, kz]]
    px = xp.where(ok, (-fx * ky * tx - (fz * kz + fy * ky) * ty + fz * fx * c0) / d, 0.0)
    py = xp.where(ok, ((fz * kz + fx * kx) * tx + fy * kx * ty + fy * fz * c0) / d, 0.0)
    pz = xp.where(ok, (-fz * ky * tx + fz * kx * ty + fz * fz * c0) / d, 0.0)
    return px, py, pz, ok


def _normal_c(normal, xp):
    """``((kx, ky, kz), |k|)`` of the slope normal."""
    k = components(normal, 3)
    return k, xp.sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2])


def _solve_vs(force, torque, normal, c0):
    """Cramer's rule on eq. (4.26) for (..., 3) inputs. Returns ``(p_hat (..., 3), ok (...))``."""
    xp = fast_namespace(force, torque, normal, c0)
    k, nnorm = _normal_c(normal, xp)
    tx, ty = components(torque, 2)
    px, py, pz, ok = _solve_vs_c(components(force, 3), k, tx, ty, c0, nnorm, xp)
    return xp.stack([px, py, pz], axis=-1), ok


def _ssp_c(f, t, r, k, nnorm, c0, xp):
    r"""Eq. (4.28) on components: :math:`\mathbf p^{est} = \mathbf r_{robot \to i} + \mathcal F_i^{-1} \mathcal V_i`
    [m]. Returns ``(px, py, pz, ok)``."""
    px, py, pz, ok = _solve_vs_c(f, k, t[0], t[1], c0, nnorm, xp)
    return r[0] + px, r[1] + py, r[2] + pz, ok


def _dsp_c(f_r, t_r, f_l, t_l, r_r, r_l, k, nnorm, c0, xp):
    """Eq. (D.5)-(D.9) on components (the equations in :func:`zmp_dsp`). Returns ``(px, py, pz, ok)``."""
    dx, dy, dz = r_l[0] - r_r[0], r_l[1] - r_r[1], r_l[2] - r_r[2]
    ftot = (f_r[0] + f_l[0], f_r[1] + f_l[1], f_r[2] + f_l[2])
    flx, fly, flz = f_l
    vx = flz * dy - fly * dz + (t_r[0] + t_l[0])
    vy = flx * dz - flz * dx + (t_r[1] + t_l[1])
    px, py, pz, ok = _solve_vs_c(ftot, k, vx, vy, c0, nnorm, xp)
    return r_r[0] + px, r_r[1] + py, r_r[2] + pz, ok


def zmp_on_virtual_slope(force, torque, normal, c0=0.0):
    r"""ZMP :math:`\hat{\mathbf p}` (3,) [m] relative to the foot frame ``S_i*``: :math:`\mathcal F \hat{\mathbf p} = \mathcal V`,
    eq. (4.26)-(4.27) (matrices in the module docstring, solution in :func:`_solve_vs_c`).

    Solves the first two moment equations of ``p_hat x F = tau`` (eq. 4.23) together with the
    Virtual Slope plane ``n . p_hat = c0`` (eq. 4.24). ``force``/``torque``: the wrench acting on
    the foot in ``S_i*`` axes (Fz < 0 when loaded); ``normal``: any normal of the slope (its sign
    and length do not matter); ``c0``: plane offset (0 for a slope through the foot origin).

    NumPy inputs (host): raises ``ValueError`` when ``det F = Fz (F . n)`` vanishes, i.e. the force
    is parallel to the slope (eq. 4.29) or the foot is unloaded. JAX inputs (inside ``jit``):
    returns ``(p_hat, ok)`` with ``p_hat = 0`` where ``ok`` is false, never raising.
    """
    xp = fast_namespace(force, torque, normal, c0)
    f, t, n = xp.asarray(force), xp.asarray(torque), xp.asarray(normal)
    c = xp.asarray(c0) + 0.0 * f[..., 0]
    p, ok = _solve_vs(f, t, n, c)
    if any(is_jax(a) for a in (f, t, n, c)):
        return p, ok
    if not np.all(ok):
        fn = float(np.sum(f * n))
        raise ValueError(
            f"ZMP on the Virtual Slope undefined (eq. 4.29): det = Fz (F . n) = {float(f[..., 2])} * {fn}; "
            f"force {f.tolist()} N is parallel to the slope with normal {n.tolist()} "
            f"(|F.n|/(|F||n|) must exceed {REL_TOL}) or the foot is unloaded (|Fz| must exceed {FZ_TOL} N)")
    return p


def zmp_ssp(force, torque, r_foot, normal, c0=0.0):
    r"""ZMP in S_robot at SSP, eq. (4.28):

    .. math::

        \mathbf p^{est} = \mathbf r_{robot \to i} + \mathcal F_i^{-1} \mathcal V_i \;[\mathrm{m}]

    ``force`` [N], ``torque`` [N m] of the stance foot in ``S_i*``; ``r_foot`` :math:`\mathbf r_{robot \to i}`
    [m]. Returns ``(p, ok)``."""
    xp = fast_namespace(force, torque, r_foot, normal, c0)
    k, nnorm = _normal_c(normal, xp)
    px, py, pz, ok = _ssp_c(components(force, 3), components(torque, 2), components(r_foot, 3), k, nnorm, c0, xp)
    return xp.stack([px, py, pz], axis=-1), ok


def zmp_dsp(f_r, t_r, f_l, t_l, r_rf, r_lf, normal, c0=0.0):
    r"""ZMP in S_robot at DSP, solved relative to ``S_rf*`` (eq. D.5-D.9). Returns ``(p, ok)``.

    With :math:`\mathbf F_{tot} = \mathbf F_{rf} + \mathbf F_{lf}`, :math:`\boldsymbol\tau_{tot} =
    \boldsymbol\tau_{rf} + \boldsymbol\tau_{lf}` (eq. D.2) and :math:`(x, y, z) = \mathbf r_{rf \to lf} =
    \mathbf r_{robot \to lf} - \mathbf r_{robot \to rf}` [m] (desired positions):

    .. math::

        \hat{\mathbf p}^{est} \times \mathbf F_{tot} = \mathbf r_{rf \to lf} \times \mathbf F_{lf}
            + \boldsymbol\tau_{tot} \quad \text{(D.6)},
        \qquad
        \mathbf p^{est} = \mathbf r_{robot \to rf} + \mathcal F^{-1} \mathcal V \quad \text{(D.8)},

        \mathcal F = \begin{pmatrix} 0 & F_{z,tot} & -F_{y,tot} \\ -F_{z,tot} & 0 & F_{x,tot} \\
                                    k_x & k_y & k_z \end{pmatrix}, \quad
        \mathcal V = \begin{pmatrix} F_{z,lf}\, y - F_{y,lf}\, z + \tau_{x,tot} \\
                                    F_{x,lf}\, z - F_{z,lf}\, x + \tau_{y,tot} \\ c_0 \end{pmatrix}
            \quad \text{(D.9)}

    Forces [N], torques [N m] in ``S_rf*`` / ``S_lf*`` axes (S_robot), ``r_rf``, ``r_lf`` [m].
    """
    xp = fast_namespace(f_r, t_r, f_l, t_l, r_rf, r_lf, normal)
    k, nnorm = _normal_c(normal, xp)
    px, py, pz, ok = _dsp_c(components(f_r, 3), components(t_r, 2), components(f_l, 3), components(t_l, 2),
                            components(r_rf, 3), components(r_lf, 3), k, nnorm, c0, xp)
    return xp.stack([px, py, pz], axis=-1), ok


def estimate_zmp_c(f_r, t_r, f_l, t_l, r_r, r_l, normal, on_r, on_l, c0=0.0):
    """:func:`estimate_zmp` on components (``f_*``, ``r_*``: 3 scalars or arrays; ``t_*``: at least the
    x, y torques), for callers that hold them already. Returns ``((px, py, pz), ok)``."""
    xp = fast_namespace(f_r, f_l, normal, on_r)
    k, nnorm = _normal_c(normal, xp)
    d = _dsp_c(f_r, t_r, f_l, t_l, r_r, r_l, k, nnorm, c0, xp)
    pr = _ssp_c(f_r, t_r, r_r, k, nnorm, c0, xp)
    pl = _ssp_c(f_l, t_l, r_l, k, nnorm, c0, xp)
    both = on_r & on_l
    only_r = on_r & logical_not(on_l)
    only_l = on_l & logical_not(on_r)
    p = tuple([xp.where(both, d[i], xp.where(only_r, pr[i], pl[i])) for i in (0, 1, 2)])
    ok = xp.where(both, d[3], xp.where(only_r, pr[3], only_l & pl[3]))
    return p, ok


def estimate_zmp(force, torque, r_feet, normal, on_ground, c0=0.0):
    """ZMP in S_robot [m] from both feet: the DSP formula (:func:`zmp_dsp`, eq. D.8) if both feet are
    on the ground, the SSP formula of the loaded foot (:func:`zmp_ssp`, eq. 4.28) if one is, ``ok =
    False`` if none (Sec. 4.2.5; the landing detector decides).

    ``force``, ``torque``, ``r_feet``: (2, 3) [right, left]; ``on_ground``: (2,) bool.
    """
    xp = fast_namespace(force, torque, r_feet, normal, on_ground)
    p, ok = estimate_zmp_c(components(force[0], 3), components(torque[0], 2), components(force[1], 3),
                           components(torque[1], 2), components(r_feet[0], 3), components(r_feet[1], 3), normal,
                           on_ground[0], on_ground[1], c0)
    return xp.stack(p, axis=-1), ok
