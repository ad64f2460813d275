"""Job files: the example jobs parse; bad keys and values are refused by key path, value and range."""

import json
import re
from pathlib import Path

import pytest

from jaxwalk import params as JP
from tuning import job as J

JOBS = Path(__file__).resolve().parents[1] / "tuning" / "jobs"

BASE = """
name = "t"
controller = "robotis"
preset = "robotis"
[[search]]
path = "balance.foot_roll_gyro_p_gain"
lower = 0.0
upper = 1.0
[[scenarios]]
name = "stand"
[objective]
[[objective.terms]]
metric = "success_rate"
"""


def test_example_jobs_parse():
    for name in ("quickstart", "robotis_default_gait", "thesis_stairs", "stairs_gait_options", "stairs_4096",
                 "stairs_targets"):
        job = J.load(JOBS / f"{name}.toml")
        assert job.name == name
        for s in job.search:
            meta = JP.leaf_meta(J.parse_path(s.path)[0])
            assert meta.lower <= s.lower < s.upper <= meta.upper
    q = J.load(JOBS / "quickstart.toml")
    assert len(q.search) == 2 and q.optimizer.population == 8 and q.optimizer.generations == 4
    big = J.load(JOBS / "stairs_4096.toml")  # issue 20's measured search: 100 generations of 4096 rollouts
    assert big.generation_batch == 4096 and big.optimizer.generations == 100
    assert [s.path for s in big.search] == [s.path for s in J.load(JOBS / "stairs_gait_options.toml").search]


def test_defaults_and_fingerprint():
    job = J.loads(BASE)
    assert job.optimizer.kind == "cmaes" and job.objective.mode == "lexicographic"
    assert job.objective.terms[0].goal == "max"  # success rate is maximised by default
    assert job.scenarios.entries[0].sensor == "none"
    other = J.loads(BASE.replace('upper = 1.0', 'upper = 0.9'))
    assert job.fingerprint() == J.loads(BASE).fingerprint() != other.fingerprint()


@pytest.mark.parametrize("patch, expect", [
    (('preset = "robotis"', 'preset = "robotis"\npopsize = 3'), r"popsize: unknown key"),
    (('[objective]', '[optimizer]\npopsize = 4\n[objective]'), r"optimizer\.popsize: unknown key"),
    (('upper = 1.0', 'upper = 5.0'), r"search\[0\]\.upper = 5\.0 is outside the safe range \[0\.0, 2\.0\]"),
    (('lower = 0.0', 'lower = 0.0\nscale = "log"'), r"search\[0\]: scale = 'log' needs lower > 0"),
    (('lower = 0.0', 'lower = 1.5'), r"lower = 1\.5 must be < upper = 1\.0"),
    (('name = "stand"', 'name = "moonwalk"'), r"scenarios\[0\]\.name = 'moonwalk' is not allowed"),
    (('name = "stand"', 'name = "stand"\nrollouts = 0'), r"scenarios\[0\]\.rollouts = 0 is outside the allowed range \[1, 4096\]"),
    (('name = "stand"', 'name = "stand"\nnoise = "loud"'), r"noise = 'loud' is not allowed; expected one of \['none', 'thesis'\]"),
    (('metric = "success_rate"', 'metric = "happiness"'), r"objective\.terms\[0\]\.metric = 'happiness' is not allowed"),
    (('controller = "robotis"', 'controller = "mpc"'), r"controller = 'mpc' is not allowed"),
    (('path = "balance.foot_roll_gyro_p_gain"', 'path = "balance.nope"'), r"search\[0\]\.path: 'balance\.nope' is not a parameter leaf"),
    (('path = "balance.foot_roll_gyro_p_gain"', 'path = "joint_feedback.p"'), r"array leaf of shape \(12,\)"),
    (('path = "balance.foot_roll_gyro_p_gain"', 'path = "joint_feedback.p[12]"'), r"index 12 is outside \[0, 11\]"),
    (('path = "balance.foot_roll_gyro_p_gain"', 'path = "balance.foot_pitch_torque_p_gain"'),
     r"search\[0\]\.path = 'balance\.foot_pitch_torque_p_gain' has no effect: preset 'robotis' keeps "
     r"common\.pitch_torque_uses_roll_gains = 1 .* applies balance\.foot_roll_torque_p_gain in its place"),
    (('[objective]', '[optimizer]\nkind = "openai_es"\npopulation = 7\n[objective]'), r"must be even"),
    (('[objective]', '[optimizer]\ngenerations = 2.5\n[objective]'), r"optimizer\.generations = 2\.5 must be of type int"),
    (('[objective]', '[optimizer]\nsigma0 = true\n[objective]'), r"optimizer\.sigma0 = True must be of type float"),
    (('[objective]', '[heldout]\nbaselines = ["robotis", "alien"]\n[objective]'), r"heldout\.baselines"),
    (('name = "stand"', 'name = "stand"\nankle_kp_scale = [0.5, 0.2]'), r"scenarios\[0\]\.ankle_kp_scale = \[0\.5, 0\.2\] must be \[lo, hi\] with 0 < lo <= hi <= 4"),
    (('name = "stand"', 'name = "stand"\nankle_kp_scale = [0.0, 1.0]'), r"ankle_kp_scale = \[0\.0, 1\.0\]"),
    (('name = "stand"', 'name = "stand"\nankle_kp_scale = 0.5'), r"ankle_kp_scale = 0\.5 must be \[lo, hi\]"),
])
def test_refusals_name_key_value_and_range(patch, expect):
    old, new = patch
    assert old in BASE
    with pytest.raises(J.JobError, match=expect):
        J.loads(BASE.replace(old, new, 1))


def test_ankle_stiffness_range_reaches_the_world_spec():
    from tuning import scenarios as SC

    job = J.loads(BASE.replace('name = "stand"', 'name = "stand"\nnoise = "thesis"\nankle_kp_scale = [0.25, 1]'))
    e = job.scenarios.entries[0]
    assert e.ankle_kp_scale == (0.25, 1.0)
    spec = SC.world_spec(e)
    assert spec.model.ankle_kp_scale == (0.25, 1.0) and spec.model.kp_scale == (0.8, 1.2)  # others: thesis
    assert SC.entry_from_dict(json.loads(json.dumps(SC.describe(job.scenarios)))[0]) == e  # report round trip
    assert SC.world_spec(J.loads(BASE).scenarios.entries[0]).model.ankle_kp_scale is None
    assert job.fingerprint() != J.loads(BASE.replace('name = "stand"', 'name = "stand"\nnoise = "thesis"')).fingerprint()


def test_all_problems_reported_at_once_and_missing_sections():
    bad = BASE.replace("upper = 1.0", "upper = 9.0").replace('name = "stand"', 'name = "x"') + "\nfoo = 1\n"
    with pytest.raises(J.JobError) as e:
        J.loads(bad)
    msg = str(e.value)
    assert "search[0].upper" in msg and "scenarios[0].name" in msg and "foo: unknown key" in msg
    with pytest.raises(J.JobError, match=r"search: required array of tables"):
        J.loads(re.sub(r"\[\[search\]\][^\[]*", "", BASE))


def test_landing_hysteresis_refused_for_overlapping_threshold_ranges():
    txt = (BASE.replace('preset = "robotis"', 'preset = "thesis_start"')
           .replace('path = "balance.foot_roll_gyro_p_gain"\nlower = 0.0\nupper = 1.0',
                    'path = "thesis.swinging_threshold"\nlower = -200.0\nupper = -20.0'))
    with pytest.raises(J.JobError, match=r"swinging_threshold .* must stay above thesis\.landing_threshold"):
        J.loads(txt)  # the thesis preset's landing threshold is -150 N


def test_file_errors_name_the_file(tmp_path):
    p = tmp_path / "j.toml"
    p.write_text("name = [unclosed")
    with pytest.raises(J.JobError, match=r"j\.toml: job is not valid TOML"):
        J.load(p)


def test_search_bounds_past_the_export_range_need_an_explicit_key():
    """Issue 19 item 4: a search stays inside the range the robot may be set to (jaxwalk.limits)
    unless the job says beyond_export_range = true; the flag changes no fingerprint."""
    hip = BASE.replace('path = "balance.foot_roll_gyro_p_gain"', 'path = "balance.hip_roll_swap_angle_rad"').replace(
        "upper = 1.0", "upper = 0.04")
    with pytest.raises(J.JobError, match=r"search\[0\]\.upper = 0\.04 is outside the export range \[0\.0, 0\.02\].*"
                                         r"BalanceParameters\.cfg.*beyond_export_range = true"):
        J.loads(hip)
    wide = J.loads(hip.replace("upper = 0.04", "upper = 0.04\nbeyond_export_range = true"))
    assert wide.search[0].beyond_export_range and wide.to_dict()["search"][0]["beyond_export_range"] is True
    assert "beyond_export_range" not in J.loads(BASE).to_dict()["search"][0]
    import dataclasses

    unflagged = J.replace(wide, search=(dataclasses.replace(wide.search[0], beyond_export_range=False),))
    assert wide.fingerprint() == unflagged.fingerprint()
    with pytest.raises(J.JobError, match=r"upper = 0\.3 is outside the export range \[0\.0, 0\.09\] \[m/m\] of thesis\.zmp_p"):
        J.loads(BASE.replace('path = "balance.foot_roll_gyro_p_gain"', 'path = "thesis.zmp_p"').replace(
            "upper = 1.0", "upper = 0.3"))


def test_a_search_over_the_stair_options_gives_each_candidate_its_own_reference(monkeypatch):
    """Issue 22 item 3: ``gait.*`` leaves are searchable; a job that searches one makes the evaluator
    build every candidate's reference from its params.gait (SimConfig.gait_from_params), and a job
    that searches none leaves the static GPG (the compiled programs of earlier jobs) as it was."""
    import sys
    import types

    import numpy as np

    from tuning import evaluators as EV
    from tuning.space import SearchSpace

    txt = (BASE.replace('controller = "robotis"', 'controller = "thesis"').replace('preset = "robotis"', 'preset = "thesis_start"')
           .replace('path = "balance.foot_roll_gyro_p_gain"\nlower = 0.0\nupper = 1.0',
                    'path = "gait.stair_lean"\nlower = 0.0\nupper = 0.3\n[[search]]\npath = "gait.stair_cob_drop"\n'
                    'lower = 0.0\nupper = 0.08'))
    job = J.loads(txt)
    with pytest.raises(J.JobError, match=r"search\[0\]\.upper = 0\.9 is outside the safe range \[-0\.5, 0\.5\]"):
        J.loads(txt.replace("upper = 0.3", "upper = 0.9"))
    space = SearchSpace.from_job(job)
    batch = space.params_batch(np.array([[0.0, 0.0], [1.0, 1.0]]))
    np.testing.assert_allclose(np.asarray(batch.gait.stair_lean), [0.0, 0.3])
    np.testing.assert_allclose(np.asarray(batch.gait.stair_cob_drop), [0.0, 0.08])
    seen = []
    monkeypatch.setitem(sys.modules, "jaxwalk.sim", types.SimpleNamespace(evaluate=lambda *a, **kw: seen.append(kw)))
    EV.sim_evaluator(job)(batch, job.scenarios, None)
    EV.sim_evaluator(J.loads(BASE))(batch, job.scenarios, None)
    assert seen[0].get("gait_from_params") is True and "gait_from_params" not in seen[1]


def test_physics_backend_setting():
    """``physics`` (issue 20): jax by default and out of the fingerprint (older runs resume), warp accepted and
    fingerprinted, an unknown name refused with the value and the choices, gradients refused on Warp."""
    job = J.loads(BASE)
    assert job.physics == "jax" and "physics" not in job.to_dict()
    warp = J.loads('physics = "warp"\n' + BASE)
    assert warp.physics == "warp" and warp.fingerprint() != job.fingerprint()
    assert J.with_physics(job, "warp").fingerprint() == warp.fingerprint()
    with pytest.raises(J.JobError, match=r"physics = 'bullet' is not allowed; expected one of \['jax', 'warp', 'auto'\]"):
        J.loads('physics = "bullet"\n' + BASE)
    grad = BASE.replace("[objective]", '[optimizer]\nkind = "gradient"\n[objective]')
    assert J.loads(grad).physics == "jax"
    with pytest.raises(J.JobError, match=r"physics = 'warp' with optimizer\.kind = 'gradient': gradients need physics = 'jax'"):
        J.loads('physics = "warp"\n' + grad)
    for bad, msg in (("bullet", r"^--physics 'bullet': expected one of jax, warp, auto$"),
                     ("warp", r"^--physics warp with optimizer\.kind = 'gradient'")):
        with pytest.raises(J.JobError, match=msg) as e:
            J.with_physics(J.loads(grad), bad)
        assert "\n" not in str(e.value)


def test_physics_auto_is_warp_on_a_gpu_only(monkeypatch):
    """``physics = "auto"`` (the default, issue 20): jax on this CPU (fingerprints of older runs unchanged);
    warp where JAX's default backend is a GPU and warp-lang is installed, but jax for a gradient job there."""
    import importlib.util

    import jax

    from jaxwalk import types as JT

    assert J.loads(BASE).physics == "jax" == J.loads('physics = "auto"\n' + BASE).physics
    assert importlib.util.find_spec("warp") is not None  # a dependency (pyproject)
    monkeypatch.setattr(jax, "default_backend", lambda: "gpu")
    grad = BASE.replace("[objective]", '[optimizer]\nkind = "gradient"\n[objective]')
    assert J.loads(BASE).physics == "warp" and J.loads(grad).physics == "jax"
    assert J.with_physics(J.loads('physics = "jax"\n' + BASE), "auto").physics == "warp"
    assert JT.resolve_physics("auto") == "warp" and JT.resolve_physics("auto", gradient=True) == "jax"
    assert JT.resolve_physics("jax") == "jax"
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None)  # no warp-lang on this GPU box
    assert JT.resolve_physics("auto") == "jax"
    with pytest.raises(ValueError, match=r"^physics='bullet': expected one of jax, warp, auto$"):
        JT.resolve_physics("bullet")
