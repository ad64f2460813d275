"""NumPy gait generator (runtime path) == JAX ``jaxwalk.gait.generate`` in float64, both variants."""

import numpy as np
import pytest

from jaxwalk.gait import GaitConfig, stairs, straight_walk
from jaxwalk.gait.numpy_generator import generate_numpy, preview_run
from jaxwalk.gait.zmp_preview import preview_gains

jax = pytest.importorskip("jax")


def _compare(plan, cfg):
    ref_np = generate_numpy(plan, cfg)
    with jax.enable_x64(True):
        from jaxwalk.gait import generate

        ref_j = jax.device_get(generate(plan, cfg))
    for name, a, b in zip(ref_np._fields, ref_np, ref_j):
        a, b = np.asarray(a), np.asarray(b)
        assert a.shape == b.shape, name
        if a.dtype.kind == "f":
            assert b.dtype == np.float64, name
            np.testing.assert_allclose(a, b, atol=1e-9, rtol=0, err_msg=name)
        else:
            np.testing.assert_array_equal(a, b, err_msg=name)
    return ref_np


@pytest.mark.parametrize("variant", ["robotis", "thesis"])
def test_numpy_generate_equals_jax(variant):
    plan = straight_walk(n_steps=4, length=0.1, step_time=1.0, dsp_ratio=0.2)
    ref = _compare(plan, GaitConfig(variant=variant))
    # the trajectory really walks: CoB advances by (n_steps - 1) * length, a swing foot lifts
    assert ref.cob_pos[-1, 0] - ref.cob_pos[0, 0] == pytest.approx(0.3, abs=0.02)
    assert np.max(ref.rf_pos[:, 2]) > 0.05 and not ref.infeasible.any()


def test_numpy_generate_equals_jax_on_stairs():
    _compare(stairs(rise=0.05, n_steps=2), GaitConfig(variant="thesis"))


def test_preview_run_tracks_a_constant_zmp():
    """Eq. (2.12) on a constant reference from rest stays there (independent of the JAX scan); the
    200-sample horizon truncates sum(gp): the CoM drifts by < 0.1 mm, the cart-table ZMP by < 1 mm."""
    g = preview_gains(0.5, 0.008, 200, "robotis", g=9.8)
    p_ref = np.tile([0.02, -0.05], (400, 1))
    x, zmp = preview_run(g, p_ref)
    np.testing.assert_allclose(x[:, :, 0], p_ref[:200], atol=1e-4)
    np.testing.assert_allclose(zmp, p_ref[:200], atol=1e-3)
    assert np.max(np.abs(x[:, :, 2])) < 0.05 and np.max(np.abs(x[-50:, :, 2])) < 1e-4  # a transient that dies out


def test_numpy_generate_equals_jax_with_the_stair_options():
    """The stair options (lean profiles, CoB drop, the reach check) run the same under JAX."""
    cfg = GaitConfig(variant="thesis", stair_lean=0.1, stair_lead_lean=-0.2, stair_cob_drop=0.03, check_reach=True)
    ref = _compare(stairs(rise=0.05, n_steps=2), cfg)
    assert np.max(np.abs(ref.cob_rpy[:, 1])) > 0.05
