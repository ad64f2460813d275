#!/usr/bin/env python3
"""Rerun replays of a tuned stairs export (issue 22 item 4): the best 15 cm attempt, the best 10 cm climb and a
10 cm failure, picked from a batch of faulted worlds.

    python experiments/stairs_replay.py EXPORT_DIR [--rollouts 32] [--seed 2207] [--physics jax]
                                        [--out experiments/results/stairs_replay]

Every world of ``stairs_up_10cm`` and ``stairs_up_15cm`` (thesis faults: sensor faults, model errors, terrain
error) runs the export (its gains and its GPG stair options, ``params.gait``); then the picks are re-simulated
with the log on (:func:`jaxwalk.sim.record_rollouts`, the same worlds) and written to ``OUT/replay.rrd``:

* ``best_15cm``: of the 15 cm worlds that succeeded the one with the least time at peak torque (the most
  margin: a pick at its stability edge may not repeat in a batch of another size), else the one that
  survived longest (``fall_time``);
* ``best_10cm``: the same on 10 cm;
* ``failure_10cm``: the 10 cm world that failed earliest.

``OUT/picks.json`` lists each pick's world, outcome and failure mode. The re-run is a batch of 3, not of the
evaluation's size, and XLA's results depend on the batch: a world at its stability edge can flip. A pick whose
re-run disagrees with the batch (success or failure mode) is replaced by the next in its ranking (``--tries``
re-runs); ``rejected`` lists those, ``replay_mismatch`` what still disagrees.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCEN = ("stairs_up_10cm", "stairs_up_15cm")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("export", help="jaxwalk.export directory (jaxwalk_params.yaml)")
    ap.add_argument("--rollouts", type=int, default=32, help="worlds per scenario (default 32)")
    ap.add_argument("--seed", type=int, default=2207)
    ap.add_argument("--physics", default="jax", choices=("auto", "jax", "warp"))
    ap.add_argument("--tries", type=int, default=4, help="re-runs to find picks that repeat (default 4)")
    ap.add_argument("--out", default=str(ROOT / "experiments/results/stairs_replay"))
    a = ap.parse_args(argv)
    if a.rollouts < 1:
        ap.error(f"--rollouts {a.rollouts}: must be >= 1")
    if a.tries < 1:
        ap.error(f"--tries {a.tries}: must be >= 1")
    if not (Path(a.export) / "jaxwalk_params.yaml").is_file():
        ap.error(f"{a.export!r}: not an export directory (no jaxwalk_params.yaml)")
    out_dir = Path(a.out)
    if (out_dir / "replay.rrd").exists():
        ap.error(f"{out_dir / 'replay.rrd'} exists: remove it or give another --out")
    try:
        import rerun  # noqa: F401
    except ImportError:
        ap.error("rerun-sdk is not installed here (pip install rerun-sdk)")

    import jax
    import numpy as np

    from jaxwalk import export as EX
    from jaxwalk import sim
    from jaxwalk.metrics import FAILURE_NAMES
    from jaxwalk.types import resolve_physics
    from tuning.scenarios import ScenarioEntry, ScenarioSet

    physics = resolve_physics(a.physics)
    params = EX.load_params(a.export)
    sset = ScenarioSet(tuple(ScenarioEntry(s, 1.0, a.rollouts, "thesis", "thesis", "thesis", "none") for s in SCEN))
    key = jax.random.PRNGKey(a.seed)
    pb = jax.tree.map(lambda x: np.asarray(x, np.float32)[None], params)
    t0 = time.perf_counter()
    o = jax.tree.map(lambda x: np.asarray(x)[0], sim.evaluate(pb, sset, key, controller="thesis", physics=physics,
                                                              gait_from_params=True))
    t_eval = time.perf_counter() - t0
    sidx = sset.rollout_scenario()

    def ranked(j):  # successes with the least time at peak torque first, then the longest-surviving failures
        r = np.flatnonzero(sidx == j)
        ok, bad = r[o.success[r]], r[~o.success[r]]
        return [int(i) for i in ok[np.argsort(o.time_at_torque_limit[ok])]] + \
            [int(i) for i in bad[np.argsort(-o.fall_time[bad])]]

    r10 = np.flatnonzero(sidx == 0)
    failed10 = r10[~o.success[r10]]
    queue = {"best_15cm": ranked(1), "best_10cm": ranked(0)}
    if failed10.size:
        queue["failure_10cm"] = [int(i) for i in failed10[np.argsort(o.fall_time[failed10])]]

    def describe(r):
        return dict(rollout=r, scenario=SCEN[int(sidx[r])], world=int(r - np.flatnonzero(sidx == sidx[r])[0]),
                    success=bool(o.success[r]), failure=FAILURE_NAMES[int(o.failure[r])],
                    fall_time=float(o.fall_time[r]), time_at_torque_limit=float(o.time_at_torque_limit[r]))

    # A re-run in a batch of another size is not bit for bit the batch's rollout (XLA vectorises over the batch),
    # and a world at its stability edge can flip: a pick whose re-run disagrees (success or failure mode) is
    # replaced by the next in its ranking, up to --tries re-runs; the rejected ones are listed.
    t1 = time.perf_counter()
    rejected = []
    for _ in range(a.tries):
        picks = {lab: q[0] for lab, q in queue.items()}
        path, re = sim.record_rollouts(params, sset, key, picks, out_dir, controller="thesis", return_outcome=True,
                                       physics=physics)
        # {label: the re-run's failure mode} where it differs from the batch's
        bad = {lab: FAILURE_NAMES[int(re.failure[j])] for j, (lab, r) in enumerate(picks.items())
               if int(re.failure[j]) != int(o.failure[r])}
        rejected += [dict(label=lab, **describe(picks[lab]), replay=mode) for lab, mode in bad.items()]
        if not bad or any(len(queue[lab]) < 2 for lab in bad):
            break
        for lab in bad:
            queue[lab] = queue[lab][1:]
    t_rec = time.perf_counter() - t1
    rows = {lab: describe(r) for lab, r in picks.items()}
    mismatch = {lab: {"batch": FAILURE_NAMES[int(o.failure[picks[lab]])], "replay": mode} for lab, mode in bad.items()}
    dev = jax.devices()[0]
    summary = {f"success {s}": float(o.success[sidx == j].mean()) for j, s in enumerate(SCEN)}
    rec = dict(export=str(a.export), physics=physics, device=f"{dev.device_kind} ({dev.platform})", seed=a.seed,
               rollouts=a.rollouts, eval_s=round(t_eval, 1), record_s=round(t_rec, 1), **summary, picks=rows,
               replay_mismatch=mismatch, rejected=rejected, rrd=str(path))
    (out_dir / "picks.json").write_text(json.dumps(rec, indent=2) + "\n")
    print(json.dumps(rec, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
