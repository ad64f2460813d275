#!/usr/bin/env python3
"""Warp physics with the batch sharded over several devices (issue 20: "past one host" on the GPU default).

    python experiments/warp_sharding.py [--devices 2] [--ticks 60]

Runs the same 4 rollouts (``default_gait``, robotis BC, thesis faults, seed 3) with ``physics="warp"`` twice, each
in a fresh process: on one device, and on ``--devices`` forced host devices (``XLA_FLAGS=
--xla_force_host_platform_device_count``), where ``jaxwalk.sim.shard`` splits the batch over the mesh. Prints the
largest qpos difference over the run. On a CPU-only machine both run on Warp's CPU device; whether XLA partitions
the Warp call or replicates it on every device (the speed on several GPUs) is not measured here.
Output: ``experiments/results/warp_sharding.txt``.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import sys, numpy as np, jax
from jaxwalk import sim
o, lg, info = sim.simulate(["default_gait"], controller="robotis", noise="thesis", batch=4, seed=3,
                           n_ticks=int(sys.argv[2]), physics="warp", log=True)
np.save(sys.argv[1], np.asarray(lg.qpos))
print(len(jax.devices()), "devices", [str(d) for d in jax.devices()], "success", np.asarray(o.success).tolist())
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--devices", type=int, default=2)
    ap.add_argument("--ticks", type=int, default=60)
    a = ap.parse_args(argv)
    if a.devices < 2 or 4 % a.devices:
        ap.error(f"--devices {a.devices}: must be 2 or 4 (it divides the batch of 4)")
    import numpy as np

    tmp = Path(tempfile.mkdtemp(prefix="warp_sharding_"))
    lines = []
    for n in (1, a.devices):
        env = dict(os.environ, JAX_PLATFORMS=os.environ.get("JAX_PLATFORMS", "cpu"))
        if n > 1:
            env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={n}").strip()
        out = subprocess.run([sys.executable, "-c", CHILD, str(tmp / f"q{n}.npy"), str(a.ticks)], env=env, cwd=ROOT,
                             capture_output=True, text=True)
        if out.returncode:
            print(out.stderr[-2000:], file=sys.stderr)
            return 1
        lines.append(out.stdout.strip().splitlines()[-1])
    q1, qn = np.load(tmp / "q1.npy"), np.load(tmp / f"q{a.devices}.npy")
    lines.append(f"max |qpos(1 device) - qpos({a.devices} devices)| over {a.ticks} ticks x 4 rollouts: "
                 f"{float(np.abs(q1 - qn).max()):.3g}")
    text = "\n".join(lines)
    print(text)
    (ROOT / "experiments/results/warp_sharding.txt").write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
