#!/usr/bin/env python3
"""Gradients through the closed loop on the shipped physics (issue 21 item 5): ``jax.grad`` of the gradient
mode's loss (``jaxwalk.sim.event_loss``: the push response, baseline-subtracted, over a horizon that covers the
pushes; reverse mode through MJX's solve by ``jaxwalk.autodiff.reverse_mode_solver``) beside forward mode
(``jax.jvp``) and central finite differences at several step sizes, for one balance gain, in float32 (what the
tuner runs) or float64 (``--x64``: is a disagreement round-off?).

    python experiments/closed_loop_gradients.py [--leaf foot_roll_torque_p_gain] [--scenario stand_push]
                                                [--pushes 1] [--modes forward,reverse] [--x64] [--out FILE]

Spring servo (the Dynamixel encoder rounding has no derivative), thesis faults, 2 rollouts, gains on at t = 0.
``--pushes N``: keep the scenario's first N pushes (a shorter horizon). Output: appended to ``--out``
(default experiments/results/closed_loop_gradients.txt).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--leaf", default="foot_roll_torque_p_gain")
    ap.add_argument("--scenario", default="stand_push")
    ap.add_argument("--pushes", type=int, default=None, help="keep the first N pushes of each rollout")
    ap.add_argument("--controller", default="robotis")
    ap.add_argument("--modes", default="forward,reverse", help="derivatives to take: forward, reverse")
    ap.add_argument("--x64", action="store_true", help="float64 physics, controller and parameters")
    ap.add_argument("--steps", default="0.1,0.05,0.02,0.01,0.005", help="FD steps, relative to the gain")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "closed_loop_gradients.txt"))
    a = ap.parse_args(argv)
    modes = [m for m in a.modes.split(",") if m]
    if not modes or set(modes) - {"forward", "reverse"}:
        print(f"closed_loop_gradients: --modes {a.modes!r}: expected forward and/or reverse", file=sys.stderr)
        return 2
    import jax

    if a.x64:
        jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp

    from jaxwalk import sim

    ft = jnp.float64 if a.x64 else jnp.float32
    model, mx = sim._model("johnny5")
    scen, n_plan, _ = sim.make_scenarios(a.scenario, "thesis", 2, seed=4, model=model)
    if a.pushes is not None:  # zero the force of every push after the first N (their times stay)
        pu = scen.world.pushes
        keep = (jnp.arange(pu.t.shape[1]) < a.pushes)[None, :, None]
        scen = scen._replace(world=scen.world._replace(pushes=pu._replace(force=jnp.where(keep, pu.force, 0.0))))
    wa, wt1, wb, n_ticks = sim.event_windows(scen.world.pushes, n_plan)
    cfg = sim.SimConfig(controller=a.controller, gait=sim.controller_gait(a.controller), n_ticks=n_plan, startup=0.0,
                        servo="spring")
    p0 = jax.tree.map(lambda x: jnp.asarray(x, ft) if jnp.issubdtype(jnp.asarray(x).dtype, jnp.floating) else x,
                      sim.default_params(a.controller))
    x0 = float(getattr(p0.balance, a.leaf))

    def loss(x):
        p = p0._replace(balance=p0.balance._replace(**{a.leaf: x}))
        return sim.event_loss(p, scen, cfg, mx)

    grads, lines = {}, []
    for mode in modes:
        t0 = time.perf_counter()
        if mode == "reverse":
            val, g = jax.jit(jax.value_and_grad(loss))(ft(x0))
        else:
            val, g = jax.jit(lambda x: jax.jvp(loss, (x,), (ft(1.0),)))(ft(x0))
        grads[mode] = (float(g), time.perf_counter() - t0)
    lj = jax.jit(loss)
    lines.append(f"## {a.scenario}{f' (first {a.pushes} push)' if a.pushes is not None else ''}, {a.controller} BC, "
                 f"spring servo, thesis faults, 2 rollouts, {'float64' if a.x64 else 'float32'}; event windows "
                 f"{np.round(wt1, 3).tolist()}..{np.round(wb, 3).tolist()} s, {n_ticks} ticks; d loss / d balance.{a.leaf} "
                 f"at {x0:g}; loss {float(val):.6e}; {platform.processor() or platform.machine()}, {jax.devices()[0].platform}")
    lines.append("; ".join(f"{m} {g:.6e} ({t:.0f} s with compile)" for m, (g, t) in grads.items()))
    g_ref = grads[modes[0]][0]
    if len(grads) == 2:
        lines[-1] += f"; reverse vs forward {abs(grads['reverse'][0] - grads['forward'][0]) / abs(grads['forward'][0]):.2e} relative"
    lines += ["", f"| FD step (relative) | central FD | {modes[0]} vs FD (relative) |", "|---|---|---|"]
    for r in [float(s) for s in a.steps.split(",")]:
        h = r * x0
        fd = (float(lj(ft(x0 + h))) - float(lj(ft(x0 - h)))) / (2 * h)
        lines.append(f"| {r:g} | {fd:.6e} | {abs(g_ref - fd) / abs(fd):.3f} |")
    text = "\n".join(lines)
    print(text, flush=True)
    with open(a.out, "a") as f:
        f.write(text + "\n\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
