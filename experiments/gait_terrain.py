"""Thesis Fig. 7.1 and 7.3: CoB and feet trajectories on 5 cm stairs (ROBOTIS vs new GPG) and on a 5 cm plateau.

Run: JAX_PLATFORMS=cpu python experiments/gait_terrain.py
"""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxwalk.gait as G  # noqa: E402

OUT = os.path.join(os.path.dirname(__file__), "figures")
os.makedirs(OUT, exist_ok=True)


def run(plan, **kw):
    r = G.generate(plan, G.GaitConfig(**kw))
    return {k: np.asarray(v) for k, v in r._asdict().items()}


def plot(ax_t, ax_x, r, style, label):
    ax_t.plot(r["t"], r["cob_pos"][:, 2], style, color="tab:blue", label=f"CoB {label}")
    ax_t.plot(r["t"], r["rf_pos"][:, 2], style, color="tab:red", label=f"right foot {label}")
    ax_t.plot(r["t"], r["lf_pos"][:, 2], style, color="tab:green", label=f"left foot {label}")
    ax_x.plot(r["cob_pos"][:, 0], r["cob_pos"][:, 2], style, color="tab:blue")
    ax_x.plot(r["rf_pos"][:, 0], r["rf_pos"][:, 2], style, color="tab:red")
    ax_x.plot(r["lf_pos"][:, 0], r["lf_pos"][:, 2], style, color="tab:green")


def clearance(r):
    mid = 0.5 * (r["rf_pos"][:, 2] + r["lf_pos"][:, 2])
    return r["cob_pos"][:, 2] - mid


def main():
    st = G.stairs(0.05, n_steps=3, bypass=False)  # Fig. 7.1 is without bypass points
    rob = run(st, variant="robotis")
    new = run(st, variant="thesis", cob_swap=False)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6))
    plot(axs[0], axs[1], rob, "--", "ROBOTIS")
    plot(axs[0], axs[1], new, "-", "new")
    axs[0].set(xlabel="t [s]", ylabel="z [m]", title="Fig. 7.1: 5 cm stairs (dashed ROBOTIS, solid new GPG without swap)")
    axs[1].set(xlabel="x [m]", ylabel="z [m]")
    axs[0].legend(fontsize=6, ncol=2)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig7_1_stairs_5cm.png"), dpi=100)
    for name, r in (("ROBOTIS", rob), ("new", new)):
        c = clearance(r)
        print(f"Fig 7.1 {name:8s}: CoB above feet middle start {c[0]:.3f} m, end {c[-1]:.3f} m, "
              f"min {c.min():.3f} m; final CoB z {r['cob_pos'][-1, 2]:.3f} m; infeasible={bool(r['infeasible'][0])}")
    # the CoB moves parallel to the stairs: slope of CoB z vs x over the climb
    sel = (new["cob_pos"][:, 0] > 0.3) & (new["cob_pos"][:, 0] < 0.6)
    print(f"Fig 7.1 new: dz/dx of the CoB between x=0.3 and 0.6 m = {np.polyfit(new['cob_pos'][sel, 0], new['cob_pos'][sel, 2], 1)[0]:.3f} "
          f"(stairs 0.05/0.25 = 0.200)")

    pl = G.plateau(0.05, n_on=2)
    newp = run(pl, variant="thesis", cob_swap=False)
    fig, axs = plt.subplots(2, 1, figsize=(8, 6))
    plot(axs[0], axs[1], newp, "-", "new")
    for x0, x1, z in G.level_profile([0, 0.05, 0.05, 0], 0.25):
        axs[1].plot([max(x0, -0.2), min(x1, 1.0)], [z, z], "k", lw=1)
    axs[0].set(xlabel="t [s]", ylabel="z [m]", title="Fig. 7.3: 5 cm plateau, new GPG without swap (with bypass points)")
    axs[1].set(xlabel="x [m]", ylabel="z [m]")
    axs[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig7_3_plateau_5cm.png"), dpi=100)
    c = clearance(newp)
    print(f"Fig 7.3 plateau: CoB z max {newp['cob_pos'][:, 2].max():.3f} m, final {newp['cob_pos'][-1, 2]:.3f} m; "
          f"CoB above feet middle in [{c.min():.3f}, {c.max():.3f}] m; max foot z {max(newp['rf_pos'][:, 2].max(), newp['lf_pos'][:, 2].max()):.3f} m; "
          f"infeasible={bool(newp['infeasible'][0])}")


if __name__ == "__main__":
    main()
