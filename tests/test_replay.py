"""jaxwalk.replay: rerun recordings of rollouts, read back with the pinned rerun-sdk (0.41).

Most tests use a small synthetic Log (a few ticks, the shapes of jaxwalk.sim.Log) built from a
MuJoCo C forward pass of the initial pose, so expected values are computed independently of the
replay code. One test runs a real 0.5 s closed-loop rollout (``stand``, 63 ticks).
"""

from pathlib import Path

import numpy as np
import pytest

from jaxwalk import replay
from jaxwalk.balance.core import Diagnostics
from jaxwalk.types import GaitReference

B, N, DT = 3, 8, 0.008
OFFSET = np.array([0.01, -0.002, 0.003])  # world - plan, chosen for the test


def _diag(b, n, rng):
    shapes = dict(phase=(), robotis_phase=(), f_des=(2, 3), ft=(2, 5), imu=(4,), cob_adj=(6,), rf_adj=(6,),
                  lf_adj=(6,), saturated=(), landing_detect=(2,), landing_status=(2,), dsp_active=(), zmp_est=(3,),
                  zmp_ok=(), fall=(), comm_break=(), stopped=(), first_step=(), last_step=(), ik_ok=(2,), ik_hold=())
    assert set(shapes) == set(Diagnostics._fields), "Diagnostics changed: update the synthetic log"
    out = {}
    for k, s in shapes.items():
        if k in ("phase", "robotis_phase", "landing_status"):
            out[k] = np.zeros((b, n) + s, np.int32)
        elif k in ("saturated", "landing_detect", "dsp_active", "zmp_ok", "fall", "comm_break", "stopped",
                   "first_step", "last_step", "ik_ok", "ik_hold"):
            out[k] = np.zeros((b, n) + s, bool)
        else:
            out[k] = rng.normal(size=(b, n) + s).astype(np.float32)
    return Diagnostics(**out)


@pytest.fixture(scope="module")
def synthetic():
    """A (B, N) Log of the robot standing still in its initial pose (MuJoCo C), random sensor data."""
    import mujoco

    from jaxwalk import robot
    from jaxwalk.sim import Log

    model = robot.load_model("johnny5")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(0)
    t = np.broadcast_to((np.arange(N) + 1) * DT, (B, N)).copy()
    rep = lambda a: np.broadcast_to(np.asarray(a, np.float32), (B, N) + np.shape(a)).copy()  # noqa: E731
    sid = {n: model.site(n).id for n in ("cob", "r_sole", "l_sole")}
    cob_plan = data.site_xpos[sid["cob"]] - OFFSET
    rf, lf = data.site_xpos[sid["r_sole"]] - OFFSET, data.site_xpos[sid["l_sole"]] - OFFSET
    z = np.zeros
    ref = GaitReference(
        t=t.copy(), cob_pos=rep(cob_plan), cob_rpy=rep(z(3)), rf_pos=rep(rf), rf_rpy=rep(z(3)), lf_pos=rep(lf),
        lf_rpy=rep(z(3)), com_acc=rep(z(3)),
        zmp_ref=rng.normal(scale=0.02, size=(B, N, 2)), zmp_model=rng.normal(scale=0.02, size=(B, N, 2)),
        step_index=np.zeros((B, N), np.int32), moving_foot=np.zeros((B, N), np.int32),
        next_moving_foot=np.zeros((B, N), np.int32), step_start=z((B, N)), step_end=np.full((B, N), 1.0),
        ssp_start=np.full((B, N), 0.1), ssp_end=np.full((B, N), 0.8), next_ssp_start=np.full((B, N), 1.1),
        vs_normal=rep([0.0, 0.0, 1.0]), infeasible=np.zeros((B, N), bool),
        robot_pos=rep(np.r_[0.5 * (rf[:2] + lf[:2]), cob_plan[2]]))
    diag = _diag(B, N, rng)
    diag.ft[..., 2] = -240.0  # loaded feet (S_robot axes: Fz < 0), so the F/T ZMP exists
    # events in rollout 2: phase change at tick 3, left landing status EARLY at tick 5, fall from tick 6
    diag.phase[2, 3:] = 1
    diag.landing_status[2, 5:, 1] = 2
    diag.fall[2, 6:] = True
    alive = np.ones((B, N), bool)
    alive[2, 6:] = False
    grf = np.abs(rng.normal(240.0, 5.0, size=(B, N, 2)))
    grf[1, 4:, 0] = 0.0  # right foot of rollout 1 lifted from tick 4
    cop = np.concatenate([rf[None, None, None, :] * np.ones((B, N, 1, 1)), lf[None, None, None, :] * np.ones((B, N, 1, 1))],
                         axis=2) + rng.normal(scale=0.01, size=(B, N, 2, 3))
    cop[grf < replay.GRF_LOADED] = np.nan
    log = Log(t=t, alive=alive, qpos=rep(data.qpos), xpos=rep(data.xpos), xquat=rep(data.xquat),
              cob=rep(cob_plan), com=rep(data.subtree_com[1] - OFFSET), ref=ref,
              ft_true=rng.normal(size=(B, N, 2, 6)), ft_meas=rng.normal(size=(B, N, 2, 6)),
              imu_true=np.concatenate([rep([0.0, 0.0, 0.0, 1.0]), rng.normal(size=(B, N, 6))], -1),
              imu_meas=np.concatenate([rep([0.0, 0.0, 0.0, 1.0]), rng.normal(size=(B, N, 6))], -1),
              cop=cop, grf=grf, q_cmd=rng.normal(size=(B, N, 12)), torque=rng.normal(size=(B, N, 12)), diag=diag)
    return model, data, log


@pytest.fixture(scope="module")
def written(synthetic, tmp_path_factory):
    from jaxwalk import terrain as T

    model, _, log = synthetic
    ter = T.make_terrain(T.terrain_params("stairs", rise=0.05, tread=0.25, n_steps=3, start_x=0.125, top_length=1.0))
    terr_b = T.Terrain(*[np.broadcast_to(np.asarray(a), (B,) + np.shape(a)) for a in ter])
    path = tmp_path_factory.mktemp("rrd") / "syn.rrd"
    replay.write_rrd(path, log, {"controller": "robotis", "names": ["stand"] * B, "noise": "none"},
                     indices=[0, 2, 1], labels=["a", "b", "c"], terrain=terr_b, model=model, spacing=2.0)
    return path, replay.read_rrd(path), ter


def test_entity_paths_and_roots(written):
    _, data, _ = written
    for i in (0, 1, 2):
        r = f"/rollout_{i}"
        for sub in ("world", "world/robot/pelvis_link", "world/robot/r_leg_foot_link/boxes", "world/terrain",
                    "world/footsteps/right", "world/support_polygon", "world/com", "world/cob", "world/zmp/ref",
                    "world/zmp/preview", "world/zmp/cop", "ft/right/fz/true", "ft/right/fz/meas",
                    "ft/left/fz/filtered", "imu/roll/true", "imu/pitch/filtered", "zmp/x/ref", "zmp/y/estimated",
                    "corrections/cob/dz", "corrections/f_des/left_fz", "phase/phase", "landing/left/status",
                    "safety/alive", "safety/fall", "events", "info"):
            assert f"{r}/{sub}" in data, f"{r}/{sub} missing"
    assert not any(k.startswith("/rollout_3") for k in data)


def test_ft_series_equal_log(written, synthetic):
    _, data, _ = written
    _, _, log = synthetic
    for i in (0, 2):
        for s, side in enumerate(("right", "left")):
            for j, nm in enumerate(("fx", "fy", "fz", "tx", "ty", "tz")):
                t, v = replay.scalar_series(data, f"/rollout_{i}/ft/{side}/{nm}/meas")
                np.testing.assert_allclose(t, log.t[i], atol=1e-9)
                np.testing.assert_allclose(v, log.ft_meas[i, :, s, j], rtol=1e-6, atol=1e-6)
                _, v = replay.scalar_series(data, f"/rollout_{i}/ft/{side}/{nm}/true")
                np.testing.assert_allclose(v, log.ft_true[i, :, s, j], rtol=1e-6, atol=1e-6)
    # filtered: S_robot axes (loaded Fz < 0) shown with the sensor sign (Rx(pi): Fy, Fz, Ty negated)
    _, v = replay.scalar_series(data, "/rollout_2/ft/left/fz/filtered")
    np.testing.assert_allclose(v, -log.diag.ft[2, :, 1, 2], rtol=1e-6)
    _, v = replay.scalar_series(data, "/rollout_2/ft/left/fx/filtered")
    np.testing.assert_allclose(v, log.diag.ft[2, :, 1, 0], rtol=1e-6)


def test_robot_transforms_world_frame_and_spacing(written, synthetic):
    _, data, _ = written
    model, d, log = synthetic
    # side by side: the j-th selected rollout (indices [0, 2, 1]) is shifted by j * spacing along y
    for i, j in ((0, 0), (2, 1), (1, 2)):
        tr = data[f"/rollout_{i}/world"]["Transform3D:translation"][1][0]
        np.testing.assert_allclose(tr, [[0.0, 2.0 * j, 0.0]], atol=1e-7)
    foot = model.body("l_leg_foot_link").id
    ent = data["/rollout_2/world/robot/l_leg_foot_link"]
    t, pos = ent["Transform3D:translation"]
    np.testing.assert_allclose(np.array(pos).reshape(N, 3), np.broadcast_to(d.xpos[foot], (N, 3)), atol=1e-6)
    _, q = ent["Transform3D:quaternion"]
    q = np.array(q).reshape(N, 4)
    np.testing.assert_allclose(q[:, [3, 0, 1, 2]], np.broadcast_to(d.xquat[foot], (N, 4)), atol=1e-6)  # xyzw
    np.testing.assert_allclose(t, log.t[2], atol=1e-9)


def test_plan_frame_quantities_shifted_to_world(written, synthetic):
    _, data, _ = written
    model, d, log = synthetic
    # the world-plan offset is recovered from the log alone
    np.testing.assert_allclose(replay.world_offset(log, model), np.broadcast_to(OFFSET, (B, 3)), atol=2e-6)
    _, com = data["/rollout_0/world/com"]["Points3D:positions"]
    np.testing.assert_allclose(np.array(com).reshape(N, 3), np.broadcast_to(d.subtree_com[1], (N, 3)), atol=2e-6)
    _, z = data["/rollout_0/world/zmp/ref"]["Points3D:positions"]
    z = np.array(z).reshape(N, 3)
    np.testing.assert_allclose(z[:, :2], log.ref.zmp_ref[0] + OFFSET[:2], atol=2e-6)
    # the whole-body CoP is the grf-weighted mean of the feet's CoPs; unloaded right foot of rollout 1
    t, v = replay.scalar_series(data, "/rollout_1/zmp/x/cop")
    w = log.grf[1]
    want = np.where(np.isfinite(log.cop[1, :, 0, 0]), w[:, 0] * log.cop[1, :, 0, 0], 0.0) + w[:, 1] * log.cop[1, :, 1, 0]
    want /= np.where(np.isfinite(log.cop[1, :, 0, 0]), w[:, 0], 0.0) + w[:, 1]
    np.testing.assert_allclose(v, want, rtol=1e-6)
    assert len(t) == N


def test_terrain_boxes(written):
    _, data, ter = written
    used = np.asarray(ter.pos)[:, 2] > -5
    _, half = data["/rollout_1/world/terrain"]["Boxes3D:half_sizes"]
    _, ctr = data["/rollout_1/world/terrain"]["Boxes3D:centers"]
    assert len(half[0]) == used.sum() == 3  # 3 nested stair boxes (the top one carries the landing)
    np.testing.assert_allclose(np.array(ctr[0]), np.asarray(ter.pos)[used], atol=1e-6)


def test_support_polygon(written, synthetic):
    _, data, _ = written
    model, d, log = synthetic

    def area(p):
        p = np.asarray(p)[:, :2]
        return 0.5 * abs(np.sum(p[:-1, 0] * p[1:, 1] - p[1:, 0] * p[:-1, 1]))

    _, strips = data["/rollout_1/world/support_polygon"]["LineStrips3D:strips"]
    # both feet loaded: hull of two parallel 0.22 x 0.15 soles = 0.22 x (outer width); right foot lifted: one sole
    corners = np.concatenate([d.geom_xpos[model.geom("r_foot_visual").id], d.geom_xpos[model.geom("l_foot_visual").id]])
    width = (d.geom_xpos[model.geom("l_foot_visual").id][1] - d.geom_xpos[model.geom("r_foot_visual").id][1]) + 0.15
    assert corners.shape == (6,)
    assert area(strips[0][0]) == pytest.approx(0.22 * width, rel=1e-3)
    assert area(strips[N - 1][0]) == pytest.approx(0.22 * 0.15, rel=1e-3)
    left = np.asarray(strips[N - 1][0])
    assert np.all(left[:, 1] > 0.0)  # the left sole only


def test_events_and_flags(written, synthetic):
    _, data, _ = written
    _, _, log = synthetic
    t, txt = data["/rollout_2/events"]["TextLog:text"]
    _, lvl = data["/rollout_2/events"]["TextLog:level"]
    ev = {(round(float(a) / DT), b[0], c[0]) for a, b, c in zip(t, txt, lvl)}
    assert (4, "phase 1: DSP : R--O->L", "DEBUG") in ev  # tick index 3 is t = 4 DT
    assert (6, "left foot landing status: EARLY_LANDING", "INFO") in ev
    assert (7, "safety: fall detected", "ERROR") in ev
    assert any(k == 7 and c == "CRITICAL" for k, _, c in ev)
    _, alive = replay.scalar_series(data, "/rollout_2/safety/alive")
    np.testing.assert_array_equal(alive, log.alive[2].astype(float))


def test_footholds_from_reference():
    from jaxwalk.types import LEFT_SWING, RIGHT_SWING

    n = 10
    t = np.arange(n) * 0.1
    rf = np.zeros((n, 3))
    rf[5:, 0] = 0.2  # the right foot moves during its swing (ticks 2..4) and lands at x = 0.2
    rf[2:5, 0] = [0.05, 0.1, 0.15]
    ref = GaitReference(t=t, cob_pos=None, cob_rpy=None, rf_pos=rf, rf_rpy=np.zeros((n, 3)), lf_pos=rf,
                        lf_rpy=np.zeros((n, 3)), com_acc=None, zmp_ref=None, zmp_model=None, step_index=None,
                        moving_foot=np.full(n, RIGHT_SWING), next_moving_foot=None, step_start=None, step_end=None,
                        ssp_start=np.full(n, 0.15), ssp_end=np.full(n, 0.45), next_ssp_start=None, vs_normal=None,
                        infeasible=None)
    p, _ = replay.footholds(ref, 0)
    np.testing.assert_allclose(p[:, 0], [0.0, 0.2])
    ref_l = ref._replace(moving_foot=np.full(n, LEFT_SWING))
    p, _ = replay.footholds(ref_l, 0)  # the right foot never swings: every distinct pose is a foothold
    assert len(p) == 5


def test_select_rollouts():
    from jaxwalk.metrics import Outcome

    f = lambda *v: np.array(v, float)  # noqa: E731
    o = Outcome(success=np.array([True, False, True, True, False]), failure=np.array([0, 1, 0, 0, 1]),
                fall_time=f(np.inf, 2.0, np.inf, np.inf, 0.5), min_zmp_margin=f(0, 0, 0, 0, 0),
                cob_rms_error=f(0.02, 0.01, 0.005, 0.03, 0.01), peak_landing_fz=f(0, 0, 0, 0, 0),
                peak_torque=f(0, 0, 0, 0, 0), time_at_torque_limit=f(0, 0, 0, 0, 0), distance=f(0, 0, 0, 0, 0),
                duration=f(0, 0, 0, 0, 0), max_tilt=f(0, 0, 0, 0, 0), time_over_continuous=f(0, 0, 0, 0, 0),
                time_tipping=f(0, 0, 0, 0, 0))
    idx, labels = replay.select_rollouts(o)
    assert idx == [2, 3, 4]  # best: lowest error; median: 3rd of [2, 0, 3, 1, 4]; worst: the earliest fall
    assert labels[0].startswith("best") and labels[2].startswith("worst")
    one = replay.select_rollouts(o._replace(**{k: getattr(o, k)[:1] for k in Outcome._fields}))
    assert one == ([0], ["best (#0)"])


def test_bad_input(synthetic, tmp_path):
    _, _, log = synthetic
    with pytest.raises(ValueError, match=r"indices \[5\]"):
        replay.write_rrd(tmp_path / "x.rrd", log, indices=[5])
    with pytest.raises(ValueError, match="log is None"):
        replay.write_rrd(tmp_path / "x.rrd", None)
    with pytest.raises(ValueError, match="spacing"):
        replay.write_rrd(tmp_path / "x.rrd", log, spacing=-1.0)
    with pytest.raises(ValueError, match="expected \\(B, n_ticks\\)"):
        replay.write_rrd(tmp_path / "x.rrd", replay._take(log, 0))
    with pytest.raises(FileNotFoundError):
        replay.read_rrd(tmp_path / "none.rrd")


def test_real_rollout(tmp_path):
    """A real 2 s closed-loop rollout (ROBOTIS controller, standing) through write_simulation."""
    from jaxwalk import sim

    # 250 ticks (2 s; it was 63): the rollout of tests/test_sim.py::test_still_stand_tracks_the_cob_the_robot_commands
    # (same scenario, controller, noise, start-up, log and batch), so both run one compiled program (the jit cache
    # of the process) instead of compiling two that differ only in n_ticks; every check below holds per tick
    out, log, info = sim.simulate("stand", controller="robotis", noise="none", batch=1, log=True, n_ticks=250)
    path = replay.write_simulation(tmp_path / "stand.rrd", out, log, info)
    data = replay.read_rrd(path)
    t, fz = replay.scalar_series(data, "/best_rollout_0/ft/right/fz/meas")  # a batch of one: its best
    np.testing.assert_allclose(t, log.t[0], atol=1e-9)
    np.testing.assert_allclose(fz, log.ft_meas[0, :, 0, 2], rtol=1e-6)
    assert np.all(fz[10:] > 100.0)  # loaded foot: Fz > 0 in the z-down sensor frame
    # the robot stands on its world-frame soles: the pelvis transform equals the logged body pose
    _, pos = data["/best_rollout_0/world/robot/pelvis_link"]["Transform3D:translation"]
    np.testing.assert_allclose(np.array(pos).reshape(-1, 3), log.xpos[0, :, 1], atol=1e-6)
    # the true CoP (plan frame) lies inside the support polygon's x-y bounding box (world frame) at every tick
    _, cop = data["/best_rollout_0/world/zmp/cop"]["Points3D:positions"]
    _, poly = data["/best_rollout_0/world/support_polygon"]["LineStrips3D:strips"]
    cop = np.array(cop).reshape(-1, 3)
    assert len(cop) == len(poly) == 250
    for c, p in zip(cop, poly):
        p = np.asarray(p[0])
        assert p[:, 0].min() - 1e-3 <= c[0] <= p[:, 0].max() + 1e-3
        assert p[:, 1].min() - 1e-3 <= c[1] <= p[:, 1].max() + 1e-3
    assert "/best_rollout_0/world/footsteps/left" in data and "/best_rollout_0/info" in data


def test_entities_name_best_median_worst(synthetic, tmp_path):
    """Issue 19: the replay entities say best, median, worst in their names (and a tuning replay's
    held-out rollout number), not only the tab titles."""
    model, _, log = synthetic
    path = replay.write_rrd(tmp_path / "p.rrd", log, {"controller": "robotis"}, indices=[0, 1, 2],
                            labels=["best (#17)", "median (#3)", "worst (#40)"], numbers=[17, 3, 40], model=model)
    roots = {k.split("/")[1] for k in replay.read_rrd(path)}
    assert {"best_rollout_17", "median_rollout_3", "worst_rollout_40"} <= roots
    assert not any(r.startswith("rollout_") for r in roots)
    # select_rollouts' picks of a batch are named the same way
    from jaxwalk.metrics import Outcome

    o = Outcome(**{k: np.zeros(B) for k in Outcome._fields})._replace(
        success=np.ones(B, bool), cob_rms_error=np.array([0.03, 0.01, 0.02]))
    idx, labels = replay.select_rollouts(o)
    assert [replay.entity_root(lab, i) for lab, i in zip(labels, idx)] == [
        "/best_rollout_1", "/median_rollout_2", "/worst_rollout_0"]
    with pytest.raises(ValueError, match="repeat"):
        replay.write_rrd(tmp_path / "q.rrd", log, indices=[0, 1], labels=["best", "best"], numbers=[1, 1], model=model)


def test_ft_zmp_single_support():
    """SSP on flat ground: p x F = tau with F = (0, 0, -F) gives p = (tau_y / F, -tau_x / F) from the
    loaded sole (eq. 4.22/4.28), mapped back from S_robot to S_global (robot at (1, 2), yaw 90 deg)."""
    n = 1
    yaw = np.pi / 2
    o = np.array([[1.0, 2.0, 0.6]])
    rf_g = np.array([[1.0, 1.9, 0.0]])  # 0.1 m to the right of S_robot's origin (robot faces +y)
    ref = GaitReference(t=np.zeros(n), cob_pos=o, cob_rpy=np.array([[0.0, 0.0, yaw]]), rf_pos=rf_g,
                        rf_rpy=np.array([[0.0, 0.0, yaw]]), lf_pos=np.array([[1.0, 2.1, 0.0]]),
                        lf_rpy=np.array([[0.0, 0.0, yaw]]), com_acc=np.zeros((n, 3)), zmp_ref=np.zeros((n, 2)),
                        zmp_model=np.zeros((n, 2)), step_index=None, moving_foot=None, next_moving_foot=None,
                        step_start=None, step_end=None, ssp_start=None, ssp_end=None, next_ssp_start=None,
                        vs_normal=np.array([[0.0, 0.0, 1.0]]), infeasible=None, robot_pos=o)
    F, tx, ty = 400.0, 4.0, 8.0
    ft = np.zeros((n, 2, 5))
    ft[0, 0] = [0.0, 0.0, -F, tx, ty]  # right foot loaded, left unloaded
    z = replay.ft_zmp_global(ref, ft)
    p_robot = np.array([ty / F, -tx / F])  # relative to the right sole, S_robot axes
    want = rf_g[0, :2] + np.array([[0.0, -1.0], [1.0, 0.0]]) @ p_robot  # Rz(90 deg)
    np.testing.assert_allclose(z[0, :2], want, atol=1e-9)
    ft[0, 0, 2] = -5.0  # below the loaded threshold: no estimate
    assert np.all(np.isnan(replay.ft_zmp_global(ref, ft)))


def test_blueprint_views(written):
    """The file carries a default blueprint: a 3D view of all rollouts plus time-series views per rollout."""
    from rerun.chunk import RrdReader

    path, _, _ = written
    rd = RrdReader(str(path))
    assert len(rd.recordings()) == 1 and len(rd.blueprints()) == 1
    views = set()
    for c in rd.stream(store=rd.blueprints()[0]):
        rb = c.to_record_batch()
        cols = {f.name for f in rb.schema}
        if "ViewBlueprint:display_name" in cols and "ViewBlueprint:space_origin" in cols:
            views.add((rb.column("ViewBlueprint:display_name").to_pylist()[0][0],
                       rb.column("ViewBlueprint:space_origin").to_pylist()[0][0]))
    assert ("rollouts", "/") in views
    for i, lab in zip((0, 2, 1), "abc"):  # one info view per rollout: a text view shows one document
        assert (f"info: {lab}", f"/rollout_{i}/info") in views
    for i in range(3):
        assert {("events", f"/rollout_{i}/events"), ("F/T right Fz [N]", f"/rollout_{i}/ft/right/fz"),
                ("ZMP y [m]", f"/rollout_{i}/zmp/y"), ("CoB corrections", f"/rollout_{i}/corrections/cob")} <= views


# ------------------------------------------------------------------------------------ the web viewer
def _colour_pixels(rgb):
    """Pixels of the recording's own colours in an (H, W, 3) crop of a screenshot: the right leg
    and foot (red), the left ones (blue), the ZMP preview (purple) and estimated (green) points."""
    r, g, b = (rgb[..., k].astype(int) for k in range(3))
    return {"red": int(np.sum((r >= 120) & (r > 1.6 * g) & (r > 1.6 * b))),
            "blue": int(np.sum((b >= 120) & (b > 1.4 * r) & (b > 1.15 * g))),
            "purple": int(np.sum((r >= 90) & (b >= 130) & (g < 0.65 * r) & (g < 0.5 * b))),
            "green": int(np.sum((g >= 100) & (g > 1.5 * r) & (g > 1.5 * b)))}


def _free_ports(n):
    import socket

    socks = [socket.socket() for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def test_replay_web_user_errors_are_one_line(capsys, tmp_path):
    """``jaxwalk replay --web`` refuses a missing file, a file that is not an .rrd and a port in
    use with one line and exit status 2, before any server starts; a file without --web too."""
    import socket

    from jaxwalk import cli

    def one_line():
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("jaxwalk replay: "), cap.err
        assert "Traceback" not in cap.err + cap.out
        return lines[0]

    missing = tmp_path / "nope.rrd"
    assert cli.main(["replay", str(missing), "--web", "--no-open"]) == 2
    assert one_line() == f"jaxwalk replay: {missing}: no such recording"
    assert cli.main(["replay", str(tmp_path), "--web", "--no-open"]) == 2  # a directory without a run
    assert "nothing to render" in one_line()
    txt = tmp_path / "notes.txt"
    txt.write_text("x")
    assert cli.main(["replay", str(txt), "--web", "--no-open"]) == 2
    assert one_line().endswith("not a rerun recording (.rrd)")
    rrd = tmp_path / "a.rrd"
    rrd.write_bytes(b"")
    assert cli.main(["replay", str(rrd)]) == 2
    assert "give --web" in one_line()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        assert cli.main(["replay", str(rrd), "--web", "--no-open", "--port", str(port)]) == 2
        assert one_line() == (f"jaxwalk replay: --port {port}: 127.0.0.1:{port} is in use (another viewer?); "
                              "give another --port")


def test_web_viewer_renders_robot_and_zmp(synthetic, tmp_path):
    """``jaxwalk replay FILE.rrd --web`` serves a recording in rerun's web viewer, and headless
    Chromium renders it: the recording's blueprint shows three 3D views side by side, one with only
    the robot's entities (``world/robot/**``), one with only the ZMPs (``world/zmp/**``) and one
    with an entity path the recording lacks. The screenshot must show the robot's right (red) and
    left (blue) legs in the first view, the ZMP preview (purple) and estimated (green) points in
    the second, and none of these colours in the third: a recording without robot or ZMP
    entities leaves its view as empty as the third."""
    import os
    import signal
    import subprocess
    import sys

    import rerun.blueprint as rrb

    if not Path(replay.CHROMIUM).exists():
        pytest.skip(f"no {replay.CHROMIUM}: the web viewer test needs Debian's chromium package "
                    "(.ci/run installs it: apt-get install -y chromium; here it could not be installed)")
    pytest.importorskip("websockets.sync.client", reason="the web viewer test drives Chromium with websockets")
    from matplotlib.image import imread

    model, _, log = synthetic
    root = "/rollout_0"
    views = [("robot", "world/robot/**", [1.3, -1.3, 1.2], [0.0, 0.0, 0.55]),
             ("zmp", "world/zmp/**", [0.25, -0.25, 0.45], [0.0, 0.0, 0.0]),
             ("nothing", "world/no_such_entity/**", [1.3, -1.3, 1.2], [0.0, 0.0, 0.55])]
    bp = rrb.Blueprint(
        rrb.Horizontal(*[rrb.Spatial3DView(name=name, origin="/", contents=f"{root}/{sub}", line_grid=False,
                                           eye_controls=rrb.EyeControls3D(position=eye, look_target=target))
                         for name, sub, eye, target in views]),
        rrb.TimePanel(state="hidden"), rrb.SelectionPanel(state="hidden"), rrb.BlueprintPanel(state="hidden"))
    path = replay.write_rrd(tmp_path / "web.rrd", log, {"controller": "robotis", "noise": "none"}, indices=[0],
                            model=model, blueprint=bp)
    web, grpc = _free_ports(2)
    out = tmp_path / "serve.log"
    with open(out, "w") as f:
        # SIGINT at its default in the child, as in a terminal: a test run started in the background of a
        # non-interactive shell (`pytest ... &`) ignores SIGINT, the child would inherit that and Ctrl-C
        # would never reach it
        proc = subprocess.Popen([sys.executable, "-m", "jaxwalk.cli", "replay", str(path), "--web", "--no-open",
                                 "--port", str(web), "--grpc-port", str(grpc)], stdout=f, stderr=subprocess.STDOUT,
                                start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert replay.wait_for_port(web, 60.0, proc), out.read_text()
        url = replay.web_viewer_url(web, grpc)
        png = tmp_path / "viewer.png"
        shot = replay.screenshot_web(url, png, size=(1500, 600), timeout=120.0)
    finally:
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C: jaxwalk stops the rerun server and exits 0
        try:
            rc = proc.wait(30)
        except subprocess.TimeoutExpired:  # fail, but leave no server behind (it would hold a core)
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
            rc = "no exit 30 s after Ctrl-C"
    assert rc == 0, f"{rc}: {out.read_text()}"
    assert f"in rerun's web viewer: {url}" in out.read_text()
    assert b"app_id=jaxwalk" in shot["state"]  # the viewer opened the served recording
    img = (imread(png)[..., :3] * 255).astype(np.uint8)
    h, w = img.shape[:2]
    counts = {name: _colour_pixels(img[70:h - 5, k * w // 3 + 8:(k + 1) * w // 3 - 8])
              for k, (name, *_) in enumerate(views)}
    msg = f"{counts} (screenshot {png})"
    assert counts["robot"]["red"] > 200 and counts["robot"]["blue"] > 200, msg
    assert counts["zmp"]["purple"] > 30 and counts["zmp"]["green"] > 30, msg
    assert max(counts["nothing"].values()) == 0, msg
