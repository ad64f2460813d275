"""Raw physics throughput of the THORMANG3 model, shared by the benchmarks in ``experiments/``
(``bench_physics.py``, ``bench_rollout.py``).

Each world starts in the ROBOTIS initial pose with a small random perturbation of the joint
targets and the servos hold it (contacts active on all 8 sole spheres): :func:`mjx_throughput`
times ``jit(scan(vmap(step)))`` after a warm-up call; :func:`physics_model` gives the model with
or without its terrain boxes and its ``max_geom_pairs`` limit.
"""

from __future__ import annotations

import contextlib
import re
import time
from typing import Optional

import jax
import jax.numpy as jnp
import mujoco
from mujoco import mjx

from jaxwalk import robot


def physics_model(terrain: bool = True, pair_limit: bool = True) -> mujoco.MjModel:
    """The johnny5 model; without its 8 terrain boxes (``terrain=False``) or its ``max_geom_pairs``
    contact limit (``pair_limit=False``: 72 contacts instead of 32)."""
    xml = robot.model_path("johnny5").read_text()
    if not terrain:
        xml = "\n".join(l for l in xml.splitlines() if not re.search(r'name="terrain_\d+"', l))
    if not pair_limit:
        xml = "\n".join(l for l in xml.splitlines() if "max_geom_pairs" not in l)
    return mujoco.MjModel.from_xml_string(xml)


def mjx_throughput(model: mujoco.MjModel, batch: int, steps: int, precision: Optional[str] = None,
                   physics: str = "jax") -> dict:
    """MJX steps/s of ``batch`` worlds over ``steps`` steps (the second call of the compiled scan),
    the compile time, and the share of worlds still standing. ``precision``: ``jax_default_matmul_precision``.
    ``physics``: ``"jax"`` or ``"warp"`` (MuJoCo Warp; contact buffers as in :mod:`jaxwalk.sim`)."""
    ctx = jax.default_matmul_precision(precision) if precision else contextlib.nullcontext()
    with ctx:
        mx = robot.put_model(model, physics) if physics != "jax" else mjx.put_model(model)
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        mujoco.mj_forward(model, data)  # Warp keeps the world geoms' poses of the data it is given
        if physics == "jax":
            d0 = mjx.put_data(model, data)
        else:
            from jaxwalk.sim import WARP_CONTACTS_PER_WORLD, WARP_NJMAX  # Warp only: the simulator's buffer sizes

            d0 = mjx.put_data(model, data, impl=physics, naconmax=batch * WARP_CONTACTS_PER_WORLD, njmax=WARP_NJMAX)
        key = jax.random.PRNGKey(0)
        ctrl = d0.ctrl + 0.01 * jax.random.normal(key, (batch, model.nu))
        db = jax.vmap(lambda c: d0.replace(ctrl=c))(ctrl)

        @jax.jit
        def run(d):
            def body(d, _):
                return jax.vmap(mjx.step, in_axes=(None, 0))(mx, d), None

            d, _ = jax.lax.scan(body, d, None, length=steps)
            return d

        t0 = time.perf_counter()
        out = run(db)
        jax.block_until_ready(out.qpos)
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        out = run(db)
        jax.block_until_ready(out.qpos)
        dt = time.perf_counter() - t0
        ok = float(jnp.mean(jnp.isfinite(out.qpos).all(axis=1) & (out.qpos[:, 2] > 0.6)))
    return dict(batch=batch, steps=steps, steps_per_s=batch * steps / dt, compile_s=t_first - dt, standing=ok)
