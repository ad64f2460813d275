#!/usr/bin/env python3
"""Do tuned stairs gains carry to the automatic step times? (issue 22 item 1: ``stair_options.auto_step_times``)

    python experiments/stairs_auto_timing.py EXPORT_DIR [--worlds 16] [--seed 2207]
                                             [--out experiments/results/stairs_auto_timing.txt]

``stairs_up_5cm`` as the scenario plans it (1 s steps) and the same stairs with every swing stretched by
:func:`jaxwalk.gait.stair_options.auto_step_times` (joint speeds <= 0.8 x the no-load speed, with the export's
stair options), both under thesis faults on the same seed, the export's gains and options; MJX (JAX).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("export", help="jaxwalk.export directory (jaxwalk_params.yaml)")
    ap.add_argument("--worlds", type=int, default=16)
    ap.add_argument("--seed", type=int, default=2207)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/stairs_auto_timing.txt"))
    a = ap.parse_args(argv)
    if a.worlds < 1:
        ap.error(f"--worlds {a.worlds}: must be >= 1")
    if not (Path(a.export) / "jaxwalk_params.yaml").is_file():
        ap.error(f"{a.export!r}: not an export directory (no jaxwalk_params.yaml)")
    import jax
    import numpy as np

    from jaxwalk import export as EX
    from jaxwalk import scenarios as SC
    from jaxwalk import sim
    from jaxwalk.gait import stair_options as SO
    from jaxwalk.gait.generator import GaitConfig
    from jaxwalk.robot import load_model

    p = EX.load_params(a.export)
    cfg = GaitConfig(variant="thesis", **{k: float(v) for k, v in p.gait._asdict().items()})
    auto = SO.auto_step_times(SC.get("stairs_up_5cm").plan(), cfg, load_model("johnny5"))
    name = "stairs_up_5cm_auto_timing"
    SC.SCENARIOS[name] = SC.get("stairs_up_5cm")._replace(name=name, plan=lambda: auto.plan)  # this process only
    lines = [f"{a.export}, thesis faults, {a.worlds} worlds (seed {a.seed}); {jax.devices()[0].platform}",
             f"automatic step times (converged {auto.converged}): {np.round(auto.plan.durations(), 2).tolist()} s",
             "plan                       success  success with <= 0.5 s at peak torque  mean s at peak  failures"]
    for s in ("stairs_up_5cm", name):
        o, _, _ = sim.simulate([s], controller="thesis", noise="thesis", batch=a.worlds, seed=a.seed, params=p)
        peak = np.asarray(o.time_at_torque_limit)
        ok = np.asarray(o.success, bool)
        lines.append(f"{s:<26} {ok.mean():>7.2f}  {np.mean(ok & (peak <= 0.5)):>37.2f}  {peak.mean():>14.2f}  "
                     f"{np.bincount(np.asarray(o.failure), minlength=6).tolist()}")
        print(lines[-1], flush=True)
    text = "\n".join(lines)
    print(text)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
