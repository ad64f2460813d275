"""``jaxwalk`` command line: one subcommand per capability.

User errors (an unknown scenario, a missing or broken file, a refused export, an unusable output
directory) end with one line on stderr, ``jaxwalk COMMAND: ...``, and exit status 2, before
anything long has run. The commands that compile JAX code keep a persistent compilation cache
(:func:`jax_cache_dir`; ``jaxwalk cache`` shows or clears it).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import json
import os
import shutil
import subprocess
import sys
import time
import webbrowser
from pathlib import Path

from jaxwalk import distributed, model_file, replay, robot
from jaxwalk import export as ex
from jaxwalk import params as P
from jaxwalk import scenarios as SC
from jaxwalk import servo as SV
from jaxwalk.distributed import DistributedError
from jaxwalk.types import AUTO_PHYSICS, CONTROLLERS, NOISE_LEVELS, PHYSICS, GaitVariant, resolve_physics
from tuning.job import JobError
from tuning.runner import ResumeError, main_tune, render_replay, run_params

# The CLI's one import boundary: jaxwalk.sim and jaxwalk.reality (JAX, MJX) are imported inside the
# commands that simulate, after _setup_jax has imported mujoco.mjx under its stdout filter, so that
# --help, scenarios, export, cache and replay --web start without loading JAX.

COMPILE_NOTICE = "compiling the closed loop (first call, ~1 min on CPU; less when the JAX cache has it)"
_WARP_LINES = ("Failed to import warp", "Failed to import mujoco_warp")


class UserError(Exception):
    """A mistake in the command line or its files: one line, exit status 2."""


def _user_error_types() -> tuple:
    return UserError, ex.ExportError, JobError, ResumeError, DistributedError, model_file.ModelFileError, OSError


def _one_line(e: BaseException) -> str:
    if isinstance(e, OSError) and e.filename is not None and not isinstance(e, UserError):
        return f"{e.filename}: {e.strerror or e}"
    return " ".join(str(e).split()) or type(e).__name__


# ------------------------------------------------------------------------------------ JAX set-up
def jax_cache_dir():
    """The persistent JAX compilation cache of the CLI: ``$JAXWALK_JAX_CACHE`` (``off`` disables it),
    else ``$JAX_COMPILATION_CACHE_DIR`` (JAX's own variable, the tests set it), else
    ``${XDG_CACHE_HOME:-~/.cache}/jaxwalk/jax``. ``None``: no cache."""
    v = os.environ.get("JAXWALK_JAX_CACHE")
    if v is not None:
        return None if v.strip().lower() in ("", "off", "none", "0", "false") else Path(v).expanduser()
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return Path(os.environ["JAX_COMPILATION_CACHE_DIR"]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "jaxwalk" / "jax"


def _setup_jax():
    """Persistent compilation cache, the compile notice, and mujoco-mjx's Warp import lines dropped
    (MJX prints 'Failed to import warp' whenever NVIDIA Warp is not installed; jaxwalk does not use
    the Warp backend, so the lines are noise)."""
    buf = io.StringIO()
    try:
        with contextlib.redirect_stdout(buf):
            import mujoco.mjx  # noqa: F401  (the boundary: MJX prints its Warp lines here, filtered)
    finally:
        for line in buf.getvalue().splitlines():
            if not line.startswith(_WARP_LINES):
                print(line)
    import jax  # the boundary (see the imports): the cache is set before the first compilation

    d = jax_cache_dir()
    if d is None:
        jax.config.update("jax_enable_compilation_cache", False)
    elif jax.config.jax_compilation_cache_dir != str(d):
        d.mkdir(parents=True, exist_ok=True)
        jax.config.update("jax_compilation_cache_dir", str(d))
    from jaxwalk import sim  # the boundary (see the imports)

    sim.compile_notice = lambda: print(COMPILE_NOTICE, flush=True)


def _check_out_file(opt: str, path):
    """Refuse an output file that could not be written, before any simulation runs."""
    if path is None:
        return
    p = Path(path)
    if p.is_dir():
        raise UserError(f"{opt} {path}: is a directory, give a file name")
    if not p.parent.is_dir():
        raise UserError(f"{opt} {path}: the directory {p.parent} does not exist")
    if not os.access(p.parent, os.W_OK):
        raise UserError(f"{opt} {path}: the directory {p.parent} is not writable")


def _cmd_model(args) -> int:
    cal = None
    if args.model:
        cal = model_file.load(args.model)  # ModelFileError: one line, exit 2
        args.variant = cal.variant
    print(f"loading the THORMANG3 model '{args.variant}' ...", flush=True)
    model = robot.load_model(args.variant, sole=cal.sole) if cal else robot.load_model(args.variant)
    if cal is not None:
        from jaxwalk import calibrate  # the boundary (see the imports): JAX, MJX

        calibrate.apply_to_mjmodel(model, calibrate.values_from_file(cal))
        print(f"calibrated model {args.model} (sha256 {cal.sha256[:12]}): base {cal.variant} + {cal.sole} sole + "
              f"{cal.servo} servo")
        for n, c in cal.constants.items():
            sig = c.get("sigma")
            print(f"  {n:12} {' '.join(f'{v:.5g}' for v in c['value']):>24} {c.get('unit', ''):6} 1-sigma "
                  f"{' '.join(f'{v:.2g}' for v in sig) if sig else '-':>14}  "
                  f"{'identified' if c.get('identified') else 'NOT identified'}")
    facts = robot.model_facts(model)
    print(f"THORMANG3 model '{args.variant}': {robot.model_path(args.variant)}")
    print(f"  total mass        {facts['total_mass_kg']:.3f} kg (above the F/T sensors {facts['mass_above_ft_kg']:.3f} kg)")
    print(f"  nq / nv / nu      {facts['nq']} / {facts['nv']} / {facts['nu']}, timestep {facts['timestep_s'] * 1e3:.1f} ms")
    print(f"  leg joints        {', '.join(facts['leg_joints'])}")
    print(f"  sensors           {', '.join(facts['sensors'])}")
    out = dict(facts)
    _check_out_file("--json", args.json)
    print(f"standing check: {args.seconds:.1f} s from the ROBOTIS initial pose, servos holding it")
    rows = []
    for backend in ("mjx", "c") if args.backend == "both" else (args.backend,):
        if backend == "mjx":
            print(f"  MJX: compiling the physics step (~1 min on CPU; less when the JAX cache has it), "
                  f"then simulating {args.seconds:.1f} s ...", flush=True)
        else:
            print(f"  MuJoCo C: simulating {args.seconds:.1f} s ...", flush=True)
        t0 = time.perf_counter()
        fn = robot.stand_check_mjx if backend == "mjx" else robot.stand_check_c
        res = fn(model, args.seconds)
        res["wall_seconds"] = time.perf_counter() - t0
        rows.append((backend, res))
        out["stand" if backend == "mjx" or args.backend == "c" else "stand_mujoco_c"] = res
    print(f"  {'backend':8} {'pelvis z[m]':>11} {'Fz L[N]':>9} {'Fz R[N]':>9} {'m g/2[N]':>9} "
          f"{'roll[rad]':>10} {'pitch[rad]':>10} {'fell':>5} {'wall[s]':>7}")
    for backend, r in rows:
        print(f"  {backend:8} {r['pelvis_height_m']:11.4f} {r['fz_left_N']:9.1f} {r['fz_right_N']:9.1f} "
              f"{r['fz_expected_N']:9.1f} {r['roll_rad']:10.5f} {r['pitch_rad']:10.5f} {str(r['fell']):>5} "
              f"{r['wall_seconds']:7.1f}")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
        print(f"wrote {args.json}")
    return 1 if any(r["fell"] for _, r in rows) else 0


def _cmd_export(args) -> int:
    prov = {"job": args.job, "held_out_score": args.score}
    if bool(args.defaults) == bool(args.params):
        print("jaxwalk export: give either PARAMS or --defaults robotis|thesis_start", file=sys.stderr)
        return 2
    try:
        if args.defaults:
            preset, kind = ex.DEFAULTS[args.defaults]
            params = P.default_params(preset)
        else:
            loaded = _load_params_arg(args.params)
            params = loaded.params
            kind = args.kind or loaded.kind
            for k in ("job", "git_revision", "date", "held_out_score", "notes"):
                if prov.get(k) is None and loaded.provenance.get(k) is not None:
                    prov[k] = loaded.provenance[k]
        old = ex.existing_export(args.out, args.format)
        if args.defaults:
            paths = ex.export_defaults(args.defaults, args.out, args.format, prov, force=args.force,
                                       overwrite=args.overwrite)
        else:
            paths = ex.export(params, args.out, args.format, kind, prov, force=args.force, overwrite=args.overwrite)
    except ex.ExportError as e:
        for w in ex.stability_warnings(params, kind) if isinstance(e, ex.StabilityError) else ():
            print(w, file=sys.stderr)
        print(f"jaxwalk export: refused, nothing written: {_one_line(e)}", file=sys.stderr)
        return 2
    for w in ex.stability_warnings(params, kind, force=True):
        print(w, file=sys.stderr)
    if old:
        print(f"replaced the earlier {args.format} export in {args.out} ({', '.join(old)}; --overwrite)")
    for path in paths:
        print(f"wrote {path}")
    return 0


def _load_params_arg(path):
    """``jaxwalk export PARAMS``: a parameter file, an export directory or a tuning run directory."""
    p = Path(path)
    if p.is_dir() and (p / "report.json").exists() and (p / "job.json").exists():
        return run_params(p)
    return ex.load(p)


def _cmd_scenarios(args) -> int:
    print(f"{'scenario':16} description")
    for name, s in SC.SCENARIOS.items():
        print(f"{name:16} {s.description}")
    print(f"controllers: {', '.join(CONTROLLERS)}; noise: {', '.join(NOISE_LEVELS)}")
    return 0


def _load_gains(path):
    """Parameters from a jaxwalk export file (see ``jaxwalk export``)."""
    return ex.load(path)


def _cmd_simulate(args) -> int:
    if args.scenario not in SC.SCENARIOS:  # every check before anything heavy
        raise UserError(f"unknown scenario {args.scenario!r}; expected one of {', '.join(SC.SCENARIOS)} "
                        "(jaxwalk scenarios)")
    if args.physics not in PHYSICS + (AUTO_PHYSICS,):
        raise UserError(f"--physics {args.physics!r}: expected one of {', '.join(PHYSICS + (AUTO_PHYSICS,))}")
    if args.batch < 1:
        raise UserError(f"--batch {args.batch}: must be >= 1")
    if args.chunk is not None and args.chunk < 1:
        raise UserError(f"--chunk {args.chunk}: must be >= 1")
    _check_out_file("--json", args.json)
    _check_out_file("--rrd", args.rrd)
    if args.model:  # a calibrated model: its sole and servo unless named the same
        cal = model_file.load(args.model)
        for opt, given, have in (("--sole", args.sole, cal.sole), ("--servo", args.servo, cal.servo)):
            if given is not None and given != have:
                raise UserError(f"{opt} {given}: the model file {args.model} was calibrated with {have}")
        args.sole, args.servo = cal.sole, cal.servo
    args.sole = args.sole or "rubber"
    args.servo = args.servo or SV.DEFAULT_SERVO
    if args.rrd:
        if importlib.util.find_spec("rerun") is None:
            raise UserError(f"--rrd {args.rrd}: rerun-sdk is not installed here (pip install rerun-sdk==0.41.0)")
    params = None
    if args.gains:
        loaded = _load_gains(args.gains)
        params = loaded.params
        if loaded.kind != args.controller:
            print(f"note: {args.gains} holds gains for the {loaded.kind!r} controller, simulated with "
                  f"--controller {args.controller}", flush=True)
    from jaxwalk import sim  # the boundary (see the imports): JAX once the arguments are checked

    args.physics = resolve_physics(args.physics)

    def progress(done, total):
        print(f"  simulated {done}/{total} rollouts", flush=True)

    print(f"simulate {args.scenario}: controller {args.controller}, noise {args.noise}, batch {args.batch}, "
          f"seed {args.seed}, servo {args.servo}, sole {args.sole}, physics {args.physics}", flush=True)
    t0 = time.perf_counter()
    outcome, log, info = sim.simulate(args.scenario, controller=args.controller, noise=args.noise, batch=args.batch,
                                      seed=args.seed, params=params, gait_variant=args.gait, log=bool(args.rrd),
                                      chunk=args.chunk, progress=progress, servo=args.servo,
                                      sole=args.sole, physics=args.physics, robot_name=args.model or "johnny5")
    wall = time.perf_counter() - t0
    rec = sim.summary(outcome, info, args.scenario, args.batch)
    rec["wall_seconds"], rec["wall_scope"] = wall, WALL_SCOPE
    rows = [("success rate", f"{rec['success_rate']:.3f}"), ("fall rate", f"{rec['fall_rate']:.3f}"),
            ("safety-stop rate", f"{rec['safety_stop_rate']:.3f}"), ("diverged rate", f"{rec['diverged_rate']:.3f}"),
            ("median min ZMP margin [m]", "n/a" if rec["median_min_zmp_margin_m"] is None
             else f"{rec['median_min_zmp_margin_m']:.4f}"),
            ("max landing force [N]", f"{rec['max_impact_N']:.1f}"),
            ("median CoB RMS error [m]", f"{rec['median_cob_rms_error_m']:.4f}"),
            ("median distance [m]", f"{rec['median_distance_m']:.3f}"),
            ("max joint torque [N m]", f"{rec['max_peak_torque_Nm']:.1f}"),
            ("mean time over continuous torque [s]", f"{rec['mean_time_over_continuous_s']:.2f}"),
            ("mean time tipping on a sole edge [s]", f"{rec['mean_time_tipping_s']:.2f}"),
            ("simulated time per rollout [s]", f"{rec['sim_seconds']:.2f}"),
            (f"wall time [s], {WALL_SCOPE}", f"{wall:.1f}")]
    w = max(len(r[0]) for r in rows)
    for k, v in rows:
        print(f"  {k:<{w}}  {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(rec, indent=2))
        print(f"wrote {args.json}")
    if args.rrd:
        replay.write_simulation(args.rrd, outcome, log, info)
        print(f"wrote {args.rrd} (open with: rerun {args.rrd})")
    return 0


WALL_SCOPE = "setup + compilation + rollouts"  # of sim.simulate; not the summary, --json or --rrd


def _cmd_tune(args) -> int:
    if args.distributed:
        _join_processes()
    return main_tune(args)


def _join_processes():
    """``--distributed``: join the ``jax.distributed`` job (:mod:`jaxwalk.distributed`) before any JAX
    computation. Processes other than 0 keep stderr (errors, warnings) and drop stdout: process 0
    prints the run, as it alone writes it."""
    distributed.settings()  # a wrong setting is one line before the long start-up
    index, count, n_dev = distributed.initialize()
    print(f"jax.distributed: process {index} of {count}, {n_dev} devices in all", flush=True)
    if index != 0:  # file descriptor 1 itself: the C++ runtime (Gloo, XLA) prints there too
        sys.stdout.flush()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.close(null)


def _cmd_replay(args) -> int:
    path = Path(args.run_dir)
    if args.web:
        return _serve_replay(args, path)
    if path.is_file():
        raise UserError(f"{path} is a file: give --web to serve a recording in the browser "
                        f"(or open it with: rerun {path}); without --web, DIR is a tuning run's --out directory")
    _setup_jax()
    return 2 if _render_replay(path) is None else 0


def _render_replay(run_dir):
    """Render a tuning run's deferred replay here (``tuning.runner.render_replay``) and say where
    it is; None after printing the one-line error."""
    try:
        res = render_replay(run_dir)
    except (ResumeError, ex.ExportError) as e:
        print(f"jaxwalk replay: {_one_line(e)}", file=sys.stderr)
        return None
    print(f"replay: {res['path']}")
    for lab, m in res["mismatch"].items():
        print(f"note: the {lab} rollout re-simulated here {'succeeds' if m['replay'] else 'fails'}, "
              f"in the run it {'succeeded' if m['run'] else 'failed'} (another backend rounds differently)")
    return res


def _serve_replay(args, path) -> int:
    """``jaxwalk replay FILE.rrd --web`` (or a run DIR: its replay, rendered first if it was
    deferred): rerun's web viewer on 127.0.0.1 (:func:`jaxwalk.replay.serve_web`) until Ctrl-C."""
    if path.is_dir():
        rrd = path / "replay" / "replay.rrd"
        if not rrd.is_file():
            print(f"{rrd} does not exist yet: rendering the run's replay first", flush=True)
            _setup_jax()
            res = _render_replay(path)
            if res is None:
                return 2
            rrd = Path(res["path"])
        path = rrd
    proc = replay.serve_web(path, args.port, args.grpc_port)  # refuses a missing file, a port in use
    try:
        if not replay.wait_for_port(args.port, 60.0, proc):
            proc.terminate()
            raise UserError(f"the rerun web viewer did not start (exit status {proc.wait()}): see its lines above")
        url = replay.web_viewer_url(args.port, args.grpc_port)
        print(f"serving {path} in rerun's web viewer: {url}", flush=True)
        print("(Ctrl-C stops it; from another machine: ssh -L "
              f"{args.port}:127.0.0.1:{args.port} -L {args.grpc_port}:127.0.0.1:{args.grpc_port} ...)", flush=True)
        if not args.no_open:
            if not webbrowser.open(url):
                print("no browser found here: open the address above yourself", flush=True)
        return proc.wait()
    except KeyboardInterrupt:
        return 0
    finally:
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _cmd_calibrate(args) -> int:
    """``jaxwalk calibrate LOGS... --model BASE --fit SPEC --out DIR``: every check before anything heavy."""
    from jaxwalk import logs as LG  # host module (NumPy, rosbags): reading the logs loads no JAX

    try:
        fit_names = _parse_fit(args.fit)
    except ValueError as e:
        raise UserError(str(e)) from None
    for opt, v, lo in (("--window", args.window, 0.05), ("--stride", args.stride, 0.008)):
        if v is not None and not v >= lo:
            raise UserError(f"{opt} {v}: must be >= {lo} s")
    if args.iters < 1:
        raise UserError(f"--iters {args.iters}: must be >= 1")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: is a file, give a directory")
    if (out / "model.yaml").exists() and not args.overwrite:
        raise UserError(f"--out {out}: already holds a calibration (model.yaml): pass --overwrite to replace it")
    start_file = None
    if model_file.is_model_file(args.model):
        start_file = model_file.load(args.model)
        variant, sole, servo = start_file.variant, start_file.sole, start_file.servo
    elif args.model in ("johnny5", "nominal"):
        variant, sole, servo = args.model, args.sole, args.servo
    else:
        raise UserError(f"--model {args.model!r}: expected johnny5, nominal or a calibrated model file (*.yaml)")
    if servo not in SV.VARIANTS:
        raise UserError(f"--servo {servo}: calibration fits the Dynamixel cascade, one of {', '.join(SV.VARIANTS)}")
    spans = None
    if args.span:
        try:
            spans = [tuple(float(x) for x in s.split(":")) for s in args.span]
            assert all(len(s) == 2 and s[0] < s[1] for s in spans)
        except (ValueError, AssertionError):
            raise UserError(f"--span {' '.join(args.span)}: expected T0:T1 in seconds with T0 < T1") from None
    logs, info = [], []
    for path in args.logs:
        try:
            lg = LG.read_log(path, args.mapping)
        except LG.LogError as e:
            raise UserError(f"{path}: {_one_line(e)}") from None
        logs.append(lg)
        info.append({"path": str(path), "sha256": model_file.sha256_file(path), "duration_s": float(lg.duration),
                     "ticks": len(lg)})
    _setup_jax()
    from jaxwalk import calibrate as CAL  # the boundary (see the imports): JAX, MJX

    prob = CAL.Problem(variant=variant, sole=sole, servo=servo)
    start = CAL.values_from_file(start_file) if start_file else CAL.base_values()
    ws = []
    for path, lg in zip(args.logs, logs):
        try:
            w, _ = CAL.make_windows(lg, prob.model, args.window, args.stride, spans)
        except ValueError as e:
            raise UserError(f"{path}: {_one_line(e)}") from None
        ws.append(w)
    windows = CAL.concat_windows(*ws)
    n_w, n_t = int(windows.q.shape[0]), int(windows.q.shape[1])
    print(f"calibrate {', '.join(fit_names)}: {len(logs)} log(s), {n_w} windows of {n_t} ticks; base {variant} + "
          f"{sole} sole + {servo} servo", flush=True)
    print("compiling the replay and its forward-mode Jacobian (first call, a few minutes on CPU)", flush=True)
    res = CAL.fit(prob, windows, fit_names, start=start, iters=args.iters, method=args.method,
                  progress=lambda s: print(s, flush=True))
    out.mkdir(parents=True, exist_ok=True)
    settings = {"window_s": args.window, "stride_s": args.stride, "spans": spans, "start": args.model}
    model_file.dump(CAL.model_doc(res, prob, info, settings), out / "model.yaml")
    text = CAL.report_text(res, prob, info)
    (out / "report.txt").write_text(text)
    print(text, end="")
    print(f"wrote {out / 'model.yaml'} and {out / 'report.txt'}")
    return 0


def _parse_fit(spec: str) -> tuple:
    """``--fit`` names without importing JAX (jaxwalk.calibrate.parse_spec's rules)."""
    names = [s.strip() for s in spec.split(",") if s.strip()]
    known = ("servo_hip", "servo_knee", "servo_ankle", "latency", "backlash", "sole_k", "sole_c", "ft_scale",
             "ft_offset", "gyro_bias", "trunk_mass", "com_offset")
    aliases = {"servo_kp": ("servo_hip", "servo_knee", "servo_ankle")}
    if not names:
        raise ValueError("--fit is empty: name at least one constant")
    out = []
    for n in names:
        if n not in known and n not in aliases:
            raise ValueError(f"--fit {n!r}: unknown constant; expected one of {', '.join(known + tuple(aliases))}")
        out.extend(aliases.get(n, (n,)))
    return tuple(n for n in known if n in out)


def _cmd_cache(args) -> int:
    d = jax_cache_dir()
    if d is None:
        print("JAX compilation cache: off (JAXWALK_JAX_CACHE=off)")
        return 0
    files = [f for f in d.rglob("*") if f.is_file()] if d.is_dir() else []
    size = sum(f.stat().st_size for f in files)
    print(f"JAX compilation cache: {d} ({len(files)} files, {size / 2**20:.1f} MiB)")
    if args.clear and d.is_dir():
        shutil.rmtree(d)
        print(f"cleared {d}")
    return 0


def _cmd_reality(args) -> int:
    from jaxwalk import reality  # the boundary (see the imports): JAX, MJX

    models = args.model.split(",")
    bad = [m for m in models if m not in reality.MODELS]
    if bad:
        print(f"jaxwalk reality: unknown model {bad[0]!r}; expected one of {', '.join(reality.MODELS)}", file=sys.stderr)
        return 2
    if args.json:
        try:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            print(f"jaxwalk reality: cannot write --json {args.json}: {e.strerror}", file=sys.stderr)
            return 2
    res = {m: reality.run(m, progress=lambda s: print(s, flush=True)) for m in models}
    print(reality.table(res))
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
        print(f"wrote {args.json}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="jaxwalk", description="THORMANG3 ZMP walking in JAX + MuJoCo MJX.")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("model", help="print the model facts and run the 5 s standing check (MJX and MuJoCo C)")
    p.add_argument("--variant", default="johnny5", choices=("nominal", "johnny5"))
    p.add_argument("--model", default=None, metavar="MODEL.yaml",
                   help="a calibrated model file (jaxwalk calibrate): its base variant with the fitted constants")
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--backend", default="both", choices=("mjx", "c", "both"))
    p.add_argument("--json", metavar="FILE")
    p.set_defaults(func=_cmd_model)
    p = sub.add_parser("scenarios", help="list the scenario library (thesis experiments)")
    p.set_defaults(func=_cmd_scenarios)
    p = sub.add_parser("simulate", help="closed-loop MJX rollouts of a scenario; summary table, --json, --rrd")
    p.add_argument("scenario")
    p.add_argument("--controller", default="robotis", choices=CONTROLLERS)
    p.add_argument("--noise", default="none", choices=NOISE_LEVELS)
    p.add_argument("--servo", default=None, choices=SV.SERVO_MODELS,
                   help=f"leg servo model (default {SV.DEFAULT_SERVO}): spring (Gazebo stiffness) or the H54 cascade "
                   "(jaxwalk.servo)")
    p.add_argument("--sole", default=None, choices=("rubber", "rigid"),
                   help="foot sole: rubber (compliant pitch/roll, default) or rigid (the old sole)")
    p.add_argument("--model", default=None, metavar="MODEL.yaml",
                   help="a calibrated model file (jaxwalk calibrate): its base model, the worlds centred on its fit")
    p.add_argument("--physics", default=AUTO_PHYSICS, metavar="|".join(PHYSICS + (AUTO_PHYSICS,)),
                   help="MJX physics backend: jax, warp (MuJoCo Warp, needs warp-lang) or auto (default: warp on a "
                   "GPU with warp-lang, else jax)")
    p.add_argument("--gait", default=None, choices=[v.value for v in GaitVariant],
                   help="GPG variant (default: robotis for the robotis controller, thesis otherwise)")
    p.add_argument("--batch", type=int, default=1)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--chunk", type=int, default=None, help="rollouts per device call (progress after each)")
    p.add_argument("--gains", metavar="FILE", help="parameter file written by jaxwalk export (jaxwalk format)")
    p.add_argument("--json", metavar="OUT")
    p.add_argument("--rrd", metavar="OUT", help="write a rerun recording of the rollouts")
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser("export", help="export parameters for the jaxwalk runtime, the ROBOTIS stack or thor-mang dynparam")
    p.add_argument("params", nargs="?", help="parameter file (jaxwalk_params.yaml), an export directory or a "
                   "tuning run directory (its exported candidate)")
    p.add_argument("--defaults", choices=("robotis", "thesis_start"),
                   help="export a built-in preset instead: robotis (OPC) or thesis_start (E.7 gains + starting guesses)")
    p.add_argument("--format", default="jaxwalk", choices=("jaxwalk", "robotis", "dynparam"))
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--kind", choices=CONTROLLERS, help="controller (default: from the file)")
    p.add_argument("--job", help="provenance: tuning job")
    p.add_argument("--score", type=float, help="provenance: held-out score")
    p.add_argument("--force", action="store_true",
                   help="export a gain above its measured stability onset (jaxwalk.limits); it still warns")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier export of this format in DIR")
    p.set_defaults(func=_cmd_export)
    p = sub.add_parser("tune", help="gain search: run or resume a tuning job (TOML) into --out DIR")
    p.add_argument("job", metavar="JOB.toml")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.npz after a stop or kill "
                   "(a finished run: says so and re-does nothing)")
    p.add_argument("--redo-heldout", action="store_true",
                   help="with --resume on a finished run: redo the held-out comparison, export and replay")
    p.add_argument("--physics", default=None, metavar="|".join(PHYSICS + (AUTO_PHYSICS,)),
                   help="MJX physics backend, overriding the job's physics (jax | warp | auto; gradient jobs need jax)")
    p.add_argument("--evaluator", default="sim", choices=("sim", "analytic"),
                   help="sim: closed-loop MJX (jaxwalk.sim.evaluate); analytic: cheap stand-in to debug a job")
    p.add_argument("--progress", default="auto", choices=("auto", "rich", "plain", "none"))
    p.add_argument("--max-wall", type=float, default=None, metavar="S",
                   help="wall-clock budget [s]: stop the generations in time for the held-out comparison")
    p.add_argument("--no-interim-heldout", action="store_true",
                   help="with --max-wall: a stop before the last generation keeps only the checkpoint (no held-out "
                   "comparison); the call that finishes the generations does it (runs split over GPU leases)")
    p.add_argument("--no-replay", action="store_true",
                   help="leave the logged re-run of the held-out picks as replay/replay_request.json (no second "
                   "compilation here); `jaxwalk replay DIR` renders it later")
    p.add_argument("--distributed", action="store_true",
                   help="one process per host on jax.distributed, the rollouts sharded over every host's devices "
                   "(JAXWALK_COORDINATOR=host:port, JAXWALK_NUM_PROCESSES, JAXWALK_PROCESS_ID, or SLURM's srun; "
                   "docs/scaling.md); only process 0 writes --out")
    p.set_defaults(func=_cmd_tune)
    p = sub.add_parser("replay", help="render a tuning run's deferred replay (made where rerun-sdk was missing), "
                       "or --web: serve a recording in rerun's web viewer")
    p.add_argument("run_dir", metavar="DIR|FILE.rrd", help="the tuning run's --out directory; with --web also a "
                   ".rrd file (jaxwalk simulate --rrd)")
    p.add_argument("--web", action="store_true", help="serve the recording (a run's replay/replay.rrd, rendered "
                   "first if deferred) in rerun's web viewer on 127.0.0.1 and print its address; Ctrl-C stops it")
    p.add_argument("--port", type=int, default=9090, help="with --web: the viewer page's HTTP port (default 9090)")
    p.add_argument("--grpc-port", type=int, default=9876,
                   help="with --web: the port of the gRPC server holding the recording (default 9876)")
    p.add_argument("--no-open", action="store_true", help="with --web: print the address, open no browser")
    p.set_defaults(func=_cmd_replay)
    p = sub.add_parser("calibrate", help="fit the model's uncertain constants to robot logs (ROS 1 bags, CSV, NPZ): "
                       "writes DIR/model.yaml and DIR/report.txt (issue 21)")
    p.add_argument("logs", nargs="+", metavar="LOG", help="robot logs: .bag (ROS 1), .csv or .npz (jaxwalk.logs)")
    p.add_argument("--model", default="johnny5", metavar="BASE",
                   help="base model: johnny5 (default), nominal, or a calibrated model.yaml to start from")
    p.add_argument("--fit", required=True, metavar="SPEC",
                   help="constants to fit, comma-separated: servo_kp (= servo_hip,servo_knee,servo_ankle), latency, "
                   "backlash, sole_k, sole_c, ft_scale, ft_offset, gyro_bias, trunk_mass, com_offset")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--servo", default=SV.DEFAULT_SERVO, choices=tuple(SV.VARIANTS), help="base servo variant")
    p.add_argument("--sole", default="rubber", choices=("rubber", "rigid"))
    p.add_argument("--window", type=float, default=0.5, metavar="S", help="replay window length [s] (default 0.5)")
    p.add_argument("--stride", type=float, default=None, metavar="S", help="window spacing [s] (default: the length)")
    p.add_argument("--span", nargs="+", default=None, metavar="T0:T1",
                   help="log time spans [s] the windows may lie in (default: the whole log); keep pushes out")
    p.add_argument("--iters", type=int, default=12, help="Levenberg-Marquardt iterations (default 12)")
    p.add_argument("--method", default="lm", choices=("lm", "cmaes"),
                   help="lm: Levenberg-Marquardt with forward-mode derivatives; cmaes: CMA-ES first, then LM")
    p.add_argument("--mapping", default=None, metavar="FILE", help="topic / joint name mapping (jaxwalk.logs)")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier calibration in DIR")
    p.set_defaults(func=_cmd_calibrate)
    p = sub.add_parser("cache", help="show (or --clear) the persistent JAX compilation cache; override its folder "
                       "with JAXWALK_JAX_CACHE=DIR, disable it with JAXWALK_JAX_CACHE=off")
    p.add_argument("--clear", action="store_true", help="delete the cache folder")
    p.set_defaults(func=_cmd_cache)
    p = sub.add_parser("reality", help="the reality checks: what the thesis saw the real robot do, on a model variant")
    p.add_argument("--model", default="spring,dynamixel_mid+sole", help="model(s), comma-separated: servo[+sole], e.g. spring (the old "
                   "model: ideal springs, rigid sole), dynamixel_soft+sole (jaxwalk.reality.MODELS)")
    p.add_argument("--json", metavar="OUT")
    p.set_defaults(func=_cmd_reality)
    return ap


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if not getattr(args, "func", None):
        ap.print_help()
        return 0
    if getattr(args, "seconds", 1.0) <= 0:
        ap.error(f"--seconds must be > 0, got {args.seconds}")
    try:
        if args.command in ("model", "simulate", "tune"):
            _setup_jax()  # replay: only where it renders (not to serve a file with --web)
        return args.func(args)
    except Exception as e:
        if not isinstance(e, _user_error_types()):
            raise
        print(f"jaxwalk {args.command}: {_one_line(e)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
