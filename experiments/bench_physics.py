#!/usr/bin/env python3
"""Raw physics throughput of the THORMANG3 model: MJX over batch sizes vs MuJoCo C on all host threads.

Each world starts in the ROBOTIS initial pose with a small random perturbation of the joint
targets and the servos hold it (contacts active on all 8 sole spheres). MJX: ``jit(scan(vmap(step)))``
of ``--steps`` steps, timed after a warm-up call (compile time reported separately;
:func:`jaxwalk.bench.mjx_throughput`). MuJoCo C:
``mujoco.rollout.rollout`` with one thread per host core.

    python experiments/bench_physics.py [--batches 1024,4096,16384] [--steps 500] [--json FILE]

Also times the model without the ``max_geom_pairs`` limit (72 contacts instead of 32), without its 8
terrain boxes (8 contacts), and with ``jax_default_matmul_precision=highest``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from jaxwalk.bench import mjx_throughput, physics_model


def bench_c(model, n_worlds: int, steps: int):
    import mujoco
    from mujoco import rollout

    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    nthread = os.cpu_count() or 1
    state = np.zeros((n_worlds, mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)))
    s0 = np.zeros(state.shape[1])
    mujoco.mj_getState(model, data, s0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state[:] = s0
    rng = np.random.default_rng(0)
    ctrl = np.repeat((data.ctrl + 0.01 * rng.standard_normal((n_worlds, model.nu)))[:, None, :], steps, axis=1)
    datas = [mujoco.MjData(model) for _ in range(nthread)]
    rollout.rollout(model, datas, state, ctrl[:, :10], nstep=10)  # warm-up
    t0 = time.perf_counter()
    rollout.rollout(model, datas, state, ctrl, nstep=steps)
    dt = time.perf_counter() - t0
    return dict(batch=n_worlds, steps=steps, steps_per_s=n_worlds * steps / dt, threads=nthread)


def device_name() -> str:
    import jax

    d = jax.devices()[0]
    return f"{d.platform}:{getattr(d, 'device_kind', d)}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batches", default="1024,2048,4096,8192,16384,32768")
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--c-worlds", type=int, default=256)
    ap.add_argument("--variants", default="terrain,allpairs,flat,highest",
                    help="comma list of: terrain (the model), allpairs (no max_geom_pairs), flat (no terrain "
                         "boxes), highest (the model with matmul precision highest)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    batches = [int(b) for b in args.batches.split(",")]
    variants = args.variants.split(",")
    import jax
    import mujoco

    print(f"device {device_name()}, jax {jax.__version__}, mujoco {mujoco.__version__}, host {platform.processor() or platform.machine()} x{os.cpu_count()}")
    rows = []
    hdr = f"{'engine':28} {'batch':>7} {'steps/s':>12} {'compile[s]':>10} {'standing':>8}"
    print(hdr)
    print("-" * len(hdr))
    for v in variants:
        model = physics_model(terrain=(v != "flat"), pair_limit=(v != "allpairs"))
        prec = "highest" if v == "highest" else None
        label = {"terrain": "MJX (32 contacts)", "allpairs": "MJX all pairs (72 contacts)",
                 "flat": "MJX flat (8 contacts)", "highest": "MJX matmul=highest"}[v]
        for b in batches:
            r = mjx_throughput(model, b, args.steps, prec)
            r["engine"] = label
            rows.append(r)
            print(f"{label:28} {b:7d} {r['steps_per_s']:12.0f} {r['compile_s']:10.1f} {r['standing']:8.2f}", flush=True)
    for v in ("terrain", "flat"):
        model = physics_model(terrain=(v == "terrain"))
        r = bench_c(model, args.c_worlds, args.steps)
        r["engine"] = f"MuJoCo C rollout{' flat' if v == 'flat' else ''} x{r['threads']}"
        rows.append(r)
        print(f"{r['engine']:28} {r['batch']:7d} {r['steps_per_s']:12.0f} {'':>10} {'':>8}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(device=device_name(), rows=rows), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
