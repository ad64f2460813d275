"""Sharding (jaxwalk.sim.shard): a batch over 4 forced host devices in a subprocess. Its own file so that
pytest-xdist can run it beside test_sim.py (tests/conftest.py SLOW_FIRST)."""

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


SHARD_SCRIPT = r"""
import json, re, jax, numpy as np
from jaxwalk import sim
assert jax.device_count() == 4, jax.devices()
model, mx = sim._model("johnny5")
scen, _, _ = sim.make_scenarios("stand", "thesis", 4, seed=5, model=model)
cfg = sim.SimConfig(controller="open_loop", gait=sim.controller_gait("open_loop"), n_ticks=40)
fn = sim.batched_rollout(cfg, mx)
pb = sim.broadcast_params(sim.default_params("open_loop"), 4)
keys = jax.random.split(jax.random.PRNGKey(0), 4)
args = sim.shard((pb, scen, keys), 4)
spec = args[1].z0.sharding.spec
a, _ = jax.device_get(fn(*args))
# each device holds one rollout: the same rollouts one at a time on one device
one = jax.jit(jax.vmap(lambda p, s, k: sim.rollout(p, s, k, cfg, mx)))
b = [jax.device_get(one(*jax.tree.map(lambda x: x[i:i + 1], (pb, scen, keys)))[0]) for i in range(4)]
b = jax.tree.map(lambda *xs: np.concatenate(xs), *b)
per_device = list(sim._COMPILED[cfg, id(mx)][2].values())  # the shard_map program the sharded call ran
hlo = per_device[0].lower(*args).compile().as_text()
print(json.dumps(dict(spec=str(spec), n_dev=len(args[1].z0.sharding.device_set), n_programs=len(per_device),
    collectives=re.findall(r"\b(all-gather|all-reduce|collective-permute|all-to-all|reduce-scatter)(?:-start)?\(", hlo),
    differ=[f for f, x, y in zip(a._fields, a, b) if not np.array_equal(x, y, equal_nan=True)])))
"""


def test_sharded_equals_unsharded():
    """A batch sharded over 4 devices runs one program per device without collectives (shard_map:
    nothing crosses devices or hosts inside a rollout) and equals, bit for bit, its rollouts run one
    at a time on one device. (Against one unsharded batch of 4, XLA vectorises differently: float32
    rounding, ~1e-7 here, and a threshold counter such as time_over_continuous one 8 ms tick off.)"""
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4", JAX_PLATFORMS="cpu",
               PYTHONPATH=str(ROOT))
    res = subprocess.run([sys.executable, "-c", SHARD_SCRIPT], env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    rec = json.loads(res.stdout.strip().splitlines()[-1])
    assert rec["n_dev"] == 4 and "batch" in rec["spec"]
    assert rec["n_programs"] == 1 and rec["collectives"] == []
    assert rec["differ"] == []
