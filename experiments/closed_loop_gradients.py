#!/usr/bin/env python3
"""Gradients through the closed loop on the shipped physics (issue 21 item 5): ``jax.grad`` of the tuning's
short-horizon loss (``jaxwalk.sim.short_horizon_loss``, reverse mode through MJX's solve by
``jaxwalk.autodiff.reverse_mode_solver``) beside forward mode (``jax.jvp``) and central finite differences at
several step sizes, for one balance gain.

    python experiments/closed_loop_gradients.py [--leaf foot_roll_torque_p_gain] [--scenario stand]
                                                [--ticks 25] [--controller robotis]

Spring servo (the Dynamixel encoder rounding has no derivative), thesis faults, 2 rollouts, gains on at t = 0.
Output: experiments/results/closed_loop_gradients.txt.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

os.environ.setdefault("JAX_PLATFORMS", "cpu")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--leaf", default="foot_roll_torque_p_gain")
    ap.add_argument("--scenario", default="stand")
    ap.add_argument("--ticks", type=int, default=25)
    ap.add_argument("--controller", default="robotis")
    ap.add_argument("--steps", default="0.1,0.05,0.02,0.01,0.005", help="FD steps, relative to the gain")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "closed_loop_gradients.txt"))
    a = ap.parse_args(argv)
    import jax
    import jax.numpy as jnp

    from jaxwalk import sim

    model, mx = sim._model("johnny5")
    scen, _, _ = sim.make_scenarios(a.scenario, "thesis", 2, seed=4, model=model)
    cfg = sim.SimConfig(controller=a.controller, gait=sim.controller_gait(a.controller), n_ticks=a.ticks, startup=0.0,
                        servo="spring")
    p0 = sim.default_params(a.controller)
    x0 = float(getattr(p0.balance, a.leaf))

    def loss(x):
        p = p0._replace(balance=p0.balance._replace(**{a.leaf: x}))
        return sim.short_horizon_loss(p, scen, cfg, mx, horizon_s=a.ticks * sim.DT)

    t0 = time.perf_counter()
    val, g_rev = jax.jit(jax.value_and_grad(loss))(jnp.float32(x0))
    t_rev = time.perf_counter() - t0
    t0 = time.perf_counter()
    g_fwd = jax.jit(lambda x: jax.jvp(loss, (x,), (jnp.float32(1.0),))[1])(jnp.float32(x0))
    t_fwd = time.perf_counter() - t0
    lj = jax.jit(loss)
    g_rev, g_fwd = float(g_rev), float(g_fwd)
    lines = [f"closed_loop_gradients: {a.scenario}, {a.controller} BC, spring servo, thesis faults, 2 rollouts, "
             f"{a.ticks} ticks; d loss / d balance.{a.leaf} at {x0:g}; loss {float(val):.6e}; "
             f"{platform.processor() or platform.machine()}, {jax.devices()[0].platform}",
             f"reverse (jax.grad, scan solve) {g_rev:.6e} ({t_rev:.0f} s with compile); forward (jax.jvp) {g_fwd:.6e} "
             f"({t_fwd:.0f} s); reverse vs forward {abs(g_rev - g_fwd) / abs(g_fwd):.2e} relative", "",
             "| FD step (relative) | central FD | reverse vs FD (relative) |", "|---|---|---|"]
    for r in [float(s) for s in a.steps.split(",")]:
        h = r * x0
        fd = (float(lj(jnp.float32(x0 + h))) - float(lj(jnp.float32(x0 - h)))) / (2 * h)
        lines.append(f"| {r:g} | {fd:.6e} | {abs(g_rev - fd) / abs(fd):.3f} |")
    text = "\n".join(lines)
    print(text)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
