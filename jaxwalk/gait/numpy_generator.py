"""NumPy path of the gait pattern generator: a footstep plan -> the whole GaitReference, no JAX.

The NumPy runtime (:mod:`jaxwalk.runtime`) generates the reference trajectory once when a plan is
loaded. :func:`generate_numpy` is :func:`jaxwalk.gait.generator.generate_xp` (the assembly that
:func:`jaxwalk.gait.generate` runs under JAX) with ``xp = numpy`` and the ZMP preview control
(eq. 2.12) stepped tick by tick by :func:`preview_run` instead of ``lax.scan``.
``tests/test_gait_numpy.py`` checks ``generate_numpy == generate`` to 1e-9 in float64 for both
variants.
"""

from __future__ import annotations

from typing import Optional

import numpy as np

from jaxwalk.gait.footsteps import FootstepPlan
from jaxwalk.gait.generator import GaitConfig, generate_xp
from jaxwalk.gait.zmp_preview import preview_init, preview_step, preview_term_window
from jaxwalk.types import GaitReference


def preview_run(gains, p_ref_ext, x0=None):
    """NumPy twin of :func:`jaxwalk.gait.zmp_preview.preview_scan`: eq. (2.12) tick by tick.

    ``p_ref_ext`` (n + N, 2). Returns ``(x (n, 2, 3), zmp_model (n, 2))``.
    """
    p_ref_ext = np.asarray(p_ref_ext, dtype=np.float64)
    N = gains.gp.shape[0]
    n = p_ref_ext.shape[0] - N
    st = preview_init(p_ref_ext[0] if x0 is None else np.asarray(x0, np.float64), np)
    xs, ps = np.empty((n, 2, 3)), np.empty((n, 2))
    for k in range(n):
        st, (x, p) = preview_step(st, p_ref_ext[k], preview_term_window(gains, p_ref_ext[k + 1:k + 1 + N]), gains)
        xs[k], ps[k] = x, p
    return xs, ps


def generate_numpy(plan: FootstepPlan, config: GaitConfig = GaitConfig(), n_ticks: Optional[int] = None,
                   options=None) -> GaitReference:
    """:func:`jaxwalk.gait.generate` in NumPy float64 (S_global, leading time axis (n_ticks,)); ``options``
    as there (the stair options as values, e.g. an exported ``params.gait``)."""
    return generate_xp(plan, config, n_ticks, xp=np, preview=preview_run, options=options)


__all__ = ["generate_numpy", "preview_run"]
