#!/usr/bin/env python3
"""Is the quickstart's win one a robotics engineer would accept? The exported quickstart gains against
the ROBOTIS OPC defaults (and the zero preset) on worlds neither the search nor the held-out
comparison saw, on every Outcome metric, plus two runs outside the job's scenario.

    python experiments/quickstart_check.py [--export DIR] [--rollouts 32] [--seed 7] [--json OUT]

1. ``short_walk`` with the thesis faults, ``--rollouts`` worlds from ``--seed`` (the job's own
   scenario, fresh worlds): success, failures, and the median of every metric; the paired
   differences tuned - OPC per world.
2. ``default_gait`` without faults (the 10-step ROBOTIS default walk; the job never walked it).
3. ``stand_push`` with the thesis faults, 8 worlds (the old quickstart's scenario: standing, pushed).

Default export: ``experiments/results/tuning/quickstart_cpu_zforce/export`` (the run the README reports; the
old model's F/T torque quickstart is ``quickstart_cpu/export``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXPORT = ROOT / "experiments/results/tuning/quickstart_cpu_zforce/export"
FIELDS = ("cob_rms_error", "time_at_torque_limit", "time_tipping", "max_tilt", "peak_landing_fz", "peak_torque",
          "time_over_continuous", "min_zmp_margin", "distance")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--export", default=str(EXPORT))
    ap.add_argument("--rollouts", type=int, default=32)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--json", metavar="OUT")
    a = ap.parse_args(argv)
    import jax

    from jaxwalk import export as EX
    from jaxwalk import params as JP
    from jaxwalk import sim
    from tuning import scenarios as MIX

    sets = {"OPC (preset:robotis)": JP.default_params("robotis"), "quickstart export": EX.load_params(Path(a.export)),
            "zero": JP.default_params("zero")}
    names = list(sets)
    batch = jax.tree.map(lambda *xs: np.stack([np.asarray(x, np.float32) for x in xs]),
                         *[JP.as_arrays(p, np.float64) for p in sets.values()])
    b, o = sets["quickstart export"].balance, sets["OPC (preset:robotis)"].balance
    diff = [f"{k} {float(getattr(b, k)):.6g} (OPC {float(getattr(o, k)):.6g})" for k in b._fields
            if not np.allclose(np.asarray(getattr(b, k)), np.asarray(getattr(o, k)))]
    print("quickstart export, the balance gains that differ from OPC: " + ("; ".join(diff) or "none"))
    runs = [("short_walk", "thesis", a.rollouts, a.seed), ("default_gait", "none", 1, a.seed),
            ("stand_push", "thesis", 8, a.seed)]
    report = {"export": str(a.export), "sets": names, "runs": []}
    for scen, noise, n, seed in runs:
        t0 = time.perf_counter()
        ss = MIX.ScenarioSet((MIX.ScenarioEntry(scen, 1.0, n, noise, noise, noise, noise),))
        out = sim.evaluate(batch, ss, jax.random.PRNGKey(seed), controller="robotis", chunk=16)
        wall = time.perf_counter() - t0
        ok = np.asarray(out.success, bool)
        print(f"\n{scen}, noise {noise}, {n} world(s) (seed {seed}), robotis BC; medians over the worlds ({wall:.0f} s)")
        print(f"{'gains':22} {'success':>8} {'failed worlds':>14} " + " ".join(f"{f[:16]:>16}" for f in FIELDS))
        rows = []
        for i, name in enumerate(names):
            med = {f: float(np.median(np.asarray(getattr(out, f))[i])) for f in FIELDS}
            bad = np.flatnonzero(~ok[i]).tolist()
            rows.append({"gains": name, "success": float(ok[i].mean()), "failed_worlds": bad, "median": med,
                         "per_world": {f: np.asarray(getattr(out, f))[i].tolist() for f in FIELDS}})
            print(f"{name:22} {ok[i].mean():8.3f} {str(bad):>14} " + " ".join(f"{med[f]:16.4g}" for f in FIELDS))
        both = ok[0] & ok[1]
        if n > 1 and both.any():
            print(f"paired, quickstart export - OPC, over the {int(both.sum())} worlds both finished: "
                  "median [fraction of worlds where the export is better]")
            diffs = {}
            standing = scen.startswith("stand")
            for f in FIELDS:
                x0, x1 = (np.asarray(getattr(out, f))[i][both] for i in (0, 1))
                if standing and f in ("time_tipping", "peak_landing_fz", "min_zmp_margin"):
                    continue  # no single support, no landing: 0 / inf for every gain set
                d = x1 - x0
                up = f == "min_zmp_margin" or (f == "distance" and not standing)  # standing: distance = drift
                better = float(np.mean(d > 0 if up else d < 0))
                diffs[f] = {"median": float(np.median(d)), "fraction_better": better}
                label = "distance (drift)" if standing and f == "distance" else f
                print(f"  {label:22} {np.median(d):+10.4g}  [{better:.2f}]")
            rows.append({"paired_export_minus_opc": diffs})
        report["runs"].append({"scenario": scen, "noise": noise, "rollouts": n, "seed": seed, "wall_s": wall,
                               "rows": rows})
    if a.json:
        Path(a.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
