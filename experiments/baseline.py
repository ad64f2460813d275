#!/usr/bin/env python3
"""Baseline success rates: the thesis scenarios under each controller with its default gains.

    python experiments/baseline.py [--batch 256] [--noise thesis] [--scenarios default_gait,stairs_up_5cm,plateau_5cm]
                                   [--servo spring|dynamixel|dynamixel_soft] [--sole rubber|rigid] [--json FILE]

Controllers: ``open_loop`` (no balance control), ``robotis`` (the robot's balance controller with
the ROBOTIS OPC ``balance_param.yaml`` gains) and ``thesis`` (the thesis balance controller at
the ``thesis_start`` preset: Table E.7 gains + jaxwalk's starting guesses for the E.8 loops), all
after the robot's 2 s start-up blend and on the thesis GPG by default (``--gait``) so only the balance
controller differs. One batch per
controller mixes the scenarios (rollout i runs scenario i mod n) with per-rollout worlds from
the noise spec. This is the baseline the tuning must beat. ``tipping[s]``: median
``Outcome.time_tipping`` of the successful rollouts (SSP time the support foot rolled on a sole edge).
``--servo`` / ``--sole``: the leg servo and foot sole model of the rollouts (``jaxwalk.sim.simulate``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from jaxwalk.metrics import FAILURE_NAMES
from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--noise", default="thesis", choices=("none", "thesis"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--controllers", default="open_loop,robotis,thesis")
    ap.add_argument("--scenarios", default="default_gait,stairs_up_5cm,plateau_5cm")
    ap.add_argument("--gait", default="thesis", choices=("robotis", "thesis", "auto"),
                    help="GPG for every controller (default thesis: the ROBOTIS GPG cannot plan bypass points, so "
                         "it refuses stairs; auto = the controller's own GPG)")
    ap.add_argument("--servo", default=DEFAULT_SERVO, choices=SERVO_MODELS,
                    help="leg servo model (jaxwalk.sim.SimConfig.servo)")
    ap.add_argument("--sole", default="rubber", choices=("rubber", "rigid"), help="foot sole model")
    ap.add_argument("--ticks", type=int, default=None, help="only the plans' first N 8 ms ticks (quick checks)")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)
    import jax

    from jaxwalk import sim

    names = args.scenarios.split(",")
    dev = jax.devices()[0]
    print(f"device {dev.platform}:{getattr(dev, 'device_kind', dev)}; servo {args.servo}; sole {args.sole}; "
          f"noise {args.noise}; batch {args.batch} per controller over {len(names)} scenarios"
          + ("" if args.ticks is None else f"; first {args.ticks} ticks of each plan"))
    hdr = f"{'controller':10} {'scenario':15} {'n':>5} {'success':>8} {'median margin[m]':>16} {'max impact[N]':>13} {'tipping[s]':>10} {'failures':>30}"
    print(hdr)
    print("-" * len(hdr))
    res = []
    for ctrl in args.controllers.split(","):
        t0 = time.perf_counter()
        out, _, info = sim.simulate(names, controller=ctrl, noise=args.noise, batch=args.batch, seed=args.seed,
                                    gait_variant=None if args.gait == "auto" else args.gait, servo=args.servo,
                                    sole=args.sole, n_ticks=args.ticks)
        wall = time.perf_counter() - t0
        scen = np.array(info["names"])
        for nm in names:
            sel = scen == nm
            o = {k: np.asarray(v)[sel] for k, v in out._asdict().items()}
            fails = {FAILURE_NAMES[int(c)]: int(np.sum(o["failure"] == c)) for c in np.unique(o["failure"]) if c}
            m = o["min_zmp_margin"][np.isfinite(o["min_zmp_margin"])]
            ok = o["success"].astype(bool)
            row = dict(controller=ctrl, scenario=nm, n=int(sel.sum()), success_rate=float(o["success"].mean()),
                       median_min_zmp_margin_m=float(np.median(m)) if m.size else None,
                       max_impact_N=float(o["peak_landing_fz"].max()),
                       median_time_tipping_ok_s=float(np.median(o["time_tipping"][ok])) if ok.any() else None,
                       failures=fails, wall_s=wall)
            res.append(row)
            mm = "n/a" if row["median_min_zmp_margin_m"] is None else f"{row['median_min_zmp_margin_m']:.4f}"
            tip = "n/a" if row["median_time_tipping_ok_s"] is None else f"{row['median_time_tipping_ok_s']:.2f}"
            print(f"{ctrl:10} {nm:15} {row['n']:5d} {row['success_rate']:8.3f} {mm:>16} "
                  f"{row['max_impact_N']:13.1f} {tip:>10} {json.dumps(fails):>30}", flush=True)
        print(f"  ({ctrl}: {wall:.1f} s wall including compilation)", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(device=str(dev), noise=args.noise, servo=args.servo, sole=args.sole,
                                                   ticks=args.ticks, rows=res), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
