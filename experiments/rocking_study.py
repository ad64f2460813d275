"""Why the thesis controller (and the thor-mang gains) rock THORMANG3 sideways while it stands.

Standing 6 s, no faults, MJX on the CPU: one batch of gain sets per controller (one compilation),
each a variant of the preset with one loop switched off. Prints, per gain set, the standard
deviation of the right sole's normal force (a robot standing still: ~10 N; rocking from foot to
foot: > 100 N), the time the servos spend at their peak torque and the peak-to-peak CoB
correction of the ZMP PD (y) and the rocking frequency. Finding (README "Results"): the F/T
torque PDs at the thor-mang / Table E.7 values (P 0.0015 rad/(N m), per-cycle D 0.0002) chatter
at 14-62 Hz (up to the 62.5 Hz Nyquist rate of the 8 ms loop) and the thesis ZMP PD (0.05) sways
the robot at 1.5-4 Hz; with both off the robot stands still.

Part 2 (``--stiffness``): is it the loop gain? Sweeps the F/T torque P gain (robotis BC, OPC
otherwise) and the thesis ZMP P gain (torque PDs off) over three ankle servo stiffnesses
(``kp_scale`` 1, 0.5, 0.25 on an_p/an_r, kv scaled by sqrt(kp_scale) to stay critically damped):
if the loop's own gain against the servo drives the rocking, its onset gain rises as kp falls
(as 1/kp for the servo alone; slower with other compliance in series). Measured: it rises for both.

Part 3 (``--walk``): the ROBOTIS BC with the OPC gains turns THORMANG3 by 1.4-3 deg of yaw over
``default_gait`` without any fault, its sign and size changing with float rounding (the same
rollout in batches of 1, 4 and 5 reached +3.1, -1.4 and +2.6 deg); with the torque PDs off, or
with 4x softer ankles, it turns by <= 0.4 deg. The torque PD at 0.0006, just below its chatter
onset on the stiff ankle, vibrates the soles and they slip in yaw; the heading error then shows
as a sideways drift of the CoB.

    python experiments/rocking_study.py [--json OUT] [--stiffness | --walk]
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def with_(p, **kw):
    """``p`` with leaves set by ``group__leaf=value`` keywords."""
    for k, v in kw.items():
        grp, leaf = k.split("__")
        p = p._replace(**{grp: getattr(p, grp)._replace(**{leaf: v})})
    return p


def variants(controller: str):
    from jaxwalk import params as JP

    torque_off = dict(balance__foot_roll_torque_p_gain=0.0, balance__foot_pitch_torque_p_gain=0.0,
                      balance__foot_roll_torque_d_gain=0.0, balance__foot_pitch_torque_d_gain=0.0)
    if controller == "robotis":
        base = JP.default_params("robotis")
        thor = JP.default_params("thor_mang")
        return {"OPC (robotis default)": base, "thor-mang gains": thor,
                "thor-mang, torque PDs off": with_(thor, **torque_off)}
    th = JP.default_params("thesis_start")
    return {"thesis default": th, "ZMP PD off": with_(th, thesis__zmp_p=0.0),
            "torque PDs off": with_(th, **torque_off),
            "ZMP PD + torque PDs off": with_(th, thesis__zmp_p=0.0, **torque_off),
            "torque P 0.0006, D 0": with_(th, **dict(torque_off, balance__foot_roll_torque_p_gain=0.0006,
                                                     balance__foot_pitch_torque_p_gain=0.0006))}


def _stand(controller: str, params_list, kp_scales, seconds, scenario: str = "stand"):
    """Run ``scenario`` (``seconds`` or, for None, the whole plan) with no faults: rollout i uses
    params_list[i] and ankle kp_scales[i]."""
    import jax
    import jax.numpy as jnp

    from jaxwalk import sim

    n = len(params_list)
    model, mx = sim._model("johnny5")
    none = sim.noise_spec("none")
    entries = [(scenario, none._replace(model=none.model._replace(ankle_kp_scale=(float(k), float(k)))), 1)
               for k in kp_scales]
    scen, plan_ticks, _ = sim.build_rollouts(entries, jax.random.PRNGKey(0), model)
    cfg = sim.SimConfig(controller=controller, gait=sim.controller_gait(controller),
                        n_ticks=plan_ticks if seconds is None else int(round(seconds / sim.DT)), log=True)
    pb = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x, jnp.float32) for x in xs]), *params_list)
    keys = jax.random.split(jax.random.PRNGKey(1), n)
    out, log = sim.batched_rollout(cfg, mx)(*sim.shard((pb, scen, keys), n))
    return jax.device_get(out), jax.device_get(log)


def _rocking(log, i):
    """(Fz_R std [N], dominant frequency [Hz]: the peak of the Fz_R spectrum above 0.2 Hz; 0 when still)."""
    alive = np.asarray(log.alive[i], bool)
    f = np.asarray(log.grf[i])[alive, 0]
    f = f[len(f) // 3:]  # skip the settling
    spec = np.abs(np.fft.rfft((f - f.mean()) * np.hanning(len(f))))
    hz = np.fft.rfftfreq(len(f), 0.008)
    band = hz > 0.2
    return float(f.std()), float(hz[band][np.argmax(spec[band])]) if f.std() > 50 else 0.0


def stiffness_sweep(seconds: float):
    from jaxwalk import params as JP

    scales = (1.0, 0.5, 0.25)
    rows = []
    tp = (0.0, 0.0003, 0.0006, 0.0009, 0.0012, 0.0015, 0.002, 0.003)
    base = JP.default_params("robotis")
    plist, kl, lab = [], [], []
    for s in scales:
        for g in tp:
            plist.append(with_(base, balance__foot_roll_torque_p_gain=g, balance__foot_pitch_torque_p_gain=g))
            kl.append(s), lab.append(("robotis", "torque P [rad/(N m)]", g, s))
    th = JP.default_params("thesis_start")
    th = with_(th, balance__foot_roll_torque_p_gain=0.0, balance__foot_pitch_torque_p_gain=0.0,
               balance__foot_roll_torque_d_gain=0.0, balance__foot_pitch_torque_d_gain=0.0)
    zp = (0.0, 0.01, 0.02, 0.035, 0.05)
    plist2, kl2, lab2 = [], [], []
    for s in scales:
        for g in zp:
            plist2.append(with_(th, thesis__zmp_p=g))
            kl2.append(s), lab2.append(("thesis", "ZMP P", g, s))
    for ctrl, pl, kk, lb in (("robotis", plist, kl, lab), ("thesis", plist2, kl2, lab2)):
        out, log = _stand(ctrl, pl, kk, seconds)
        for i, (c, what, g, s) in enumerate(lb):
            std, hz = _rocking(log, i)
            rows.append(dict(controller=c, gain=what, value=g, ankle_kp_scale=s, grf_r_std_N=std, freq_hz=hz,
                             time_at_torque_limit_s=float(out.time_at_torque_limit[i]), success=bool(out.success[i])))
    print(f"standing {seconds:g} s, no faults: right-sole Fz std [N] (rocking frequency [Hz]) per ankle kp scale")
    for c, what in (("robotis", "torque P [rad/(N m)]"), ("thesis", "ZMP P")):
        print(f"{c} BC, {what:22}" + "".join(f"{f'kp x{s:g}':>16}" for s in scales))
        vals = sorted({r["value"] for r in rows if r["controller"] == c})
        for v in vals:
            cells = [next(r for r in rows if r["controller"] == c and r["value"] == v and r["ankle_kp_scale"] == s)
                     for s in scales]
            print(f"{'':12}{v:22.4g}" + "".join(f"{r['grf_r_std_N']:9.0f} ({r['freq_hz']:4.2f})" for r in cells))
    return rows


def walk_yaw():
    """Part 3: the yaw creep of the ROBOTIS BC while walking (default_gait, no faults)."""
    from jaxwalk import params as JP

    opc = JP.default_params("robotis")
    tq0 = with_(opc, balance__foot_roll_torque_p_gain=0.0, balance__foot_pitch_torque_p_gain=0.0)
    vs = [("OPC", opc, 1.0), ("OPC, torque PDs off", tq0, 1.0), ("OPC, ankle kp x0.25", opc, 0.25),
          ("zero gains", JP.default_params("zero"), 1.0)]
    out, log = _stand("robotis", [v[1] for v in vs], [v[2] for v in vs], None, "default_gait")
    rows = []
    print("default_gait, robotis BC, no faults: pelvis yaw and the CoB's end point")
    print(f"{'gains':24} {'success':>7} {'max|yaw|[deg]':>13} {'end yaw[deg]':>12} {'end CoB x, y [m]':>17} {'Fz_R std standing[N]':>20} {'tipping[s]':>10}")
    for i, (name, _, s) in enumerate(vs):
        q = np.asarray(log.qpos[i])[np.asarray(log.alive[i], bool)]
        w, x, y, z = q[:, 3:7].T
        yaw = np.degrees(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))
        cob = np.asarray(log.cob[i])[np.asarray(log.alive[i], bool)]
        fz = float(np.asarray(log.grf[i])[:180, 0].std())  # the 1.5 s stand before the first step
        rows.append(dict(gains=name, ankle_kp_scale=s, success=bool(out.success[i]), max_abs_yaw_deg=float(np.abs(yaw).max()),
                         end_yaw_deg=float(yaw[-1]), end_cob=[float(cob[-1, 0]), float(cob[-1, 1])], fz_r_std_standing_N=fz,
                         time_tipping_s=float(out.time_tipping[i])))
        print(f"{name:24} {str(rows[-1]['success']):>7} {np.abs(yaw).max():13.2f} {yaw[-1]:12.2f} "
              f"{cob[-1, 0]:8.3f} {cob[-1, 1]:+8.3f} {fz:20.0f} {out.time_tipping[i]:10.2f}")
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=6.0)
    ap.add_argument("--json", metavar="OUT")
    ap.add_argument("--stiffness", action="store_true", help="part 2: onset gains vs ankle servo stiffness")
    ap.add_argument("--walk", action="store_true", help="part 3: yaw creep of the ROBOTIS BC on default_gait")
    args = ap.parse_args()
    import jax

    if args.stiffness or args.walk:
        rows = stiffness_sweep(args.seconds) if args.stiffness else walk_yaw()
        if args.json:
            with open(args.json, "w") as f:
                json.dump(rows, f, indent=2)
        return 0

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
                         "grf_r_std_N": float(grf[:, 0].std()), "freq_hz": _rocking(log, i)[1], "grf_r_range_N": [float(grf[:, 0].min()), float(grf[:, 0].max())],
                         "time_at_torque_limit_s": float(out.time_at_torque_limit[i]),
                         "cob_adj_y_p2p_m": float(np.ptp(cy))})
    print(f"standing {args.seconds:g} s, no faults, MJX ({info['devices'][0]})")
    print(f"{'controller':9} {'gains':28} {'Fz_R std[N]':>11} {'Fz_R min..max[N]':>17} {'t@peak[s]':>9} {'ZMP-PD y p2p[mm]':>16} {'rocking[Hz]':>11}")
    for r in rows:
        lo, hi = r["grf_r_range_N"]
        print(f"{r['controller']:9} {r['gains']:28} {r['grf_r_std_N']:11.1f} {lo:8.0f}..{hi:<8.0f} "
              f"{r['time_at_torque_limit_s']:9.2f} {1e3 * r['cob_adj_y_p2p_m']:16.1f} {r['freq_hz']:11.2f}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
