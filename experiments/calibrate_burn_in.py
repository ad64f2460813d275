#!/usr/bin/env python3
"""Does a longer burn-in remove the replay's start-state bias? (issue 21: the constants "identified" yet wrong)

    python experiments/calibrate_burn_in.py [--burn 0.04,0.08,0.12] [--window 0.2] [--out FILE]

The 3-constant problem of ``tests/test_calibrate.py`` (knee servo factor, F/T scale, gyro bias from the synthetic
squat ``tests/data/calib_squat.npz``, windows of ``--window`` s in 0.9-1.35 s), fitted once per burn-in: the first
``burn`` s of every window left out of the residual (``calibrate.Fitter(burn=)``, default ``BURN_IN`` 0.04 s).
Per burn-in: each constant's error against the log's truth, its 1-sigma, identified or not, the residual's
autocorrelation time. MJX (JAX) on this device; one compile per burn-in.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIT = ("servo_knee", "ft_scale", "gyro_bias")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--burn", default="0.04,0.08,0.12", help="burn-ins [s], comma-separated")
    ap.add_argument("--window", type=float, default=0.2)
    ap.add_argument("--iters", type=int, default=6)
    ap.add_argument("--out", default=str(ROOT / "experiments/results/calibrate_burn_in.txt"))
    a = ap.parse_args(argv)
    try:
        burns = [float(x) for x in a.burn.split(",") if x]
    except ValueError:
        ap.error(f"--burn {a.burn!r}: expected numbers [s], comma-separated")
    if not burns or min(burns) < 0 or max(burns) >= a.window:
        ap.error(f"--burn {a.burn!r}: each must be in [0, --window {a.window}) s")
    import numpy as np

    from jaxwalk import calibrate as C
    from jaxwalk import logs as L

    log = L.read_npz(ROOT / "tests/data/calib_squat.npz")
    truth = log.meta["origin"]["truth"]
    prob = C.Problem()
    w, _ = C.make_windows(log, prob.model, a.window, spans=[(0.9, 1.35)])
    lines = [f"3-constant squat (tests/data/calib_squat.npz), {int(w.q.shape[0])} windows of {a.window} s, "
             f"{a.iters} LM iterations",
             "burn [s]  ticks used  tau [ticks]  constant     fitted       true         error        1-sigma      id"]
    for b in burns:
        fitter = C.Fitter(prob, FIT, int(w.q.shape[0]), int(w.q.shape[1]), burn=b, single_program=True)
        res = C.fit(prob, w, FIT, fitter=fitter, iters=a.iters)
        for n in FIT:
            got, want, sig = (np.asarray(x, float) for x in (res.values[n], truth[n], res.sigma[n]))
            fmt = lambda v: " ".join(f"{x:+.4g}" for x in np.atleast_1d(v))  # noqa: E731
            lines.append(f"{b:8.3f}  {fitter.n_used:10d}  {res.autocorr_ticks:11.3g}  {n:<12} {fmt(got):<12} "
                         f"{fmt(want):<12} {fmt(got - want):<12} {fmt(sig):<12} {'yes' if res.identified[n] else 'no'}")
            print(lines[-1], flush=True)
    text = "\n".join(lines)
    print(text)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
