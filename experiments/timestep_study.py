#!/usr/bin/env python3
"""Justify the MJCF solver settings: accuracy of candidate (timestep, integrator, iterations) against
a fine MuJoCo C reference (0.5 ms, Newton, 100 iterations, tolerance 1e-12).

Motion: from the ROBOTIS initial pose the servos sway the CoB laterally (+-0.085 m, 0.25 Hz) and lift
each foot 2 cm while the CoB is over the other foot (contact make/break, single support), 8 s.
Servo targets come from the analytic IK at the 8 ms control rate, held between ticks (zero-order
hold, as on the robot). Printed: max / RMS pelvis position error, max pelvis tilt error, RMS F/T Fz
error against the reference, whether the robot stayed up, and MuJoCo C speed (1 thread).

    python experiments/timestep_study.py [--variant johnny5] [--seconds 6]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from jaxwalk import kinematics as K
from jaxwalk import robot

CTRL_DT = 0.008


def targets(t: float, com_ahead: float) -> np.ndarray:
    """Servo targets of the sway-and-lift motion at time t (CoB frame).

    The feet are placed ``com_ahead`` forward so the whole-body CoM sits over the sole centres;
    the CoB sways +-0.085 m at 0.25 Hz and the unloaded foot is lifted 2 cm while the CoB is
    within 10 % of the sway extreme (single support over the other foot).
    """
    ramp = min(t / 2.0, 1.0)
    s = np.sin(2 * np.pi * 0.25 * t)
    y_cob = 0.085 * s * ramp
    lift = lambda u: 0.02 * np.clip((u - 0.9) / 0.1, 0.0, 1.0) * ramp  # noqa: E731
    y = K.LEG_SIDE_OFFSET / 2
    x = 0.01 + com_ahead
    rf = np.array([x, -y - y_cob, 0.0])
    lf = np.array([x, y - y_cob, 0.0])
    # CoB at +y (s > 0) stands over the left foot: lift the right one, and vice versa.
    rf[2], lf[2] = -K.INITIAL_COB_HEIGHT + lift(s), -K.INITIAL_COB_HEIGHT + lift(-s)
    q, ok = K.legs_ik(rf, np.zeros(3), lf, np.zeros(3))
    assert np.all(ok)
    return q


def simulate(model: mujoco.MjModel, seconds: float):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("init").id)
    n_sub = int(round(CTRL_DT / model.opt.timestep))
    n_ticks = int(round(seconds / CTRL_DT))
    mujoco.mj_forward(model, data)
    com_ahead = float(data.subtree_com[model.body("pelvis_link").id][0] - data.site("r_sole").xpos[0])
    log = np.zeros((n_ticks, 9))
    wall = 0.0
    for k in range(n_ticks):
        data.ctrl[:] = targets(k * CTRL_DT, com_ahead)
        t0 = time.perf_counter()
        for _ in range(n_sub):
            mujoco.mj_step(model, data)
        wall += time.perf_counter() - t0
        m = robot.true_measurements(data.sensordata)
        rpy = K.matrix_to_rpy(data.xmat[model.body("pelvis_link").id].reshape(3, 3))
        log[k] = [*data.qpos[:3], rpy[0], rpy[1], m.ft_r[2], m.ft_l[2], np.isfinite(data.qacc).all(), 0]
    return log, n_ticks * n_sub / wall


def configure(model, dt, integrator, iterations, ls_iterations, tolerance=1e-8):
    model.opt.timestep = dt
    model.opt.integrator = {"euler": mujoco.mjtIntegrator.mjINT_EULER,
                            "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}[integrator]
    model.opt.iterations = iterations
    model.opt.ls_iterations = ls_iterations
    model.opt.tolerance = tolerance
    return model


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variant", default="johnny5", choices=robot.VARIANTS)
    ap.add_argument("--seconds", type=float, default=8.0)
    args = ap.parse_args(argv)

    ref_model = configure(robot.load_model(args.variant), 0.0005, "implicitfast", 100, 50, 1e-12)
    ref, _ = simulate(ref_model, args.seconds)
    candidates = [
        (0.001, "implicitfast", 4, 8), (0.002, "implicitfast", 8, 16), (0.002, "implicitfast", 4, 8),
        (0.002, "implicitfast", 3, 6), (0.002, "implicitfast", 2, 4), (0.002, "implicitfast", 1, 4),
        (0.002, "euler", 4, 8), (0.002, "euler", 3, 6), (0.002, "euler", 2, 4), (0.001, "euler", 3, 6),
        (0.004, "implicitfast", 4, 8),
    ]
    print(f"reference: 0.5 ms, implicitfast, Newton 100/50, tol 1e-12; {args.seconds:.1f} s sway-and-lift, "
          f"variant {args.variant}; reference fell: {bool(ref[:, 2].min() < 0.5)}")
    hdr = f"{'dt[ms]':>6} {'integrator':>12} {'it/ls':>6} {'max|dp|[mm]':>11} {'rms|dp|[mm]':>11} " \
          f"{'max|dtilt|[mrad]':>16} {'rms dFz[N]':>10} {'fell':>5} {'C steps/s':>10}"
    print(hdr)
    print("-" * len(hdr))
    for dt, integ, it, ls in candidates:
        log, sps = simulate(configure(robot.load_model(args.variant), dt, integ, it, ls), args.seconds)
        ok = np.isfinite(log).all()
        dp = np.linalg.norm(log[:, :3] - ref[:, :3], axis=1) * 1e3 if ok else np.array([np.inf])
        dtilt = np.abs(log[:, 3:5] - ref[:, 3:5]).max() * 1e3 if ok else np.inf
        dfz = np.sqrt(np.mean((log[:, 5:7] - ref[:, 5:7]) ** 2)) if ok else np.inf
        fell = (not ok) or bool(log[:, 2].min() < 0.5)
        print(f"{dt * 1e3:6.1f} {integ:>12} {it:>2}/{ls:<3} {dp.max():11.3f} {np.sqrt(np.mean(dp ** 2)):11.3f} "
              f"{dtilt:16.3f} {dfz:10.2f} {str(fell):>5} {sps:10.0f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
