"""The reality-check suite on the servo x sole models (``jaxwalk.reality.MODELS``), side by side.

    python experiments/reality_check.py [--models spring,dynamixel] [--json FILE] [--out FILE]

Each check is one observation of the real Johnny #5 in the thesis (``jaxwalk.reality.CHECKS``, with
its section and its pass threshold); every model runs the same rollouts (no faults). Writes the
table to ``experiments/results/reality_check.txt`` by default.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", default="spring,dynamixel_mid+sole")
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "results" / "reality_check.txt"))
    args = ap.parse_args(argv)
    import jax

    from jaxwalk import reality

    res, t0 = {}, time.perf_counter()
    for m in args.models.split(","):
        res[m] = reality.run(m, progress=lambda s: print(s, flush=True))
    dev = jax.devices()[0]
    text = (f"reality checks, device {dev.platform}, {time.perf_counter() - t0:.0f} s wall; no faults; "
            f"models (servo[+rubber sole]): {', '.join(res)}\n" + reality.table(res))
    print(text)
    Path(args.out).write_text(text + "\n")
    if args.json:
        Path(args.json).write_text(json.dumps(dict(device=str(dev), results=res), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
