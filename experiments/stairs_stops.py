#!/usr/bin/env python3
"""What a stairs safety stop is (issue 22 item 3, failure modes): per faulted world, the first tick of the thesis
fall detector (4.3.2) and of the communication-breakdown detector (4.3.3), and the true pelvis roll / pitch there.

    python experiments/stairs_stops.py [--scenario stairs_up_5cm] [--params EXPORT_DIR] [--worlds 8] [--seed 2207]
                                       [--out experiments/results/stairs_stops.txt]

Default gains: preset ``thesis_start`` (thesis GPG). MJX (JAX) on whatever device JAX has.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="stairs_up_5cm")
    ap.add_argument("--params", help="jaxwalk.export directory (default: preset thesis_start)")
    ap.add_argument("--worlds", type=int, default=8)
    ap.add_argument("--seed", type=int, default=2207)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/stairs_stops.txt"))
    a = ap.parse_args(argv)
    if a.worlds < 1:
        ap.error(f"--worlds {a.worlds}: must be >= 1")
    from jaxwalk import scenarios as SC

    if a.scenario not in SC.SCENARIOS:
        ap.error(f"--scenario {a.scenario!r}: not a scenario (jaxwalk.scenarios.SCENARIOS)")
    import jax
    import numpy as np

    from jaxwalk import export as EX
    from jaxwalk import params as JP
    from jaxwalk import sim
    from jaxwalk.metrics import FAILURE_NAMES
    from jaxwalk.rotation import quat_to_roll_pitch

    params = EX.load_params(a.params) if a.params else JP.default_params("thesis_start")
    o, lg, _ = sim.simulate([a.scenario], controller="thesis", noise="thesis", batch=a.worlds, seed=a.seed,
                            params=params, log=True)
    d = lg.diag
    dt = sim.DT

    def first(x):
        x = np.asarray(x, bool)
        return int(np.argmax(x)) if x.any() else None

    def at(k):
        return "-" if k is None else f"{k * dt:.2f} s"

    lines = [f"{a.scenario}, thesis controller, {a.params or 'preset thesis_start'}, thesis faults, {a.worlds} worlds "
             f"(seed {a.seed}); {jax.devices()[0].platform}",
             "world  outcome           fall detector  comm breakdown  true roll / pitch at the stop [rad]"]
    for b in range(a.worlds):
        kf, kc, ks = first(d.fall[b]), first(d.comm_break[b]), first(d.stopped[b])
        rp = ""
        if ks is not None:
            r, p = (float(v) for v in quat_to_roll_pitch(jax.numpy.asarray(np.asarray(lg.qpos[b][ks, 3:7]))))
            rp = f"{r:+.3f} / {p:+.3f}"
        out = "success" if bool(o.success[b]) else FAILURE_NAMES[int(o.failure[b])]
        lines.append(f"{b:>5}  {out:<17} {at(kf):>13}  {at(kc):>14}  {rp}")
    text = "\n".join(lines)
    print(text)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
