"""Replay demo: simulate a batch, write the best / median / worst rollouts to a rerun .rrd, then
picture it twice: a screenshot of rerun's web viewer showing the file (docs/replay.png) and a
matplotlib summary of the data read back from it (docs/replay_summary.png).

    python experiments/replay_demo.py --scenario short_walk --noise thesis --batch 3 \
        --rrd experiments/results/replay_demo.rrd --web-png docs/replay.png --png ''
    jaxwalk replay experiments/results/replay_demo.rrd --web    # the interactive view, in the browser
    rerun experiments/results/replay_demo.rrd                   # the same, in rerun's native viewer

The web screenshot serves the file as ``jaxwalk replay FILE --web`` does (:func:`jaxwalk.replay.serve_web`)
and loads it in headless Chromium (:func:`jaxwalk.replay.screenshot_web`, the Debian package;
WebGL on SwiftShader, so it works without a GPU or a display); the viewer follows the data, so the
3D view shows the last tick of the rollouts.

The summary PNG (``--png``; docs/replay_summary.png was made with ``--scenario default_gait
--spacing 1.0 --t-snap 6.3``) is NOT the viewer: it is drawn with matplotlib from the entities read
back out of the .rrd (robot boxes/capsules at one instant, terrain, footsteps, paths, and the main
time series), so it shows exactly what the recording holds.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from jaxwalk import replay


def _quat_xyzw_to_mat(q):
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _at(ent, comp, t):
    """Latest row of a component at time t (static rows have times None)."""
    times, vals = ent[comp]
    if times is None:
        return vals[0]
    k = max(0, int(np.searchsorted(times, t, side="right")) - 1)
    return vals[k]


def _box_faces(c, h, rot):
    s = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float) * h
    v = c + s @ rot.T
    idx = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [[v[i] for i in f] for f in idx]


def draw_world(ax, data, root, t):
    """The 3D content of one rollout at time t, from the .rrd entities (world frame + y shift)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    w = f"{root}/world"
    shift = np.array(data[w]["Transform3D:translation"][1][0][0])
    faces, colors = [], []
    if f"{w}/terrain" in data:
        e = data[f"{w}/terrain"]
        for c, h, q in zip(_at(e, "Boxes3D:centers", t), _at(e, "Boxes3D:half_sizes", t), _at(e, "Boxes3D:quaternions", t)):
            h = np.array(h) * [1, 0.35, 1]  # draw a 0.7 m wide strip of the 2 m wide boxes
            faces += _box_faces(np.array(c) + shift, h, _quat_xyzw_to_mat(q))
            colors += [(0.62, 0.56, 0.5, 0.35)] * 6
    bodies = sorted({k.rsplit("/", 1)[0] for k in data if k.startswith(f"{w}/robot/") and k.endswith("/links")}
                    | {k.rsplit("/", 1)[0] for k in data if k.startswith(f"{w}/robot/") and k.endswith("/boxes")})
    for b in bodies:
        tr = np.array(_at(data[b], "Transform3D:translation", t)[0]) + shift
        rot = _quat_xyzw_to_mat(_at(data[b], "Transform3D:quaternion", t)[0])
        if f"{b}/boxes" in data:
            e = data[f"{b}/boxes"]
            for c, h, q, col in zip(_at(e, "Boxes3D:centers", t), _at(e, "Boxes3D:half_sizes", t),
                                    _at(e, "Boxes3D:quaternions", t), _at(e, "Boxes3D:colors", t)):
                faces += _box_faces(tr + rot @ np.array(c), np.array(h), rot @ _quat_xyzw_to_mat(q))
                rgba = [(col >> s & 255) / 255 for s in (24, 16, 8)]
                colors += [(*rgba, 0.9)] * 6
        if f"{b}/links" in data:
            e = data[f"{b}/links"]
            for ln, q, in zip(_at(e, "Capsules3D:lengths", t), _at(e, "Capsules3D:quaternions", t)):
                d = rot @ _quat_xyzw_to_mat(q) @ np.array([0, 0, ln])
                ax.plot(*np.stack([tr, tr + d]).T, color="0.35", lw=4, solid_capstyle="round")
    ax.add_collection3d(Poly3DCollection(faces, facecolors=colors, edgecolors=(0, 0, 0, 0.15), linewidths=0.3))
    for side, col in (("right", "tab:red"), ("left", "tab:blue")):
        e = data.get(f"{w}/footsteps/{side}")
        if e:
            for strip in _at(e, "LineStrips3D:strips", t):
                s = np.array(strip) + shift
                ax.plot(*s.T, color=col, lw=0.8)
    for name, col in (("paths/com", "orange"), ("paths/zmp_ref", "0.5")):
        e = data.get(f"{w}/{name}")
        if e:
            s = np.array(_at(e, "LineStrips3D:strips", t)[0]) + shift
            ax.plot(*s.T, color=col, lw=1.0)
    poly = data.get(f"{w}/support_polygon")
    if poly:
        s = _at(poly, "LineStrips3D:strips", t)
        if s and len(s[0]):
            ax.plot(*(np.array(s[0]) + shift).T, color="tab:green", lw=1.5)
    for name, col, m in (("com", "orange", "o"), ("zmp/cop", "red", "x"), ("zmp/ref", "0.3", "+")):
        e = data.get(f"{w}/{name}")
        if e:
            p = np.array(_at(e, "Points3D:positions", t)[0]) + shift
            ax.scatter(*p, color=col, marker=m, s=25, depthshade=False)
    return shift


def render(rrd, png, t_snap=None, title=""):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = replay.read_rrd(rrd)
    roots = ["/" + r for r in {k.split("/")[1] for k in data if k.count("/") >= 2 and k.split("/")[2] == "world"}]
    roots.sort(key=lambda r: data[f"{r}/world"]["Transform3D:translation"][1][0][0][1])  # selection order (y shift)
    labels = {r: data[f"{r}/info"]["TextDocument:text"][1][0][0].splitlines()[0].lstrip("# ") for r in roots}
    t_all, _ = replay.scalar_series(data, f"{roots[0]}/ft/right/fz/meas")
    t_snap = float(t_all[len(t_all) * 2 // 3]) if t_snap is None else t_snap

    fig = plt.figure(figsize=(16, 9))
    gs = fig.add_gridspec(4, 3, width_ratios=[1.5, 1, 1], hspace=0.45, wspace=0.25)
    ax = fig.add_subplot(gs[:, 0], projection="3d")
    xs = []
    for r in roots:
        xs.append(draw_world(ax, data, r, t_snap))
        p = np.array(_at(data[f"{r}/world/com"], "Points3D:positions", t_snap)[0]) + xs[-1]
        ax.text(p[0], p[1], 1.25, labels[r], fontsize=8, ha="center")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ys = [s[1] for s in xs]
    pel = np.array(_at(data[f"{roots[0]}/world/robot/pelvis_link"], "Transform3D:translation", t_snap)[0])
    (y0, y1), (x0, x1), (z0, z1) = (min(ys) - 0.5, max(ys) + 0.5), (pel[0] - 0.9, pel[0] + 0.9), (-0.05, 1.3)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_zlim(z0, z1)
    ax.set_box_aspect((x1 - x0, y1 - y0, z1 - z0))  # true proportions
    ax.view_init(elev=18, azim=-35)
    ax.set_title(f"3D view at t = {t_snap:.2f} s (robot boxes/capsules, terrain, footsteps,\n"
                 "CoM path (orange), ZMP ref (grey), support polygon (green), CoP (x))", fontsize=9)

    r0 = roots[0]

    def series(a, ent_prefix, names, root=r0):
        for k, nm in enumerate(names):
            ent = f"{root}/{ent_prefix}/{nm}" if nm else f"{root}/{ent_prefix}"
            if ent in data:
                t, v = replay.scalar_series(data, ent)
                st = dict(ref=dict(color="k", lw=1.6, zorder=5), cop=dict(color="tab:red", lw=0.5, alpha=0.6),
                          meas=dict(lw=0.6, alpha=0.8)).get(nm, dict(lw=1.0))
                a.plot(t, v, label=nm or root, **st)
        a.axvline(t_snap, color="k", lw=0.5, ls=":")
        a.legend(fontsize=7, loc="upper right", ncol=2)
        a.tick_params(labelsize=7)

    panels = [
        ("ft/right/fz", ["true", "meas", "filtered"], f"{labels[r0]}: right F/T Fz [N] (sensor frame, loaded > 0)"),
        ("ft/left/fz", ["true", "meas", "filtered"], "left F/T Fz [N]"),
        ("zmp/y", ["ref", "preview", "estimated", "cop"], "ZMP y [m] (plan frame)"),
        ("zmp/x", ["ref", "preview", "estimated", "cop"], "ZMP x [m]"),
        ("imu/roll", ["true", "meas", "filtered"], "pelvis roll [rad]"),
        ("imu/pitch", ["true", "meas", "filtered"], "pelvis pitch [rad]"),
        ("corrections/rf", ["dx", "dy", "dz", "droll", "dpitch"], "right foot corrections [m, rad] (ROBOTIS acts on the feet)"),
        ("corrections/f_des", ["right_fz", "left_fz"], "desired foot forces [N]"),
    ]
    for k, (pre, names, ttl) in enumerate(panels):
        a = fig.add_subplot(gs[k // 2, 1 + k % 2])
        series(a, pre, names)
        a.set_title(ttl, fontsize=8)
    fig.suptitle(f"{title} — matplotlib rendering of the data recorded in {Path(rrd).name} "
                 f"(open it with `rerun {Path(rrd).name}` for the interactive view)", fontsize=10)
    Path(png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110, bbox_inches="tight")
    plt.close(fig)


def web_screenshot(rrd, png):
    """A screenshot of rerun's web viewer showing ``rrd`` (served on free ports, headless Chromium)."""
    import socket
    import subprocess

    ports = []
    for _ in range(2):
        with socket.socket() as s:
            s.bind((replay.HOST, 0))
            ports.append(s.getsockname()[1])
    web, grpc = ports
    proc = replay.serve_web(rrd, web, grpc, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        if not replay.wait_for_port(web, 60.0, proc):
            raise RuntimeError(f"the rerun web viewer did not start for {rrd}")
        return replay.screenshot_web(replay.web_viewer_url(web, grpc), png, size=(1600, 900), timeout=300.0)
    finally:
        proc.terminate()
        proc.wait(30)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", default="default_gait")
    ap.add_argument("--controller", default="robotis")
    ap.add_argument("--noise", default="thesis")
    ap.add_argument("--batch", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--n-ticks", type=int, default=None)
    ap.add_argument("--rrd", default="experiments/results/replay_demo.rrd")
    ap.add_argument("--png", default="docs/replay_summary.png", help="matplotlib summary ('' for none)")
    ap.add_argument("--web-png", default="docs/replay.png", help="web viewer screenshot ('' for none)")
    ap.add_argument("--t-snap", type=float, default=None, help="time of the 3D snapshot [s]")
    ap.add_argument("--spacing", type=float, default=replay.DEFAULT_SPACING, help="m between rollouts along y")
    args = ap.parse_args()

    from jaxwalk import sim

    t0 = time.perf_counter()
    out, log, info = sim.simulate(args.scenario, controller=args.controller, noise=args.noise, batch=args.batch,
                                  seed=args.seed, log=True, n_ticks=args.n_ticks)
    t_sim = time.perf_counter() - t0
    t0 = time.perf_counter()
    path = replay.write_simulation(args.rrd, out, log, info, spacing=args.spacing)
    t_write = time.perf_counter() - t0
    t0 = time.perf_counter()
    if args.png:
        render(path, args.png, args.t_snap, f"{args.scenario}, {args.controller}, noise {args.noise}")
    t_png = time.perf_counter() - t0
    t_web = None
    if args.web_png:
        t_web = web_screenshot(path, args.web_png)["seconds"]
    idx, labels = replay.select_rollouts(out)
    print(f"{'step':28} {'value':>12}")
    print(f"{'simulate (incl. compile) [s]':28} {t_sim:12.1f}")
    print(f"{'ticks x rollouts':28} {info['n_ticks']:>7} x {args.batch}")
    print(f"{'write .rrd [s]':28} {t_write:12.2f}")
    print(f"{'.rrd size [MB]':28} {Path(path).stat().st_size / 1e6:12.2f}")
    if args.png:
        print(f"{'render png [s]':28} {t_png:12.2f}")
    if t_web is not None:
        print(f"{'web viewer screenshot [s]':28} {t_web:12.2f}")
    for i, lab in zip(idx, labels):
        print(f"  {lab:24} success={bool(out.success[i])} failure={int(out.failure[i])} "
              f"cob_rms={float(out.cob_rms_error[i]):.4f} m distance={float(out.distance[i]):.3f} m")
    print(f"wrote {', '.join(str(p) for p in (path, args.png, args.web_png) if p)}")


if __name__ == "__main__":
    main()
