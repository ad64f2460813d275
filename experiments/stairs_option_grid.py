"""The grid behind the README's "no option set passes 15 cm": every combination of CoB height, stair_cob_drop,
stair_lead_lean and stair_lean (swing height from the edge, 1.5 cm approach, automatic step times) on the
10 / 15 cm and human stairs, up and down; one line per combination with the open-loop verdict.

    python experiments/stairs_option_grid.py up10 dn10 up15 dn15 hup hdn \
        > experiments/results/stairs_option_grid.txt      # ~10 min of one CPU core per 3 cases

Columns: case, cob_height, stair_cob_drop, stair_lead_lean, stair_lean, dz_appro, auto_step_times
converged, longest step [s] | verdict | worst torque / peak ratio (not meaningful after an IK clip).
"""
import itertools
import sys

import numpy as np

from jaxwalk import gait, robot
from jaxwalk.gait import feasibility as F
from jaxwalk.gait import stair_options as SO
from jaxwalk.gait import swing as sw
from jaxwalk.gait.generator import GaitConfig

m = robot.load_model("johnny5")
cases = dict(up10=(0.10, 0.25, 3, True, 0.0), dn10=(0.10, 0.25, 3, False, 0.0), up15=(0.15, 0.25, 2, True, 0.0),
             dn15=(0.15, 0.25, 2, False, 0.0), hup=(0.17, 0.28, 3, True, "auto"), hdn=(0.17, 0.28, 3, False, "auto"))
for name in sys.argv[1:]:
    rise, tread, n, up, e = cases[name]
    for h, drop, lead, lean, dza in itertools.product((0.63, 0.66), (0.04, 0.07, 0.10), (0.0, -0.25, -0.45), (0.0, 0.15), (0.015,)):
        p = gait.stairs(rise=rise, tread=tread, n_steps=n, up=up, cob_height=h, validate=False, extra_step=e, swing_height="edge")
        cfg = GaitConfig(stair_cob_drop=drop, stair_lean=lean, stair_lead_lean=lead, swing_cfg=sw.SwingConfig(dz_appro=dza))
        a = SO.auto_step_times(p, cfg, m, iterations=5)
        try:
            F.check_torques(a.plan, report=a.report)
            msg = "OK"
        except F.InfeasiblePlan as ex:
            msg = str(ex)
        print(name, h, drop, lead, lean, dza, a.converged, np.round(a.plan.durations()[1:-1].max(), 2), "|", msg, "|", np.round(a.report.worst()[2], 2), flush=True)
