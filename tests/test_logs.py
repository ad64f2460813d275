"""jaxwalk.logs: ROS 1 bag / CSV / NPZ round trips, the refusals of bad logs, mapping files, the check CLI."""

import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from jaxwalk import logs as L
from jaxwalk.balance.preprocess import body_roll_pitch_quat
from jaxwalk.kinematics import LEG_JOINTS, initial_pose_angles
from jaxwalk.rotation import quat_to_mat

ROOT = Path(__file__).resolve().parents[1]
T0_NS = 1_700_000_000 * 10**9


def make_log(n=200, with_ik=True) -> L.RobotLog:
    """A smooth 1 Hz sway in the initial pose: every channel consistent with the others."""
    t = np.arange(n) * L.TICK
    w = 2.0 * math.pi
    q0 = initial_pose_angles()
    q_goal = q0 + 0.05 * np.sin(w * t)[:, None]
    q_present = q0 + 0.05 * np.sin(w * (t - 0.01))[:, None]
    dq = 0.05 * w * np.cos(w * (t - 0.01))[:, None] * np.ones(12)
    s = np.sin(w * t)
    z = np.zeros_like(s)
    ft_r = np.stack([5 * s, z + 2, 238 + 100 * s, z + 1, 3 * s, z], 1)
    ft_l = np.stack([-5 * s, z - 2, 238 - 100 * s, z - 1, -3 * s, z], 1)
    quat = np.stack([np.asarray(body_roll_pitch_quat(0.02 * np.sin(w * x), 0.01 * np.cos(w * x))) for x in t])
    qq = np.concatenate([quat[:1], quat, quat[-1:]])
    gyro = L._rotvec(L._qmul(L._qconj(qq[:-2]), qq[2:])) / (2 * L.TICK)  # body rates, central differences
    gyro[[0, -1]] *= 2.0
    accel = np.stack([quat_to_mat(q).T @ np.array([0.0, 0.0, 9.81]) for q in quat])
    return L.RobotLog(t=t, q_goal=q_goal, q_present=q_present, dq_present=dq, ft_right=ft_r, ft_left=ft_l,
                      imu_quat=quat, gyro=gyro, accel=accel, q_ik=(q_goal - 0.001) if with_ik else None,
                      meta={"t0_ns": T0_NS})


def assert_same(a: L.RobotLog, b: L.RobotLog, atol=1e-12):
    assert len(a) == len(b)
    np.testing.assert_allclose(a.t, b.t, rtol=0, atol=1e-12)
    assert a.channels().keys() == b.channels().keys()
    for name, v in a.channels().items():
        tol = max(atol, 1e-6) if name == "q_ik" else atol  # float32 in WalkingJointStatesStamped
        np.testing.assert_allclose(getattr(b, name), v, rtol=0, atol=tol, err_msg=name)


@pytest.fixture(scope="module")
def log():
    return make_log()


@pytest.fixture(scope="module")
def messages(log):
    return L.bag_messages(log)


def refused(tmp_path, messages, match, mapping=None, name="bad.bag"):
    path = L.write_bag_messages(tmp_path / name, messages)
    with pytest.raises(L.LogError, match=match) as e:
        L.read_bag(path, mapping)
    assert "\n" not in str(e.value)
    return str(e.value)


def scaled(log, **factors):
    return replace(log, **{k: getattr(log, k) * f for k, f in factors.items()})


# ---------------------------------------------------------------- round trips
def test_bag_round_trip_is_exact(tmp_path, log):
    path = L.write_bag(log, tmp_path / "a.bag")
    back = L.read_bag(path)
    assert_same(log, back, atol=1e-15)
    assert back.meta["t0_ns"] == T0_NS
    assert back.meta["dq_source"] == "velocity"
    info = back.meta["topics"]["/robotis/present_joint_states"]
    assert info["messages"] == len(log) and info["period_ms"] == pytest.approx(8.0)


def test_bag_has_the_robot_topics_and_types(tmp_path, log):
    from rosbags.rosbag1 import Reader

    path = L.write_bag(log, tmp_path / "a.bag")
    with Reader(path) as r:
        types = {c.topic: c.msgtype for c in r.connections}
    assert types == {
        "/robotis/goal_joint_states": "sensor_msgs/msg/JointState",
        "/robotis/present_joint_states": "sensor_msgs/msg/JointState",
        "/robotis/sensor/ft_right_foot/scaled": "geometry_msgs/msg/WrenchStamped",
        "/robotis/sensor/ft_left_foot/scaled": "geometry_msgs/msg/WrenchStamped",
        "/robotis/sensor/imu/imu": "sensor_msgs/msg/Imu",
        "/robotis/walking/walking_joint_states": "thormang3_walking_module_msgs/msg/WalkingJointStatesStamped",
    }


def test_imu_quaternion_convention_is_the_walking_modules(log):
    """The bag carries the z-down MicroStrain quaternion; Rx(pi) * q_msg is the log's (§5.2)."""
    msg = next(m for top, _, _, m in L.bag_messages(log) if top == L.TOPICS["imu"])
    o = msg.orientation
    q_msg = np.array([o.w, o.x, o.y, o.z])
    rx_pi = np.array([0.0, 1.0, 0.0, 0.0])
    np.testing.assert_allclose(L._qmul(rx_pi, q_msg), log.imu_quat[0], atol=1e-15)
    np.testing.assert_allclose(L._imu_from_msg(q_msg, L.ImuReference.Z_DOWN), log.imu_quat[0], atol=1e-15)


def test_npz_and_csv_round_trips(tmp_path, log):
    assert_same(log, L.read_npz(L.write_npz(log, tmp_path / "a.npz")), atol=1e-15)  # quaternion renormalised
    back = L.read_csv(L.write_csv(log, tmp_path / "a.csv"))
    assert_same(log, back, atol=1e-15)
    assert back.meta["t0_ns"] == T0_NS
    bag = L.write_bag(L.read_csv(tmp_path / "a.csv"), tmp_path / "b.bag")
    assert_same(log, L.read_bag(bag), atol=1e-6)


def test_csv_without_velocities_uses_differences_and_slower_logs_are_resampled(tmp_path):
    """A 100 Hz CSV without dq_present: channels linear in time land exactly on the 8 ms ticks."""
    base = make_log(n=2, with_ik=False)
    t = np.arange(125) * 0.010
    chans = {name: np.tile(v[0], (len(t), 1)) for name, v in base.channels().items() if name != "dq_present"}
    chans["q_present"] = chans["q_present"] + 0.3 * t[:, None]  # 0.3 rad/s on every joint
    chans["accel"][:, 0] = 0.1 * t
    cols = {"t": t, **{f"{name}.{c}": col for name, v in chans.items() for c, col in zip(L.COLUMNS[name], v.T)}}
    path = tmp_path / "slow.csv"
    path.write_text(",".join(cols) + "\n" + "\n".join(",".join(repr(float(v)) for v in row)
                                                   for row in np.stack(list(cols.values()), 1)) + "\n")
    back = L.read_csv(path)
    assert back.meta["dq_source"] == "difference"
    assert len(back) == int(round(1.24 / L.TICK)) + 1
    np.testing.assert_allclose(np.diff(back.t), L.TICK, atol=1e-12)
    np.testing.assert_allclose(back.dq_present, 0.3, atol=1e-9)
    np.testing.assert_allclose(back.q_present, base.q_present[0] + 0.3 * back.t[:, None], atol=1e-12)
    np.testing.assert_allclose(back.accel[:, 0], 0.1 * back.t, atol=1e-12)


def test_jittered_250hz_imu_is_resampled_onto_the_tick(tmp_path, log, messages):
    """IMU at 4 ms with 0.3 ms jitter: the linear channels come back at the ticks."""
    rng = np.random.default_rng(0)
    imu_top = L.TOPICS["imu"]
    out = [m for m in messages if m[0] != imu_top]
    ts = L.typestore()
    V3 = ts.types["geometry_msgs/msg/Vector3"]
    tmpl = next(m for m in messages if m[0] == imu_top)[3]
    for k in range(2 * len(log) - 1):
        dt = k * 0.004 + rng.uniform(-3e-4, 3e-4) * (0 < k < 2 * len(log) - 2)
        ns = T0_NS + int(round(dt * 1e9))
        hdr = replace(tmpl.header, seq=k, stamp=replace(tmpl.header.stamp, sec=ns // 10**9, nanosec=ns % 10**9))
        acc = V3(x=0.1 * dt, y=0.0, z=9.81)  # linear in time
        out.append((imu_top, L.IMU, ns, replace(tmpl, header=hdr, linear_acceleration=acc,
                                                angular_velocity=V3(x=0.0, y=0.0, z=0.0))))
    out.sort(key=lambda m: m[2])
    back = L.read_bag(L.write_bag_messages(tmp_path / "imu.bag", out))
    np.testing.assert_allclose(back.accel[:, 0], 0.1 * back.t, atol=1e-12)
    assert back.meta["topics"][imu_top]["period_ms"] == pytest.approx(4.0, abs=0.05)


def test_zero_header_stamps_fall_back_to_the_record_time(tmp_path, log, messages):
    top = L.TOPICS["ft_left"]
    out = []
    for m in messages:
        if m[0] == top:
            h = m[3].header
            m = (m[0], m[1], m[2], replace(m[3], header=replace(h, stamp=replace(h.stamp, sec=0, nanosec=0))))
        out.append(m)
    back = L.read_bag(L.write_bag_messages(tmp_path / "zero.bag", out))
    assert back.meta["topics"][top]["stamps"] == "record"
    assert_same(log, back, atol=1e-6)


def test_walking_joint_states_can_give_the_goal(tmp_path, log):
    path = L.write_bag(log, tmp_path / "a.bag")
    back = L.read_bag(path, {"topics": {"q_goal": L.TOPICS["q_ik"]}})
    np.testing.assert_allclose(back.q_goal, log.q_ik, atol=1e-6)


# ---------------------------------------------------------------- refusals
def test_missing_topic_is_named(tmp_path, messages):
    msg = refused(tmp_path, [m for m in messages if m[0] != L.TOPICS["q_present"]],
                  r"^missing topic /robotis/present_joint_states: needed for q_present")
    assert "/robotis/goal_joint_states" in msg  # the bag's topics are listed
    refused(tmp_path, [m for m in messages if m[0] not in (L.TOPICS["imu"], L.TOPICS["ft_left"])],
            r"^missing topic /robotis/sensor/ft_left_foot/scaled: needed for ft_left; also missing: "
            r"/robotis/sensor/imu/imu \(imu_quat, gyro and accel\)", name="bad2.bag")


def test_optional_walking_joint_states_may_be_absent(tmp_path, messages):
    path = L.write_bag_messages(tmp_path / "a.bag", [m for m in messages if m[0] != L.TOPICS["q_ik"]])
    assert L.read_bag(path).q_ik is None
    with pytest.raises(L.LogError, match="missing topic /robotis/walking/walking_joint_states: needed for q_ik"):
        L.read_bag(path, {"topics": {"q_ik": L.TOPICS["q_ik"]}})  # named in a mapping: required


def test_walking_joint_states_of_part_of_the_bag_are_left_out(tmp_path, messages):
    """The walking module publishes them only while enabled: not a reason to refuse the bag."""
    top = L.TOPICS["q_ik"]
    part = [m for m in messages if m[0] != top or m[2] > T0_NS + 500_000_000]
    back = L.read_bag(L.write_bag_messages(tmp_path / "part.bag", part))
    assert back.q_ik is None and len(back) == 200
    assert back.meta["left_out"][top].startswith(f"{top} covers t = 0.504 s .. t = 1.592 s of the window t = 0.000 s")
    assert "left out (optional): /robotis/walking/walking_joint_states" in L.summary(back)


def test_missing_joint_is_named(tmp_path, log):
    msgs = L.bag_messages(log)
    top = L.TOPICS["q_goal"]
    out = [(a, b, c, replace(m, name=["x" if n == "l_leg_kn_p" else n for n in m.name])) if a == top else (a, b, c, m)
           for a, b, c, m in msgs]
    refused(tmp_path, out, r"^/robotis/goal_joint_states: joint l_leg_kn_p missing \(needed for q_goal\)")


def test_non_monotonic_stamps_are_refused(tmp_path, messages):
    top = L.TOPICS["ft_left"]
    idx = [i for i, m in enumerate(messages) if m[0] == top]
    out = list(messages)
    a, b = idx[100], idx[101]  # swap the header stamps of messages 100 and 101 (record times stay in order)
    ha, hb = out[a][3].header, out[b][3].header
    out[a] = out[a][:3] + (replace(out[a][3], header=replace(ha, stamp=hb.stamp)),)
    out[b] = out[b][:3] + (replace(out[b][3], header=replace(hb, stamp=ha.stamp)),)
    msg = refused(tmp_path, out, r"^non-monotonic stamps on /robotis/sensor/ft_left_foot/scaled: message 101 "
                                 r"\(t = 0\.800 s\) is stamped before message 100 \(t = 0\.808 s\)")
    assert "1 such message" in msg


def test_dropped_samples_are_refused_with_gap_and_time(tmp_path, messages):
    top = L.TOPICS["q_present"]
    idx = [i for i, m in enumerate(messages) if m[0] == top]
    drop = set(idx[100:104])  # 4 lost samples after t = 0.792 s: a 40 ms gap
    refused(tmp_path, [m for i, m in enumerate(messages) if i not in drop],
            r"^dropped samples on /robotis/present_joint_states: a gap of 40\.0 ms at t = 0\.792 s \(after message 99\), "
            r"more than 2\.5 x its 8\.0 ms period")
    one = set(idx[100:101])  # one lost sample (16 ms) passes the default 2.5 periods...
    path = L.write_bag_messages(tmp_path / "one.bag", [m for i, m in enumerate(messages) if i not in one])
    assert len(L.read_bag(path)) == 200
    with pytest.raises(L.LogError, match="gap of 16.0 ms"):  # ... and not a stricter mapping's 1.5
        L.read_bag(path, {"max_gap_periods": 1.5})


def test_slow_topic_is_refused(tmp_path, messages):
    top = L.TOPICS["imu"]
    k = [0]

    def keep(m):
        if m[0] != top:
            return True
        k[0] += 1
        return k[0] % 3 == 1

    refused(tmp_path, [m for m in messages if keep(m)],
            r"^/robotis/sensor/imu/imu: one message every 24\.0 ms \(41\.7 Hz, expected 250 Hz\), slower than the "
            r"8 ms control tick")


@pytest.mark.parametrize("change, match", [
    (dict(q_present=180 / math.pi), r"^/robotis/present_joint_states: q_present r_leg_kn_p reads -64\.38 at t = "
                                    r"[0-9.]+ s, beyond \+-2 pi = 6\.283 rad: degrees\?"),
    (dict(q_goal=-1.0), r"^/robotis/goal_joint_states: q_goal \w+ reads [+-][0-9.]+ rad at t = [0-9.]+ s, outside its "
                        r"URDF range \[[+-][0-9.]+, [+-][0-9.]+\] rad by more than 0.1 rad: joint map"),
    (dict(ft_right=1e-3), r"^/robotis/sensor/ft_right_foot/scaled: ft_right \|Fz\| reaches only 0\.33\d* \(99th "
                          r"percentile\), below 52 N .*: kN, or the foot never loaded\?"),
    (dict(ft_left=1000 / 9.81), r"^/robotis/sensor/ft_left_foot/scaled: ft_left \|Fz\| reaches 3\.4\d*e\+04 \(99th "
                                r"percentile\), beyond the walking module's 2000 N clip: not newtons \(grams-force\?\)"),
    (dict(gyro=180 / math.pi), r"^/robotis/sensor/imu/imu: angular_velocity is 57\.\d x the rate of the orientation "
                               r"\(limits 0\.5 \.\. 2\.0, 0\.\d\d rad/s RMS of motion\): deg/s\?"),
    (dict(gyro=-1.0), r"^/robotis/sensor/imu/imu: angular_velocity is -0\.99\d x the rate .*: sign flipped\?"),
    (dict(accel=1 / 9.81), r"^/robotis/sensor/imu/imu: \|linear_acceleration\| has a median of 1, expected about "
                           r"g = 9\.80665 m/s\^2 \(limits 4\.90 \.\. 19\.61\): in g\?"),
    (dict(dq_present=180 / math.pi), r"^/robotis/present_joint_states: velocity is 57\.\d x the rate of the "
                                     r"positions .*: deg/s\? \(dq_present: difference"),
])
def test_unit_problems_are_refused_naming_value_and_limit(tmp_path, log, change, match):
    refused(tmp_path, L.bag_messages(scaled(log, **change)), match)


def test_fast_gyro_and_unit_quaternion_are_checked(tmp_path, log):
    fast = replace(log, gyro=log.gyro + np.array([0.0, 0.0, 20.0]))
    refused(tmp_path, L.bag_messages(fast), r"^/robotis/sensor/imu/imu: \|angular_velocity\| reaches 20 \(99th "
                                            r"percentile\), beyond 10 rad/s: deg/s\?")
    zero = replace(log, imu_quat=np.zeros_like(log.imu_quat))
    refused(tmp_path, L.bag_messages(zero), r"^/robotis/sensor/imu/imu: orientation has norm 0 at t = 0\.000 s, not a "
                                            r"unit quaternion", name="z.bag")


def test_wrong_imu_reference_and_swapped_ft_topics_are_refused(tmp_path, log):
    path = L.write_bag(log, tmp_path / "a.bag")
    with pytest.raises(L.LogError, match=r"^/robotis/sensor/imu/imu: the orientation puts the pelvis at a median "
                                         r"\|roll\| 3\.1\d rad.*upside down.*imu_reference"):
        L.read_bag(path, {"imu_reference": "z_up"})
    swap = {"topics": {"ft_right": L.TOPICS["ft_left"], "ft_left": L.TOPICS["ft_right"]}}
    with pytest.raises(L.LogError, match=r"^/robotis/sensor/ft_left_foot/scaled: frame_id 'l_foot_ft_link', expected "
                                         r"'r_foot_ft_link' for ft_right: topics swapped\?"):
        L.read_bag(path, swap)


def test_left_right_swapped_joint_map_is_refused(tmp_path, log):
    swap = {"joints": {**{f"l{j[1:]}": j for j in LEG_JOINTS[:6]}, **{f"r{j[1:]}": j for j in LEG_JOINTS[6:]}}}
    path = L.write_bag(log, tmp_path / "a.bag")
    with pytest.raises(L.LogError, match=r"^/robotis/goal_joint_states: q_goal r_leg_kn_p reads \+1\.074 rad .* "
                                         r"outside its URDF range"):
        L.read_bag(path, swap)


def test_topics_that_do_not_overlap_are_refused(tmp_path, messages):
    imu, js = L.TOPICS["imu"], L.TOPICS["q_present"]
    cut = [m for m in messages if not (m[0] == imu and m[2] < T0_NS + 600_000_000)
           and not (m[0] == js and m[2] > T0_NS + 500_000_000)]
    refused(tmp_path, cut, r"^the topics overlap for only 0\.0 ms: /robotis/sensor/imu/imu starts at t = 0\.600 s, "
                           r"/robotis/present_joint_states ends at t = 0\.496 s")


def test_resampling_tolerance_guards_a_looser_gap_limit(tmp_path, messages):
    top = L.TOPICS["ft_right"]
    idx = [i for i, m in enumerate(messages) if m[0] == top]
    drop = set(idx[100:104])  # a 40 ms gap: the middle tick is 16 ms from a real sample
    path = L.write_bag_messages(tmp_path / "gap.bag", [m for i, m in enumerate(messages) if i not in drop])
    with pytest.raises(L.LogError, match=r"^/robotis/sensor/ft_right_foot/scaled: no sample within 10\.0 ms of the "
                                         r"tick at t = 0\.808 s \(nearest 16\.0 ms away\): resampling tolerance"):
        L.read_bag(path, {"max_gap_periods": 6})
    assert len(L.read_bag(path, {"max_gap_periods": 6}, tolerance=0.020)) == 200


def test_file_logs_are_refused_naming_the_column(tmp_path, log):
    path = L.write_csv(log, tmp_path / "a.csv")
    lines = path.read_text().splitlines()
    header = lines[1].split(",")
    k = header.index("ft_left.fz")
    cut = "\n".join([lines[0]] + [",".join(r.split(",")[:k] + r.split(",")[k + 1:]) for r in lines[1:]])
    (tmp_path / "b.csv").write_text(cut + "\n")
    with pytest.raises(L.LogError, match=r"^missing column ft_left\.fz in b\.csv: needed for ft_left"):
        L.read_csv(tmp_path / "b.csv")
    rows = lines[2:]
    rows[50], rows[51] = rows[51], rows[50]
    (tmp_path / "c.csv").write_text("\n".join(lines[:2] + rows) + "\n")
    with pytest.raises(L.LogError, match=r"^non-monotonic stamps on c\.csv column t: message 51"):
        L.read_csv(tmp_path / "c.csv")
    deg = L.write_npz(scaled(log, q_goal=180 / math.pi), tmp_path / "d.npz")
    with pytest.raises(L.LogError, match=r"^d\.npz q_goal: q_goal \w+ reads .* beyond \+-2 pi"):
        L.read_npz(deg)
    with pytest.raises(L.LogError, match=r"unknown log format '\.txt'"):
        L.read_log(tmp_path / "a.txt")


# ---------------------------------------------------------------- mapping files
def test_mapping_file_renames_topics_and_joints(tmp_path, log):
    mapping = tmp_path / "thor_mang.yaml"
    mapping.write_text(
        "topics:\n"
        "  imu: /thor_mang/sensor/imu/raw\n"
        "  ft_left: /thor_mang/ft/left\n"
        "  q_ik: null\n"
        "joints:\n"
        "  r_hip_yaw: r_leg_hip_y\n"
        "  l_knee: l_leg_kn_p\n")
    path = L.write_bag(log, tmp_path / "thor.bag", mapping)
    with pytest.raises(L.LogError, match=r"^missing topic /robotis/sensor/ft_left_foot/scaled: needed for ft_left"):
        L.read_bag(path)
    back = L.read_bag(path, mapping)
    assert_same(replace(log, q_ik=None), back, atol=1e-15)
    assert "/thor_mang/sensor/imu/raw" in back.meta["topics"]
    names = next(m for top, _, _, m in L.bag_messages(log, mapping) if top == L.TOPICS["q_present"]).name
    assert names[0] == "r_hip_yaw" and names[9] == "l_knee" and names[1] == "r_leg_hip_r"


@pytest.mark.parametrize("bad, match", [
    ({"topic": {}}, r"unknown key 'topic'"),
    ({"topics": {"imu_raw": "/x"}}, r"unknown topic key 'imu_raw'"),
    ({"topics": {"q_present": None}}, r"topic q_present cannot be switched off"),
    ({"joints": {"knee": "r_knee"}}, r"joint 'knee' maps to 'r_knee', not a leg joint"),
    ({"imu_reference": "ned"}, r"'ned' is not a choice"),
    ({"topics": ["/robotis/sensor/imu/imu"]}, r"topics must be a map, not list"),
    ({"max_gap_periods": "two"}, r"max_gap_periods 'two' must be a number > 1"),
])
def test_bad_mapping_is_refused(bad, match):
    with pytest.raises(L.LogError, match=match):
        L.load_mapping(bad)


# ---------------------------------------------------------------- the check CLI
def test_check_cli_prints_rates_and_exits_2_on_a_bad_bag(tmp_path, log, messages):
    good = L.write_bag(log, tmp_path / "good.bag")
    bad = L.write_bag_messages(tmp_path / "bad.bag", [m for m in messages if m[0] != L.TOPICS["ft_right"]])
    run = [sys.executable, "-m", "jaxwalk.logs", "check"]
    env = {"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}
    ok = subprocess.run(run + [str(good)], capture_output=True, text=True, env=env, cwd=ROOT)
    assert ok.returncode == 0, ok.stderr
    assert "/robotis/sensor/imu/imu" in ok.stdout and "125.0" in ok.stdout and "OK: 200 ticks" in ok.stdout
    no = subprocess.run(run + [str(bad)], capture_output=True, text=True, env=env, cwd=ROOT)
    assert no.returncode == 2
    assert no.stderr.count("\n") == 1
    assert no.stderr.startswith("python -m jaxwalk.logs check: missing topic /robotis/sensor/ft_right_foot/scaled")


def test_convert_in_process(tmp_path, log, capsys):
    good = L.write_bag(log, tmp_path / "good.bag")
    assert L.main(["convert", str(good), str(tmp_path / "good.npz")]) == 0
    assert_same(log, L.read_npz(tmp_path / "good.npz"), atol=1e-6)
    assert L.main(["convert", str(good), str(tmp_path / "good.npz")]) == 2
    assert "exists" in capsys.readouterr().err


def test_logs_import_no_jax():
    code = "import sys, jaxwalk.logs; print('jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}, cwd=ROOT)
    assert out.stdout.strip() == "False", out.stderr
