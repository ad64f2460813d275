"""Thesis Fig. 2.6, 2.7, 6.7, 6.8: preview gains and CoM/ZMP trajectories of the ZMP preview control.

Run: JAX_PLATFORMS=cpu python experiments/gait_preview.py  (writes experiments/figures/gait_fig*.png)
"""

import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import jaxwalk.gait as G  # noqa: E402

OUT = os.path.join(os.path.dirname(__file__), "figures")
os.makedirs(OUT, exist_ok=True)


def main():
    g5, g7 = G.preview_gains(0.5), G.preview_gains(0.7)
    t = np.arange(1, 201) * 0.008
    print("Fig 2.6  H=0.5 m, Ts=8 ms, N=200, Qe=1, Qx=0, R=1e-6 (kajita weighting)")
    print(f"  Gi={g5.gi:.3f}  Gx={np.round(g5.gx, 3)}  Gp(1)={g5.gp[0]:.3f}  sum Gp={g5.gp.sum():.3f}  "
          f"|Gp(N)|/|Gp|max={abs(g5.gp[-1]) / np.abs(g5.gp).max():.2e}")
    rb = G.preview_gains(0.5, weighting="robotis", g=9.8)
    print(f"  robotis weighting (g=9.8): Gi={rb.gi:.3f}  Gx={np.round(rb.gx, 3)}")
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, g5.gp)
    ax.set(xlabel="preview time [s]", ylabel="G_p", title="Fig. 2.6: preview gain, H = 0.5 m")
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig2_6_preview_gain.png"), dpi=100)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(t, g5.gp, label="H = 0.5 m")
    ax.plot(t, g7.gp, label="H = 0.7 m")
    ax.set(xlabel="preview time [s]", ylabel="G_p", title="Fig. 6.7: preview gain vs H_com")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig6_7_preview_gain_hcom.png"), dpi=100)
    print(f"Fig 6.7  Gp(1): H=0.5 {g5.gp[0]:.1f}, H=0.7 {g7.gp[0]:.1f};  Gp at 0.8 s: {g5.gp[99]:.2f} vs {g7.gp[99]:.2f}")

    plan = G.straight_walk(6)
    refs = {}
    for h in (0.5, 0.7):
        cfg = G.GaitConfig(variant="thesis", h_com=h, cob_offset=(0.0, 0.0))
        refs[h] = G.generate(plan, cfg)
    r = refs[0.5]
    com = np.asarray(r.cob_pos)
    zr, zm = np.asarray(r.zmp_ref), np.asarray(r.zmp_model)
    ssp = (np.asarray(r.t) > np.asarray(r.ssp_start) + 0.1) & (np.asarray(r.t) < np.asarray(r.ssp_end) - 0.1) & (np.asarray(r.moving_foot) != 0)
    print(f"Fig 2.7  default walk (6 steps, 0.1 m, 1 s, DSP 0.2), H=0.5: max|ZMP-ZMP_ref| inner SSP = "
          f"{1000 * np.abs(zm - zr)[ssp].max():.2f} mm, overall {1000 * np.abs(zm - zr).max():.2f} mm")
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(zr[:, 0], zr[:, 1], "k--", label="ZMP reference")
    ax.plot(zm[:, 0], zm[:, 1], label="ZMP (cart-table)")
    ax.plot(com[:, 0], com[:, 1], label="CoM")
    for f, c in ((plan.rf, "tab:red"), (plan.lf, "tab:green")):
        for p in f:
            ax.add_patch(plt.Rectangle((p[0] - 0.11, p[1] - 0.075), 0.22, 0.15, fill=False, color=c, lw=0.6))
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Fig. 2.7: ZMP preview control, H = 0.5 m", aspect="equal")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig2_7_com_zmp.png"), dpi=100)

    fig, axs = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for h, rr in refs.items():
        c = np.asarray(rr.cob_pos)
        tt = np.asarray(rr.t)
        axs[0].plot(tt, c[:, 0], label=f"H = {h} m")
        axs[1].plot(tt, c[:, 1], label=f"H = {h} m")
        sup_y = np.where(np.asarray(rr.moving_foot) == 1, np.asarray(rr.lf_pos)[:, 1], np.asarray(rr.rf_pos)[:, 1])
        sel = (np.asarray(rr.moving_foot) != 0) & (tt > np.asarray(rr.ssp_start)) & (tt < np.asarray(rr.ssp_end))
        k = np.argmin(np.abs(tt - 3.0))
        print(f"Fig 6.8  H={h}: min |y_CoM - y_support| in SSP = {np.abs(c[sel, 1] - sup_y[sel]).min() * 1000:.1f} mm, "
              f"x_CoM at t=3.0 s = {c[k, 0]:.4f} m, max |y_CoM| = {np.abs(c[:, 1]).max() * 1000:.1f} mm")
    axs[0].plot(tt, np.asarray(refs[0.5].zmp_ref)[:, 0], "k--", lw=0.7, label="ZMP ref")
    axs[1].plot(tt, np.asarray(refs[0.5].zmp_ref)[:, 1], "k--", lw=0.7)
    axs[0].set(ylabel="x [m]", title="Fig. 6.8: CoM vs H_com")
    axs[1].set(ylabel="y [m]", xlabel="t [s]")
    axs[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(OUT, "gait_fig6_8_com_hcom.png"), dpi=100)


if __name__ == "__main__":
    main()
