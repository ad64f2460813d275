#!/usr/bin/env python3
"""Closed-loop throughput: control ticks/s and physics steps/s of jaxwalk.sim over batch sizes, next to
raw MJX of the same model (servos holding a pose, no controller) and MuJoCo C on all host cores,
and the wall time of one tuning-size generation (4096 rollouts x 10 s).

    python experiments/bench_rollout.py [--batches 1024,4096] [--seconds 2] [--controller robotis]
                                        [--generation 4096x10] [--json FILE]

Closed loop = gait reference (precomputed per rollout by the GPG scan) + sensor fault model +
balance controller + IK + joint feedback + 4 MJX substeps per 8 ms tick, with thesis noise.
The "controller + sensors overhead" column is closed-loop time over raw-physics time, minus one;
"setup" is the host side before the first call (model, GPG plans, sampled worlds, transfer).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from jaxwalk.bench import mjx_throughput, physics_model


def closed_loop(batch: int, seconds: float, controller: str, scenario: str = "default_gait", servo: str = "spring",
                sole: str = "rubber", physics: str = "jax"):
    import jax

    from jaxwalk import robot, sim

    t_setup = time.perf_counter()
    model = robot.load_model("johnny5", sole=sole)
    mx = sim.put_model(model, physics)
    scen, n_ticks, _ = sim.make_scenarios(scenario, "thesis", batch, 0, model)
    n_ticks = min(n_ticks, int(round(seconds / sim.DT)))
    cfg = sim.SimConfig(controller=controller, gait=sim.controller_gait(controller), n_ticks=n_ticks, servo=servo,
                        physics=physics)
    params = sim.broadcast_params(sim.default_params(controller), batch)
    keys = jax.random.split(jax.random.PRNGKey(1), batch)
    fn = sim.batched_rollout(cfg, mx)
    args = sim.shard((params, scen, keys), batch)
    jax.block_until_ready(args)
    setup = time.perf_counter() - t_setup
    t0 = time.perf_counter()
    out, _ = fn(*args)
    jax.block_until_ready(out.success)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    out, _ = fn(*args)
    jax.block_until_ready(out.success)
    dt = time.perf_counter() - t0
    ticks = batch * (n_ticks + cfg.startup_ticks)  # every simulated tick, the 2 s start-up included
    return dict(batch=batch, n_ticks=n_ticks + cfg.startup_ticks, ticks_per_s=ticks / dt, steps_per_s=ticks * cfg.n_substeps / dt,
                wall_s=dt, compile_s=first - dt, setup_s=setup, success=float(np.mean(np.asarray(out.success))))


def raw_physics(batch: int, steps: int):
    return mjx_throughput(physics_model(terrain=True), batch, steps, None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batches", default="1024,4096")
    ap.add_argument("--seconds", type=float, default=2.0,
                    help="simulated plan seconds per rollout for the sweep (+ the 2 s start-up; ticks counts both)")
    ap.add_argument("--controller", default="robotis", choices=("open_loop", "robotis", "thesis"))
    ap.add_argument("--servos", default="spring", help="models side by side, SERVO[:SOLE] (sole rubber by default), "
                    "e.g. spring:rigid,dynamixel_soft:rubber")
    ap.add_argument("--generation", default="4096x10", help="BATCHxSECONDS of the timed generation ('' to skip)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    import jax

    dev = jax.devices()[0]
    print(f"device {dev.platform}:{getattr(dev, 'device_kind', dev)} x{jax.device_count()}, host cores {os.cpu_count()}")
    rows = []
    hdr = (f"{'servo:sole':>21} {'batch':>6} {'ticks':>6} {'closed-loop ticks/s':>20} {'closed-loop steps/s':>20} "
           f"{'raw MJX steps/s':>16} {'overhead':>9} {'compile[s]':>10} {'setup[s]':>8} {'success':>8}")
    print(hdr)
    print("-" * len(hdr))
    raws = {}
    for b, servo in [(int(x), s) for x in args.batches.split(",") if x.strip() for s in args.servos.split(",")]:
        sv, _, sole = servo.partition(":")
        cl = closed_loop(b, args.seconds, args.controller, servo=sv, sole=sole or "rubber")
        if b not in raws:
            raws[b] = raw_physics(b, cl["n_ticks"] * 4)  # raw MJX of the rubber-sole model
        raw = raws[b]
        over = raw["steps_per_s"] / cl["steps_per_s"] - 1.0
        rows.append(dict(servo=servo, closed_loop=cl, raw=raw, overhead=over))
        print(f"{servo:>21} {b:6d} {cl['n_ticks']:6d} {cl['ticks_per_s']:20.0f} {cl['steps_per_s']:20.0f} "
              f"{raw['steps_per_s']:16.0f} {over:9.1%} {cl['compile_s']:10.1f} {cl['setup_s']:8.1f} {cl['success']:8.2f}", flush=True)
    gen = None
    if args.generation:
        b, s = args.generation.lower().split("x")
        g = closed_loop(int(b), float(s), args.controller)
        gen = dict(batch=int(b), seconds=float(s), wall_s=g["wall_s"], compile_s=g["compile_s"], success=g["success"])
        print(f"generation {b} x {s} s ({args.controller}, thesis noise): {g['wall_s']:.1f} s wall "
              f"(+{g['compile_s']:.1f} s compile), {g['ticks_per_s']:.0f} ticks/s, success {g['success']:.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(device=str(dev), rows=rows, generation=gen), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
