"""Benchmark of the NumPy runtime: ms per 8 ms tick on one CPU core (target < 0.5 ms).

Runs :meth:`jaxwalk.runtime.Runtime.step` over the default gait (straight_walk(10, 0.1 m, 1.0 s,
dsp 0.2)) fed by synthetic sensor streams (jaxwalk.balance.synthetic), for both controllers, in a
process that never imports JAX, pinned to one core. Prints a table and the CPU name.

    python experiments/bench_runtime.py [--ticks N]
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np


def cpu_name() -> str:
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def bench(kind: str, n_ticks: int):
    from jaxwalk.balance.synthetic import measurement_stream
    from jaxwalk.gait import straight_walk
    from jaxwalk.params import controller_preset, default_params
    from jaxwalk.runtime import Runtime

    t0 = time.perf_counter()
    rt = Runtime(default_params(controller_preset(kind)), kind)
    ref = rt.load_plan(straight_walk(n_steps=10, length=0.1, step_time=1.0, dsp_ratio=0.2))
    t_load = time.perf_counter() - t0
    meas = measurement_stream(ref, seed=0)
    n = min(n_ticks, rt.n_ticks)
    ticks = [type(meas)(*[np.asarray(f)[k] for f in meas]) for k in range(n)]
    for k in range(50):  # warm-up
        rt.step(ticks[k], k * 0.008)
    rt.reset()
    dts = np.empty(n)
    for k in range(n):
        a = time.perf_counter()
        rt.step(ticks[k], k * 0.008)
        dts[k] = time.perf_counter() - a
    return t_load, dts * 1e3


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=1650)
    args = ap.parse_args()
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        pinned = "pinned to 1 core"
    except (AttributeError, OSError):
        pinned = "not pinned"
    print(f"CPU: {cpu_name()} ({pinned}); Python {platform.python_version()}, NumPy {np.__version__}")
    print(f"{'controller':10} {'plan load [s]':>13} {'ticks':>6} {'mean [ms]':>9} {'median':>7} {'p99':>7} "
          f"{'max':>7} {'< 0.5 ms':>8}")
    for kind in ("robotis", "thesis"):
        t_load, ms = bench(kind, args.ticks)
        print(f"{kind:10} {t_load:13.3f} {len(ms):6d} {ms.mean():9.3f} {np.median(ms):7.3f} "
              f"{np.percentile(ms, 99):7.3f} {ms.max():7.3f} {str(bool(np.percentile(ms, 99) < 0.5)):>8}")
    jax_loaded = [m for m in sys.modules if m == "jax" or m.startswith(("jax.", "jaxlib"))]
    print(f"JAX modules loaded: {jax_loaded or 'none'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
