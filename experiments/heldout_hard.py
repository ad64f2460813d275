"""Rank ROBOTIS gain sets on the harder held-out walks (issue 17 item 6), all on the same rollouts.

    python experiments/heldout_hard.py [--rollouts 16] [--servo S] [--sole S] [--tuned NAME=EXPORT_DIR ...]
                                       [--out FILE] [--json FILE]

Flat walking cannot rank gain sets: open loop walks ``default_gait`` 20 of 20 times. The mix here is
``walk_push_{40,80,120}N`` (default_gait pushed in mid single support, forward then sideways),
``boards_2cm`` (1-2 cm boards under the footholds) and ``slope_5deg``, each under the thesis faults
(sensor faults, model errors, terrain error; ``jaxwalk.randomize.default_spec``). Every gain set runs
the same worlds (common random numbers). Rank: mean success over the mix, then CoB RMS error.
Columns: success per scenario, mean time at the torque limit, mean CoB RMS error.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS

SCENARIOS = ("walk_push_40N", "walk_push_80N", "walk_push_120N", "boards_2cm", "slope_5deg")
PRESETS = {"OPC (preset robotis)": "robotis", "E.7 (preset thor_mang)": "thor_mang", "zero gains": "zero"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rollouts", type=int, default=16, help="worlds per scenario (default 16)")
    ap.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVO_MODELS)
    ap.add_argument("--sole", default="rubber", choices=("rubber", "rigid"))
    ap.add_argument("--tuned", action="append", default=[], metavar="NAME=EXPORT_DIR",
                    help="a tuned gain set: jaxwalk.export directory (repeatable)")
    ap.add_argument("--seed", type=int, default=2025)
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "heldout_hard.txt"))
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    if args.rollouts < 1:
        ap.error(f"--rollouts {args.rollouts}: must be >= 1")
    sets = {}
    for item in args.tuned:
        name, sep, path = item.partition("=")
        if not sep or not Path(path).is_dir():
            ap.error(f"--tuned {item!r}: expected NAME=EXPORT_DIR with an existing directory")
        sets[name] = ("export", path)
    import jax
    import numpy as np

    from jaxwalk import export as EX
    from jaxwalk import params as JP
    from jaxwalk import sim
    from tuning.scenarios import ScenarioEntry, ScenarioSet

    cand = {k: JP.default_params(v) for k, v in PRESETS.items()}
    for k, (_, path) in sets.items():
        cand[k] = EX.load_params(path)
    names = list(cand)
    pb = jax.tree.map(lambda *xs: np.stack([np.asarray(x, np.float32) for x in xs]), *[cand[k] for k in names])
    entries = tuple(ScenarioEntry(s, 1.0, args.rollouts, "thesis", "thesis", "thesis", "none") for s in SCENARIOS)
    sset = ScenarioSet(entries)
    t0 = time.perf_counter()
    out = sim.evaluate(pb, sset, jax.random.PRNGKey(args.seed), controller="robotis", servo=args.servo, sole=args.sole,
                       chunk=min(len(names) * sset.n_rollouts, 4096))
    out = jax.tree.map(np.asarray, out)
    wall = time.perf_counter() - t0
    sidx = sset.rollout_scenario()
    rows = []
    for i, n in enumerate(names):
        ok = out.success[i].astype(float)
        per = [float(ok[sidx == j].mean()) for j in range(len(SCENARIOS))]
        cob = out.cob_rms_error[i]
        rows.append(dict(name=n, success=per, mean_success=float(np.mean(per)),
                         t_limit=float(np.mean(out.time_at_torque_limit[i])),
                         cob_mm=float(1e3 * np.mean(cob[np.isfinite(cob)])),
                         failures={int(c): int(np.sum(out.failure[i] == c)) for c in np.unique(out.failure[i])}))
    rows.sort(key=lambda r: (-r["mean_success"], r["cob_mm"]))
    dev = jax.devices()[0]
    head = (f"held-out hard walks: {args.rollouts} worlds per scenario (thesis faults), servo {args.servo}, "
            f"sole {args.sole}, seed {args.seed}; {jax.device_count()} x {dev.device_kind} ({dev.platform}), "
            f"{wall:.0f} s wall")
    cols = "".join(f"{s:>15}" for s in SCENARIOS)
    lines = [head, f"{'rank':<5}{'gain set':<26}{cols}{'mean':>8}{'t_limit s':>11}{'CoB mm':>8}  failures (code: n)"]
    for k, r in enumerate(rows):
        lines.append(f"{k + 1:<5}{r['name']:<26}" + "".join(f"{v:>15.2f}" for v in r["success"])
                     + f"{r['mean_success']:>8.3f}{r['t_limit']:>11.2f}{r['cob_mm']:>8.1f}  {r['failures']}")
    text = "\n".join(lines)
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(header=head, rows=rows), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
