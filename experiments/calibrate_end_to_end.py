#!/usr/bin/env python3
"""Record -> calibrate -> tune -> export, end to end on CPU (issue #21 item 6), each step a separate command
as a user would type it, with its wall time.

    python experiments/calibrate_end_to_end.py [--out runs/e2e] [--generations 2] [--population 8]

1. a synthetic ROS 1 bag of the squat (the CoM-height experiment of thesis 6.3.3) from a hidden model
   (``experiments/calibrate_synthetic.py --bags-only``: the servo groups x0.85 / 0.80 / 1.15, sensor noise);
2. ``jaxwalk calibrate squat.bag --fit servo_kp`` -> ``cal/model.yaml``;
3. ``jaxwalk tune`` of the quickstart job (``tuning/jobs/quickstart.toml``) with ``robot = "cal/model.yaml"``
   and fewer generations (``--generations``, ``--population``; its held-out comparison as shipped);
4. ``jaxwalk export RUN --format robotis`` -> the ROBOTIS stack's parameter files.

Writes OUT/walls.md (the table for the README) and refuses an OUT that exists (nothing overwritten).
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default="runs/e2e")
    ap.add_argument("--generations", type=int, default=2)
    ap.add_argument("--population", type=int, default=8)
    args = ap.parse_args(argv)
    out = Path(args.out)
    if out.exists():
        print(f"calibrate_end_to_end: --out {out} exists: give a new directory", file=sys.stderr)
        return 2
    if args.generations < 1 or args.population < 4:
        print(f"calibrate_end_to_end: --generations {args.generations} (>= 1), --population {args.population} "
              "(>= 4)", file=sys.stderr)
        return 2
    out.mkdir(parents=True)
    job = (ROOT / "tuning" / "jobs" / "quickstart.toml").read_text()
    job = job.replace('robot = "johnny5"', f'robot = "{(out / "cal" / "model.yaml").resolve()}"', 1)
    job = re.sub(r"(?m)^generations = \d+", f"generations = {args.generations}", job, count=1)
    job = re.sub(r"(?m)^population = \d+", f"population = {args.population}", job, count=1)
    job = job.replace('name = "quickstart"', 'name = "quickstart_on_fitted_model"', 1)
    (out / "job.toml").write_text(job)
    py, jw = sys.executable, [sys.executable, "-m", "jaxwalk.cli"]
    steps = [
        ("synthetic bag (squat, hidden model)",
         [py, str(ROOT / "experiments" / "calibrate_synthetic.py"), "--experiments", "squat", "--bags-only",
          "--out", str(out / "bags")]),
        ("jaxwalk calibrate --fit servo_kp",
         jw + ["calibrate", str(out / "bags" / "squat.bag"), "--model", "johnny5", "--fit", "servo_kp",
               "--out", str(out / "cal"), "--span", "0.8:3.3", "--iters", "10"]),
        (f"jaxwalk tune (quickstart, {args.generations} x {args.population}, on cal/model.yaml)",
         jw + ["tune", str(out / "job.toml"), "--out", str(out / "tune"), "--progress", "plain"]),
        ("jaxwalk export --format robotis",
         jw + ["export", str(out / "tune"), "--format", "robotis", "--out", str(out / "export")]),
    ]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    env.setdefault("JAX_PLATFORMS", "cpu")
    rows = []
    for label, cmd in steps:
        print(f"== {label}: {' '.join(cmd)}", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.run(cmd, env=env, cwd=ROOT).returncode
        wall = time.perf_counter() - t0
        rows.append((label, wall, rc))
        print(f"== {label}: exit {rc}, {wall:.0f} s", flush=True)
        if rc != 0:
            break
    lines = [f"calibrate_end_to_end ({platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
             f"JAX_PLATFORMS={env['JAX_PLATFORMS']}, JAX cache {env.get('JAX_COMPILATION_CACHE_DIR', 'none')})", "",
             "| step | wall [s] | exit |", "|---|---|---|"]
    lines += [f"| {label} | {wall:.0f} | {rc} |" for label, wall, rc in rows]
    text = "\n".join(lines)
    (out / "walls.md").write_text(text + "\n")
    print(text)
    return max(rc for _, _, rc in rows)


if __name__ == "__main__":
    raise SystemExit(main())
