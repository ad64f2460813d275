#!/usr/bin/env python3
"""Why the minimum ZMP margin is about 0: where the support foot's true CoP goes.

    python experiments/sole_contact.py [--scenario default_gait] [--json FILE]

Part 1 (MuJoCo C, standing): the ankle pitch servos of both legs get an offset of -4..+4 mrad, the robot
settles for 2 s, and the right foot's CoP (normal-force-weighted mean of its 4 sole-sphere contacts) is
read back. A sole that "rests on its toe or heel spheres whenever the ankle is a milliradian off"
would show the CoP jumping to x = +-0.11 m; a well-posed contact shows a smooth shift.

Part 2 (MJX closed loop, no faults): one rollout per controller. From the log, per SSP tick, the
support foot's CoP margin (:func:`jaxwalk.replay.support_margin`), which edge is nearest (toe/heel or
side), the lateral CoP position against the sole centre, and the lateral sway of the CoB and the
whole-body CoM over the support foot. ``Outcome.time_tipping`` counts the ticks within
``TIP_MARGIN`` of an edge: the contact CoP cannot leave the sole, so the foot rolls on that edge.

Part 3 (MJX, open loop, no faults): the ROBOTIS hip-roll feedforward ``hip_roll_swap_angle_rad``
(ROBOTIS_STACK §4: the support hip roll gets +angle at mid-SSP), the stack's own knob against
the support hip's sag, swept over 0..0.03 rad: does it keep the open-loop foot off its inner edge?
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

OFFSETS = (-0.004, -0.002, -0.001, 0.0, 0.001, 0.002, 0.004)  # rad, ankle pitch servo offset
SWAP_VALUES = (0.0, 0.005, 0.01, 0.02, 0.03)  # rad, hip_roll_swap_angle_rad


def static_cop(offsets=OFFSETS, settle_s: float = 2.0):
    """Right-foot CoP x (m, sole frame) and the deepest sole penetration (m) after settling."""
    import mujoco

    from jaxwalk import robot

    m = robot.load_model("johnny5")
    names = list(robot.LEG_JOINTS)  # actuator (ctrl) order
    pitch = {i: (1.0 if names[i].startswith("r_") else -1.0) for i in range(12) if names[i].endswith("an_p")}
    sole = {i for i in range(m.ngeom) if m.geom(i).name.startswith("r_sole_")}
    rows = []
    for off in offsets:
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        ctrl = d.ctrl.copy()
        for i, s in pitch.items():  # mirrored pitch axes: the same physical tilt on both legs
            ctrl[i] += s * off
        for _ in range(int(round(settle_s / m.opt.timestep))):
            d.ctrl[:] = ctrl
            mujoco.mj_step(m, d)
        f, p, pen = 0.0, np.zeros(3), 0.0
        for c in range(d.ncon):
            con = d.contact[c]
            if con.geom1 not in sole and con.geom2 not in sole:
                continue
            fr = np.zeros(6)
            mujoco.mj_contactForce(m, d, c, fr)
            f += fr[0]
            p += fr[0] * con.pos
            pen = max(pen, -con.dist)
        site = d.site("r_sole")
        x = float((site.xmat.reshape(3, 3).T @ (p / max(f, 1e-9) - site.xpos))[0])
        rows.append(dict(offset_rad=off, cop_x_m=x, fz_N=f, penetration_m=pen))
    return rows


def walk_stats(scenario: str, controller: str):
    from jaxwalk import replay, sim
    from jaxwalk.metrics import TIP_MARGIN
    from jaxwalk.types import LEFT_SWING

    out, lg, _ = sim.simulate(scenario, controller=controller, noise="none", batch=1, log=True)
    model = sim._model("johnny5")[0]
    margin, edge = (a[0] for a in replay.support_margin(lg, model))
    ssp = np.isfinite(margin)
    tip = ssp & (margin < TIP_MARGIN)
    ref = lg.ref
    left = np.asarray(ref.moving_foot[0]) == LEFT_SWING  # right foot supports
    foot_y = np.where(left, ref.rf_pos[0][:, 1], ref.lf_pos[0][:, 1])
    out_sign = np.where(left, -1.0, 1.0)  # + = outboard of the support foot
    cop_y = np.where(left, lg.cop[0][:, 0, 1], lg.cop[0][:, 1, 1])

    def lateral(v):  # mean outboard offset over the SSP ticks [m]
        return float(np.nanmean((out_sign * (v - foot_y))[ssp]))

    return dict(controller=controller, success=bool(out.success[0]), ssp_s=float(ssp.sum() * sim.DT),
                time_tipping_s=float(out.time_tipping[0]), tipping_ticks_log=int(tip.sum()),
                side_edge_share=float(np.mean(edge[tip] == 1)) if tip.any() else None,
                min_margin_m=float(out.min_zmp_margin[0]), median_margin_m=float(np.median(margin[ssp])),
                cop_lateral_m=lateral(cop_y), cob_lateral_m=lateral(lg.cob[0][:, 1]),
                com_lateral_m=lateral(lg.com[0][:, 1]))


def swap_sweep(scenario: str, values=SWAP_VALUES):
    import jax.numpy as jnp

    from jaxwalk import replay, sim

    pb = sim.broadcast_params(sim.default_params("open_loop"), len(values))
    pb = pb._replace(balance=pb.balance._replace(hip_roll_swap_angle_rad=jnp.asarray(values, jnp.float32)))
    out, lg, _ = sim.simulate(scenario, controller="open_loop", noise="none", batch=len(values), params=pb, log=True)
    margin, _ = replay.support_margin(lg, sim._model("johnny5")[0])
    rows = []
    for i, v in enumerate(values):
        ok = np.isfinite(margin[i])
        rows.append(dict(hip_roll_swap_angle_rad=float(v), success=bool(out.success[i]),
                         time_tipping_s=float(out.time_tipping[i]), median_margin_m=float(np.median(margin[i][ok])),
                         max_tilt_rad=float(out.max_tilt[i])))
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenario", default="default_gait")
    ap.add_argument("--controllers", default="open_loop,robotis")
    ap.add_argument("--json", metavar="FILE")
    args = ap.parse_args(argv)

    print("part 1: standing, MuJoCo C, both ankle pitch servos offset, right-foot CoP after 2 s")
    print(f"{'offset[mrad]':>12} {'CoP x[mm]':>10} {'Fz[N]':>7} {'penetration[mm]':>16}")
    st = static_cop()
    for r in st:
        print(f"{1e3 * r['offset_rad']:12.0f} {1e3 * r['cop_x_m']:10.1f} {r['fz_N']:7.1f} {1e3 * r['penetration_m']:16.2f}")
    slope = np.polyfit([r["offset_rad"] for r in st], [r["cop_x_m"] for r in st], 1)[0]
    print(f"  CoP shift {slope:.2f} mm per mrad of ankle offset (m/rad = mm/mrad)")

    print(f"\npart 2: {args.scenario}, no faults, support foot in SSP (lateral: mean offset outboard of the "
          f"foot frame origin, the ankle axis; the sole centre is 14 mm outboard)")
    hdr = (f"{'controller':10} {'ok':>3} {'SSP[s]':>7} {'tipping[s]':>10} {'side edge':>9} {'min margin[mm]':>14} "
           f"{'median margin[mm]':>17} {'CoP lat[mm]':>11} {'CoB lat[mm]':>11} {'CoM lat[mm]':>11}")
    print(hdr)
    print("-" * len(hdr))
    walks = []
    for c in args.controllers.split(","):
        w = walk_stats(args.scenario, c)
        walks.append(w)
        side = "n/a" if w["side_edge_share"] is None else f"{w['side_edge_share']:.0%}"
        print(f"{c:10} {'yes' if w['success'] else 'no':>3} {w['ssp_s']:7.2f} {w['time_tipping_s']:10.2f} {side:>9} "
              f"{1e3 * w['min_margin_m']:14.2f} {1e3 * w['median_margin_m']:17.1f} {1e3 * w['cop_lateral_m']:11.1f} "
              f"{1e3 * w['cob_lateral_m']:11.1f} {1e3 * w['com_lateral_m']:11.1f}", flush=True)
    print(f"\npart 3: {args.scenario}, open loop, no faults, ROBOTIS hip-roll feedforward swept")
    print(f"{'hip_roll_swap[rad]':>18} {'ok':>3} {'tipping[s]':>10} {'median margin[mm]':>17} {'max tilt[rad]':>13}")
    swaps = swap_sweep(args.scenario)
    for r in swaps:
        print(f"{r['hip_roll_swap_angle_rad']:18.3f} {'yes' if r['success'] else 'no':>3} {r['time_tipping_s']:10.2f} "
              f"{1e3 * r['median_margin_m']:17.1f} {r['max_tilt_rad']:13.3f}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(dict(static=st, cop_slope_m_per_rad=float(slope), walks=walks,
                                                   hip_roll_swap=swaps), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
