#!/usr/bin/env python3
"""Joint torques against the servo limits over one stair step, the thesis GPG beside the GPG with stair
options (issue 22 item 4), in closed loop (MJX, thesis BC, no faults, nominal world).

Both rollouts run in one batch: each takes its stair options from its own ``params.gait``
(``SimConfig.gait_from_params``), the balance gains are the same. The step shown is the first
upper-support step (the trailing leg swings up onto the stair, the support knee carries the robot
up: thesis 7.4). Lines: the model's peak torque (actuator forcerange, the H54 datasheet peak) and the
continuous rating (``jaxwalk.robot.CONTINUOUS_TORQUE``). Prints per joint the peak |torque| in the step
and the time at the peak limit over the whole rollout; writes a PNG.

    python experiments/stair_torques.py [--scenario stairs_up_5cm] [--gains EXPORT_DIR]
        [--options EXPORT_DIR | --option stair_lean=0.15 ...] [--out experiments/figures/stair_torques.png]

``--gains``: the balance parameters (default: the thesis_stairs 40-generation export,
experiments/results/tuning/gpu_h200_s8/runs.tgz, else the ``thesis_start`` preset); ``--options``: an
export whose ``params.gait`` gives the stair options (a stairs_gait_options run); ``--option``: set them by
hand instead (default: thesis 7.4's two proposals, lean 0.1 rad forward and the CoB 3 cm lower; hand-picked
values, not tuned). Result: experiments/results/stair_torques.txt, experiments/figures/stair_torques.png.
"""

from __future__ import annotations

import argparse
import os
import sys
import tarfile
import tempfile
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
S8 = ROOT / "experiments/results/tuning/gpu_h200_s8/runs.tgz"
SHOWN = ("r_leg_hip_p", "r_leg_kn_p", "r_leg_an_p", "l_leg_hip_p", "l_leg_kn_p", "l_leg_an_p")


def _default_gains():
    """The thesis_stairs export of the 40-generation H200 run, unpacked to a temporary folder."""
    if not S8.exists():
        return None
    d = Path(tempfile.mkdtemp(prefix="stair_torques_"))
    with tarfile.open(S8) as tf:
        tf.extractall(d, members=[m for m in tf.getmembers() if m.name.startswith("thesis_stairs/export")],
                      filter="data")
    return d / "thesis_stairs/export"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="stairs_up_5cm")
    ap.add_argument("--gains", metavar="EXPORT_DIR")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--options", metavar="EXPORT_DIR", help="an export whose params.gait gives the stair options")
    g.add_argument("--option", action="append", default=[], metavar="KEY=VALUE",
                   help="a stair option by hand (stair_lean, stair_lead_lean, stair_cob_drop); repeatable")
    ap.add_argument("--out", default=str(ROOT / "experiments/figures/stair_torques.png"))
    a = ap.parse_args(argv)

    import jax
    import jax.numpy as jnp

    from jaxwalk import export as ex
    from jaxwalk import params as P
    from jaxwalk import robot, sim
    from jaxwalk import scenarios as SC
    from jaxwalk.gait import stair_options as SO
    from jaxwalk.gait.footsteps import step_timing
    from jaxwalk.kinematics import LEG_JOINTS

    if a.scenario not in SC.SCENARIOS:
        print(f"stair_torques.py: --scenario {a.scenario!r} is not a scenario (jaxwalk.scenarios)", file=sys.stderr)
        return 2
    gains_dir = a.gains or _default_gains()
    base = ex.load(gains_dir).params if gains_dir else P.default_params("thesis_start")
    if a.options:
        opts = ex.load(a.options).params.gait
    else:
        kv = {}
        for it in a.option or ["stair_lean=0.1", "stair_cob_drop=0.03"]:  # thesis 7.4: lean forward, lower CoB
            k, _, v = it.partition("=")
            if k not in P.GaitOptions._fields:
                print(f"stair_torques.py: --option {it!r}: KEY must be one of {P.GaitOptions._fields}", file=sys.stderr)
                return 2
            try:
                kv[k] = float(v)
            except ValueError:
                print(f"stair_torques.py: --option {it!r}: VALUE must be a number", file=sys.stderr)
                return 2
        opts = P.GaitOptions(**kv)
    try:
        P.validate(base._replace(gait=opts))
    except ValueError as e:
        print(f"stair_torques.py: {e}", file=sys.stderr)
        return 2
    labels = ("thesis GPG", "GPG + stair options (" + ", ".join(f"{k} {float(v):g}" for k, v in opts._asdict().items()
                                                               if float(v)) + ")")

    t0 = time.perf_counter()
    model, mx = sim._model("johnny5")
    scen, n_ticks, _ = sim.make_scenarios(a.scenario, "none", 2, seed=0, model=model)
    cfg = sim.SimConfig(controller="thesis", gait=sim.controller_gait("thesis"), n_ticks=n_ticks, log=True,
                        gait_from_params=True)
    pb = sim.broadcast_params(P.as_arrays(base._replace(gait=P.GaitOptions()), np.float32), 2)
    pb = pb._replace(gait=P.GaitOptions(*(jnp.array([0.0, float(v)], jnp.float32) for v in opts)))
    out, log = jax.device_get(sim.batched_rollout(cfg, mx)(pb, scen, jax.random.split(jax.random.PRNGKey(0), 2)))
    wall = time.perf_counter() - t0

    plan = SC.get(a.scenario).plan()
    upper, _ = SO.support_levels(plan)
    steps = np.flatnonzero(np.asarray(upper) > 0)
    if not steps.size:
        print(f"stair_torques.py: {a.scenario} has no upper-support step (no stairs up)", file=sys.stderr)
        return 2
    tim = step_timing(plan)
    s = int(steps[0])
    w = (log.t[0] >= float(tim.t_start[s])) & (log.t[0] <= float(tim.t_end[s]))
    peak = np.asarray(model.actuator_forcerange[:12, 1])
    cont = robot.CONTINUOUS_TORQUE
    jj = [LEG_JOINTS.index(n) for n in SHOWN]

    print(f"{a.scenario}, thesis BC ({gains_dir or 'preset thesis_start'}), no faults, nominal world; "
          f"{jax.devices()[0].platform}, {wall:.0f} s wall")
    print(f"step {s} ({float(tim.t_start[s]):.2f}-{float(tim.t_end[s]):.2f} s), the first upper-support step")
    for i, lab in enumerate(labels):
        fail = "succeeds" if bool(out.success[i]) else f"fails (code {int(out.failure[i])}) at {float(out.fall_time[i]):.2f} s"
        print(f"  {lab}: {fail}; time at the torque limit {float(out.time_at_torque_limit[i]):.2f} s")
        alive = np.asarray(log.alive[i][w], bool)
        if not alive.any():
            print("    (failed before the step: no torques to show)")
            continue
        for j in jj:
            tau = np.abs(log.torque[i][w, j])[alive]
            print(f"    {LEG_JOINTS[j]:12s} peak |tau| in the step {tau.max():6.1f} N m (servo peak {peak[j]:.1f}, "
                  f"continuous {cont[j]:.1f}); over continuous {np.mean(tau > cont[j]) * 100:5.1f} % of the "
                  f"{alive.mean() * 100:.0f} % of the step it lived")

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 6.5), sharex=True)
    for ax, j in zip(axes.ravel(), jj):
        for i, (lab, c) in enumerate(zip(labels, ("tab:red", "tab:blue"))):
            tau = np.where(np.asarray(log.alive[i][w], bool), log.torque[i][w, j], np.nan)  # not after a failure
            ax.plot(log.t[i][w], tau, color=c, lw=1.2, label=lab)
        for y, ls, name in ((peak[j], "-", "servo peak"), (cont[j], "--", "continuous")):
            ax.axhline(y, color="k", ls=ls, lw=0.8, label=name)
            ax.axhline(-y, color="k", ls=ls, lw=0.8)
        ax.set_title(LEG_JOINTS[j])
        ax.set_ylabel("torque [N m]")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("plan time [s]")
    h, lab = axes[0, 0].get_legend_handles_labels()
    fig.legend(h, lab, loc="lower center", ncol=4, fontsize=8)
    fig.suptitle(f"{a.scenario}: joint torques over the first upper-support step (step {s}), thesis BC, MJX, no faults "
                 "(a line ends where its rollout failed)")
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out, dpi=110)
    print(f"figure: {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
