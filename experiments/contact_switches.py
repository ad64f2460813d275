#!/usr/bin/env python3
"""Do the soles' contacts switch inside the gradient loss's window? (issue 21 item 5; README "Gradients through
the closed loop"). The rollouts of ``experiments/closed_loop_gradients.py`` (``stand_push`` with its first push,
ROBOTIS BC, spring servo, thesis faults, 2 rollouts, gains on at t = 0) at the gain and at +-``--rel`` of it,
with the log on; MuJoCo C (``mj_forward`` on each logged ``qpos``) lists the sole contacts with penetration
(``dist < 0``) per tick. Printed per rollout: the ticks inside the loss window (sim.event_windows) whose set of
touching sole geoms differs from the tick before, and the ticks where the set at ``x (1 + rel)`` differs from the
set at ``x (1 - rel)``: contact events that a derivative along one path does not see.

    python experiments/contact_switches.py [--leaf foot_roll_torque_p_gain] [--rel 0.03] [--out FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def touching(model, data, qpos, sole_geoms):
    """Per tick, the frozenset of sole geoms with a penetrating contact (MuJoCo C on the logged qpos)."""
    import mujoco

    out = []
    for q in qpos:
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        s = set()
        for c in data.contact[:data.ncon]:
            if c.dist < 0:
                s.update(g for g in (c.geom1, c.geom2) if g in sole_geoms)
        out.append(frozenset(s))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--leaf", default="foot_roll_torque_p_gain")
    ap.add_argument("--rel", type=float, default=0.03, help="relative gain change of the two compared runs")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "contact_switches.txt"))
    a = ap.parse_args(argv)
    import jax
    import jax.numpy as jnp
    import mujoco

    from jaxwalk import sim

    model, mx = sim._model("johnny5")
    scen, n_plan, _ = sim.make_scenarios("stand_push", "thesis", 2, seed=4, model=model)
    pu = scen.world.pushes
    keep = (jnp.arange(pu.t.shape[1]) < 1)[None, :, None]  # the first push only, as closed_loop_gradients --pushes 1
    scen = scen._replace(world=scen.world._replace(pushes=pu._replace(force=jnp.where(keep, pu.force, 0.0))))
    wa, wt1, wb, n_ticks = sim.event_windows(scen.world.pushes, n_plan)
    cfg = sim.SimConfig(controller="robotis", gait=sim.controller_gait("robotis"), n_ticks=n_ticks, startup=0.0,
                        servo="spring", log=True)
    p0 = sim.default_params("robotis")
    x0 = float(getattr(p0.balance, a.leaf))
    run = jax.jit(jax.vmap(lambda pp, s: sim.rollout(pp, s, None, cfg, mx)))
    ids = sim._ids()
    sole_geoms = {int(g) for side in ("r", "l") for g in ids[f"{side}_geoms"]}  # the 4 contact spheres per sole
    data = mujoco.MjData(model)
    sets = {}
    for f in (1 - a.rel, 1.0, 1 + a.rel):
        p = p0._replace(balance=p0.balance._replace(**{a.leaf: jnp.float32(x0 * f)}))
        _, log = jax.device_get(run(sim.broadcast_params(p, 2), scen))
        sets[f] = [touching(model, data, np.asarray(log.qpos[r], np.float64), sole_geoms) for r in range(2)]
    t = np.arange(n_ticks) * sim.DT
    lines = [f"contact_switches: stand_push (first push), robotis BC, spring servo, thesis faults, 2 rollouts, float32; "
             f"balance.{a.leaf} = {x0:g} x (1, 1 +- {a.rel:g}); sole geoms {len(sole_geoms)}; "
             f"{platform.processor() or platform.machine()}", "",
             "| rollout | window [s] | ticks in window | contact-set changes at x | ticks where x(1+rel) and x(1-rel) touch differently |",
             "|---|---|---|---|---|"]
    for r in range(2):
        win = (t >= wt1[r]) & (t < wb[r])
        s0 = sets[1.0][r]
        changes = sum(1 for k in range(1, n_ticks) if win[k] and s0[k] != s0[k - 1])
        differ = sum(1 for k in range(n_ticks) if win[k] and sets[1 + a.rel][r][k] != sets[1 - a.rel][r][k])
        lines.append(f"| {r} | {wt1[r]:.2f}-{wb[r]:.2f} | {int(win.sum())} | {changes} | {differ} |")
    text = "\n".join(lines)
    print(text)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
