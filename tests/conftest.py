"""Test configuration: CPU only, JAX persistent compilation cache inside the checkout."""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(ROOT / ".jax_cache"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "1")
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES", "0")

# The slowest test files first (seconds of test time each, summed from `--durations=0` of a clean-clone
# `.ci/run` on a 2-core VM, sessions 9 and 11): with `--dist loadfile --no-loadscope-reorder` ([tool.pytest]
# addopts) the two xdist workers take whole files in this order as they become free, longest first, so
# neither is left with a long file at the end while the other idles. Files not named keep their order.
SLOW_FIRST = ("test_distributed.py",  # ~550 s: three processes compiling side by side
              "test_sim.py",  # ~470 s
              "test_autodiff.py",  # ~240-400 s cold: a reverse-mode compile of 20 MJX steps
              "test_tuning_runner.py",  # ~450 s (its CLI and kill -9 tests run --no-replay)
              "test_warp.py",  # ~290 s
              "test_calibrate.py",  # ~230 s cold
              "test_sharding.py",  # ~200 s: a subprocess on 4 forced devices (out of test_sim.py)
              "test_randomize.py", "test_replay.py", "test_reality.py", "test_plant_c.py",
              "test_balance_parity.py", "test_model.py", "test_gait_generator.py")


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(SLOW_FIRST)))  # stable: file order kept within
