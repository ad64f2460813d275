#!/usr/bin/env python3
"""MJX physics backends side by side on one device (issue 20): raw physics and the closed loop, JAX vs Warp,
at each batch, and the wall time of one tuning-size generation per backend; prints a table naming the device.

    python experiments/bench_warp.py [--batches 4096,16384,32768] [--seconds 2] [--controller robotis]
                                     [--generation 4096x10] [--physics jax,warp] [--json FILE]

Raw physics = ``jit(scan(vmap(mjx.step)))`` of the johnny5 model with its terrain boxes, servos holding the
initial pose (:func:`jaxwalk.bench.mjx_throughput`), as many steps as the closed loop takes. Closed loop =
``experiments/bench_rollout.py``'s: default_gait, thesis noise, GPG + sensor faults + balance controller + IK
+ 4 substeps per 8 ms tick, the 2 s start-up included; the model is the default one (``dynamixel_mid``, rubber
sole). Timings are the second call of the compiled program. On a CPU run it only with a tiny batch, to check
that it works (``--batches 2 --seconds 0.1 --generation 2x0.2``): speed on CPU means nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_rollout beside this script

from bench_rollout import closed_loop  # noqa: E402

from jaxwalk.bench import mjx_throughput, physics_model  # noqa: E402
from jaxwalk.servo import DEFAULT_SERVO  # noqa: E402
from jaxwalk.types import PHYSICS  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batches", default="4096,16384,32768")
    ap.add_argument("--seconds", type=float, default=2.0, help="plan seconds per closed-loop rollout (+ the 2 s start-up)")
    ap.add_argument("--controller", default="robotis", choices=("open_loop", "robotis", "thesis"))
    ap.add_argument("--generation", default="4096x10", help="BATCHxSECONDS of the timed generation ('' to skip)")
    ap.add_argument("--physics", default=",".join(PHYSICS), help="backends, comma-separated")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    backends = [p for p in args.physics.split(",") if p]
    bad = [p for p in backends if p not in PHYSICS]
    if bad:
        print(f"bench_warp: --physics {bad[0]!r}: expected one of {', '.join(PHYSICS)}", file=sys.stderr)
        return 2
    import jax

    dev = jax.devices()[0]
    device = f"{dev.platform}:{getattr(dev, 'device_kind', dev)} x{jax.device_count()}"
    print(f"device {device}, host {platform.processor() or platform.machine()} ({os.cpu_count()} cores), "
          f"servo {DEFAULT_SERVO}, rubber sole, controller {args.controller}")
    hdr = (f"{'physics':>8} {'batch':>6} {'ticks':>6} {'raw steps/s':>13} {'raw compile[s]':>14} "
           f"{'closed-loop ticks/s':>20} {'closed-loop steps/s':>20} {'compile[s]':>10} {'overhead':>9} {'success':>8}")
    print(hdr)
    print("-" * len(hdr))
    rows = []
    for b in [int(x) for x in args.batches.split(",") if x.strip()]:
        for physics in backends:
            cl = closed_loop(b, args.seconds, args.controller, servo=DEFAULT_SERVO, physics=physics)
            raw = mjx_throughput(physics_model(terrain=True), b, cl["n_ticks"] * 4, None, physics=physics)
            over = raw["steps_per_s"] / cl["steps_per_s"] - 1.0
            rows.append(dict(physics=physics, batch=b, closed_loop=cl, raw=raw, overhead=over))
            print(f"{physics:>8} {b:6d} {cl['n_ticks']:6d} {raw['steps_per_s']:13.0f} {raw['compile_s']:14.1f} "
                  f"{cl['ticks_per_s']:20.0f} {cl['steps_per_s']:20.0f} {cl['compile_s']:10.1f} {over:9.1%} "
                  f"{cl['success']:8.2f}", flush=True)
    gens = []
    if args.generation:
        b, s = args.generation.lower().split("x")
        for physics in backends:
            g = closed_loop(int(b), float(s), args.controller, servo=DEFAULT_SERVO, physics=physics)
            gens.append(dict(physics=physics, batch=int(b), seconds=float(s), wall_s=g["wall_s"],
                             compile_s=g["compile_s"], success=g["success"]))
            print(f"generation {b} x {s} s, {physics}: {g['wall_s']:.1f} s wall (+{g['compile_s']:.1f} s compile), "
                  f"{g['ticks_per_s']:.0f} ticks/s, success {g['success']:.2f}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(device=device, rows=rows, generations=gens), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
