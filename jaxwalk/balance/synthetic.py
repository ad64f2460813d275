"""Synthetic reference and sensor streams for tests and examples (NumPy only).

``reference_stream`` builds a ROBOTIS-like GaitReference sequence in S_robot (standing, then
alternating steps, then standing); ``measurement_stream`` builds matching Measurements in robot
conventions (z-down F/T frames, loaded foot Fz > 0, imu_link quaternion), with noise and
perturbations so every loop of the controllers is excited.
"""

from __future__ import annotations

import numpy as np

from jaxwalk.balance.filters import min_jerk
from jaxwalk.balance.preprocess import RX_PI, body_roll_pitch_quat
from jaxwalk.kinematics import INITIAL_COB_HEIGHT, legs_ik
from jaxwalk.rotation import rpy_to_matrix
from jaxwalk.types import LEFT_SWING, RIGHT_SWING, STANDING, GaitReference, Measurements

HALF_WIDTH = 0.093


def step_plan(n_steps=4, t_stand=0.5, step_time=1.0, dsp_ratio=0.2, first="right"):
    """List of steps ``(moving_foot, t_start, t_end)``: standing, ``n_steps`` alternating, standing."""
    steps = [(STANDING, 0.0, t_stand)]
    t, foot = t_stand, (RIGHT_SWING if first == "right" else LEFT_SWING)
    for _ in range(n_steps):
        steps.append((foot, t, t + step_time))
        t += step_time
        foot = LEFT_SWING if foot == RIGHT_SWING else RIGHT_SWING
    steps.append((STANDING, t, t + 1e6))
    return steps, dsp_ratio


def reference_stream(duration, dt=0.008, n_steps=4, t_stand=0.5, step_time=1.0, dsp_ratio=0.2,
                     step_length=0.1, foot_lift=0.1, sway=0.04, cob_x_offset=0.0, slope=0.0):
    """GaitReference with a leading time axis (n,) for ``t = k dt``. ``slope``: Virtual Slope grade."""
    steps, rho = step_plan(n_steps, t_stand, step_time, dsp_ratio)
    n = int(round(duration / dt))
    out = {k: [] for k in GaitReference._fields}
    x_feet = {RIGHT_SWING: 0.0, LEFT_SWING: 0.0}
    # precompute feet x at each step start
    starts = []
    for i, (mf, a, b) in enumerate(steps):
        starts.append(dict(x_feet))
        if mf != STANDING:
            x_feet[mf] = x_feet[mf] + (step_length if i > 1 else step_length / 2)
    normal = np.array([-slope, 0.0, 1.0]) / np.sqrt(1.0 + slope**2)
    for k in range(n):
        t = k * dt
        i = next(j for j, (_, a, b) in enumerate(steps) if a <= t < b) if t < steps[-1][2] else len(steps) - 1
        mf, a, b = steps[i]
        nmf, na, nb = steps[i + 1] if i + 1 < len(steps) else (STANDING, b, b + 1.0)
        T = b - a
        if mf == STANDING:
            ssp_s = ssp_e = a
        else:
            ssp_s, ssp_e = a + 0.5 * rho * T, b - 0.5 * rho * T
        nssp = na + 0.5 * rho * (nb - na) if nmf != STANDING else na
        x0 = starts[i]
        x1 = starts[i + 1] if i + 1 < len(starts) else x0
        s = min_jerk((t - ssp_s) / max(ssp_e - ssp_s, 1e-9)) if mf != STANDING else 0.0
        xr = x0[RIGHT_SWING] + (x1[RIGHT_SWING] - x0[RIGHT_SWING]) * s
        xl = x0[LEFT_SWING] + (x1[LEFT_SWING] - x0[LEFT_SWING]) * s
        mid = (ssp_s + ssp_e) / 2
        lift = foot_lift * (min_jerk((t - ssp_s) / max(mid - ssp_s, 1e-9)) if t <= mid
                            else 1.0 - min_jerk((t - mid) / max(ssp_e - mid, 1e-9))) if mf != STANDING else 0.0
        zr = lift if mf == RIGHT_SWING else 0.0
        zl = lift if mf == LEFT_SWING else 0.0
        w = np.pi / step_time
        walking = steps[1][1] <= t < steps[-1][1]
        yc = sway * np.sin(w * (t - steps[1][1])) * (-1.0) * walking
        ay = -sway * w * w * np.sin(w * (t - steps[1][1])) * (-1.0) * walking
        xc = 0.5 * (xr + xl) - cob_x_offset
        out["t"].append(t)
        out["cob_pos"].append([xc, yc, INITIAL_COB_HEIGHT])
        out["cob_rpy"].append([0.0, 0.0, 0.0])
        out["rf_pos"].append([xr, -HALF_WIDTH, zr])
        out["rf_rpy"].append([0.0, 0.0, 0.0])
        out["lf_pos"].append([xl, HALF_WIDTH, zl])
        out["lf_rpy"].append([0.0, 0.0, 0.0])
        out["com_acc"].append([0.3 * np.sin(2 * w * t) * walking, ay, 0.0])
        sup = {RIGHT_SWING: [xl, HALF_WIDTH], LEFT_SWING: [xr, -HALF_WIDTH]}.get(mf, [xc, 0.0])
        out["zmp_ref"].append(sup)
        out["zmp_model"].append([xc + 0.01 * np.sin(w * t), yc * 0.6])
        out["step_index"].append(i)
        out["moving_foot"].append(mf)
        out["next_moving_foot"].append(nmf)
        out["step_start"].append(a)
        out["step_end"].append(min(b, 1e5))
        out["ssp_start"].append(ssp_s)
        out["ssp_end"].append(ssp_e)
        out["next_ssp_start"].append(min(nssp, 1e5))
        out["vs_normal"].append(normal)
        out["infeasible"].append(False)
        if "robot_pos" in out:
            out["robot_pos"].append([0.5 * (xr + xl), 0.0, 0.0])
    ints = {"step_index", "moving_foot", "next_moving_foot"}
    return GaitReference(**{k: np.asarray(v, dtype=np.int32 if k in ints else (bool if k == "infeasible" else np.float64))
                            for k, v in out.items()})


def tick(stream, k):
    """The k-th element of a stream (GaitReference / Measurements with a leading time axis)."""
    return type(stream)(*[None if f is None else np.asarray(f)[k] for f in stream])


def wrench_to_raw(w_robot, foot_rpy, scale=1.0, air=None):
    """Raw sensor reading (z-down F/T frame) whose calibrated, S_robot-axes wrench is ``w_robot``."""
    r = rpy_to_matrix(np.asarray(foot_rpy)) @ RX_PI
    scaled = np.concatenate([r.T @ w_robot[0:3], r.T @ w_robot[3:6]])
    raw = scaled / scale
    return raw if air is None else raw + air


def measurement_stream(ref, mass=42.533, g=9.8, seed=0, noise_f=3.0, noise_t=0.3, imu_noise=2e-3,
                       roll_amp=0.03, pitch_amp=0.02, landing_shift=0.0, push_time=None, scale=1.0):
    """Measurements for a reference stream: contact from the plan (touch-down shifted by
    ``landing_shift`` s), load sharing, CoP wobble, IMU sway, noise and an optional push."""
    rng = np.random.default_rng(seed)
    n = len(ref.t)
    mg = mass * g
    ft_r, ft_l, quat, gyro, acc, q = [], [], [], [], [], []
    prev_rp = None
    for k in range(n):
        r = tick(ref, k)
        t = float(r.t)
        air_r = r.moving_foot == RIGHT_SWING and r.ssp_start < t <= r.ssp_end + landing_shift
        air_l = r.moving_foot == LEFT_SWING and r.ssp_start < t <= r.ssp_end + landing_shift
        wr = 0.0 if air_r else (1.0 if air_l else 0.5 + 0.25 * np.sin(2 * np.pi * 0.6 * t))
        wl = 1.0 - wr
        fz = np.array([-wr * mg, -wl * mg]) + rng.normal(0, noise_f, 2)
        cop = np.array([[0.01 * np.sin(3 * t), 0.005 * np.cos(2 * t)], [0.01 * np.cos(3 * t), -0.005 * np.sin(2 * t)]])
        ws = []
        for i, fzi in enumerate(fz):
            fx, fy = rng.normal(0, noise_f, 2) - 0.5 * mass * np.asarray(r.com_acc[0:2])
            tx = cop[i, 1] * fzi + rng.normal(0, noise_t)
            ty = -cop[i, 0] * fzi + rng.normal(0, noise_t)
            ws.append(np.array([fx, fy, fzi, tx, ty, rng.normal(0, noise_t)]))
        ft_r.append(wrench_to_raw(ws[0], r.rf_rpy, scale))
        ft_l.append(wrench_to_raw(ws[1], r.lf_rpy, scale))
        roll = roll_amp * np.sin(2 * np.pi * 0.5 * t) + rng.normal(0, imu_noise)
        pitch = pitch_amp * np.sin(2 * np.pi * 0.8 * t + 0.3) + rng.normal(0, imu_noise)
        if push_time is not None and push_time <= t < push_time + 0.3:
            roll += 0.06 * np.sin(np.pi * (t - push_time) / 0.3)
        quat.append(body_roll_pitch_quat(roll, pitch, 0.0))
        rp = np.array([roll, pitch])
        rate = np.zeros(2) if prev_rp is None else (rp - prev_rp) / 0.008
        prev_rp = rp
        gyro.append(np.array([-rate[0], -rate[1], rng.normal(0, 1e-3)]))
        acc.append(np.array([0.0, 0.0, g]))
        qi, _ = legs_ik(r.rf_pos, r.rf_rpy, r.lf_pos, r.lf_rpy, r.cob_pos, r.cob_rpy)
        q.append(qi + rng.normal(0, 2e-3, 12))
    return Measurements(t=np.asarray(ref.t), ft_r=np.array(ft_r), ft_l=np.array(ft_l), imu_quat=np.array(quat),
                        imu_gyro=np.array(gyro), imu_acc=np.array(acc), joint_pos=np.array(q))
