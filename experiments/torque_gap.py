#!/usr/bin/env python3
"""Why the planned-motion torque check and the closed loop disagree (issue 22): per step of a stairs plan,
the support knee's peak torque that :func:`jaxwalk.gait.feasibility.plan_torques` predicts (inverse dynamics
of the planned motion, rigid tracking) beside the one MJX draws in closed loop (thesis BC, nominal world, no
faults), and at the predicted peak the quantities that explain the gap: each foot's load (plan share vs MJX
normal force), the knee angle (plan IK vs the BC's command vs MJX), and the CoP on the support sole (plan vs
MJX, relative to the foot link; the sole spans +-0.11 m).

    python experiments/torque_gap.py [--scenario stairs_up_5cm] [--option stair_lean=0.1 --option stair_cob_drop=0.03]
                                     [--gains EXPORT_DIR]

Gains: the thesis_stairs export of experiments/results/tuning/gpu_h200_s8/runs.tgz (as stair_torques.py), else
the thesis_start preset. Output: experiments/results/torque_gap.txt (with --out).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from stair_torques import _default_gains  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="stairs_up_5cm")
    ap.add_argument("--option", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--gains", metavar="EXPORT_DIR")
    ap.add_argument("--out", default=None)
    a = ap.parse_args(argv)
    import jax
    import jax.numpy as jnp

    from jaxwalk import export as ex
    from jaxwalk import params as P
    from jaxwalk import robot, sim
    from jaxwalk import scenarios as SC
    from jaxwalk.gait import feasibility as F
    from jaxwalk.gait.numpy_generator import generate_numpy
    from jaxwalk.kinematics import LEG_JOINTS
    from jaxwalk.types import LEFT_SWING, RIGHT_SWING

    if a.scenario not in SC.SCENARIOS:
        print(f"torque_gap.py: --scenario {a.scenario!r} is not a scenario (jaxwalk.scenarios)", file=sys.stderr)
        return 2
    kv = {}
    for it in a.option or ["stair_lean=0.1", "stair_cob_drop=0.03"]:
        k, _, v = it.partition("=")
        if k not in P.GaitOptions._fields:
            print(f"torque_gap.py: --option {it!r}: KEY must be one of {P.GaitOptions._fields}", file=sys.stderr)
            return 2
        kv[k] = float(v)
    opts = P.GaitOptions(**kv)
    gains_dir = a.gains or _default_gains()
    base = ex.load(gains_dir).params if gains_dir else P.default_params("thesis_start")
    t0 = time.perf_counter()
    model, mx = sim._model("johnny5")
    scen, n_ticks, _ = sim.make_scenarios(a.scenario, "none", 1, seed=0, model=model)
    cfg = sim.SimConfig(controller="thesis", gait=sim.controller_gait("thesis"), n_ticks=n_ticks, log=True,
                        gait_from_params=True)
    pb = sim.broadcast_params(P.as_arrays(base._replace(gait=opts), np.float32), 1)
    pb = pb._replace(gait=P.GaitOptions(*(jnp.array([float(v)], jnp.float32) for v in opts)))
    out, log = jax.device_get(sim.batched_rollout(cfg, mx)(pb, scen, jax.random.split(jax.random.PRNGKey(0), 1)))
    wall = time.perf_counter() - t0
    plan = SC.get(a.scenario).plan()
    gcfg = dataclasses.replace(sim.controller_gait("thesis"), **opts._asdict())
    ref = generate_numpy(plan, gcfg)
    cob_off = (float(base.balance.cob_x_offset_m), float(base.balance.cob_y_offset_m)) \
        if hasattr(base.balance, "cob_x_offset_m") else (0.0, 0.0)
    rep = F.reference_torques(plan, ref, model, cob_offset=cob_off)
    qa = robot.leg_qpos_adr(model)
    tt, alive = np.asarray(log.t[0]), np.asarray(log.alive[0], bool)
    lines = [f"{a.scenario}, options {kv}, thesis BC ({gains_dir or 'preset thesis_start'}), nominal world, no faults; "
             f"closed loop {'succeeds' if bool(out.success[0]) else 'fails'}, time at the torque limit "
             f"{float(out.time_at_torque_limit[0]):.2f} s; {jax.devices()[0].platform}, {wall:.0f} s",
             f"plan torques: inverse dynamics of the planned motion, CoB offset {cob_off} m (the BC's constant offset)",
             "",
             "| step | support | plan peak knee [N m] (t) | MJX peak knee in the step [N m] | at the plan's peak: plan share "
             "support/swing | MJX Fz support/swing [N] | knee q plan / BC command / MJX [rad] | plan CoP x on the support "
             "sole [m] | MJX CoP x on the support sole [m] |",
             "|---|---|---|---|---|---|---|---|---|"]
    for s in range(rep.peak_torque.shape[0]):
        mf = int(rep.moving_foot[s])
        if mf not in (LEFT_SWING, RIGHT_SWING):
            continue
        sup = 0 if mf == LEFT_SWING else 1  # right support when the left foot swings
        j = LEG_JOINTS.index(("r" if sup == 0 else "l") + "_leg_kn_p")
        tp = float(rep.peak_time[s, j])
        k = int(np.argmin(np.abs(rep.t - tp)))
        m = int(np.argmin(np.abs(tt - tp)))
        t_a = float(rep.step_start[s])
        t_b = float(rep.step_start[s + 1]) if s + 1 < len(rep.step_start) else tt[-1]
        w = (tt >= t_a) & (tt < t_b) & alive
        mjx_peak = float(np.max(np.abs(log.torque[0][w, j]))) if w.any() else float("nan")
        fz = np.asarray(log.grf[0][m])
        foot = model.body(("r" if sup == 0 else "l") + "_leg_foot_link").id
        cop_mjx = float(log.cop[0][m, sup, 0] - log.xpos[0][m, foot, 0])  # foot level, yaw 0 on these stairs
        lines.append(f"| {s} | {'right' if sup == 0 else 'left'} | {rep.peak_torque[s, j]:.1f} ({tp:.2f} s) | {mjx_peak:.1f} | "
                     f"{rep.foot_share[k, sup]:.2f} / {rep.foot_share[k, 1 - sup]:.2f} | {fz[sup]:.0f} / {fz[1 - sup]:.0f} | "
                     f"{rep.q[k, j]:+.3f} / {float(log.q_cmd[0][m, j]):+.3f} / {float(log.qpos[0][m, qa[j]]):+.3f} | "
                     f"{rep.cop[k, sup, 0]:+.3f} | {cop_mjx:+.3f} |")
    text = "\n".join(lines)
    print(text)
    out_path = Path(a.out) if a.out else Path(__file__).resolve().parent / "results" / "torque_gap.txt"
    out_path.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
