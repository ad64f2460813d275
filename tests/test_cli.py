"""The command line (issue 19 items 2 and 3): user errors end in one line and exit status 2 before
anything runs, the long steps say what they wait for, the JAX compilation cache. No test here
compiles the closed loop: the simulator is replaced where a command would reach it."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from jaxwalk import cli
from jaxwalk import export as ex
from jaxwalk import params as P

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def no_sim(monkeypatch):
    """jaxwalk.sim.simulate replaced by a failure: a user error must be caught before it."""
    from jaxwalk import sim

    def boom(*a, **k):
        raise AssertionError("the simulation started although the command line was wrong")

    monkeypatch.setattr(sim, "simulate", boom)


def _one_line_error(capsys, prefix="jaxwalk simulate: "):
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(prefix), cap.err
    assert "Traceback" not in cap.err + cap.out
    return lines[0]


def _gains_file(tmp_path):
    ex.export(P.default_params("robotis"), tmp_path / "g", "jaxwalk")
    return tmp_path / "g" / "jaxwalk_params.yaml"


def test_simulate_unknown_scenario(no_sim, capsys):
    assert cli.main(["simulate", "moonwalk"]) == 2
    line = _one_line_error(capsys)
    assert "unknown scenario 'moonwalk'" in line and "default_gait" in line


def test_simulate_missing_gains_file(no_sim, capsys, tmp_path):
    assert cli.main(["simulate", "stand", "--gains", str(tmp_path / "nothing.yaml")]) == 2
    assert "nothing.yaml: no such parameter file" in _one_line_error(capsys)


def test_simulate_truncated_gains_file(no_sim, capsys, tmp_path):
    f = _gains_file(tmp_path)
    text = f.read_text()
    for cut in (len(text) // 2, len(text) // 3 + 7):
        f.write_text(text[:cut])
        assert cli.main(["simulate", "stand", "--gains", str(f)]) == 2
        line = _one_line_error(capsys)
        assert str(f) in line and ("missing" in line or "malformed YAML" in line), line


def test_simulate_wrong_version_gains_file(no_sim, capsys, tmp_path):
    f = _gains_file(tmp_path)
    doc = yaml.safe_load(f.read_text())
    f.write_text(yaml.safe_dump({**doc, "schema_version": 7}))
    assert cli.main(["simulate", "stand", "--gains", str(f)]) == 2
    assert "unknown schema_version 7; this jaxwalk reads version 1" in _one_line_error(capsys)
    f.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")  # not even text
    assert cli.main(["simulate", "stand", "--gains", str(f)]) == 2
    assert "not a text (YAML) file" in _one_line_error(capsys)


def test_simulate_bad_numbers_and_unwritable_outputs(no_sim, capsys, tmp_path):
    assert cli.main(["simulate", "stand", "--batch", "0"]) == 2
    assert "--batch 0: must be >= 1" in _one_line_error(capsys)
    assert cli.main(["simulate", "stand", "--chunk", "-3"]) == 2
    assert "--chunk -3" in _one_line_error(capsys)
    # the outputs are checked before the (long) simulation, so no result is lost at the end
    assert cli.main(["simulate", "stand", "--json", str(tmp_path / "no" / "dir" / "out.json")]) == 2
    assert "does not exist" in _one_line_error(capsys)
    assert cli.main(["simulate", "stand", "--rrd", str(tmp_path)]) == 2
    assert "is a directory" in _one_line_error(capsys)


def test_unknown_physics_backend_is_one_line(no_sim, capsys, tmp_path):
    """--physics (issue 20): an unknown backend is refused with the value and the choices, exit status 2."""
    assert cli.main(["simulate", "stand", "--physics", "bullet"]) == 2
    assert _one_line_error(capsys).endswith("--physics 'bullet': expected one of jax, warp, auto")
    quick = ROOT / "tuning" / "jobs" / "quickstart.toml"
    assert cli.main(["tune", str(quick), "--out", str(tmp_path / "q"), "--evaluator", "analytic",
                     "--physics", "bullet"]) == 2
    assert "--physics 'bullet': expected one of jax, warp, auto" in _one_line_error(capsys, "jaxwalk tune: ")
    assert not (tmp_path / "q").exists()


def test_replay_and_export_user_errors_are_one_line(capsys, tmp_path):
    assert cli.main(["replay", str(tmp_path)]) == 2
    _one_line_error(capsys, "jaxwalk replay: ")
    assert cli.main(["export", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")]) == 2
    _one_line_error(capsys, "jaxwalk export: ")
    (tmp_path / "file").write_text("x")
    assert cli.main(["export", "--defaults", "robotis", "--out", str(tmp_path / "file")]) == 2
    assert "not a directory" in _one_line_error(capsys, "jaxwalk export: ")


def test_simulate_prints_one_wall_time_with_its_scope(monkeypatch, capsys, tmp_path):
    from jaxwalk import metrics as M
    from jaxwalk import sim

    def fake(names, *, batch, progress, **kw):
        progress(batch, batch)
        z = np.zeros(batch)
        o = M.Outcome(**{k: z.copy() for k in M.Outcome._fields})._replace(success=np.ones(batch, bool),
                                                                          failure=np.zeros(batch, int))
        return o, None, dict(n_ticks=10, sim_seconds=0.08, wall_seconds=123.0, names=[names] * batch,
                             devices=["cpu"], controller=kw["controller"], noise=kw["noise"])

    monkeypatch.setattr(sim, "simulate", fake)
    out_json = tmp_path / "s.json"
    assert cli.main(["simulate", "stand", "--batch", "2", "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    import re

    timed = [ln for ln in out.splitlines() if "wall time" in ln or re.search(r"\d s\)", ln)]
    assert len(timed) == 1 and cli.WALL_SCOPE in timed[0], out
    import json

    rec = json.loads(out_json.read_text())
    assert rec["wall_scope"] == cli.WALL_SCOPE and rec["wall_seconds"] < 100.0  # the CLI's clock, not the fake's


def test_model_says_what_it_waits_for(monkeypatch, capsys):
    from jaxwalk import robot

    seen = []

    def check(name):
        def fn(model, seconds):
            seen.append((name, capsys.readouterr().out))  # what was printed before the long call
            return dict(pelvis_height_m=0.72, fz_left_N=221.0, fz_right_N=221.0, fz_expected_N=221.3, roll_rad=0.0,
                        pitch_rad=0.0, fell=False)
        return fn

    monkeypatch.setattr(robot, "stand_check_mjx", check("mjx"))
    monkeypatch.setattr(robot, "stand_check_c", check("c"))
    assert cli.main(["model", "--seconds", "0.5"]) == 0
    (n1, before_mjx), (n2, before_c) = seen
    assert n1 == "mjx" and "MJX: compiling the physics step" in before_mjx and "loading the THORMANG3 model" in before_mjx
    assert n2 == "c" and "MuJoCo C: simulating 0.5 s" in before_c


def test_compile_notice_before_each_new_compilation(monkeypatch):
    from jaxwalk import sim

    calls = []
    monkeypatch.setattr(sim, "compile_notice", lambda: calls.append(1))
    monkeypatch.setattr(sim, "_CALLED", set())
    cfg = sim.SimConfig(controller="robotis", gait=sim.controller_gait("robotis"), n_ticks=5)
    a = (np.zeros((4, 3), np.float32), np.zeros(4, np.int32))
    sim._before_call(cfg, "mx", a)
    sim._before_call(cfg, "mx", (np.ones((4, 3), np.float32), np.ones(4, np.int32)))  # same shapes: compiled
    assert len(calls) == 1
    sim._before_call(cfg, "mx", (np.zeros((8, 3), np.float32), np.zeros(8, np.int32)))  # new batch: compiles
    assert len(calls) == 2
    # the CLI installs the notice with the promised text
    cli._setup_jax()
    assert sim.compile_notice is not None and cli.COMPILE_NOTICE.startswith(
        "compiling the closed loop (first call, ~1 min on CPU")


def test_jax_cache_location_override_and_clear(monkeypatch, tmp_path, capsys):
    for var in ("JAXWALK_JAX_CACHE", "JAX_COMPILATION_CACHE_DIR"):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cli.jax_cache_dir() == tmp_path / "xdg" / "jaxwalk" / "jax"  # the user's cache folder
    monkeypatch.setenv("JAX_COMPILATION_CACHE_DIR", str(tmp_path / "jaxvar"))
    assert cli.jax_cache_dir() == tmp_path / "jaxvar"
    monkeypatch.setenv("JAXWALK_JAX_CACHE", str(tmp_path / "mine"))
    assert cli.jax_cache_dir() == tmp_path / "mine"
    (tmp_path / "mine" / "sub").mkdir(parents=True)
    (tmp_path / "mine" / "sub" / "entry").write_bytes(b"x" * 1000)
    assert cli.main(["cache"]) == 0 and "1 files" in capsys.readouterr().out
    assert cli.main(["cache", "--clear"]) == 0
    assert f"cleared {tmp_path / 'mine'}" in capsys.readouterr().out and not (tmp_path / "mine").exists()
    monkeypatch.setenv("JAXWALK_JAX_CACHE", "off")
    assert cli.jax_cache_dir() is None


def test_cli_process_sets_the_cache_and_drops_the_warp_lines(tmp_path):
    """A fresh process: the CLI points JAX at the cache folder and mujoco-mjx's 'Failed to import
    warp' lines (printed when NVIDIA Warp is absent; jaxwalk does not use it) do not reach the user."""
    env = {k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}
    env.update(PYTHONPATH=str(ROOT), JAX_PLATFORMS="cpu", JAXWALK_JAX_CACHE=str(tmp_path / "c"))
    code = ("import sys; from jaxwalk import cli; rc = cli.main(sys.argv[1:]); import jax; "
            "print('CACHE', jax.config.jax_compilation_cache_dir); sys.exit(rc)")
    r = subprocess.run([sys.executable, "-c", code, "simulate", "moonwalk"], env=env, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and "unknown scenario 'moonwalk'" in r.stderr
    assert "warp" not in (r.stdout + r.stderr).lower(), r.stdout + r.stderr
    assert f"CACHE {tmp_path / 'c'}" in r.stdout and (tmp_path / "c").is_dir()


def test_tune_redo_heldout_needs_resume(capsys, tmp_path):
    quick = ROOT / "tuning" / "jobs" / "quickstart.toml"
    assert cli.main(["tune", str(quick), "--out", str(tmp_path / "q"), "--evaluator", "analytic",
                     "--redo-heldout"]) == 2
    assert "give --resume too" in _one_line_error(capsys, "jaxwalk tune: ") and not (tmp_path / "q").exists()
