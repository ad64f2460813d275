#!/usr/bin/env python3
"""Do the gains survive a softer ankle? Held-out success of gain sets with the thesis faults, with
and without a wide ankle-servo stiffness range (``ModelSpec.ankle_kp_scale``).

The README's rocking finding suggests the real ankle is <= 1/4 as stiff as the simulated
8000-10000 N m/rad. This evaluates each gain set on the same worlds twice: the thesis model
errors as they are (ankle kp x U(0.8, 1.2)) and with the ankles alone at x U(lo, hi)
(kv x sqrt, critical damping kept; every other draw identical, own random stream).

    python experiments/ankle_transfer.py [--controller robotis] [--scenario default_gait]
        [--rollouts 16] [--ankle 0.25,1.2] [--gains NAME=EXPORT_DIR ...] [--json OUT]

Gain sets: the controller's preset, ``zero``, and each ``--gains`` export directory (default for
robotis: the H100 tuning run in ``experiments/results/tuning/robotis_default_gait_h100/export``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
TUNED = {"robotis": ROOT / "experiments/results/tuning/robotis_default_gait_h100/export",
         "thesis": ROOT / "experiments/results/tuning/thesis_stairs_h100/export"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controller", default="robotis", choices=("robotis", "thesis"))
    ap.add_argument("--scenario", default="default_gait")
    ap.add_argument("--rollouts", type=int, default=16)
    ap.add_argument("--ankle", default="0.25,1.2", help="lo,hi of the ankle kp factor")
    ap.add_argument("--gains", action="append", default=[], metavar="NAME=EXPORT_DIR")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--json", metavar="OUT")
    a = ap.parse_args(argv)
    import jax
    import jax.numpy as jnp

    from jaxwalk import export as EX
    from jaxwalk import params as JP
    from jaxwalk import randomize as R
    from jaxwalk import sim

    lo, hi = (float(x) for x in a.ankle.split(","))
    sets = {f"{a.controller} preset": JP.default_params(a.controller), "zero": JP.default_params("zero")}
    for g in a.gains or ([f"tuned={TUNED[a.controller]}"] if TUNED[a.controller].exists() else []):
        name, path = g.split("=", 1)
        sets[name] = EX.load_params(Path(path))
    model, mx = sim._model("johnny5")
    th = R.default_spec()
    soft = th._replace(model=th.model._replace(ankle_kp_scale=(lo, hi)))
    n = a.rollouts
    # same key for both entries' worlds: rollout r of either entry gets fold_in(key, r) ...
    s_th, n_ticks, _ = sim.build_rollouts([(a.scenario, th, n)], jax.random.PRNGKey(a.seed), model)
    s_soft, _, _ = sim.build_rollouts([(a.scenario, soft, n)], jax.random.PRNGKey(a.seed), model)
    # ... so the two halves differ only in the ankle servos
    scen = jax.tree.map(lambda x, y: jnp.concatenate([x, y]), s_th, s_soft)
    cfg = sim.SimConfig(controller=a.controller, gait=sim.controller_gait(a.controller), n_ticks=n_ticks)
    fn = sim.batched_rollout(cfg, mx)
    keys = jnp.concatenate([jax.random.split(jax.random.PRNGKey(a.seed + 1), n)] * 2)
    rows = []
    print(f"{a.scenario}, {a.controller} BC, thesis faults, {n} rollouts per cell (same worlds in both columns)")
    print(f"{'gains':28} {'success, ankle kp x U(0.8,1.2)':>31} {f'x U({lo:g},{hi:g})':>15} {'survived, soft [s]':>19}")
    for name, p in sets.items():
        t0 = time.perf_counter()
        out, _ = fn(*sim.shard((sim.broadcast_params(p, 2 * n), scen, keys), 2 * n))
        out = jax.device_get(out)
        ok = np.asarray(out.success, bool)
        ft = np.minimum(np.asarray(out.fall_time)[n:], n_ticks * sim.DT)  # time survived (inf: no fall)
        r = dict(gains=name, success_nominal_ankle=float(ok[:n].mean()), success_soft_ankle=float(ok[n:].mean()),
                 mean_time_survived_soft_s=float(ft.mean()), wall_s=time.perf_counter() - t0)
        rows.append(r)
        print(f"{name:28} {r['success_nominal_ankle']:31.2f} {r['success_soft_ankle']:15.2f} {r['mean_time_survived_soft_s']:19.2f}",
              flush=True)
    if a.json:
        Path(a.json).write_text(json.dumps(dict(scenario=a.scenario, controller=a.controller, rollouts=n,
                                                ankle_kp_scale=[lo, hi], rows=rows), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
