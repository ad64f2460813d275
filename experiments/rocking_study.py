"""Why the thesis controller (and the thor-mang gains) rock THORMANG3 sideways while it stands.

Standing 6 s, no faults, MJX on the CPU: one batch of gain sets per controller (one compilation),
each a variant of the preset with one loop switched off. Prints, per gain set, the standard
deviation of the right sole's normal force (a robot standing still: ~10 N; rocking from foot to
foot: > 100 N), the time the servos spend at their peak torque and the peak-to-peak CoB
correction of the ZMP PD (y). Finding (README "Results"): the F/T torque PDs at the thor-mang /
Table E.7 values (P 0.0015 rad/(N m), per-cycle D 0.0002) and the thesis ZMP PD (0.05) each keep
a ~0.5 Hz foot-to-foot rocking going; with both off the robot stands still.

    PYTHONPATH=. python experiments/rocking_study.py [--json OUT]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def variants(controller: str):
    from jaxwalk import params as JP

    def with_(p, **kw):
        for k, v in kw.items():
            grp, leaf = k.split("__")
            p = p._replace(**{grp: getattr(p, grp)._replace(**{leaf: v})})
        return p

    torque_off = dict(balance__foot_roll_torque_p_gain=0.0, balance__foot_pitch_torque_p_gain=0.0,
                      balance__foot_roll_torque_d_gain=0.0, balance__foot_pitch_torque_d_gain=0.0)
    if controller == "robotis":
        base = JP.default_params("robotis")
        thor = JP.default_params("thor_mang")
        return {"OPC (robotis default)": base, "thor-mang gains": thor,
                "thor-mang, torque PDs off": with_(thor, **torque_off)}
    th = JP.default_params("thesis")
    return {"thesis default": th, "ZMP PD off": with_(th, thesis__zmp_p=0.0),
            "torque PDs off": with_(th, **torque_off),
            "ZMP PD + torque PDs off": with_(th, thesis__zmp_p=0.0, **torque_off),
            "torque P 0.0006, D 0": with_(th, **dict(torque_off, balance__foot_roll_torque_p_gain=0.0006,
                                                     balance__foot_pitch_torque_p_gain=0.0006))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--json", metavar="OUT")
    args = ap.parse_args()
    import jax

    from jaxwalk import sim

    rows = []
    for controller in ("robotis", "thesis"):
        vs = variants(controller)
        pb = jax.tree.map(lambda *xs: np.stack([np.asarray(x, np.float32) for x in xs]), *vs.values())
        n = len(vs)
        out, log, info = sim.simulate(["stand"] * n, controller=controller, noise="none", batch=n, params=pb, log=True,
                                      n_ticks=int(round(args.seconds / 0.008)))
        for i, name in enumerate(vs):
            alive = np.asarray(log.alive[i], bool)
            grf = np.asarray(log.grf[i])[alive]
            cy = np.asarray(log.diag.cob_adj[i])[alive][:, 1]
            rows.append({"controller": controller, "gains": name, "success": bool(out.success[i]),
                         "grf_r_std_N": float(grf[:, 0].std()), "grf_r_range_N": [float(grf[:, 0].min()), float(grf[:, 0].max())],
                         "time_at_torque_limit_s": float(out.time_at_torque_limit[i]),
                         "cob_adj_y_p2p_m": float(np.ptp(cy))})
    print(f"standing {args.seconds:g} s, no faults, MJX ({info['devices'][0]})")
    print(f"{'controller':9} {'gains':28} {'Fz_R std[N]':>11} {'Fz_R min..max[N]':>17} {'t@peak[s]':>9} {'ZMP-PD y p2p[mm]':>16}")
    for r in rows:
        lo, hi = r["grf_r_range_N"]
        print(f"{r['controller']:9} {r['gains']:28} {r['grf_r_std_N']:11.1f} {lo:8.0f}..{hi:<8.0f} "
              f"{r['time_at_torque_limit_s']:9.2f} {1e3 * r['cob_adj_y_p2p_m']:16.1f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
