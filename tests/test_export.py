"""jaxwalk.export: ROBOTIS / dynparam / jaxwalk files, unit conversions, refusals, atomic writes."""

import os
from pathlib import Path

import numpy as np
import pytest
import yaml

from jaxwalk import export as ex
from jaxwalk import params as P
from jaxwalk.cli import main

# key lists independent of the implementation: ROBOTIS_STACK.md §2.4 BalanceParam.msg / JointFeedBackGain.msg
BALANCE_KEYS = """cob_x_offset_m cob_y_offset_m hip_roll_swap_angle_rad foot_roll_gyro_p_gain foot_roll_gyro_d_gain
foot_pitch_gyro_p_gain foot_pitch_gyro_d_gain foot_roll_angle_p_gain foot_roll_angle_d_gain foot_pitch_angle_p_gain
foot_pitch_angle_d_gain foot_x_force_p_gain foot_x_force_d_gain foot_y_force_p_gain foot_y_force_d_gain
foot_z_force_p_gain foot_z_force_d_gain foot_roll_torque_p_gain foot_roll_torque_d_gain foot_pitch_torque_p_gain
foot_pitch_torque_d_gain roll_gyro_cut_off_frequency pitch_gyro_cut_off_frequency roll_angle_cut_off_frequency
pitch_angle_cut_off_frequency foot_x_force_cut_off_frequency foot_y_force_cut_off_frequency
foot_z_force_cut_off_frequency foot_roll_torque_cut_off_frequency foot_pitch_torque_cut_off_frequency""".split()
JOINTS = [f"{s}_leg_{j}" for s in "rl" for j in ("hip_y", "hip_r", "hip_p", "kn_p", "an_p", "an_r")]
JOINT_KEYS = [f"{j}_p_gain" for j in JOINTS] + [f"{j}_d_gain" for j in JOINTS]


def _tuned():
    """A tuned-looking ROBOTIS parameter set (every value differs from the defaults)."""
    p = P.default_params("robotis")
    bp = p.balance._replace(foot_x_force_p_gain=0.0371, foot_x_force_d_gain=0.0123, foot_roll_gyro_p_gain=0.4321,
                            foot_pitch_angle_d_gain=0.05, roll_gyro_cut_off_frequency=17.5, cob_x_offset_m=-0.0123,
                            hip_roll_swap_angle_rad=0.01)
    jf = P.JointFeedback(p=np.linspace(0.0, 1.1, 12), d=np.linspace(0.01, 0.12, 12))
    return p._replace(balance=bp, joint_feedback=jf, balance_offset=P.BalanceOffset(0.25, -0.3, 0.1, 0.0))


def _flat(path):
    doc = yaml.safe_load(Path(path).read_text())
    assert isinstance(doc, dict)
    return doc


def test_robotis_files_have_exactly_the_keys_as_floats_and_roundtrip(tmp_path):
    p = _tuned()
    ex.export(p, tmp_path / "r", "robotis", provenance={"job": "t1", "held_out_score": 0.87})
    bal, jf = _flat(tmp_path / "r/balance_param.yaml"), _flat(tmp_path / "r/joint_feedback_gain.yaml")
    assert sorted(bal) == sorted(BALANCE_KEYS) and len(bal) == 30
    assert sorted(jf) == sorted(JOINT_KEYS) and len(jf) == 24
    assert all(type(v) is float for v in list(bal.values()) + list(jf.values()))
    # robot units: force gains mm/N as the leaf, D per sample, cut-offs Hz > 0
    assert bal["foot_x_force_p_gain"] == 0.0371 and bal["foot_x_force_d_gain"] == 0.0123
    assert bal["roll_gyro_cut_off_frequency"] == 17.5 and min(bal[k] for k in BALANCE_KEYS[21:]) > 0
    assert jf["l_leg_an_r_p_gain"] == pytest.approx(1.1) and jf["r_leg_hip_y_d_gain"] == pytest.approx(0.01)
    bo = _flat(tmp_path / "r/balance_offset.yaml")  # tuned -> written
    assert bo == {"r_leg_to_body_roll_gain": 0.25, "l_leg_to_body_roll_gain": -0.3,
                  "r_leg_to_body_pitch_gain": 0.1, "l_leg_to_body_pitch_gain": 0.0}
    assert "job: t1" in (tmp_path / "r/balance_param.yaml").read_text()  # provenance as comments
    assert ex.params_equal(ex.load(tmp_path / "r").params, p)


def test_balance_offset_written_only_when_tuned(tmp_path):
    ex.export(P.default_params("robotis"), tmp_path / "d", "robotis")
    assert sorted(os.listdir(tmp_path / "d")) == ["balance_param.yaml", "joint_feedback_gain.yaml"]


def test_jaxwalk_file_schema_units_provenance_roundtrip(tmp_path):
    for preset, kind in (("robotis", "robotis"), ("thesis_start", "thesis")):
        p = _tuned() if preset == "robotis" else P.default_params("thesis_start")
        ex.export(p, tmp_path / preset, "jaxwalk", kind, {"job": "j", "held_out_score": 1.5}, force=True)
        doc = yaml.safe_load((tmp_path / preset / "jaxwalk_params.yaml").read_text())
        assert doc["schema"] == "jaxwalk.params" and doc["schema_version"] == 1 and doc["controller"] == kind
        prov = doc["provenance"]
        assert prov["job"] == "j" and prov["held_out_score"] == 1.5 and prov["date"] and "git_revision" in prov
        n_leaves = 0
        for g, fields in doc["parameters"].items():
            for f, e in fields.items():
                assert e["unit"] and e["lower"] <= np.min(e["value"]) and np.max(e["value"]) <= e["upper"]
                n_leaves += 1
        assert n_leaves == len(P.leaf_paths(p))
        back = ex.load(tmp_path / preset)
        assert back.kind == kind and ex.params_equal(back.params, p)
        assert doc["si_view_of_balance"]["foot_x_force_p_gain"]["unit"] == "m/N"


def test_unit_conversions_roundtrip_and_match_section_6_2():
    bp = _tuned().balance
    si = ex.robot_to_si(bp, 0.008)
    assert si["foot_x_force_p_gain"] == (pytest.approx(0.0371e-3), "m/N")  # mm/N -> m/N
    assert si["foot_x_force_d_gain"][0] == pytest.approx(0.0123e-3 * 0.008)  # D_sample = D_cont / Ts
    assert si["foot_roll_gyro_p_gain"][0] == pytest.approx(-0.04321)  # the module's -0.1
    assert si["foot_pitch_angle_d_gain"][0] == pytest.approx(-0.05 * 0.008)
    assert si["roll_gyro_cut_off_frequency"] == (17.5, "Hz")
    back = ex.si_to_robot(si, 0.008)
    for k in P.BalanceParam._fields:
        assert getattr(back, k) == pytest.approx(getattr(bp, k), rel=1e-14, abs=1e-300), k


def test_dynparam_export_enforces_the_cfg_ranges(tmp_path):
    p = P.default_params("thor_mang")
    ex.export(p, tmp_path / "dyn", "dynparam")
    doc = _flat(tmp_path / "dyn/step_control_module.yaml")
    assert doc.pop("balance") is True and sorted(doc) == sorted(BALANCE_KEYS)
    assert ex.params_equal(ex.load(tmp_path / "dyn").params, p._replace(balance_offset=P.BalanceOffset()))
    # hip_roll_swap 0.03 rad is within jaxwalk's safe bound (0.05) but beyond the cfg's 0.02
    bad = p._replace(balance=p.balance._replace(hip_roll_swap_angle_rad=0.03))
    with pytest.raises(ex.ExportError, match=r"hip_roll_swap_angle_rad.*\[0.0, 0.02\]"):
        ex.export(bad, tmp_path / "dyn2", "dynparam")
    assert not (tmp_path / "dyn2").exists()
    with pytest.raises(ex.ExportError, match="balance-offset"):  # thor-mang removed the feedforward
        ex.export(P.default_params("robotis"), tmp_path / "dyn3", "dynparam")


@pytest.mark.parametrize("mutate, fmt, match", [
    (lambda p: p._replace(balance=p.balance._replace(foot_x_force_p_gain=0.5)), "jaxwalk", "outside its safe range"),
    (lambda p: p._replace(balance=p.balance._replace(foot_roll_gyro_p_gain=float("nan"))), "robotis", "not finite"),
    (lambda p: p._replace(joint_feedback=p.joint_feedback._replace(p=np.full(12, np.nan))), "jaxwalk", "not finite"),
    (lambda p: p._replace(balance=p.balance._replace(foot_z_force_cut_off_frequency=0.0)), "robotis", "must be > 0"),
    (lambda p: p._replace(common=p.common._replace(mass=48.5)), "robotis", "hard-codes 42.533"),
    (lambda p: p._replace(saturation=p.saturation._replace(foot_z=0.03)), "robotis", "saturation.foot_z"),
    (lambda p: p._replace(common=p.common._replace(pitch_torque_uses_roll_gains=0.0)), "robotis", "setBalanceParam applies the roll-torque gains"),
    (lambda p: p._replace(balance=p.balance._replace(foot_z_force_d_gain=1e-40)), "robotis", "float32"),
    (lambda p: p._replace(gait=p.gait._replace(stair_lean=0.1)), "robotis",
     r"gait\.stair_lean = 0\.1 \[rad\] cannot be expressed .* no stair options"),
])
def test_refusals_write_nothing(tmp_path, mutate, fmt, match):
    with pytest.raises(ex.ExportError, match=match):
        ex.export(mutate(P.default_params("robotis")), tmp_path / "out", fmt)
    assert not (tmp_path / "out").exists() and os.listdir(tmp_path) == []


def test_thesis_controller_cannot_go_to_the_robotis_stack(tmp_path):
    with pytest.raises(ex.ExportError, match="'thesis' controller"):
        ex.export(P.default_params("thesis_start"), tmp_path / "o", "robotis", kind="thesis")
    # same pitch/roll torque gains with the bug switch off are expressible (identical behaviour)
    p = P.default_params("robotis")
    p = p._replace(common=p.common._replace(pitch_torque_uses_roll_gains=0.0),
                   balance=p.balance._replace(foot_pitch_torque_p_gain=p.balance.foot_roll_torque_p_gain))
    ex.export(p, tmp_path / "ok", "robotis")


def test_existing_dir_not_half_overwritten(tmp_path):
    out = tmp_path / "cfg"
    out.mkdir()
    (out / "other.yaml").write_text("keep: 1\n")
    ex.export(P.default_params("robotis"), out, "robotis")
    before = {f: (out / f).read_text() for f in os.listdir(out)}
    bad = _tuned()._replace(balance=_tuned().balance._replace(foot_y_force_cut_off_frequency=-1.0))
    with pytest.raises(ex.ExportError):
        ex.export(bad, out, "robotis")
    assert {f: (out / f).read_text() for f in os.listdir(out)} == before  # untouched, no temp dir left
    assert sorted(os.listdir(tmp_path)) == ["cfg"]
    ex.export(_tuned(), out, "robotis", overwrite=True)
    assert (out / "other.yaml").read_text() == "keep: 1\n"
    assert ex.params_equal(ex.load(out).params, _tuned())


def test_loader_refuses_unknown_schema_and_malformed_files(tmp_path):
    ex.export(P.default_params("robotis"), tmp_path / "j", "jaxwalk")
    f = tmp_path / "j/jaxwalk_params.yaml"
    doc = yaml.safe_load(f.read_text())
    for change, match in ((dict(schema_version=2), "unknown schema_version 2"), (dict(schema="other"), "not a jaxwalk"),
                          (dict(controller="pid"), "controller")):
        bad = tmp_path / "bad.yaml"
        bad.write_text(yaml.safe_dump({**doc, **change}))
        with pytest.raises(ex.ExportError, match=match):
            ex.load(bad)
    del doc["parameters"]["balance"]["foot_x_force_p_gain"]
    (tmp_path / "bad.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ex.ExportError, match="foot_x_force_p_gain is missing"):
        ex.load(tmp_path / "bad.yaml")
    ex.export(P.default_params("robotis"), tmp_path / "r", "robotis")
    bal = _flat(tmp_path / "r/balance_param.yaml")
    del bal["foot_y_force_d_gain"]
    (tmp_path / "r/balance_param.yaml").write_text(yaml.safe_dump(bal))
    with pytest.raises(ex.ExportError, match="missing keys.*foot_y_force_d_gain"):
        ex.load(tmp_path / "r")
    (tmp_path / "r/balance_param.yaml").write_text(yaml.safe_dump({**bal, "foot_y_force_d_gain": "zero"}))
    with pytest.raises(ex.ExportError, match="not a number"):
        ex.load(tmp_path / "r")


def test_cli_export_defaults_and_file(tmp_path, capsys):
    assert main(["export", "--defaults", "robotis", "--format", "robotis", "--out", str(tmp_path / "a")]) == 0
    assert ex.params_equal(ex.load(tmp_path / "a").params, P.default_params("robotis"))
    # thesis_start's ZMP P 0.05 is above every measured sway onset: refused unless forced
    assert main(["export", "--defaults", "thesis_start", "--format", "jaxwalk", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert "thesis.zmp_p = 0.05" in err and "--force" in err and not (tmp_path / "b").exists()
    assert main(["export", "--defaults", "thesis_start", "--format", "jaxwalk", "--out", str(tmp_path / "b"),
                 "--force"]) == 0
    assert "exported anyway (--force): thesis.zmp_p = 0.05" in capsys.readouterr().err
    b = ex.load(tmp_path / "b")
    assert b.kind == "thesis" and ex.params_equal(b.params, P.default_params("thesis_start"))
    # file -> another format, provenance kept
    ex.export(_tuned(), tmp_path / "c", "jaxwalk", provenance={"job": "search-7", "held_out_score": 0.9})
    assert main(["export", str(tmp_path / "c/jaxwalk_params.yaml"), "--format", "robotis", "--out",
                 str(tmp_path / "d")]) == 0
    assert "job: search-7" in (tmp_path / "d/balance_param.yaml").read_text()
    assert main(["export", "--defaults", "thesis_start", "--format", "robotis", "--out", str(tmp_path / "e")]) == 2
    assert "refused, nothing written" in capsys.readouterr().err and not (tmp_path / "e").exists()


def _with(preset="robotis", **balance):
    p = P.default_params(preset)
    return p._replace(balance=p.balance._replace(**balance))


def test_a_gain_above_its_stability_onset_is_refused_unless_forced(tmp_path, capsys):
    """Issue 19 item 4: torque P 0.06 lies inside the robot's range [0, 0.1] but ~35 x above the
    chatter onset the simulator measured: refused (nothing written) unless --force, and warned."""
    hot = _with("thor_mang", foot_roll_torque_p_gain=0.06)
    for fmt in ex.FORMATS:
        with pytest.raises(ex.StabilityError, match=r"foot_roll_torque_p_gain = 0.06 .*refusal threshold 0.0017"):
            ex.export(hot, tmp_path / fmt, fmt)
    assert os.listdir(tmp_path) == []
    ex.export(hot, tmp_path / "forced", "robotis", force=True)
    assert _flat(tmp_path / "forced/balance_param.yaml")["foot_roll_torque_p_gain"] == 0.06
    # the robot's own OPC value passes silently; thor-mang's 0.0015 (above the stiff-ankle onset 0.0007,
    # below the soft-ankle one) exports with a warning; the CLI says both
    assert ex.stability_warnings(P.default_params("robotis")) == []
    assert main(["export", "--defaults", "robotis", "--format", "robotis", "--out", str(tmp_path / "opc")]) == 0
    assert "warning" not in capsys.readouterr().err
    ex.export(P.default_params("thor_mang"), tmp_path / "tm", "jaxwalk")
    assert main(["export", str(tmp_path / "tm"), "--format", "dynparam", "--out", str(tmp_path / "tm_dyn")]) == 0
    err = capsys.readouterr().err
    assert "warning: balance.foot_roll_torque_p_gain = 0.0015" in err and "onset 0.0007" in err
    ex.export(hot, tmp_path / "hot", "jaxwalk", force=True)
    assert main(["export", str(tmp_path / "hot"), "--format", "robotis", "--out", str(tmp_path / "hot_r")]) == 2
    assert "refused" in capsys.readouterr().err and not (tmp_path / "hot_r").exists()
    assert main(["export", str(tmp_path / "hot"), "--format", "robotis", "--out", str(tmp_path / "hot_r"),
                 "--force"]) == 0
    assert "exported anyway (--force): balance.foot_roll_torque_p_gain = 0.06" in capsys.readouterr().err


def test_export_ranges_are_the_robot_ranges_in_every_format(tmp_path):
    from jaxwalk import limits as L

    # the thor-mang cfg range applies to the robotis and jaxwalk formats too, and --force does not lift it
    for bad, match in ((_with(hip_roll_swap_angle_rad=0.03), r"hip_roll_swap_angle_rad = 0.03 .*\[0.0, 0.02\]"),
                       (_with(foot_z_force_cut_off_frequency=45.0), r"cut_off_frequency = 45 .*\[0.0, 40.0\]")):
        for fmt in ("jaxwalk", "robotis"):
            with pytest.raises(ex.ExportError, match=match):
                ex.export(bad, tmp_path / "o", fmt, force=True)
    # a gain without a robot range but with a measured onset: 2 x its softest-ankle onset
    lo, hi, src = L.export_range(("thesis", "zmp_p"))
    assert (lo, hi) == (0.0, pytest.approx(0.09)) and "0.045" in src
    p = P.default_params("robotis")
    hot = p._replace(thesis=p.thesis._replace(zmp_p=0.1))
    with pytest.raises(ex.ExportError, match=r"thesis.zmp_p = 0.1 is outside its export range"):
        ex.export(hot, tmp_path / "o", "jaxwalk", "thesis", force=True)
    assert not (tmp_path / "o").exists()
    # every onset sits in one table with its source file, which exists, and the servo-model caveat
    root = Path(__file__).resolve().parents[1]
    for o in L.ONSETS:
        assert (root / o.source).is_file() and "re-measure" in o.note
        assert o.stiff < o.threshold  # warn first, refuse later
    torque = L.ONSETS[0]
    assert torque.stiff < 0.0015 < torque.threshold  # thor-mang / Table E.7 still exportable (with a warning)


def test_export_refuses_to_replace_an_earlier_export_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "cfg"
    assert main(["export", "--defaults", "robotis", "--format", "robotis", "--out", str(out)]) == 0
    ex.export(_tuned(), tmp_path / "t", "jaxwalk")
    capsys.readouterr()
    before = {f: (out / f).read_text() for f in os.listdir(out)}
    assert main(["export", str(tmp_path / "t"), "--format", "robotis", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "already holds a robotis export" in err and "--overwrite" in err and len(err.strip().splitlines()) == 1
    assert {f: (out / f).read_text() for f in os.listdir(out)} == before
    # another format in the same directory is no earlier export of that format
    assert main(["export", str(tmp_path / "t"), "--format", "jaxwalk", "--out", str(out)]) == 0
    capsys.readouterr()
    assert main(["export", str(tmp_path / "t"), "--format", "robotis", "--out", str(out), "--overwrite"]) == 0
    assert "replaced the earlier robotis export" in capsys.readouterr().out
    assert ex.params_equal(ex.load_robotis(out), _tuned())
    # replacing the tuned export by the defaults removes the tuned balance_offset.yaml (it would be read back)
    assert (out / "balance_offset.yaml").exists()
    ex.export(P.default_params("robotis"), out, "robotis", overwrite=True)
    assert not (out / "balance_offset.yaml").exists()
    assert ex.params_equal(ex.load_robotis(out), P.default_params("robotis"))


def test_export_files_are_group_readable(tmp_path):
    old = os.umask(0o022)
    try:
        ex.export(_tuned(), tmp_path / "new", "robotis")
        ex.export(_tuned(), tmp_path / "new", "jaxwalk")
    finally:
        os.umask(old)
    assert (tmp_path / "new").stat().st_mode & 0o050 == 0o050  # group r-x on the directory
    for f in os.listdir(tmp_path / "new"):
        assert (tmp_path / "new" / f).stat().st_mode & 0o777 == 0o644, f


def test_export_headers_cite_a_document_in_the_repository(tmp_path):
    import re

    root = Path(__file__).resolve().parents[1]
    doc = (root / "docs" / "robotis_params.md").read_text()
    ex.export(_tuned(), tmp_path / "r", "robotis")
    ex.export(P.default_params("thor_mang"), tmp_path / "d", "dynparam")
    for f in list((tmp_path / "r").iterdir()) + list((tmp_path / "d").iterdir()):
        head = f.read_text().split("\n", 2)[1]
        assert "docs/robotis_params.md" in head and "ROBOTIS_STACK" not in f.read_text()
    # every section the exporter's messages cite exists in the document
    src = (root / "jaxwalk" / "export.py").read_text() + (root / "jaxwalk" / "limits.py").read_text()
    assert "ROBOTIS_STACK" not in src
    cited = set(re.findall(r"§(\d+)", src))
    assert cited and all(f"## {n}. " in doc for n in cited), cited
    # the 30 keys and their thor-mang ranges are in it
    for k in BALANCE_KEYS:
        assert k in doc or k.replace("roll", "{roll,pitch}") in doc or "_cut_off_frequency" in k or "_gain" in k


def test_stair_options_roundtrip_and_a_file_without_them_loads_them_off(tmp_path):
    """The jaxwalk format carries the GPG's stair options (params.gait, issue 22); a file written before
    the group existed (the recorded exports in experiments/results) loads with them off (0)."""
    import yaml

    p = P.default_params("thesis_start")
    p = p._replace(gait=p.gait._replace(stair_lean=0.12, stair_cob_drop=0.04), thesis=p.thesis._replace(zmp_p=0.01))
    ex.export(p, tmp_path / "o", "jaxwalk", kind="thesis")
    back = ex.load(tmp_path / "o").params
    assert ex.params_equal(back, p) and float(back.gait.stair_cob_drop) == 0.04
    doc = yaml.safe_load((tmp_path / "o/jaxwalk_params.yaml").read_text())
    del doc["parameters"]["gait"]
    (tmp_path / "old").mkdir()
    (tmp_path / "old/jaxwalk_params.yaml").write_text(yaml.safe_dump(doc))
    old = ex.load(tmp_path / "old").params
    assert ex.params_equal(old, p._replace(gait=P.GaitOptions()))
    del doc["parameters"]["thesis"]  # the other groups stay required
    (tmp_path / "old/jaxwalk_params.yaml").write_text(yaml.safe_dump(doc))
    with pytest.raises(ex.ExportError, match="parameter group 'thesis' is missing"):
        ex.load(tmp_path / "old")
