"""The THORMANG3 MJCF: structure, reproducibility, MJX/MuJoCo C agreement, standing check, CLI."""

import json
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

from jaxwalk import robot

ROOT = Path(__file__).resolve().parents[1]
URDF = ROOT.parent / "shared" / "thormang3" / "thormang3.real_inertia.urdf"


@pytest.mark.parametrize("variant,mass", [("nominal", 42.535), ("johnny5", 48.5)])
def test_model_structure(variant, mass):
    model = robot.load_model(variant)
    assert mujoco.mj_getTotalmass(model) == pytest.approx(mass, abs=1e-3)
    # free joint, 12 legs, the rubber sole's pitch and roll per foot (between the legs in qpos)
    assert model.nq == 23 and model.nv == 22 and model.nu == 12
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert robot.leg_qpos_adr(model).tolist() == [*range(7, 13), *range(15, 21)]
    rigid = robot.load_model(variant, sole="rigid")
    assert rigid.nq == 19 and rigid.nv == 18 and robot.leg_qpos_adr(rigid).tolist() == list(range(7, 19))
    assert mujoco.mj_getTotalmass(rigid) == pytest.approx(mass, abs=1e-3)
    np.testing.assert_allclose(rigid.key_qpos[0], np.delete(model.key_qpos[0], [13, 14, 21, 22]))
    with pytest.raises(ValueError, match="sole='foam'"):
        robot.load_model(variant, sole="foam")
    # torque limits: H54-100 on hip yaw, H54-200 elsewhere
    lim = model.actuator_forcerange[:, 1]
    np.testing.assert_allclose(lim, 2.4 * robot.CONTINUOUS_TORQUE, atol=0.06)  # peak = 2.4 x continuous
    # only sole spheres can collide, and only with floor/terrain (no self-collision)
    colliders = [model.geom(i).name for i in range(model.ngeom) if model.geom_contype[i]]
    assert len(colliders) == 8 and all("_sole_" in n for n in colliders)
    for i in range(model.ngeom):
        if model.geom_contype[i]:
            assert model.geom_conaffinity[i] == 0
    # F/T frame 0.0275 m above the sole plane, z axis down
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_kinematics(model, data)
    for s in ("r", "l"):
        ft, sole = data.site(f"{s}_foot_ft"), data.site(f"{s}_sole")
        assert ft.xpos[2] - sole.xpos[2] == pytest.approx(0.0275, abs=1e-9)
        assert ft.xmat.reshape(3, 3)[:, 2] @ [0, 0, 1] == pytest.approx(-1.0)
        assert sole.xpos[2] == pytest.approx(0.0, abs=1e-6)  # initial pose stands on the floor


@pytest.mark.skipif(not URDF.is_file(), reason="shared URDF not available")
def test_mjcf_is_reproducible(tmp_path):
    subprocess.run([sys.executable, str(ROOT / "assets/thormang3/build_mjcf.py"), "--urdf", str(URDF),
                    "--out", str(tmp_path)], check=True, capture_output=True)
    for v in robot.VARIANTS:
        assert (tmp_path / f"thormang3_{v}.xml").read_text() == robot.model_path(v).read_text()


def test_mjx_step_matches_mujoco_c():
    """MJX and MuJoCo C of the pinned release agree (float64) on a perturbed contact state with
    saturated servos (the reason the model uses Euler: MJX's implicitfast differs there)."""
    import jax
    from mujoco import mjx

    model = robot.load_model("johnny5")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    rng = np.random.default_rng(0)
    data.qpos[2] -= 0.0005  # every sole sphere in contact
    data.qvel[:] = rng.normal(0, 0.05, model.nv)
    data.ctrl[:] += rng.choice([-1.0, 1.0], 12) * 0.03  # 0.03 rad * 8e3-1e4 N m/rad: every servo at its limit
    with jax.enable_x64(True):
        mx = mjx.put_model(model)
        dx = mjx.put_data(model, data)
        step = jax.jit(mjx.step)
        for _ in range(10):
            dx = step(mx, dx)
        qpos, qvel, sens = (np.asarray(a) for a in (dx.qpos, dx.qvel, dx.sensordata))
    saturated = 0
    for _ in range(10):
        mujoco.mj_step(model, data)
        saturated = max(saturated, int(np.sum(np.abs(data.actuator_force) >= model.actuator_forcerange[:, 1] - 1e-9)))
    assert saturated >= 8
    np.testing.assert_allclose(qpos, data.qpos, atol=1e-6)  # implicitfast: 4e-3
    np.testing.assert_allclose(qvel, data.qvel, atol=1e-4)
    np.testing.assert_allclose(sens[:12], data.sensordata[:12], rtol=1e-4, atol=1e-2)


def test_standing_check_mjx_and_c_agree():
    model = robot.load_model("johnny5")
    mjx_res = robot.stand_check_mjx(model, 5.0)
    c_res = robot.stand_check_c(model, 5.0)
    mg2 = robot.mass_above_ft(model) * 9.81 / 2
    for r in (mjx_res, c_res):
        assert not r["fell"]
        for key in ("fz_left_N", "fz_right_N"):
            assert r[key] > 0  # z-down sensor frame: a loaded foot reads +Fz, as on the robot
            assert abs(r[key] - mg2) / mg2 < 0.03
        assert abs(r["roll_rad"]) < 0.01 and abs(r["pitch_rad"]) < 0.01
        assert 0.70 < r["pelvis_height_m"] < 0.74
    assert abs(mjx_res["pelvis_height_m"] - c_res["pelvis_height_m"]) < 1e-3
    for key in ("fz_left_N", "fz_right_N"):
        assert abs(mjx_res[key] - c_res[key]) / abs(c_res[key]) < 0.03


def test_cli_help_and_model_json(tmp_path):
    out = subprocess.run([sys.executable, "-m", "jaxwalk.cli", "--help"], capture_output=True, text=True, check=True)
    assert "model" in out.stdout
    js = tmp_path / "m.json"
    subprocess.run([sys.executable, "-m", "jaxwalk.cli", "model", "--backend", "c", "--variant", "nominal",
                    "--json", str(js)], capture_output=True, text=True, check=True)
    rec = json.loads(js.read_text())
    assert rec["total_mass_kg"] == pytest.approx(42.535, abs=1e-3)
    assert rec["leg_joints"][0] == "r_leg_hip_y" and len(rec["leg_joints"]) == 12
    assert set(rec["stand"]) >= {"seconds", "pelvis_height_m", "fz_left_N", "fz_right_N", "roll_rad", "pitch_rad", "fell"}
    bad = subprocess.run([sys.executable, "-m", "jaxwalk.cli", "model", "--seconds", "-1"], capture_output=True, text=True)
    assert bad.returncode != 0 and "--seconds must be > 0, got -1" in bad.stderr


def test_import_jaxwalk_does_not_import_jax():
    code = "import sys, jaxwalk, jaxwalk.kinematics, jaxwalk.types, jaxwalk.xp; print('jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
