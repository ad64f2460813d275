"""Thesis Fig. 3.9-3.13: swing-foot trajectories (flat, step up/down, 15 cm stairs with bypass points)
and the per-step cost of bypass-point handling (thesis: <= 0.07 ms in C++).

Run: JAX_PLATFORMS=cpu python experiments/gait_swing.py
"""

import os
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jaxwalk.gait import swing as sw  # noqa: E402

OUT = os.path.join(os.path.dirname(__file__), "figures")
os.makedirs(OUT, exist_ok=True)
CFG = sw.SwingConfig()
T0, T1 = 0.1, 0.9  # SSP of the default step (1 s, DSP 0.2)
NOBP = (np.zeros((0, 2)), np.zeros((0,), bool))


def traj(length, z_end, bp=None, valid=None):
    bp, valid = (NOBP if bp is None else (np.asarray(bp, float), np.asarray(valid, bool)))
    p = sw.plan_swing(T0, T1, 0.0, z_end, length, 0.1, bp, valid, CFG)
    t = np.linspace(0.0, 1.0, 1001)
    pose = sw.improved_swing_pose(t, p, np.array([0, -0.093, 0, 0, 0, 0.0]), np.array([length, -0.093, z_end, 0, 0, 0.0]), CFG)
    return p, t, pose


def main():
    print(f"Table E.3: dT_appro={CFG.dt_appro} s, dZ_appro={CFG.dz_appro} m, dZ_min=0.10 m, dZ_max={CFG.dz_max} m, "
          f"V_max={CFG.v_max:.3f} m/s, A_appro={CFG.a_appro:.3f} m/s^2")
    p, t, pose = traj(0.2, 0.0)
    rob = sw.robotis_swing_pose(t, T0, T1, np.zeros(6), np.array([0.2, 0, 0, 0, 0, 0.0]), 0.1)
    zd = np.gradient(pose[:, 2], t)
    app = t >= p.t_appro
    print(f"Fig 3.9/3.10 flat 0.2 m: z_max={float(p.z_max):.3f} t_max,start={float(p.t_ms):.3f} t_max,end={float(p.t_me):.3f} "
          f"t_appro={float(p.t_appro):.3f} s; max|zdot| in approach={np.abs(zd[app]).max():.3f} m/s; "
          f"x moves in approach: {np.ptp(pose[app, 0]):.1e} m")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for i, n in enumerate("xyz"):
        ax.plot(t, pose[:, i] - (pose[0, i] if n == "y" else 0), label=n)
    ax.axvline(float(p.t_appro), color="k", lw=0.5, ls=":")
    ax.set(xlabel="t [s]", ylabel="[m]", title="Fig. 3.9: new swing trajectory, flat ground")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig3_9_swing_xyz.png"), dpi=100)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(rob[:, 0], rob[:, 2], "--", label="ROBOTIS")
    ax.plot(pose[:, 0], pose[:, 2], label="vertical landing")
    ax.set(xlabel="x [m]", ylabel="z [m]", title="Fig. 3.10: swing trajectory in x-z", aspect="equal")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig3_10_swing_xz.png"), dpi=100)

    fig, axs = plt.subplots(1, 2, figsize=(9, 3.5))
    for ax, dz in zip(axs, (0.1, -0.1)):
        p, t, pose = traj(0.25, dz)
        ax.plot(t, pose[:, 2])
        for tt, lab in ((p.t_ms, "t_max,start"), (p.t_me, "t_max,end"), (p.t_appro, "t_appro")):
            ax.axvline(float(tt), color="k", lw=0.5, ls=":")
        ax.set(xlabel="t [s]", ylabel="z [m]", title=f"Fig. 3.11: step {'up' if dz > 0 else 'down'} 10 cm")
        print(f"Fig 3.11 step {'up' if dz > 0 else 'down'} 10 cm: z_max={float(p.z_max):.3f} m, t_max,end moved by "
              f"{float(p.t_me - 0.5 * (p.t_start + p.t_appro)) * 1000:.1f} ms (Appendix B)")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig3_11_swing_z_updown.png"), dpi=100)

    # Fig. 3.12: landing polynomials of order n on [t_appro, t_end], z = z_end + dZ*u^n, u = (t_end - t)/dT_appro:
    # convex, decreasing, z(t_appro) = z_appro (3.9), z(t_end) = z_end, zdot(t_end) = 0 (n >= 2), zddot(t_end) = 0
    # (n >= 3); zdot(t_appro) = -n dZ/dT, smallest for the quadratic (3.7) -> V_max (3.10). The library z (swing_z,
    # flat 0.2 m step) is overlaid to check it is that quadratic. Extra curve (not in the thesis): the convex quartic
    # 2u^3 - u^4 meets all four BCs of (3.8), which the quadratic does not (its zddot(t_end) = A_appro), with the same
    # zdot(t_appro) as the quadratic. The monomials and that quartic are computed here; the library has no such function.
    p, _, _ = traj(0.2, 0.0)
    dT, dZ, te, ze = CFG.dt_appro, CFG.dz_appro, float(p.t_end), float(p.z_end)
    tt = np.linspace(te - dT, te, 161)
    u = (te - tt) / dT
    lib = sw.swing_z(tt[:-1], p, CFG)  # t < t_end: phase 4
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.5))
    curves = {f"order {n}": (u**n, n * u ** (n - 1)) for n in (2, 3, 4, 5)}
    curves["quartic 2u³-u⁴"] = (2 * u**3 - u**4, 6 * u**2 - 4 * u**3)
    for lab, (f, fp) in curves.items():
        ls = "--" if "quartic" in lab else "-"
        axs[0].plot(tt, ze + dZ * f, ls, label=lab)
        axs[1].plot(tt, -dZ / dT * fp, ls, label=lab)
    axs[0].plot(tt[:-1:10], lib[0][::10], "k.", ms=4, label="jaxwalk swing_z")
    axs[1].plot(tt[:-1:10], lib[1][::10], "k.", ms=4)
    axs[1].axhline(-CFG.v_max, color="k", lw=0.5, ls=":")
    axs[0].set(xlabel="t [s]", ylabel="z [m]", title="Fig. 3.12: landing polynomials")
    axs[1].set(xlabel="t [s]", ylabel="zdot [m/s]", title="vertical velocity (dotted: -V_max)")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig3_12_landing_orders.png"), dpi=100)
    quad = ze + dZ * u[:-1] ** 2
    print(f"Fig 3.12 landing (dZ_appro={dZ} m, dT_appro={dT} s): zdot(t_appro) = "
          + ", ".join(f"{-n * dZ / dT:.3f} (order {n})" for n in (2, 3, 4, 5))
          + f", {-2 * dZ / dT:.3f} (quartic 2u^3-u^4) m/s; library: zdot(t_appro)={float(lib[1][0]):.3f} m/s "
          f"(-V_max={-CFG.v_max:.3f}), max|z-quadratic|={np.abs(lib[0] - quad).max():.1e} m, "
          f"zddot(t_end-)={float(lib[2][-1]):.3f} m/s^2 (=A_appro {CFG.a_appro:.3f}, not 0 as (3.8) states)")

    # Fig. 3.13: 15 cm stairs, tread 0.25 m; bypass points for the toe (up) / heel (down), margins 1 cm / 2 cm
    fig, axs = plt.subplots(1, 2, figsize=(10, 3.8))
    cases = {"up": (0.15, [[0.005, 0.17], [0.245, 0.17]], [True, True]),
             "down": (-0.15, [[0.245, 0.02], [0, 0]], [True, False])}
    for ax, (name, (dz, bp, v)) in zip(axs, cases.items()):
        p0, t, nom = traj(0.25, dz)
        p, t, pose = traj(0.25, dz, bp, v)
        off = 0.11 if name == "up" else -0.11
        ax.plot(nom[:, 0], nom[:, 2], ":", label="nominal")
        ax.plot(pose[:, 0], pose[:, 2], label="with bypass points")
        ax.plot(pose[:, 0] + off, pose[:, 2], "--", lw=0.8, label="foot " + ("front" if name == "up" else "back"))
        b = np.array(bp)[np.array(v)]
        ax.plot(b[:, 0], b[:, 1], "kx")
        edge = 0.125
        lo, hi = (0.0, 0.15) if name == "up" else (0.0, -0.15)
        ax.plot([-0.15, edge, edge, 0.45], [lo, lo, hi, hi] if name == "up" else [0, 0, -0.15, -0.15], "k", lw=1)
        ax.set(xlabel="x [m]", ylabel="z [m]", title=f"Fig. 3.13: 15 cm stair, step {name}", aspect="equal")
        ax.legend(fontsize=7)
        print(f"Fig 3.13 {name}: feasible={bool(p.feasible)} z_max={float(p.z_max):.3f} t_xyrpy={float(p.t_xy):.3f} "
              f"t_max,start={float(p.t_ms):.3f} t_max,end={float(p.t_me):.3f} (nominal {float(p0.t_ms):.3f}/{float(p0.t_me):.3f})")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig3_13_stairs_bypass.png"), dpi=100)

    # cost of the bypass handling per step: NumPy (host) and jitted JAX (CPU), one step, 2 bypass points
    import jax
    import jax.numpy as jnp

    bp, v = np.array([[0.005, 0.25], [0.245, 0.17]]), np.array([True, True])  # thesis worst case: 25 cm, 5 mm
    args = (T0, T1, 0.0, 0.15, 0.25, 0.1)

    def bench(f, n=20):
        f()
        t0 = time.perf_counter()
        for _ in range(n):
            f()
        return (time.perf_counter() - t0) / n * 1e3

    np_nom = bench(lambda: sw.plan_swing(*args, *NOBP, CFG))
    np_bp = bench(lambda: sw.plan_swing(*args, bp, v, CFG))
    jf = jax.jit(lambda b, vv: sw.plan_swing(*args, b, vv, CFG))
    jn = jax.jit(lambda b, vv: sw.plan_swing(*args, b[:0], vv[:0], CFG))
    jbp, jv = jnp.asarray(bp, jnp.float32), jnp.asarray(v)
    j_bp = bench(lambda: jax.block_until_ready(jf(jbp, jv)), 200)
    j_nom = bench(lambda: jax.block_until_ready(jn(jbp, jv)), 200)
    jb = jax.jit(jax.vmap(lambda b, vv: sw.plan_swing(*args, b, vv, CFG)))
    B = 1000
    bb, vb = jnp.broadcast_to(jbp, (B, 2, 2)), jnp.broadcast_to(jv, (B, 2))
    j_batch = bench(lambda: jax.block_until_ready(jb(bb, vb)), 10) / B
    print("\nPer-step swing planning cost [ms] (thesis: bypass handling <= 0.07 ms in C++)")
    print(f"{'backend':<28}{'nominal':>10}{'2 bypass':>10}{'bypass extra':>14}")
    print(f"{'NumPy (host, float64)':<28}{np_nom:>10.3f}{np_bp:>10.3f}{np_bp - np_nom:>14.3f}")
    print(f"{'JAX jit CPU (1 step)':<28}{j_nom:>10.3f}{j_bp:>10.3f}{j_bp - j_nom:>14.3f}")
    print(f"{'JAX jit CPU vmap/1000 steps':<28}{'':>10}{j_batch:>10.4f}")


if __name__ == "__main__":
    main()
