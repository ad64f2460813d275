"""Which Dynamixel loop scales let the OPC and the thor-mang / Table E.7 gains stand still?

    python experiments/servo_sweep.py

Stand, no faults, the ROBOTIS BC on ``servo = "dynamixel"`` with the world's servo errors fixed to a
grid of factors: ``kp_scale`` multiplies the position loop K_pp, ``kv_scale`` the velocity PI
(``jaxwalk.sim.dynamixel_model``). One batch, one compiled program. On the real robot both gain
sets stand still (thesis 6.4.3, 7.2).
"""
import itertools
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk import randomize, sim
from jaxwalk.params import as_arrays, default_params

model, mx = sim._model("johnny5")
base = randomize.none_spec()
opc, thor = default_params("robotis"), default_params("thor_mang")
scales = [(1.0, 1.0), (1.0, 0.5), (1.0, 0.25), (0.5, 1.0), (0.5, 0.5), (0.25, 0.25)]  # (kp_scale -> K_pp, kv_scale -> K_vp, K_vi)
entries, plist, labels = [], [], []
for (kp, kv), (gname, p) in itertools.product(scales, (("OPC", opc), ("thor-mang", thor))):
    spec = base._replace(model=base.model._replace(kp_scale=(kp, kp), kv_scale=(kv, kv)))
    entries.append(("stand", spec, 1))
    plist.append(as_arrays(p, np.float32))
    labels.append((kp, kv, gname))
scen, n_ticks, _ = sim.build_rollouts(entries, jax.random.PRNGKey(0), model)
n = 500
cfg = sim.SimConfig(controller="robotis", gait=sim.controller_gait("robotis"), n_ticks=n, servo="dynamixel", log=True)
pb = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *plist)
keys = jax.random.split(jax.random.PRNGKey(1), len(entries))
t0 = time.time()
out, log = jax.device_get(sim.batched_rollout(cfg, mx)(pb, scen, keys))
print("wall", round(time.time() - t0, 1), "s; stand, no faults, dynamixel servo, 2 s start-up + 4 s")
print(f"{'K_pp x':>6} {'K_v x':>6} {'gains':10} {'Fz std [N]':>10} {'limit [s]':>9} {'>cont [s]':>9} {'fail':>4}")
for i, (kp, kv, g) in enumerate(labels):
    fz = log.grf[i, -250:, 0]
    print(f"{kp:6.2f} {kv:6.2f} {g:10} {fz.std():10.1f} {out.time_at_torque_limit[i]:9.2f} {out.time_over_continuous[i]:9.2f} {int(out.failure[i]):4d}")
