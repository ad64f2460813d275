"""Scenario library named after the thesis experiments (host side, NumPy).

A scenario is a footstep plan (:mod:`jaxwalk.gait`), the terrain it was planned for
(:mod:`jaxwalk.terrain` parameters), a vertical offset of the start (stairs down start on a
landing) and deterministic pushes (``stand_push``, thesis Sec. 6.4.3). Faults, model errors and
random pushes come on top from the randomisation spec (:mod:`jaxwalk.randomize`).
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import numpy as np

from jaxwalk import gait
from jaxwalk import terrain as T
from jaxwalk.gait.stair_options import auto_step_times


class ScenarioDef(NamedTuple):
    name: str
    description: str
    plan: Callable[[], "gait.FootstepPlan"]
    terrain: Callable[[], "T.TerrainParams"]
    z0: float = 0.0  # m, height of the start stance above the floor
    pushes: tuple = ()  # ((t [s], duration [s], (Fx, Fy, Fz) [N]), ...) on the pelvis
    # open-loop verdict of jaxwalk.gait.feasibility.check_torques on the plan with GaitConfig() (thesis
    # GPG, nominal 48.5 kg model): "" = feasible, else its refusal. Checked by tests/test_gait_feasibility.py.
    # Not a closed-loop result: the simulator runs the plan either way (FAIL_INFEASIBLE covers check_plan).
    feasibility: str = ""


def _flat():
    return T.terrain_params("flat")


# The automatically timed stairs (issue 22 item 1; thesis 7.3 "the step duration should be computed by the
# GPG"): every swing stretched by jaxwalk.gait.stair_options.auto_step_times until the planned joint speeds
# stay under 0.8 x the H54 no-load speed and the torques under the servo peak, for the GPG options the plan
# is timed with. 10 cm also takes the swing height from the stair edge and a 1.5 cm vertical approach
# (assumption, the thesis' Table E.3 has 3 cm: 3.15a then lifts the lead foot to rise + 6 cm and its hip
# pitch past the URDF limit) and is timed with a 4 cm CoB drop and a -0.25 rad lead lean, the set of
# experiments/stairs_feasibility.py that passes the open-loop check. A job walking them should start its
# gait.* options there (the timing holds for those options; other values are the closed loop's to judge).
AUTO_TIMING_OPTIONS = {"stairs_up_5cm_auto": {}, "stairs_up_10cm_auto": {"stair_cob_drop": 0.04, "stair_lead_lean": -0.25}}


@functools.lru_cache(maxsize=None)
def _auto_timed(name: str):
    if name == "stairs_up_5cm_auto":
        plan = gait.stairs(rise=0.05, tread=0.25, n_steps=3)
    else:
        plan = gait.stairs(rise=0.10, tread=0.25, n_steps=3, swing_height="edge", approach=0.015, validate=False)
    a = auto_step_times(plan, gait.GaitConfig(variant="thesis", **AUTO_TIMING_OPTIONS[name]))  # MuJoCo inside
    if not a.converged:
        raise RuntimeError(f"{name}: auto_step_times did not converge")
    return gait.validate_plan(a.plan)


def _stairs_down(rise, n, tread=0.25):
    # up-then-down stairs whose descending edges sit at (k + 1/2) tread, k = 0..n-1, the robot
    # starting on the top landing (z0 = n rise) as gait.stairs(up=False) plans it.
    top = 1.5
    return T.terrain_params("stairs", rise=rise, tread=tread, n_steps=n, descend=1,
                            start_x=tread / 2 - top - (n - 1) * tread, top_length=top)


def _stairs_up(rise, n, tread=0.25):
    return T.terrain_params("stairs", rise=rise, tread=tread, n_steps=n, start_x=tread / 2, top_length=1.0)


def _shift_plan(plan, dz):
    rf, lf = np.array(plan.rf, float), np.array(plan.lf, float)
    rf[:, 2] += dz
    lf[:, 2] += dz
    bp = np.array(plan.bypass, float)
    bp[..., 1] += dz
    return plan._replace(rf=rf, lf=lf, bypass=bp)


def _rough_plan(max_height=0.02, seed=0, min_height=0.0):
    """Default-length walk over rough blocks: each foothold at the block height under the sole centre."""
    tp = _rough_terrain(max_height, seed, min_height)
    ter = T.make_terrain(tp)
    plan = gait.straight_walk(n_steps=10, length=0.1, validate=False)
    rf, lf = np.array(plan.rf, float), np.array(plan.lf, float)
    for f, off in ((rf, -T.SOLE_LATERAL_OFFSET), (lf, T.SOLE_LATERAL_OFFSET)):
        f[:, 2] = [float(T.height_at(ter, x, y + off)) for x, y in f[:, :2]]
    plan = plan._replace(rf=rf, lf=lf)
    gait.validate_plan(plan)
    return plan


def _rough_terrain(max_height=0.02, seed=0, min_height=0.0):
    rng = np.random.default_rng(seed)
    return T.terrain_params("rough", start_x=0.2, block_length=0.3, block_width=0.25, n_rows=4,
                            block_heights=rng.uniform(min_height, max_height, T.N_BOXES))


# harder held-out walks (issue 17 item 6): flat default_gait cannot rank gain sets (open loop walks it).
# Pushes in mid single support of step 3 (forward, t = 4.1 s) and step 6 (sideways to the left, 7.1 s),
# 0.2 s each; default_gait's steps run [1.6 + k, 2.6 + k] s.
WALK_PUSH_FORCES = (40.0, 80.0, 120.0)  # N: 8, 16, 24 N s on 48.5 kg = 0.16-0.49 m/s
BOARDS_SEED = 7
SLOPE_5DEG = float(np.tan(np.deg2rad(5.0)))


def _boards_plan():
    return _rough_plan(0.02, BOARDS_SEED, min_height=0.01)


def _boards_terrain():
    return _rough_terrain(0.02, BOARDS_SEED, min_height=0.01)


def _walk_push(force: float) -> ScenarioDef:
    return ScenarioDef(f"walk_push_{force:.0f}N", f"default_gait pushed {force:.0f} N forward at 4.1 s and sideways at "
                       "7.1 s, 0.2 s each (mid single support)", lambda: gait.straight_walk(n_steps=10, length=0.1),
                       _flat, pushes=((4.1, 0.2, (force, 0.0, 0.0)), (7.1, 0.2, (0.0, force, 0.0))))


# Open-loop verdicts of jaxwalk.gait.feasibility.check_torques (GaitConfig(), johnny5): ScenarioDef.feasibility
# (tests/test_gait_feasibility.py keeps them true). Refreshed by hand when the model or the GPG changes.
OPEN_LOOP = {
    "stairs_up_10cm": ("step 2 (right support, t 2.7 s): "
        "the left foot is out of the leg's reach (hip-to-ankle 0.610 m > 0.600 m)"),
    "stairs_up_10cm_auto": ("step 2 (right support, t 3.4 s): "  # with its options (AUTO_TIMING_OPTIONS): feasible
        "the left foot is out of the leg's reach (hip-to-ankle 0.619 m > 0.600 m)"),
    "stairs_up_15cm": ("step 1 (left support, t 2.2 s): "
        "r_leg_hip_p at 1.54 rad leaves its URDF limit 1.2566 rad"),
    "stairs_down_10cm": ("step 1 (left support, t 2.3 s): "
        "the right foot is out of the leg's reach (hip-to-ankle 0.615 m > 0.600 m)"),
    "stairs_down_15cm": ("step 1 (left support, t 2.3 s): "
        "the right foot is out of the leg's reach (hip-to-ankle 0.604 m > 0.600 m)"),
    "stairs_up_15cm_3": ("step 1 (left support, t 2.2 s): "
        "r_leg_hip_p at 1.54 rad leaves its URDF limit 1.2566 rad"),
    "stairs_human_up": ("step 2 (right support, t 3.6 s): "
        "r_leg_kn_p needs 113.7 N m > peak 107.3 N m"),
    "stairs_human_down": ("step 3 (left support, t 4.3 s): "
        "the right foot is out of the leg's reach (hip-to-ankle 0.618 m > 0.600 m)"),
}


SCENARIOS = {s.name: s for s in (
    ScenarioDef("stand", "stand 6 s in the initial pose", lambda: gait.stand(6.0), _flat),
    ScenarioDef("stand_push", "stand 8 s, pushed 40 N forward (t = 2 s) and 40 N sideways (t = 5 s) for 0.2 s "
                "(thesis 6.4.3)", lambda: gait.stand(8.0), _flat,
                pushes=((2.0, 0.2, (40.0, 0.0, 0.0)), (5.0, 0.2, (0.0, 40.0, 0.0)))),
    ScenarioDef("walk_in_place", "10 steps in place, 1.0 s, DSP 0.2", lambda: gait.walk_in_place(n_steps=10), _flat),
    ScenarioDef("short_walk", "4 steps of 0.1 m, 1.0 s, DSP 0.2, 1 s start/end (tests, quick jobs)",
                lambda: gait.straight_walk(n_steps=4, length=0.1, step_time=1.0, dsp_ratio=0.2, start_end_time=1.0),
                _flat),
    ScenarioDef("default_gait", "ROBOTIS default gait: 10 steps of 0.1 m, 1.0 s, DSP 0.2",
                lambda: gait.straight_walk(n_steps=10, length=0.1, step_time=1.0, dsp_ratio=0.2), _flat),
    ScenarioDef("big_steps", "8 steps of 0.25 m, 1.2 s, DSP 0.2",
                lambda: gait.straight_walk(n_steps=8, length=0.25, step_time=1.2, dsp_ratio=0.2), _flat),
    ScenarioDef("stairs_up_5cm", "3 stairs up, 5 cm rise, 25 cm tread (thesis Fig. 7.1)",
                lambda: gait.stairs(rise=0.05, tread=0.25, n_steps=3),
                lambda: T.terrain_params("stairs", rise=0.05, tread=0.25, n_steps=3, start_x=0.125, top_length=1.0)),
    ScenarioDef("stairs_down_5cm", "3 stairs down, 5 cm rise, 25 cm tread",
                lambda: _shift_plan(gait.stairs(rise=0.05, tread=0.25, n_steps=3, up=False), 0.15),
                lambda: _stairs_down(0.05, 3), z0=0.15),
    ScenarioDef("stairs_up_10cm", "3 stairs up, 10 cm rise, 25 cm tread (thesis 7.4)",
                lambda: gait.stairs(rise=0.10, tread=0.25, n_steps=3),
                lambda: T.terrain_params("stairs", rise=0.10, tread=0.25, n_steps=3, start_x=0.125, top_length=1.0),
                feasibility=OPEN_LOOP["stairs_up_10cm"]),
    ScenarioDef("stairs_up_5cm_auto", "stairs_up_5cm with automatic step times (thesis 7.3; 1.5-1.6 s swings)",
                lambda: _auto_timed("stairs_up_5cm_auto"), lambda: _stairs_up(0.05, 3)),
    ScenarioDef("stairs_up_10cm_auto", "stairs_up_10cm with automatic step times, swing height from the edge and a "
                "1.5 cm approach (timed for a 4 cm CoB drop, -0.25 rad lead lean)",
                lambda: _auto_timed("stairs_up_10cm_auto"), lambda: _stairs_up(0.10, 3),
                feasibility=OPEN_LOOP["stairs_up_10cm_auto"]),
    ScenarioDef("stairs_up_15cm", "2 stairs up, 15 cm rise, 25 cm tread, CoB lowered to 0.58 m (thesis 7.4)",
                lambda: gait.stairs(rise=0.15, tread=0.25, n_steps=2, cob_height=0.58),
                lambda: T.terrain_params("stairs", rise=0.15, tread=0.25, n_steps=2, start_x=0.125, top_length=1.0),
                feasibility=OPEN_LOOP["stairs_up_15cm"]),
    # issue 22 item 2: down 10 / 15 cm, three 15 cm stairs, human stairs (17 x 28 cm, thesis 7.4 footnote).
    # The 15 cm and human plans lower the CoB to 0.58 m as stairs_up_15cm does (at 0.63 m the step-end
    # check refuses them: the trailing leg is out of reach); the human ones add the thesis' 3 cm step
    # on each tread (extra_step="auto": every climb stays at 25 cm).
    ScenarioDef("stairs_down_10cm", "3 stairs down, 10 cm rise, 25 cm tread",
                lambda: _shift_plan(gait.stairs(rise=0.10, tread=0.25, n_steps=3, up=False), 0.30),
                lambda: _stairs_down(0.10, 3), z0=0.30,
                feasibility=OPEN_LOOP["stairs_down_10cm"]),
    ScenarioDef("stairs_down_15cm", "2 stairs down, 15 cm rise, 25 cm tread, CoB lowered to 0.58 m",
                lambda: _shift_plan(gait.stairs(rise=0.15, tread=0.25, n_steps=2, up=False, cob_height=0.58), 0.30),
                lambda: _stairs_down(0.15, 2), z0=0.30,
                feasibility=OPEN_LOOP["stairs_down_15cm"]),
    ScenarioDef("stairs_up_15cm_3", "3 stairs up, 15 cm rise, 25 cm tread, CoB lowered to 0.58 m",
                lambda: gait.stairs(rise=0.15, tread=0.25, n_steps=3, cob_height=0.58), lambda: _stairs_up(0.15, 3),
                feasibility=OPEN_LOOP["stairs_up_15cm_3"]),
    ScenarioDef("stairs_human_up", "3 human stairs up, 17 cm rise, 28 cm tread, CoB 0.58 m, an extra 3 cm step "
                "on each tread (thesis 7.4)",
                lambda: gait.stairs(rise=0.17, tread=0.28, n_steps=3, cob_height=0.58, extra_step="auto"),
                lambda: _stairs_up(0.17, 3, 0.28),
                feasibility=OPEN_LOOP["stairs_human_up"]),
    ScenarioDef("stairs_human_down", "3 human stairs down, 17 cm rise, 28 cm tread, CoB 0.58 m, an extra 3 cm "
                "step on each tread",
                lambda: _shift_plan(gait.stairs(rise=0.17, tread=0.28, n_steps=3, up=False, cob_height=0.58,
                                                extra_step="auto"), 0.51),
                lambda: _stairs_down(0.17, 3, 0.28), z0=0.51,
                feasibility=OPEN_LOOP["stairs_human_down"]),
    ScenarioDef("plateau_5cm", "onto a 5 cm plateau and down again (thesis Fig. 7.3)",
                lambda: gait.plateau(height=0.05, n_on=2, tread=0.25),
                lambda: T.terrain_params("plateau", rise=0.05, tread=0.25, start_x=0.125, top_length=0.5)),
    ScenarioDef("slope_10pct", "8 steps of 0.1 m onto a 10 % ramp",
                lambda: gait.slope(grade=0.1, n_steps=8, length=0.1, ramp_start=0.12),
                lambda: T.terrain_params("slope", grade=0.1, slope_length=2.0, start_x=0.12, top_length=1.0)),
    ScenarioDef("rough_2cm", "10 steps of 0.1 m over blocks up to 2 cm high", _rough_plan, _rough_terrain),
    ScenarioDef("boards_2cm", "10 steps of 0.1 m over boards 1-2 cm high under the footholds (held-out)",
                _boards_plan, _boards_terrain),
    ScenarioDef("slope_5deg", "8 steps of 0.1 m onto a 5 deg ramp (held-out)",
                lambda: gait.slope(grade=SLOPE_5DEG, n_steps=8, length=0.1, ramp_start=0.12),
                lambda: T.terrain_params("slope", grade=SLOPE_5DEG, slope_length=2.0, start_x=0.12, top_length=1.0)),
    *(_walk_push(f) for f in WALK_PUSH_FORCES),
)}


def get(name: str) -> ScenarioDef:
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {sorted(SCENARIOS)}")
    return SCENARIOS[name]


def push_record(pushes, max_pushes: int):
    """(t, duration, force, height) arrays of ``max_pushes`` slots for :class:`jaxwalk.randomize.Pushes`."""
    if len(pushes) > max_pushes:
        raise ValueError(f"{len(pushes)} pushes > {max_pushes} push slots")
    t = np.full(max_pushes, 1e9)
    dur = np.zeros(max_pushes)
    force = np.zeros((max_pushes, 3))
    for i, (t0, d, f) in enumerate(pushes):
        t[i], dur[i], force[i] = t0, d, f
    return t, dur, force, np.zeros(max_pushes)
