"""Identifiability of the calibration (issue #21 item 3): logs of a hidden model variant, written as ROS 1
bags, fitted by ``jaxwalk calibrate``; recovered vs true per experiment.

The "robot" is the calibration's own MJX plant (:func:`jaxwalk.calibrate.generate_log`: the Dynamixel
cascade *with* the encoder's rounding, the hidden constants below, sensor noise at
:data:`jaxwalk.calibrate.SIGMA`), started from the ``init`` keyframe and driven by goal joint positions
of safe experiments the thesis ran (leg IK of a CoB trajectory, feet fixed):

* ``stand``: the initial pose held (thesis 6.2);
* ``squat``: the CoM-height experiment of 6.3.3, CoB height 0.63 -> 0.59 m and back, 2 s period (the
  amplitude is an assumption: the thesis gives the procedure, not this number);
* ``zmp_shift``: the ZMP tests of 6.4.2 (tests 1-2), CoB shifted +-0.02 m in x then +-0.03 m in y
  (reality.py's ``_ZMP_SHIFTS``), 2 s per shift.

Not here: the held push (its force is not measured, so an open-loop replay cannot include it: keep pushes
out of the windows, ``--span``) and the default gait (swing phases: windows need a foot on the ground; not
run in this session). Usage: ``python experiments/calibrate_synthetic.py [--out DIR] [--fixture PATH]
[--experiments squat --bags-only]`` (the bags only: ``experiments/calibrate_end_to_end.py``'s first step).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from jaxwalk import calibrate as C
from jaxwalk import logs as L
from jaxwalk import model_file
from jaxwalk.kinematics import LEG_SIDE_OFFSET, legs_ik

HOLD = 0.5  # s of the initial pose before each experiment (the keyframe settles)
DURATION = 3.3  # s per experiment log
SETTLE = 0.8  # s: windows start after this (the keyframe transient)

# the hidden model: every constant away from the fit's start (the base values)
TRUTH = {"servo_hip": [0.85], "servo_knee": [0.80], "servo_ankle": [1.15], "sole_k": [1.6], "ft_scale": [1.03],
         "ft_offset": [4.0, -3.0], "gyro_bias": [0.003, -0.002, 0.001], "trunk_mass": [1.5],
         "com_offset": [0.01, -0.005, 0.0], "latency": [1.0]}
# tolerances on |recovered - true| (relative for factors): assumption, the accuracy a tuning would care about
TOL = {"servo_hip": 0.05, "servo_knee": 0.05, "servo_ankle": 0.05, "sole_k": 0.15, "ft_scale": 0.01, "ft_offset": 2.0,
       "gyro_bias": 0.0005, "trunk_mass": 0.5, "com_offset": 0.003, "latency": 0.0}
RELATIVE = ("servo_hip", "servo_knee", "servo_ankle", "sole_k", "ft_scale")
# the tests' fixture (tests/test_calibrate.py): only the three constants its fit recovers differ from the base
FIXTURE_TRUTH = {"servo_knee": [0.80], "ft_scale": [1.03], "gyro_bias": [0.003, -0.002, 0.001]}
FIT = "servo_kp,sole_k,ft_scale,ft_offset,gyro_bias,trunk_mass,com_offset,latency"


def cob_goals(dx, dy, h):
    """(T, 12) leg IK of CoB offsets ``dx, dy`` [m] and height ``h`` [m] per tick, feet level and fixed."""
    x0, y = 0.010, LEG_SIDE_OFFSET / 2.0
    z = np.zeros((len(h), 3))
    rf = np.stack([x0 - dx, -y - dy, -h], -1)
    lf = np.stack([x0 - dx, y - dy, -h], -1)
    q, ok = legs_ik(rf, z, lf, z)
    assert np.all(ok)
    return np.asarray(q)


def smooth(t, t0, period):
    """0 before t0, then 0.5 (1 - cos(2 pi (t - t0) / period)): one smooth excursion per period."""
    return np.where(t < t0, 0.0, 0.5 * (1.0 - np.cos(2 * math.pi * (t - t0) / period)))


def experiment_goals(name: str) -> np.ndarray:
    t = np.arange(int(round(DURATION / C.DT))) * C.DT
    zero, h0 = np.zeros_like(t), np.full_like(t, 0.63)
    if name == "stand":
        return cob_goals(zero, zero, h0)
    if name == "squat":
        return cob_goals(zero, zero, h0 - 0.04 * smooth(t, HOLD, 2.0))
    if name == "zmp_shift":
        s = smooth(t, HOLD, 2.0)
        return cob_goals(np.where(t < HOLD + 1.0, 0.02 * s, 0.0), np.where(t >= HOLD + 1.0, 0.03 * s, 0.0), h0)
    raise ValueError(name)


def truth_values() -> dict:
    v = C.base_values()
    v.update({k: np.asarray(x, float) for k, x in TRUTH.items()})
    return v


def row_error(name, got, true):
    got, true = np.asarray(got, float), np.asarray(true, float)
    err = np.abs(got - true) / (np.abs(true) if name in RELATIVE else 1.0)
    return float(np.max(err))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="experiments/results/calibrate_synthetic")
    ap.add_argument("--experiments", default="stand,squat,zmp_shift")
    ap.add_argument("--fit", default=FIT)
    ap.add_argument("--window", type=float, default=0.5)
    ap.add_argument("--iters", type=int, default=10)
    ap.add_argument("--reuse", action="store_true", help="keep bags and fits already in --out (a run split in parts)")
    ap.add_argument("--no-combined", action="store_true", help="skip the fit of all experiments together")
    ap.add_argument("--fixture", default=None, help="only write the test fixture (a short squat NPZ) to this path")
    ap.add_argument("--bags-only", action="store_true", help="only write the experiments' bags into --out (no fit)")
    args = ap.parse_args(argv)
    from jaxwalk import cli  # the application's entry point: the script runs jaxwalk calibrate in-process

    prob = C.Problem()
    truth = truth_values()
    if args.fixture:
        goals = experiment_goals("squat")[: int(round(2.0 / C.DT))]
        ftruth = C.base_values()
        ftruth.update({k: np.asarray(v, float) for k, v in FIXTURE_TRUTH.items()})
        log = C.generate_log(prob, ftruth, goals, noise_seed=1)
        log = L.RobotLog(**{**{k: getattr(log, k) for k in ("t",) + L.CHANNELS},
                            "meta": dict(log.meta, truth=FIXTURE_TRUTH)})
        L.write_npz(log, args.fixture, overwrite=True)
        print(f"wrote {args.fixture} ({len(log)} ticks)")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.experiments.split(",")
    bags, walls, rows = {}, {}, {}
    for name in names:
        if args.reuse and (out / f"{name}.bag").exists():
            bags[name] = out / f"{name}.bag"
            continue
        t0 = time.perf_counter()
        log = C.generate_log(prob, truth, experiment_goals(name), noise_seed=hash(name) % 1000)
        bags[name] = L.write_bag(log, out / f"{name}.bag", overwrite=True)
        print(f"{name}: {len(log)} ticks -> {bags[name]} ({time.perf_counter() - t0:.1f} s)", flush=True)
    if args.bags_only:
        return 0
    runs = [(n, [bags[n]]) for n in names] + ([("all", [bags[n] for n in names])]
                                              if len(names) > 1 and not args.no_combined else [])
    for label, paths in runs:
        if args.reuse and (out / label / "model.yaml").exists():
            doc = model_file.load(out / label / "model.yaml").doc
            walls[label] = float(doc["settings"]["wall_s"])
        else:
            t0 = time.perf_counter()
            rc = cli.main(["calibrate", *map(str, paths), "--model", "johnny5", "--fit", args.fit, "--out",
                           str(out / label), "--window", str(args.window), "--span", f"{SETTLE}:{DURATION}", "--iters",
                           str(args.iters), "--overwrite"])
            walls[label] = time.perf_counter() - t0
            assert rc == 0, rc
        cal = model_file.load(out / label / "model.yaml")
        rows[label] = {n: {"value": cal.value(n), "sigma": cal.sigma(n), "identified": cal.identified(n) or
                           (n == "latency" and bool(cal.constants[n]["identified"]))} for n in cal.constants}
    # the table
    lines = [f"calibrate_synthetic: hidden model vs jaxwalk calibrate --fit {args.fit}, windows {args.window} s from "
             f"{SETTLE} s, noise 1 x SIGMA; {platform.processor() or platform.machine()}",
             "", "| constant | true | start | tol | " + " | ".join(f"{r} (err, id)" for r in rows) + " |",
             "|---|---|---|---|" + "---|" * len(rows)]
    base = C.base_values()
    for n in TRUTH:
        if n not in rows[next(iter(rows))]:
            continue
        cells = []
        for r in rows:
            d = rows[r][n]
            e = row_error(n, d["value"], TRUTH[n])
            ok = e <= TOL[n] + 1e-12
            cells.append(f"{' '.join(f'{v:.4g}' for v in d['value'])} ({e:.3g}{'' if ok else ' > tol'}, "
                         f"{'yes' if d['identified'] else 'no'})")
        lines.append(f"| {n} | {' '.join(f'{v:g}' for v in TRUTH[n])} | {' '.join(f'{v:g}' for v in base[n])} | "
                     f"{TOL[n]:g}{' rel' if n in RELATIVE else ''} | " + " | ".join(cells) + " |")
    iters = {r: model_file.load(out / r / "model.yaml").doc["settings"]["iterations"] for r in rows}
    lines += ["", "wall time per calibrate call [s] (LM iterations): " +
              ", ".join(f"{k} {v:.0f} ({iters[k]})" for k, v in walls.items())]
    text = "\n".join(lines)
    print(text)
    (out / "table.md").write_text(text + "\n")
    (out / "rows.json").write_text(json.dumps({"rows": rows, "walls": walls, "truth": TRUTH, "tol": TOL}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
