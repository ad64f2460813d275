"""Parameter pytree: presets, metadata, bounds, YAML mapping."""

import numpy as np
import pytest

from jaxwalk.params import (
    PRESETS,
    BalanceParam,
    Params,
    as_arrays,
    balance_offset_yaml,
    balance_param_yaml,
    default_params,
    joint_feedback_yaml,
    leaf_meta,
    leaf_paths,
    validate,
)


def test_every_leaf_has_metadata_and_presets_are_within_bounds():
    for preset in PRESETS:
        p = default_params(preset)
        assert isinstance(p, Params)
        validate(p)
        for path, value in leaf_paths(p):
            meta = leaf_meta(path)
            assert meta.unit and meta.description
            v = np.asarray(value, float)
            assert np.all(v >= meta.lower) and np.all(v <= meta.upper), (preset, path)


def test_robotis_opc_values_and_yaml_roundtrip():
    p = default_params("robotis")
    y = balance_param_yaml(p)
    assert list(y) == list(BalanceParam._fields) and len(y) == 30  # every key the loaders require
    assert y["foot_roll_gyro_p_gain"] == 0.25 and y["foot_x_force_p_gain"] == 0.025
    assert y["foot_pitch_torque_p_gain"] == 0.0003 and y["roll_gyro_cut_off_frequency"] == 40.0
    assert y["cob_x_offset_m"] == -0.015
    assert p.common.mass == 42.533 and p.common.pitch_torque_uses_roll_gains == 1.0
    jf = joint_feedback_yaml(p)
    assert len(jf) == 24 and jf["r_leg_hip_r_p_gain"] == 1.5 and jf["l_leg_an_r_p_gain"] == 0.05
    assert jf["l_leg_kn_p_d_gain"] == 0.0
    assert balance_offset_yaml(p) == {"r_leg_to_body_roll_gain": 0.5, "l_leg_to_body_roll_gain": -0.5,
                                      "r_leg_to_body_pitch_gain": 0.0, "l_leg_to_body_pitch_gain": 0.0}
    assert p.saturation.foot_rp == pytest.approx(np.deg2rad(15.0))


def test_thesis_ppc_thormang_zero():
    t = default_params("thesis_start")
    assert t.common.mass == 48.5
    assert (t.saturation.foot_xy, t.saturation.foot_z, t.saturation.foot_rp) == (0.01, 0.03, 0.13)  # Table E.9
    assert t.balance.roll_gyro_cut_off_frequency == 12.0 and t.balance.foot_z_force_cut_off_frequency == 10.0
    assert t.balance.foot_roll_gyro_p_gain == 0.3 and t.balance.foot_x_force_d_gain == 0.001  # Table E.7
    assert t.thesis.landing_threshold == -150.0 and t.thesis.swinging_threshold == -50.0
    assert t.safety.fall_angle == 0.23 and t.safety.fall_enable == 1.0
    assert default_params("ppc").balance.foot_z_force_p_gain == 0.02
    assert default_params("thor_mang").balance.pitch_gyro_cut_off_frequency == 12.0
    z = default_params("zero")
    gains = [v for (g, f), v in leaf_paths(z) if g == "balance" and f.endswith("_gain")]
    assert all(float(g) == 0.0 for g in gains) and not np.any(z.joint_feedback.p)


def test_validate_rejects_with_clear_message():
    p = default_params("robotis")
    bad = p._replace(balance=p.balance._replace(foot_x_force_p_gain=0.5))
    with pytest.raises(ValueError, match=r"balance.foot_x_force_p_gain = 0.5 .*\[0.0, 0.1\]"):
        validate(bad)
    bad = p._replace(thesis=p.thesis._replace(swinging_threshold=-200.0))
    with pytest.raises(ValueError, match="hysteresis"):
        validate(bad)
    with pytest.raises(ValueError, match="unknown parameter preset"):
        default_params("nope")


def test_as_arrays_is_a_uniform_pytree():
    p = as_arrays(default_params("thesis_start"))
    leaves = [v for _, v in leaf_paths(p)]
    assert all(isinstance(v, np.ndarray) and v.dtype == np.float64 for v in leaves)
    jax = pytest.importorskip("jax")
    assert len(jax.tree.leaves(p)) == len(leaves)


def test_invented_values_are_marked_and_not_called_thesis():
    """Table E.8 gives only controller types: the E.8 loop values are assumptions, and the preset that
    carries them is not named as if it were the thesis'."""
    from jaxwalk.params import assumptions

    marked = {f for (g, f) in assumptions()}
    for f in ("dsp_fz_p", "impact_d", "impact_k", "zmp_p", "raising_duration", "landing_duration",
              "impact_ramp_time", "z_return_time", "freeze_time"):
        assert f in marked, f
    assert all(reason.startswith("assumption: ") and len(reason) > 20 for reason in assumptions().values())
    # thesis-sourced values are not marked (Table E.7 gains, Sec. 4.2.1 thresholds, Sec. 4.3.2 angle)
    assert not marked & {"landing_threshold", "swinging_threshold", "fall_angle", "foot_roll_torque_p_gain"}
    with pytest.raises(ValueError, match="renamed 'thesis_start'"):
        default_params("thesis")
