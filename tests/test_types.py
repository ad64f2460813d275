"""Facts in the types: the modes are enums in one place, and the shapes and dtypes written in the
annotations of the controller state and diagnostics are those the controllers produce."""

import numpy as np
import pytest

from jaxwalk import types as TY
from jaxwalk.balance import Diagnostics, control_tick, init_state
from jaxwalk.balance.core import BalanceState
from jaxwalk.balance.phases import LandingState
from jaxwalk.balance.safety import SafetyState
from jaxwalk.balance.synthetic import measurement_stream
from jaxwalk.gait import straight_walk
from jaxwalk.params import as_arrays, controller_preset, default_params
from jaxwalk.runtime import Runtime

KINDS = {"float": np.floating, "int32": np.integer, "bool": np.bool_}  # NumPy: 0-d leaves may be Python scalars


def _check(tree, cls, where, exact=None):
    """Every annotated leaf of ``tree`` has its shape and dtype (``exact``: {"float": dtype} for JAX,
    where every dtype is exact; None: NumPy, where the dtype's kind must match)."""
    specs = TY.array_specs(cls)
    assert specs, cls
    for f in cls._fields:
        v = getattr(tree, f)
        if f not in specs:  # a nested state
            _check(v, type(v), f"{where}.{f}", exact)
            continue
        spec, shape, dtype = specs[f], tuple(np.shape(v)), np.dtype(getattr(v, "dtype", None) or np.asarray(v).dtype)
        assert shape == spec.shape, (f"{where}.{f}", shape, spec)
        if exact is None:
            assert np.issubdtype(dtype, KINDS[spec.dtype]), (f"{where}.{f}", dtype, spec)
        else:
            assert dtype == np.dtype(exact.get(spec.dtype, spec.dtype)), (f"{where}.{f}", dtype, spec)


def _inputs(kind):
    params = as_arrays(default_params(controller_preset(kind)))
    rt = Runtime(params, kind.value, safety=False)
    ref = rt.load_plan(straight_walk(n_steps=2))
    return params, ref, measurement_stream(ref, seed=0)


def _at(tree, k, dtype=None):
    def leaf(x):
        a = np.asarray(x)[k]
        return a.astype(dtype) if dtype is not None and np.issubdtype(a.dtype, np.floating) else a
    return type(tree)(*[leaf(x) for x in tree])


@pytest.mark.parametrize("kind", list(TY.Controller))
def test_numpy_state_and_diagnostics_have_their_annotated_shapes(kind):
    params, ref, meas = _inputs(kind)
    state = init_state(params, _at(ref, 0), _at(meas, 0))
    _check(state.balance, BalanceState, "BalanceState")
    for k in (0, 150, 160):  # standing, single support, landing
        state, q, diag = control_tick(state, _at(ref, k), _at(meas, k), params, kind)
        _check(state.balance, BalanceState, f"BalanceState after tick {k}")
        _check(diag, Diagnostics, f"Diagnostics of tick {k}")


@pytest.mark.parametrize("kind", list(TY.Controller))
def test_jax_state_and_diagnostics_have_their_annotated_shapes_and_dtypes(kind):
    """Traced (not compiled) in float32, the batched rollouts' dtype: every dtype is the annotation's."""
    jax = pytest.importorskip("jax")
    params, ref, meas = _inputs(kind)
    p32 = type(params)(*[type(g)(*[np.asarray(x, np.float32) for x in g]) for g in params])
    r0, m0 = _at(ref, 150, np.float32), _at(meas, 150, np.float32)
    state = jax.eval_shape(lambda r, m: init_state(p32, r, m), r0, m0)
    _check(state.balance, BalanceState, "BalanceState", {"float": np.float32})
    out = jax.eval_shape(lambda s, r, m: control_tick(s, r, m, p32, kind),
                         init_state(p32, r0, m0, xp=jax.numpy, dtype=np.float32), r0, m0)
    _check(out[0].balance, BalanceState, "BalanceState after a tick", {"float": np.float32})
    _check(out[2], Diagnostics, "Diagnostics", {"float": np.float32})
    assert set(TY.array_specs(BalanceState)) | {"landing", "safety"} == set(BalanceState._fields)
    for cls in (Diagnostics, LandingState, SafetyState):
        assert set(TY.array_specs(cls)) == set(cls._fields), cls


def test_modes_are_string_enums_accepted_as_their_strings():
    assert TY.CONTROLLERS == ("robotis", "thesis", "open_loop") == tuple(TY.Controller)
    assert TY.NOISE_LEVELS == ("none", "thesis")
    c = TY.Controller("thesis")
    assert c is TY.Controller.THESIS and c == "thesis" and hash(c) == hash("thesis") and f"{c}" == "thesis"
    assert {"thesis": 1}[c] == 1  # a static jit argument or dict key is the same either way
    with pytest.raises(ValueError):
        TY.Controller("pid")
    for mode in (TY.GaitVariant, TY.PreviewWeighting, TY.ZmpReference, TY.SwingTrajectory, TY.VerticalMotion,
                 TY.RobotFrame):
        assert all(isinstance(m, str) and m == m.value for m in mode)


def test_every_parameter_leaf_carries_its_facts_in_its_annotation():
    """Unit, bounds, ROBOTIS key, source and shape are read from the field (METADATA is derived)."""
    from typing import get_type_hints

    from jaxwalk import params as P

    assert set(P.METADATA) == {path for path, _ in P.leaf_paths()}
    for g, group in get_type_hints(P.Params).items():
        hints = get_type_hints(group, include_extras=True)
        assert list(hints) == list(group._fields), g
        for f, hint in hints.items():
            (meta,) = [m for m in hint.__metadata__ if isinstance(m, P.LeafMeta)]
            derived = P.leaf_meta((g, f))
            assert derived._replace(yaml_key=meta.yaml_key) == meta
            assert derived.yaml_key != P.FIELD_KEY
    # the ROBOTIS keys: BalanceParam.msg and balance_offset.yaml name the fields, the joint arrays 12 keys each
    assert all(P.leaf_meta(("balance", f)).yaml_key == f for f in P.BalanceParam._fields)
    assert all(P.leaf_meta(("balance_offset", f)).yaml_key == f for f in P.BalanceOffset._fields)
    assert len(P.leaf_meta(("joint_feedback", "p")).yaml_key) == 12 == P.leaf_meta(("joint_feedback", "p")).shape[0]
    for preset in P.PRESETS:
        for path, v in P.leaf_paths(P.default_params(preset)):
            assert np.shape(v) == P.leaf_meta(path).shape, (preset, path)
