"""Robot stand-in: the NumPy runtime drives THORMANG3 in MuJoCo C with exported gains.

MuJoCo C at a 1 ms timestep, 8 substeps per 8 ms tick. The run starts with the robot's start-up
(``Runtime.startup`` s at plan times t < 0, the 2 s SetBalanceParam blend while standing, as every
``jaxwalk.sim`` rollout), then walks the plan from t = 0. Each tick reads the sensors with
``jaxwalk.robot.true_measurements(data.sensordata)``, calls ``Runtime.step`` and hands the 12 joint
commands to the leg servos of :class:`jaxwalk.plant_c.Plant` (``--servo``: ``spring`` writes them to
the position actuators' ``data.ctrl[:12]``; ``dynamixel`` / ``dynamixel_soft`` run the H54 cascade per
physics substep, here 1 ms, on last cycle's goal). ``--sole``: the foot's sole model. Default gait:
``straight_walk(n_steps=10, length=0.1, step_time=1.0, dsp_ratio=0.2)``. Reports success (no fall:
pelvis height > 0.5 m and |roll|, |pitch| < 0.23 rad until the end, and no servo overload shutdown,
which ends the run as in ``jaxwalk.sim``), the distance walked, the runtime's ms per tick, and where a
fall or a shutdown happened (time, step, ROBOTIS phase, the tripped joints).

    python experiments/robot_standin.py [--params DIR_OR_FILE | --defaults robotis|thesis_start|both]
        [--variant nominal|johnny5] [--servo spring|dynamixel|dynamixel_soft] [--sole rubber|rigid]
        [--steps 10 | --scenario NAME] [--gait-option KEY=VALUE ...] [--no-mjx]

``--scenario``: a scenario's plan on its nominal terrain (compiled into the MuJoCo C model; e.g.
``stairs_up_5cm``, the stair transfer check of issue 22 item 5), compared with the same scenario in MJX.
``--gait-option``: :class:`jaxwalk.gait.GaitConfig` fields over the runtime's gait (the stair options,
``stair_lean=0.1``, ...), in both engines.

``--defaults both`` runs the robotis and the thesis_start presets one after the other.

MJX comparison (:func:`compare_mjx`; skipped with ``--no-mjx`` or when ``--steps`` != 10, as the
plan must be the ``default_gait`` scenario's): the same plan, controller kind and parameters (the
export's, with the safety overrides the runtime applies) in ``jaxwalk.sim.simulate("default_gait",
noise="none", batch=1, log=True, model=<the same variant and sole>, servo=<the same servo>)``. NB
the physics differ on purpose:
this stand-in steps MuJoCo C (float64) at 1 ms x 8 substeps, the MJX model (float32) at its own
2 ms x 4 substeps. Both CoB paths (pelvis ``cob`` site) are expressed in the plan frame S_global
(start feet middle of the plan at the origin): world minus (soles middle at the start - plan start
feet middle), the offset ``jaxwalk.sim.rollout`` uses; sample k is the state after tick k's
physics in both. The C run is repeated at 2 ms x 4 substeps (the MJX timestep) to separate the
timestep's share of the difference from MJX-vs-C. Printed: success and distance of each (MJX:
over the plan's ticks; C: at the plan's end and after the ``extra_ticks``), max / RMS / tick-0
distance between the two CoB paths over the ticks both ran. Fall criteria differ: the stand-in's (above) vs sim's (tilt > 0.5 rad or
pelvis < 0.45 m above the lowest sole) and a safety stop.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time

import numpy as np

from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS  # noqa: E402


def roll_pitch(quat):
    w, x, y, z = quat
    return (float(np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))),
            float(np.arcsin(np.clip(2 * (w * y - z * x), -1, 1))))


def gait_options(items) -> dict:
    """``KEY=VALUE`` strings -> :class:`jaxwalk.gait.GaitConfig` fields (value parsed as the field's
    default type: bool, float or str)."""
    import dataclasses

    from jaxwalk.gait import GaitConfig

    fields = {f.name: f for f in dataclasses.fields(GaitConfig)}
    out = {}
    for it in items or ():
        k, sep, v = it.partition("=")
        if not sep or k not in fields:
            raise SystemExit(f"robot_standin.py: --gait-option {it!r}: expected KEY=VALUE with KEY a GaitConfig "
                             f"field ({', '.join(sorted(fields))})")
        low = v.strip().lower()
        if low in ("true", "false"):
            out[k] = low == "true"
        else:
            try:
                out[k] = float(v)
            except ValueError:
                out[k] = v
    return out


def run(params_path, variant="nominal", n_steps=10, extra_ticks=50, verbose=True, timestep=0.001,
        servo="spring", sole="rubber", scenario=None, gait_opts=None):
    """One stand-in run. ``scenario``: a scenario's plan and terrain (nominal world) instead of the
    straight walk of ``n_steps``; ``gait_opts``: GaitConfig fields over the runtime's gait (e.g. the
    stair options of a tuned gait, :func:`gait_options`)."""
    import dataclasses

    import mujoco

    from jaxwalk import plant_c, robot
    from jaxwalk import servo as SV
    from jaxwalk.balance.phases import ROBOTIS_PHASE_NAMES
    from jaxwalk.gait import straight_walk
    from jaxwalk.runtime import Runtime

    rt = Runtime.from_file(params_path)
    if gait_opts:
        rt = Runtime.from_file(params_path, gait_config=dataclasses.replace(rt.gait_config, **gait_opts))
    z0 = 0.0
    if scenario is None:
        plan = straight_walk(n_steps=n_steps, length=0.1, step_time=1.0, dsp_ratio=0.2)
        m = robot.load_model(variant, sole=sole)
    else:  # the scenario's plan on its nominal terrain, compiled in (C bounds world geoms at compile time)
        import jax

        from jaxwalk import randomize, sim
        from jaxwalk import scenarios as SC

        plan = SC.get(scenario).plan()
        scen, _, _ = sim.make_scenarios(scenario, "none", 1, 0, robot.load_model(variant, sole=sole))
        world = jax.device_get(randomize.world_at(scen.world, 0))
        m = robot.load_model(variant, terrain=randomize.true_terrain(world), sole=sole)
        z0 = float(scen.z0[0])
    rt.load_plan(plan)
    ref_g = rt.plan_reference(plan)  # S_global: the plan frame (the export's stair options included)
    n_sub = int(round(0.008 / timestep))
    if n_sub < 1 or abs(n_sub * timestep - 0.008) > 1e-12:
        raise ValueError(f"timestep={timestep} s must divide the 8 ms tick")
    m.opt.timestep = timestep
    plant = plant_c.Plant(m, servo)  # the leg servos (no model errors: the nominal world)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("init").id)
    d.qpos[2] += z0  # the scenario's start height (jaxwalk.sim: scen.z0)
    plant.reset(d)  # ctrl as jaxwalk.sim.rollout starts it, mj_forward
    x0 = float(d.qpos[0])
    sid = {nm: m.site(nm).id for nm in ("r_sole", "l_sole", "cob")}
    # world -> plan frame: soles middle at the start minus the plan's start feet middle (as jaxwalk.sim)
    offset = (0.5 * (d.site_xpos[sid["r_sole"]] + d.site_xpos[sid["l_sole"]])
              - 0.5 * (ref_g.rf_pos[0] + ref_g.lf_pos[0]))
    cob0 = d.site_xpos[sid["cob"]] - offset
    fell, t_ms, fall_info = False, [], None
    n_su = int(round(rt.startup / 0.008))
    n = rt.n_ticks + extra_ticks
    cob, xs = np.zeros((n, 3)), np.zeros(n)
    k = -1
    for kk in range(n_su + n):
        k = kk - n_su  # plan tick (< 0: start-up); rows of cob/xs are the plan's ticks, as the MJX log
        t = k * 0.008
        meas = robot.true_measurements(np.array(d.sensordata), t)
        a = time.perf_counter()
        q, st = rt.step(meas, t)
        t_ms.append((time.perf_counter() - a) * 1e3)
        plant.tick(d, q)
        if k >= 0:
            cob[k], xs[k] = d.site_xpos[sid["cob"]] - offset, d.qpos[0] - x0
        roll, pitch = roll_pitch(d.qpos[3:7])
        if d.qpos[2] < 0.5 or abs(roll) > 0.23 or abs(pitch) > 0.23 or not np.all(np.isfinite(d.qpos)):
            phase = ROBOTIS_PHASE_NAMES[st.phase] if rt.kind == "robotis" and 0 <= st.phase < 9 else st.phase
            fall_info = dict(t=t, step=st.step_index, phase=phase, z=float(d.qpos[2]), roll=roll, pitch=pitch)
            fell = True
            break
        if plant.tripped.any():  # overload shutdown (latched): the end of the run, as in jaxwalk.sim
            phase = ROBOTIS_PHASE_NAMES[st.phase] if rt.kind == "robotis" and 0 <= st.phase < 9 else st.phase
            fall_info = dict(t=t, step=st.step_index, phase=phase, overload_shutdown=plant.tripped_joints())
            fell = True
            break
        if st.stopped and fall_info is None:
            fall_info = dict(t=t, step=st.step_index, phase=st.phase, reason=st.reason)
    res = dict(success=not fell, distance_m=float(d.qpos[0]) - x0, ticks=max(k + 1, 0), fall=fall_info,
               ms_per_tick_median=float(np.median(t_ms)), ms_per_tick_p99=float(np.percentile(t_ms, 99)),
               kind=rt.kind, variant=variant, servo=servo, sole=sole, timestep=timestep, params=rt.params, plan=plan,
               n_plan_ticks=rt.n_ticks, scenario=scenario, gait_config=rt.gait_config, max_heat=float(np.max(plant.state.heat)) if plant.dynamixel else None,
               cob=cob[:max(k + 1, 0)], x=xs[:max(k + 1, 0)], cob0=cob0, startup=rt.startup)
    if verbose:
        what = f"{n_steps} steps" if scenario is None else f"scenario {scenario}"
        opts = f", gait options {gait_opts}" if gait_opts else ""
        print(f"controller {rt.kind}, model {variant}, servo {servo}, sole {sole}, {rt.startup:g} s start-up + "
              f"{what}{opts}, MuJoCo C {timestep * 1e3:g} ms x {n_sub} substeps")
        print(f"{'success':>8} {'distance [m]':>12} {'ticks':>6} {'runtime median [ms]':>19} {'p99 [ms]':>8}")
        print(f"{str(res['success']):>8} {res['distance_m']:12.3f} {res['ticks']:6d} "
              f"{res['ms_per_tick_median']:19.3f} {res['ms_per_tick_p99']:8.3f}")
        if res["max_heat"] is not None:
            print(f"servo overload state max {res['max_heat']:.2f} (trips at {SV.TRIP_LEVEL:g})")
        if fall_info:
            print(f"fall / stop: {fall_info}")
    return res


def compare_mjx(c: dict, extra_c=(), verbose=True) -> list:
    """The stand-in run ``c`` (:func:`run`'s result) repeated in MJX: same plan (``default_gait``),
    controller kind, parameters and model variant, noise-free sensors; CoB paths compared in the
    plan frame (see the module docstring). ``extra_c``: more C runs of the same export (e.g. at the
    MJX timestep) compared with the same MJX run. One table row per C run."""
    from jaxwalk import robot, sim
    from jaxwalk import scenarios as SC

    name = c["scenario"] or "default_gait"
    ref_plan = SC.get(name).plan()
    for f in ref_plan._fields:
        if not np.array_equal(np.asarray(getattr(ref_plan, f)), np.asarray(getattr(c["plan"], f))):
            raise ValueError(f"stand-in plan differs from the {name} scenario's in {f!r}: "
                             "the MJX comparison needs --steps 10")
    out, log, info = sim.simulate(name, controller=c["kind"], noise="none", batch=1, log=True,
                                  params=c["params"], model=robot.load_model(c["variant"], sole=c["sole"]),
                                  servo=c["servo"], gait_config=c["gait_config"])
    mjx_cob = np.asarray(log.cob[0], np.float64)
    n_mjx = int(info["n_ticks"])
    # MJX freezes a failed rollout; compare only the ticks both were alive (C stops at a fall)
    alive = np.asarray(log.alive[0], bool)
    n_alive = int(np.argmin(alive)) + 1 if not alive.all() else n_mjx
    if verbose:
        print(f"MJX ({c['kind']}): success {bool(out.success[0])} (failure code {int(out.failure[0])}, fall time "
              f"{float(out.fall_time[0])}), distance {float(out.distance[0]):.3f} m over {n_mjx} ticks "
              f"({info['wall_seconds']:.0f} s wall incl. compile); C start CoB (plan frame) {np.round(c['cob0'], 4)}")
    rows = []
    for cc in (c, *extra_c):
        n = min(n_alive, len(cc["cob"]), n_mjx)
        d = mjx_cob[:n] - cc["cob"][:n]
        dist = np.linalg.norm(d, axis=1)
        k_end = min(n_mjx, len(cc["x"])) - 1
        rows.append(dict(
            controller=cc["kind"], variant=cc["variant"], servo=cc["servo"], sole=cc["sole"], scenario=name,
            c_timestep_s=cc["timestep"], c_success=bool(cc["success"]),
            mjx_success=bool(out.success[0]), mjx_failure=int(out.failure[0]), mjx_fall_time=float(out.fall_time[0]),
            c_distance_plan_end=float(cc["x"][k_end]), c_distance_final=float(cc["distance_m"]),
            mjx_distance=float(out.distance[0]), n_compared=n, n_plan_ticks_c=int(cc["n_plan_ticks"]),
            n_ticks_mjx=n_mjx, cob_diff_tick0_m=float(dist[0]), max_cob_diff_m=float(dist.max()),
            max_abs_diff_xyz_m=np.abs(d).max(axis=0), rms_cob_diff_m=float(np.sqrt(np.mean(dist ** 2))),
            tick_of_max=int(np.argmax(dist)), mjx_wall_s=float(info["wall_seconds"])))
    return rows


def print_table(rows):
    print()
    models = sorted({f"servo {r['servo']}, sole {r['sole']}" for r in rows})
    print("MuJoCo C stand-in (NumPy runtime, float64, 1 ms x 8 substeps) vs MJX jaxwalk.sim "
          f"(float32, 2 ms x 4 substeps); {', '.join(sorted({r['scenario'] for r in rows}))}, noise none; "
          f"{'; '.join(models)}; CoB in the plan frame")
    print(f"{'controller':10} {'model':8} {'C dt[ms]':>8} {'C ok':>5} {'MJX ok':>6} {'C dist[m]':>9} {'C dist+50[m]':>12} "
          f"{'MJX dist[m]':>11} {'ticks':>5} {'|dCoB| t0[m]':>12} {'max|dCoB|[m]':>12} {'@tick':>5} "
          f"{'rms|dCoB|[m]':>12} {'max|dx|,|dy|,|dz| [m]':>22}")
    for r in rows:
        print(f"{r['controller']:10} {r['variant']:8} {r['c_timestep_s'] * 1e3:8g} {str(r['c_success']):>5} {str(r['mjx_success']):>6} "
              f"{r['c_distance_plan_end']:9.3f} {r['c_distance_final']:12.3f} {r['mjx_distance']:11.3f} "
              f"{r['n_compared']:5d} {r['cob_diff_tick0_m']:12.2e} {r['max_cob_diff_m']:12.2e} "
              f"{r['tick_of_max']:5d} {r['rms_cob_diff_m']:12.2e} "
              f"{' '.join(f'{v:.4f}' for v in r['max_abs_diff_xyz_m']):>22}")
    print("The stand-in proper is the C dt = 1 ms row; the 2 ms row reruns it at the MJX timestep (4 substeps) "
          "to separate the timestep's share of the difference from MJX-vs-C.")
    print("C dist: pelvis x travel at the plan's last tick (MJX's horizon); C dist+50: after the 50 extra "
          "ticks. Fall criteria differ (stand-in: z < 0.5 m or |roll|,|pitch| > 0.23 rad; sim: tilt > 0.5 rad "
          "or pelvis < 0.45 m above the lowest sole).")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--params", help="export (jaxwalk_params.yaml or an export directory)")
    g.add_argument("--defaults", choices=("robotis", "thesis_start", "both"), default="robotis")
    ap.add_argument("--variant", choices=("nominal", "johnny5"), default="nominal")
    ap.add_argument("--servo", choices=SERVO_MODELS, default=DEFAULT_SERVO,
                    help="leg servo model of the stand-in and the MJX comparison (jaxwalk.sim.SimConfig.servo)")
    ap.add_argument("--sole", choices=("rubber", "rigid"), default="rubber", help="foot sole of both")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--scenario", help="a scenario's plan and nominal terrain (e.g. stairs_up_5cm) instead of "
                    "the straight walk of --steps")
    ap.add_argument("--gait-option", action="append", default=[], metavar="KEY=VALUE",
                    help="a jaxwalk.gait.GaitConfig field over the runtime's gait, e.g. stair_lean=0.1 (repeatable)")
    ap.add_argument("--no-mjx", action="store_true", help="skip the MJX comparison")
    args = ap.parse_args()
    gopts = gait_options(args.gait_option)
    if args.scenario is not None:
        from jaxwalk import scenarios as SC

        if args.scenario not in SC.SCENARIOS:
            raise SystemExit(f"robot_standin.py: --scenario {args.scenario!r}: unknown (jaxwalk scenarios lists them)")
    paths = [args.params] if args.params else []
    if not paths:
        from jaxwalk.export import export_defaults

        for name in (("robotis", "thesis_start") if args.defaults == "both" else (args.defaults,)):
            path = tempfile.mkdtemp(prefix="jaxwalk_export_")
            export_defaults(name, path, "jaxwalk", force=True)  # thesis_start's ZMP P guess 0.05 is above its sway onset
            print(f"exported the {name} defaults to {path}")
            paths.append(path)
    ok, rows = True, []
    for path in paths:
        kw = dict(servo=args.servo, sole=args.sole, scenario=args.scenario, gait_opts=gopts)
        try:
            res = run(path, args.variant, args.steps, **kw)
        except ValueError as e:  # the runtime refuses an infeasible plan before the first tick, as the robot
            print(f"stand-in: plan refused, nothing ran: {e}")
            ok = False
            continue
        ok &= res["success"]
        if args.no_mjx:
            print("MJX comparison: skipped (--no-mjx)")
        elif args.steps != 10 and args.scenario is None:
            print("MJX comparison: skipped (needs --steps 10: the default_gait scenario)")
        else:
            res2 = run(path, args.variant, args.steps, timestep=0.002, **kw)  # MJX's dt
            rows += compare_mjx(res, extra_c=[res2])
        sys.stdout.flush()
    if rows:
        print_table(rows)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
