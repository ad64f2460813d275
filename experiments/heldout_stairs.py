#!/usr/bin/env python3
"""The stairs people use, held out (issue 22 items 3-4): thesis controller gain sets on every stairs scenario,
all on the same worlds, with the failure modes counted.

    python experiments/heldout_stairs.py [--rollouts 32] [--tuned NAME=EXPORT_DIR ...] [--scenarios a,b,...]
                                         [--servo S] [--sole S] [--out FILE] [--json FILE]

Gain sets: the thesis BC's starting point (preset ``thesis_start``, thesis GPG) and every ``--tuned`` export
(``jaxwalk.export`` directory; an export that carries ``gait`` stair options walks the reference of its own
options, ``params.gait``). Each scenario runs under the thesis faults (sensor faults, model errors, terrain
error; :func:`jaxwalk.randomize.default_spec`) on the default model. Per gain set and scenario: success rate,
the failures by mode (``jaxwalk.metrics.FAILURE_NAMES``: fall, safety stop, overload shutdown, infeasible plan,
diverged), and ``peak>0.5s``: the successes whose leg servos spent more than 0.5 s at their peak torque in all
(issue 22's bound; ``time_at_torque_limit`` sums over the run, so it is stricter than "0.5 s at a stretch").
Success at target: success AND at most 0.5 s at peak torque.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS

SCENARIOS = ("stairs_up_5cm", "stairs_up_10cm", "plateau_5cm", "stairs_down_10cm", "stairs_up_15cm",
             "stairs_down_15cm", "stairs_up_15cm_3", "stairs_human_up", "stairs_human_down")
TARGETS = {"stairs_up_5cm": 0.95, "stairs_up_10cm": 0.9}  # issue 22 item 3
PEAK_S = 0.5  # s at peak torque a success may spend (issue 22)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rollouts", type=int, default=32, help="worlds per scenario (default 32)")
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVO_MODELS)
    ap.add_argument("--sole", default="rubber", choices=("rubber", "rigid"))
    ap.add_argument("--tuned", action="append", default=[], metavar="NAME=EXPORT_DIR",
                    help="a tuned gain set: jaxwalk.export directory (repeatable)")
    ap.add_argument("--physics", default="auto", choices=("auto", "jax", "warp"),
                    help="physics backend (default auto: Warp on a GPU with warp-lang, else JAX)")
    ap.add_argument("--seed", type=int, default=2207)
    ap.add_argument("--chunk", type=int, default=4096, help="rollouts per device call (default 4096)")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "heldout_stairs.txt"))
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    if args.rollouts < 1:
        ap.error(f"--rollouts {args.rollouts}: must be >= 1")
    from jaxwalk import scenarios as SC

    scen = tuple(s for s in args.scenarios.split(",") if s)
    for s in scen:
        if s not in SC.SCENARIOS:
            ap.error(f"--scenarios: {s!r} is not a scenario (jaxwalk.scenarios.SCENARIOS)")
    sets = {}
    for item in args.tuned:
        name, sep, path = item.partition("=")
        if not sep or not (Path(path) / "jaxwalk_params.yaml").is_file():
            ap.error(f"--tuned {item!r}: expected NAME=EXPORT_DIR, a directory with jaxwalk_params.yaml")
        sets[name] = path
    import jax
    import numpy as np

    from jaxwalk import export as EX
    from jaxwalk import params as JP
    from jaxwalk import sim
    from jaxwalk.metrics import FAIL_NONE, FAILURE_NAMES
    from jaxwalk.types import resolve_physics
    from tuning.scenarios import ScenarioEntry, ScenarioSet

    cand = {"thesis GPG + thesis_start": JP.default_params("thesis_start")}
    for k, path in sets.items():
        cand[k] = EX.load_params(path)
    names = list(cand)
    # every set carries params.gait (zeros = the thesis GPG), so all walk their own options in one program
    pb = jax.tree.map(lambda *xs: np.stack([np.asarray(x, np.float32) for x in xs]), *[cand[k] for k in names])
    entries = tuple(ScenarioEntry(s, 1.0, args.rollouts, "thesis", "thesis", "thesis", "none") for s in scen)
    sset = ScenarioSet(entries)
    t0 = time.perf_counter()
    out = sim.evaluate(pb, sset, jax.random.PRNGKey(args.seed), controller="thesis", servo=args.servo, sole=args.sole,
                       chunk=min(len(names) * sset.n_rollouts, args.chunk), gait_from_params=True,
                       physics=resolve_physics(args.physics))
    out = jax.tree.map(np.asarray, out)
    wall = time.perf_counter() - t0
    sidx = sset.rollout_scenario()
    rows = []
    for i, n in enumerate(names):
        per = {}
        for j, s in enumerate(scen):
            m = sidx == j
            ok = out.success[i][m]
            peak = out.time_at_torque_limit[i][m]
            fails = {FAILURE_NAMES[int(c)]: int(np.sum(out.failure[i][m] == c))
                     for c in np.unique(out.failure[i][m]) if int(c) != FAIL_NONE}
            per[s] = dict(success=float(ok.mean()), at_target=float(np.mean(ok & (peak <= PEAK_S))),
                          peak_over=int(np.sum(ok & (peak > PEAK_S))),
                          peak_s_max_success=float(peak[ok].max()) if ok.any() else None, failures=fails)
        rows.append(dict(name=n, scenarios=per,
                         gait={k: float(v) for k, v in cand[n].gait._asdict().items()}))
    dev = jax.devices()[0]
    head = (f"held-out stairs: {args.rollouts} worlds per scenario (thesis faults), thesis controller, servo "
            f"{args.servo}, sole {args.sole}, seed {args.seed}; {jax.device_count()} x {dev.device_kind} "
            f"({dev.platform}), physics {resolve_physics(args.physics)}, {wall:.0f} s wall")
    lines = [head, f"success (success with <= {PEAK_S} s at peak torque) [successes over {PEAK_S} s]  failures"]
    for r in rows:
        lines.append(f"== {r['name']}  gait options {r['gait']}")
        for s, v in r["scenarios"].items():
            tgt = TARGETS.get(s)
            mark = "" if tgt is None else (f"  target {tgt}: " + ("met" if v["at_target"] >= tgt else "NOT met"))
            lines.append(f"   {s:<20}{v['success']:>6.2f} ({v['at_target']:.2f}) [{v['peak_over']}]  "
                         f"{v['failures'] or '-'}{mark}")
    text = "\n".join(lines)
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(header=head, rows=rows), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
