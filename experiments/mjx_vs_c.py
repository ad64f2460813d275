#!/usr/bin/env python3
"""The same closed loop in MJX (jaxwalk.sim) and in MuJoCo C: outcome and CoB path compared.

    python experiments/mjx_vs_c.py [--scenarios default_gait,stairs_up_5cm] [--controller open_loop]
        [--servo spring|dynamixel|dynamixel_soft] [--sole rubber|rigid] [--startup 2.0] [--ticks N] [--json FILE]

MJX side: ``jaxwalk.sim.simulate(..., noise="none", log=True, servo=, sole=)`` (float32). MuJoCo C side
(float64): the same scenario world applied to the MjModel of the same sole
(``jaxwalk.randomize.apply_world``), the same leg servo model (:class:`jaxwalk.plant_c.Plant`: position
actuators for the spring, the Dynamixel cascade per 2 ms substep with its 8 ms command latency), the
same gait reference (``jaxwalk.gait.generate``), the same start-up (``--startup`` s standing on the
plan's first reference while the gains blend in, as every rollout) and the same controller maths
through its NumPy path (``jaxwalk.balance.control_tick`` on NumPy arrays) fed with noise-free sensors,
4 x 2 ms ``mj_step`` per 8 ms tick. A fall (sim's criterion) or a servo's overload shutdown ends a run.
Printed: success (or the failure) of each, distance, and the max / RMS distance between the two CoB
paths over the plan's ticks. ``--ticks``: only the plan's first N ticks (quick checks).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS


def run_c(scenario: str, controller: str, seed: int = 0, servo: str = "spring", sole: str = "rubber",
          startup: float = 2.0, n_ticks=None):
    import jax
    import mujoco

    from jaxwalk import balance, gait, plant_c, randomize, robot, sim
    from jaxwalk.balance import startup as su

    scen, plan_ticks, _ = sim.make_scenarios(scenario, "none", 1, seed, robot.load_model("johnny5", sole=sole))
    n_ticks = plan_ticks if n_ticks is None else int(n_ticks)
    world = jax.device_get(randomize.world_at(scen.world, 0))
    # the terrain compiled in (MuJoCo C caches world-geom bounds at compile time), then the world
    model = robot.load_model("johnny5", terrain=randomize.true_terrain(world), sole=sole)
    randomize.apply_world(model, world)
    plant = plant_c.Plant(model, servo, errors=world.model)  # the leg servos of sim.rollout (servo=)
    cfg = sim.controller_gait(controller)
    plan = jax.tree.map(lambda x: x[0], scen.plan)
    ref_g = jax.device_get(jax.jit(lambda p: gait.generate(p, cfg, n_ticks))(plan))
    ref_g = jax.tree.map(lambda x: np.asarray(x, np.float64), ref_g)
    ref_r = gait.to_robot_frame(ref_g)
    if bool(np.asarray(ref_g.infeasible)[0]):  # as sim.rollout: the plan is refused before the first tick
        return dict(success=False, failure="infeasible_plan", fall_time=0.0, cob=np.zeros((n_ticks, 3)),
                    distance=0.0)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    data.qpos[2] += float(scen.z0[0])
    qpos0 = np.array(data.qpos)
    plant.reset(data)  # ctrl as sim.rollout starts it, mj_forward
    ids = sim._ids()
    offset = 0.5 * (data.site_xpos[ids["r_sole"]] + data.site_xpos[ids["l_sole"]]) - 0.5 * (ref_g.rf_pos[0] + ref_g.lf_pos[0])
    params = jax.tree.map(lambda x: np.asarray(x, np.float64), sim.default_params(controller))
    at = lambda tree, k: jax.tree.map(lambda x: x[k], tree)  # noqa: E731
    state = balance.init_state(params, ref=at(ref_r, 0), meas=robot.true_measurements(data.sensordata, 0.0),
                               q0=np.array(model.key_ctrl[0]))
    n_su = int(round(startup / sim.DT))
    cob = np.zeros((n_ticks, 3))
    alive, failure = True, "none"
    fall_time = np.inf
    for kk in range(n_su + n_ticks):  # as sim.rollout's tick: plan time t < 0 is the start-up
        k = kk - n_su
        t = k * sim.DT
        p_k = su.startup_params(params, su.blend_factor(t, startup, sim.DT)) if n_su else params
        meas = robot.true_measurements(np.array(data.sensordata), t)
        state, q_cmd, _ = balance.control_tick(state, at(ref_r, max(k, 0)), meas, p_k, controller)
        plant.tick(data, q_cmd)
        if k >= 0:
            cob[k] = data.site_xpos[ids["cob"]] - offset
        roll, pitch = robot.matrix_to_rpy(data.xmat[1].reshape(3, 3))[:2]
        low = data.qpos[2] - min(data.site_xpos[ids["r_sole"], 2], data.site_xpos[ids["l_sole"], 2])
        fell = max(abs(roll), abs(pitch)) > 0.5 or low < 0.45 or not np.isfinite(data.qpos).all()
        if fell or plant.tripped.any():
            alive, fall_time = False, t + sim.DT
            failure = "fall" if fell else "overload_shutdown " + ",".join(plant.tripped_joints())
            if k >= 0:
                cob[k + 1:] = cob[k]
            break
    # distance as jaxwalk.sim.rollout's Outcome.distance: pelvis travel along the plan's start -> end direction
    # (at the last simulated tick: with --ticks the plan's end may not be reached; no direction: the norm)
    goal = 0.5 * (ref_g.rf_pos[-1, :2] + ref_g.lf_pos[-1, :2]) - 0.5 * (ref_g.rf_pos[0, :2] + ref_g.lf_pos[0, :2])
    moved = data.qpos[:2] - qpos0[:2]
    g = np.linalg.norm(goal)
    distance = float(moved @ (goal / g) if g > 1e-6 else np.linalg.norm(moved))
    return dict(success=alive, failure=failure, fall_time=fall_time, cob=cob, distance=distance)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenarios", default="default_gait,stairs_up_5cm")
    ap.add_argument("--controller", default="open_loop", choices=("open_loop", "robotis", "thesis"))
    ap.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVO_MODELS,
                    help="leg servo model of both engines (jaxwalk.sim.SimConfig.servo)")
    ap.add_argument("--sole", default="rubber", choices=("rubber", "rigid"), help="foot sole of both engines")
    ap.add_argument("--startup", type=float, default=2.0, help="s of start-up before the plan (both engines)")
    ap.add_argument("--ticks", type=int, default=None, help="only the plan's first N 8 ms ticks (default: all)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    from jaxwalk import sim
    from jaxwalk.metrics import FAILURE_NAMES

    rows = []
    print(f"servo {args.servo}, sole {args.sole}, start-up {args.startup:g} s, noise none; MJX float32 vs MuJoCo C "
          "float64, 2 ms x 4 substeps per 8 ms tick")
    print(f"{'scenario':15} {'controller':10} {'MJX ok':>6} {'C ok':>5} {'MJX dist[m]':>11} {'C dist[m]':>9} "
          f"{'max|dCoB|[m]':>12} {'rms|dCoB|[m]':>12}  failures (MJX / C)")
    for name in args.scenarios.split(","):
        out, log, info = sim.simulate(name, controller=args.controller, noise="none", batch=1, log=True,
                                      n_ticks=args.ticks, startup=args.startup, servo=args.servo, sole=args.sole)
        c = run_c(name, args.controller, servo=args.servo, sole=args.sole, startup=args.startup,
                  n_ticks=info["n_ticks"])
        n = min(len(c["cob"]), log.cob.shape[1])
        d = np.linalg.norm(np.asarray(log.cob[0, :n], np.float64) - c["cob"][:n], axis=1)
        if c["failure"] == "infeasible_plan" or FAILURE_NAMES[int(out.failure[0])] == "infeasible_plan":
            d = np.full(1, np.nan)  # a refused plan has no path to compare
        row = dict(scenario=name, controller=args.controller, servo=args.servo, sole=args.sole, startup_s=args.startup,
                   n_ticks=int(info["n_ticks"]), mjx_success=bool(out.success[0]),
                   mjx_failure=FAILURE_NAMES[int(out.failure[0])], mjx_fall_time=float(out.fall_time[0]),
                   c_success=bool(c["success"]), c_failure=c["failure"], c_fall_time=float(c["fall_time"]),
                   mjx_distance=float(out.distance[0]), c_distance=c["distance"],
                   max_cob_diff_m=float(d.max()), rms_cob_diff_m=float(np.sqrt(np.mean(d ** 2))))
        rows.append(row)
        fails = "" if row["mjx_success"] and row["c_success"] else (
            f"{row['mjx_failure']} @{row['mjx_fall_time']:g} s / {row['c_failure']} @{row['c_fall_time']:g} s")
        print(f"{name:15} {args.controller:10} {str(row['mjx_success']):>6} {str(row['c_success']):>5} "
              f"{row['mjx_distance']:11.3f} {row['c_distance']:9.3f} {row['max_cob_diff_m']:12.2e} "
              f"{row['rms_cob_diff_m']:12.2e}  {fails}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
