"""Stair options of the GPG (thesis 7.3, 7.4, 8.2) and the torque feasibility of a plan (NumPy + MuJoCo C).

Inverse dynamics of the planned motion (:mod:`jaxwalk.gait.feasibility`) is checked against a case
computed another way: the servos holding the initial pose in a MuJoCo C simulation (contacts, soft
constraints, servo sag) give the knee and hip pitch torques of standing.
"""

import re

import mujoco
import numpy as np
import pytest

from jaxwalk import gait, robot
from jaxwalk import scenarios as SC
from jaxwalk.gait import feasibility as F
from jaxwalk.gait.numpy_generator import generate_numpy
from jaxwalk.kinematics import LEG_JOINTS

REFUSAL = re.compile(r"^step (\d+) \((right|left|double) support, t [\d.]+ s\): (\w+) needs ([\d.]+) N m "
                     r"> peak ([\d.]+) N m$")


@pytest.fixture(scope="module")
def model():
    return robot.load_model("johnny5")


def test_planned_motion_recovers_the_planned_feet_and_the_base_balances(model):
    """FK of the IK'd qpos puts MuJoCo's sole sites on the planned feet; the ground wrench absorbs the base rows."""
    plan = SC.get("stairs_up_5cm").plan()
    ref = generate_numpy(plan)
    qpos, ok, _, _ = F.planned_qpos(model, ref)
    assert ok.all()
    d = mujoco.MjData(model)
    for k in range(0, qpos.shape[0], 5):
        d.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, d)
        np.testing.assert_allclose(d.site_xpos[model.site("r_sole").id], ref.rf_pos[k], atol=1e-9)
        np.testing.assert_allclose(d.site_xpos[model.site("l_sole").id], ref.lf_pos[k], atol=1e-9)
    rep = F.plan_torques(plan, model=model)
    assert rep.base_residual < 1e-8
    np.testing.assert_allclose(rep.foot_share.sum(axis=1), 1.0)


def test_standing_torques_match_a_mujoco_simulation_of_the_servos_holding_the_pose(model):
    """Static check: after 3 s of the position servos holding the initial pose on the floor (MuJoCo C,
    contacts), the knee and hip pitch actuator torques equal the inverse dynamics' within 1.5 N m (the
    servos sag ~3 mrad under the load; the lateral split between the feet is statically indeterminate,
    so hip/ankle roll are not compared). Knee ~30 N m per leg in double support."""
    rep = F.plan_torques(gait.stand(1.0), model=model)
    tau = rep.tau[rep.t.shape[0] // 2]
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("init").id)
    for _ in range(int(round(3.0 / model.opt.timestep))):
        mujoco.mj_step(model, d)
    act = np.array(d.actuator_force[:12])
    for name in ("r_leg_kn_p", "l_leg_kn_p", "r_leg_hip_p", "l_leg_hip_p"):
        i = LEG_JOINTS.index(name)
        assert abs(tau[i] - act[i]) < 1.5, (name, tau[i], act[i])
    assert 25.0 < abs(tau[3]) < 35.0


def test_refusal_names_the_step_support_and_joint(model):
    """A plan that needs more than a servo's peak torque is refused before it runs, naming the step, its
    support, the time, the joint, the torque it needs and the limit."""
    plan = gait.straight_walk(n_steps=4, length=0.1)
    rep = F.plan_torques(plan, model=model)
    limit = rep.limit.copy()
    limit[[3, 9]] = 60.0  # knees: single support of the 48.5 kg robot needs ~75 N m
    with pytest.raises(F.InfeasiblePlan) as e:
        F.check_torques(plan, model=model, limit=limit)
    m = REFUSAL.match(str(e.value))
    assert m, str(e.value)
    step, sup, joint = int(m.group(1)), m.group(2), m.group(3)
    assert joint in ("r_leg_kn_p", "l_leg_kn_p") and e.value.joint == joint and e.value.step == step
    assert float(m.group(5)) == 60.0 and float(m.group(4)) > 60.0
    assert sup == ("left" if plan.moving_foot[step] == 1 else "right")  # support = the foot not swinging
    first = int(np.flatnonzero(np.any(rep.peak_torque > limit, axis=1))[0])
    assert step == first
    F.check_torques(plan, report=rep)  # with the real peak torques the flat walk passes


def test_unreachable_and_joint_limit_refusals_name_step_and_leg(model):
    with pytest.raises(F.InfeasiblePlan, match=r"^step 2 \(right support, t [\d.]+ s\): the left foot is out of the "
                       r"leg's reach \(hip-to-ankle 0\.6\d\d m > 0\.600 m\)$") as e:
        F.check_torques(SC.get("stairs_up_10cm").plan(), model=model)
    assert e.value.kind == "reach" and e.value.needed > e.value.limit
    with pytest.raises(F.InfeasiblePlan, match=r"^step 1 \(left support, t [\d.]+ s\): r_leg_hip_p at 1\.\d\d rad "
                       r"leaves its URDF limit 1\.2566 rad$"):
        F.check_torques(SC.get("stairs_up_15cm").plan(), model=model)


def test_scenario_feasibility_notes_are_what_the_tool_says(model):
    """Each stairs scenario's ``feasibility`` note names the step, support and joint (or foot) of the
    tool's refusal; "" where the plan passes."""
    for name, s in SC.SCENARIOS.items():
        if not name.startswith(("stairs", "plateau")):
            continue
        try:
            F.check_torques(s.plan(), model=model)
            verdict = ""
        except F.InfeasiblePlan as e:
            verdict = str(e)
        head = (lambda v: re.sub(r"t [\d.]+ s|[\d.]+ (N m|rad|m)", "#", v))  # noqa: E731
        assert head(s.feasibility) == head(verdict), (name, s.feasibility, verdict)


def test_scenario_plans_put_every_sole_on_its_tread():
    """The stairs scenarios' footholds lie fully on the planned terrain (sole front, centre and back at
    the foot's height): no sole overhangs an edge, also with the extra small steps of the human stairs."""
    from jaxwalk import terrain as T

    for name, s in SC.SCENARIOS.items():
        if not name.startswith("stairs"):
            continue
        ter, plan = T.make_terrain(s.terrain()), s.plan()
        for f, off in ((plan.rf, -T.SOLE_LATERAL_OFFSET), (plan.lf, T.SOLE_LATERAL_OFFSET)):
            for x, y, z in np.asarray(f)[:, :3]:
                for dx in (-0.105, 0.0, 0.105):
                    assert abs(float(T.height_at(ter, x + dx, y + off)) - z) < 1e-6, (name, x, dx, z)
