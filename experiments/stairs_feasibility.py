"""Open-loop feasibility of the stairs scenarios and of the GPG stair options (issue 22; thesis 7.3, 7.4).

For each stairs scenario's plan (thesis GPG, ``GaitConfig()``, 48.5 kg johnny5 model) and for plans built
with the stair options: :func:`jaxwalk.gait.feasibility.check_torques`' verdict (the first refusal in
time), the worst joint's peak torque against the servo's peak (107.3 N m, hip yaw 59.5 N m), the
fastest joint against the H54 no-load speed (3.47 rad/s), and the support knee's RMS torque over
single support. Open loop only: no balance controller, no model errors, nominal servo.

    python experiments/stairs_feasibility.py > experiments/results/stairs_feasibility.txt
"""

from __future__ import annotations

import time

import numpy as np

from jaxwalk import gait, robot
from jaxwalk import scenarios as SC
from jaxwalk.gait import feasibility as F
from jaxwalk.gait import stair_options as SO
from jaxwalk.gait.generator import GaitConfig
from jaxwalk.kinematics import LEG_JOINTS

# the option sets: the 10 cm stairs feasible (found by a grid over CoB 0.63/0.66, drop 0.04-0.10,
# lead lean 0/-0.25/-0.45, lean 0/0.15, swing height from the edge, 1.5 cm approach, automatic step times)
OPTS = GaitConfig(stair_cob_drop=0.04, stair_lead_lean=-0.25, swing_cfg=gait.SwingConfig(dz_appro=0.015))
OPTS_LEAN = GaitConfig(stair_cob_drop=0.04, stair_lead_lean=-0.25, stair_lean=0.15,
                       swing_cfg=gait.SwingConfig(dz_appro=0.015))


def _options_cases():
    def st(rise, tread, n, up, extra=0.0, h=0.63):
        return gait.stairs(rise=rise, tread=tread, n_steps=n, up=up, cob_height=h, extra_step=extra, swing_height="edge",
                           validate=False)

    return [
        ("stairs_up_5cm, automatic step time only", gait.stairs(rise=0.05, tread=0.25, n_steps=3), GaitConfig(), True),
        ("stairs_up_10cm + options", st(0.10, 0.25, 3, True), OPTS, True),
        ("stairs_up_10cm + options + lean 0.15", st(0.10, 0.25, 3, True), OPTS_LEAN, True),
        ("stairs_down_10cm + options", st(0.10, 0.25, 3, False), OPTS, True),
        ("stairs_up_15cm at CoB 0.63 m, no options", st(0.15, 0.25, 2, True), GaitConfig(), False),
        ("stairs_up_15cm + options", st(0.15, 0.25, 2, True), OPTS, True),
        ("stairs_down_15cm + options", st(0.15, 0.25, 2, False), OPTS, True),
        ("stairs_human_up + options, extra 3 cm step", st(0.17, 0.28, 3, True, "auto"), OPTS, True),
        ("stairs_human_down + options, extra 3 cm step", st(0.17, 0.28, 3, False, "auto"), OPTS, True),
    ]


def row(name, plan, cfg, model, auto=False):
    t0 = time.time()
    steps = ""
    if auto:
        a = SO.auto_step_times(plan, cfg, model)
        if a.converged:
            plan, rep = a.plan, a.report
            steps = f"{np.max(plan.durations()[1:-1]):.2f} s (auto)"
        else:  # stretching to the cap only moves the CoM further ahead of the trailing foot: show 1 s steps
            rep = F.plan_torques(plan, cfg, model)
            steps = f"{np.max(plan.durations()[1:-1]):.2f} s (auto: no step time <= 4 s passes)"
    else:
        rep = F.plan_torques(plan, cfg, model)
        steps = f"{np.max(plan.durations()[1:-1]):.2f} s"
    try:
        F.check_torques(plan, report=rep)
        verdict = "feasible"
    except F.InfeasiblePlan as e:
        verdict = str(e)
    s, j, _ = rep.worst()
    unreachable = not rep.reachable.all()
    worst = f"{LEG_JOINTS[j]} {rep.peak_torque[s, j]:.0f} / {rep.limit[j]:.1f}" + (" (IK clipped)" if unreachable else "")
    jv = int(np.argmax(rep.peak_speed.max(axis=0)))
    speed = f"{rep.peak_speed[:, jv].max():.2f} ({LEG_JOINTS[jv]})"
    knee = F.support_torque(rep, "kn_p")
    return f"| {name} | {steps} | {verdict} | {worst} | {speed} | {knee:.0f} |", time.time() - t0


def main():
    model = robot.load_model("johnny5")
    print("| plan | longest step | open-loop verdict (first refusal) | worst joint: peak / servo peak [N m] "
          "| fastest joint [rad/s] (no-load 3.47) | support knee RMS [N m] |")
    print("|---|---|---|---|---|---|")
    total = 0.0
    for name, s in SC.SCENARIOS.items():
        if name.startswith(("stairs", "plateau")):
            line, dt = row(f"`{name}`", s.plan(), GaitConfig(), model)
            total += dt
            print(line, flush=True)
    for name, plan, cfg, auto in _options_cases():
        line, dt = row(name, plan, cfg, model, auto)
        total += dt
        print(line, flush=True)
    print(f"\n{total:.1f} s of CPU for the table")


if __name__ == "__main__":
    main()
