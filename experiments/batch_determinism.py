#!/usr/bin/env python3
"""Is a rollout's outcome independent of the batch it runs in? (the replays of issue 22 item 4)

    python experiments/batch_determinism.py [EXPORT_DIR]

The stairs_replay worlds (32 each of stairs_up_10cm and stairs_up_15cm, thesis faults, seed 2207) with the
``stairs_4096`` export: rollouts 62, 10, 25 run in the whole batch of 64 (no log), alone in a batch of 3 (no log)
and in a batch of 3 with the log on (what :func:`jaxwalk.sim.record_rollouts` runs). MJX (JAX) on this device.
Output: ``experiments/results/batch_determinism.txt``.
"""
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk import export as EX
from jaxwalk import sim
from tuning.scenarios import ScenarioEntry, ScenarioSet

ROOT = Path(__file__).resolve().parents[1]
export = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "experiments/results/tuning/stairs_4096_h100/export")
p = EX.load_params(export)
sset = ScenarioSet(tuple(ScenarioEntry(s, 1.0, 32, "thesis", "thesis", "thesis", "none")
                         for s in ("stairs_up_10cm", "stairs_up_15cm")))
model, mx, scen, n_ticks, names = sim._robot_rollouts("johnny5", "rubber", "jax", sset, jax.random.PRNGKey(2207))
R = scen.z0.shape[0]


def run(idx, log):
    sel = jax.tree.map(lambda x: jnp.asarray(x)[idx], scen)
    cfg = sim.SimConfig(controller="thesis", gait=sim.controller_gait("thesis"), n_ticks=n_ticks, log=log,
                        gait_from_params=True)
    pb = sim.broadcast_params(jax.tree.map(np.asarray, p), len(idx))
    out, _ = jax.device_get(sim.batched_rollout(cfg, mx)(pb, sel, jax.random.split(jax.random.PRNGKey(0), len(idx))))
    return out


idx3 = np.array([62, 10, 25])
lines = [f"{export}; rollouts {idx3.tolist()}; {jax.devices()[0].platform}"]
for name, idx, log in (("batch 64, no log", np.arange(R), False), ("batch 3, no log", idx3, False),
                       ("batch 3, log", idx3, True)):
    t = time.time()
    o = run(idx, log)
    sel = [list(idx).index(i) for i in idx3]
    lines.append(f"{name:<17} success {np.asarray(o.success)[sel].tolist()} failure {np.asarray(o.failure)[sel].tolist()} "
                 f"fall_time {np.round(np.asarray(o.fall_time)[sel], 3).tolist()}  ({time.time() - t:.0f} s)")
    print(lines[-1], flush=True)
(ROOT / "experiments/results/batch_determinism.txt").write_text("\n".join(lines) + "\n")
