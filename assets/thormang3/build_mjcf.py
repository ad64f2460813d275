#!/usr/bin/env python3
"""Build the THORMANG3 MJCF models of jaxwalk from the ROBOTIS URDF.

    python assets/thormang3/build_mjcf.py [--urdf ../shared/thormang3/thormang3.real_inertia.urdf]

Writes ``thormang3_nominal.xml`` and ``thormang3_johnny5.xml`` next to this script. The output is
deterministic: running it twice gives byte-identical files (a test checks the committed files
against a fresh build whenever the URDF is present).

What the model is, and where each number comes from (``source:`` or ``assumption:``):

* Floating base ``pelvis_link`` with the 12 leg joints (ROBOTIS names, URDF axes, origins and
  limits). Everything above the pelvis (torso, arms, head) is **rigid in the walking pose** and
  merged into one inertial on the pelvis; the merge is computed by MuJoCo's own kinematics of the
  URDF so the whole-body mass and CoM are exactly the URDF's in that pose.
  source: walking pose of the upper body = ``ARM_POSE``, the ``tar_pose`` of the ROBOTIS base
  module's ``thormang3_base_module/data/ini_pose.yaml`` (identical in ROBOTIS-GIT
  ROBOTIS-THORMANG-P-MPC and thor-mang ROBOTIS-THORMANG-MPC): shoulder pitch -/+25, roll -/+75,
  pitch2 -/+5, elbow yaw +/-30 deg (right/left), wrists, torso and head at 0. The robot goes to this
  pose before walking and the walking module never commands the arms (ROBOTIS_STACK §2.4). The
  URDF's zero pose bends the elbows 90 deg forward; the pose here brings the arms' CoM from 0.105 m
  to -0.021 m in x of the pelvis (nominal model: whole-body CoM 29.6 mm further back).
  assumption: the grippers are left at 0 (``tar_pose`` closes them to 60 deg; < 1 kg of fingers).
* Mass variants. ``nominal``: URDF data, 42.535 kg. ``johnny5``: 48.5 kg (thesis Table 1.1). The
  5.965 kg difference is the lab's hardware that the URDF lacks (thesis Sec. 6.1: housings for
  electrical components, spacers that heighten the torso, cables).
  assumption: it is a uniform box ``JOHNNY5_BOX_SIZE`` on the back of the torso, centred at
  ``JOHNNY5_BOX_POS`` in the pelvis frame (where batteries/PC housings sit on THORMANG3's back).
* Servos: MuJoCo ``position`` actuators on the 12 leg joints.
  source (torque): DYNAMIXEL PRO datasheets (docs.robotis.com): H54-200-S500-R continuous torque
  44.7 N m (continuous current 9.3 A), gear ratio 501.923:1; H54-100-S500-R 24.8 N m. H54-100 on
  hip yaw, H54-200 elsewhere (ROBOTIS_STACK §1.4, ``THORMANG3.robot``).
  assumption (peak torque = ``forcerange``): ``PEAK_OVER_CONTINUOUS`` = 2.4 x the continuous rating
  (the servo's current limit, about 22 A, over its 9.3 A continuous current). The continuous
  rating cannot be the limit: statics of the initial pose need ~65 N m in the support knee of the
  48.5 kg robot in single support, yet Johnny #5 walks (thesis 6.2.1 reports the knee lagging its
  command in SSP, not collapsing). Time above the continuous rating is what the simulator reports
  as the overload / shutdown risk (thesis 6.4.2, 7.1).
  source (stiffness): ROBOTIS's own Gazebo ``position_controller.yaml`` (ROBOTIS_STACK §1.4): p 8000
  (hip_y, hip_p, an_p) / 10000 (hip_r, kn_p, an_r) N m/rad.
  assumption (damping): the servo's velocity loop critically damps the reflected rotor inertia,
  kv = 2 sqrt(kp J_arm) (84-183 N m s/rad). Gazebo's d = 400-500 would be 2.6x over-damped and, with
  the explicit Euler integrator, gives 25 N RMS F/T error at 2 ms (experiments/timestep_study.py).
  assumption (armature): reflected rotor inertia J_rotor * N^2 with J_rotor = 3.3e-6 kg m^2
  (200 W Maxon BLDC class) -> 0.84 kg m^2, and 0.87e-6 kg m^2 (100 W) -> 0.22 kg m^2.
  source (damping): URDF ``damping="0.1"``. assumption (friction loss): 0.5 N m gear friction.
* Feet: the 0.22 x 0.15 m sole (URDF collision box, centred 0.014 m outboard) as 4 corner spheres
  of radius ``SOLE_SPHERE_RADIUS`` whose lowest points lie in the sole plane. Only soles collide,
  and only with the floor and the terrain boxes (contype 1 / conaffinity 0 on soles, contype 0 /
  conaffinity 1 on floor and terrain): no self-collision. assumption: friction 1.0.
* Rubber sole (thesis 6.3.3, 6.4.2 name its deformation as an error source; no datasheet gives it): the
  spheres sit on a sole plate ``<side>_sole_plate`` hinged to the foot link at the sole centre by a
  pitch and a roll joint (``<side>_sole_pitch``/``_roll``) with stiffness and damping, below the F/T
  frame as on the robot. assumption: an elastic layer of uniform stiffness per area over the sole box,
  ``SOLE_KZ`` = 1e6 N/m per foot (the robot's weight on one foot compresses it 0.5 mm), so
  k_pitch = k_z L^2/12 = 4033 N m/rad, k_roll = k_z W^2/12 = 1875 N m/rad; damping = loss factor
  ``SOLE_LOSS`` 0.15 x k / (2 pi 10 Hz). Randomised by ``sole_stiffness_scale`` (0.33-3,
  :mod:`jaxwalk.randomize`). The vertical compliance stays MuJoCo's soft contact. assumption
  (numerical): ``SOLE_ARMATURE`` 0.05 kg m^2 keeps the plate's free mode at dt omega < 1 at 2 ms.
  ``jaxwalk.robot.load_model(sole="rigid")`` removes the two joints (the plate is welded: the old sole).
* Terrain: ``N_TERRAIN_BOXES`` box geoms ``terrain_<k>`` parked 10 m below the floor. Their
  ``geom_pos``/``geom_size``/``geom_quat`` are batched per rollout by :mod:`jaxwalk.terrain`, so one
  compiled MJX model serves stairs, plateaus, slopes and rough blocks.
* Sensors: 6-axis F/T at ``r_foot_ft``/``l_foot_ft`` (the URDF ``*_foot_ft_link``: 0.0275 m above
  the sole, x forward, y right, z down; loaded feet read negative Fz as on the robot), IMU at
  ``imu`` (URDF ``imu_link``: x backward, y right, z up) with orientation, gyro and accelerometer,
  and the 12 leg joint positions.
* Solver settings: see ``OPTION`` and ``experiments/timestep_study.py`` for the measurement that
  justifies them against a fine MuJoCo C reference.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_URDF = HERE.parents[2] / "shared" / "thormang3" / "thormang3.real_inertia.urdf"

LEG_CHAIN = ("hip_y", "hip_r", "hip_p", "kn_p", "an_p", "an_r")
# deg, ini_pose.yaml tar_pose (ROBOTIS base module); URDF joint angles (ROBOTIS joint states)
ARM_POSE = {"r_arm_sh_p1": -25.0, "l_arm_sh_p1": 25.0, "r_arm_sh_r": -75.0, "l_arm_sh_r": 75.0,
            "r_arm_sh_p2": -5.0, "l_arm_sh_p2": 5.0, "r_arm_el_y": 30.0, "l_arm_el_y": -30.0}
JOHNNY5_MASS = 48.5  # kg, thesis Table 1.1
JOHNNY5_BOX_POS = (-0.10, 0.0, 0.30)  # m, pelvis frame: back of the torso
JOHNNY5_BOX_SIZE = (0.12, 0.30, 0.30)  # m, full extents x, y, z
SOLE_SIZE = (0.22, 0.15)  # m, URDF collision box
SOLE_Y_OUTBOARD = 0.014  # m, sole centre outboard of the ankle axis
SOLE_PLANE_Z = -0.0275  # m, sole plane in the foot (F/T) frame
SOLE_SPHERE_RADIUS = 0.005  # m
SOLE_KZ = 1.0e6  # N/m per foot, assumption (rubber layer, see the docstring)
SOLE_LOSS = 0.15  # rubber loss factor, assumption
SOLE_F_REF = 10.0  # Hz, the balance loop's band: damping = SOLE_LOSS k / (2 pi f), assumption
SOLE_ARMATURE = 0.05  # kg m^2, assumption (numerical, see the docstring)
SOLE_PLATE_MASS = 0.05  # kg, taken from the foot link's mass (the total stays the URDF's)
SOLE_STIFFNESS = {"pitch": SOLE_KZ * SOLE_SIZE[0] ** 2 / 12.0, "roll": SOLE_KZ * SOLE_SIZE[1] ** 2 / 12.0}
SOLE_AXES = {"pitch": "0 1 0", "roll": "1 0 0"}
N_TERRAIN_BOXES = 8
# MJX has no broad phase: it would solve 8 spheres x (floor + 8 boxes) = 72 contacts every step.
# ``max_geom_pairs`` keeps the 24 sphere-box pairs whose bounding spheres are closest (3 boxes per
# sole sphere), so 32 contacts reach the solver (MuJoCo C ignores it: it has its own broad phase).
# 3 because jaxwalk.terrain builds stairs as nested boxes: on the 3rd stair a sole sphere touches
# 3 boxes. With 16 pairs the open-loop 5 cm stairs fell backwards on the 2nd stair: the pairs of
# the box under the feet were dropped and the soles sank (tests/test_sim.py checks the budget).
# jaxwalk.terrain must keep ``geom_rbound`` consistent with the batched box sizes.
MJX_MAX_GEOM_PAIRS = 24
FRICTION = 1.0

# joint -> servo: continuous and peak torque N m, kp N m/rad, kv N m s/rad, armature kg m^2
PEAK_OVER_CONTINUOUS = 2.4
H54_200 = dict(continuous=44.7, torque=round(44.7 * PEAK_OVER_CONTINUOUS, 1), armature=0.84)
H54_100 = dict(continuous=24.8, torque=round(24.8 * PEAK_OVER_CONTINUOUS, 1), armature=0.22)
SERVO = {
    "hip_y": dict(H54_100, model="H54-100-S500-R", kp=8000.0),
    "hip_r": dict(H54_200, model="H54-200-S500-R", kp=10000.0),
    "hip_p": dict(H54_200, model="H54-200-B500-R", kp=8000.0),
    "kn_p": dict(H54_200, model="H54-200-S500-R", kp=10000.0),
    "an_p": dict(H54_200, model="H54-200-B500-R", kp=8000.0),
    "an_r": dict(H54_200, model="H54-200-S500-R", kp=10000.0),
}
for _s in SERVO.values():
    _s["kv"] = round(2.0 * float(np.sqrt(_s["kp"] * _s["armature"])), 1)  # critical damping
JOINT_DAMPING = 0.1  # N m s/rad, URDF
JOINT_FRICTIONLOSS = 0.5  # N m, assumption

# Solver settings, justified by experiments/timestep_study.py (numbers in README.md): at 2 ms, Newton
# 3/6 is as accurate as 8/16. Euler (not implicitfast) because MJX's implicitfast keeps the actuator
# damping derivative when the force is clamped at its torque limit and MuJoCo C drops it, so the two
# engines part ways exactly when a servo saturates; with Euler they agree to 1e-15 (tests/test_model.py).
OPTION = dict(timestep="0.002", iterations="3", ls_iterations="6", solver="Newton",
              integrator="Euler", cone="pyramidal")


def _f(x) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.atleast_1d(x))


def _urdf(path: Path):
    root = ET.parse(path).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}
    return links, joints


def _origin(el):
    o = el.find("origin")
    xyz = np.array([float(v) for v in o.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in o.get("rpy", "0 0 0").split()])
    return xyz, rpy


def _inertial(link) -> dict:
    i = link.find("inertial")
    xyz, rpy = _origin(i)
    assert np.allclose(rpy, 0.0), link.get("name")
    t = i.find("inertia")
    full = [float(t.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
    return dict(mass=float(i.find("mass").get("value")), pos=xyz, full=full)


def _upper_body_inertial(urdf: Path) -> dict:
    """Mass, CoM and inertia (pelvis frame) of pelvis + torso + arms + head in the walking pose."""
    import mujoco

    spec = mujoco.MjSpec.from_file(str(urdf))
    model = spec.compile()
    data = mujoco.MjData(model)
    for joint, deg in ARM_POSE.items():
        data.joint(joint).qpos[0] = np.deg2rad(deg)
    mujoco.mj_kinematics(model, data)
    pelvis = model.body("pelvis_link").id
    p0, r0 = data.xpos[pelvis].copy(), data.xmat[pelvis].reshape(3, 3).copy()

    def in_leg(b: int) -> bool:
        while b > 0:
            if "_leg_" in model.body(b).name:
                return True
            b = model.body_parentid[b]
        return False

    m_tot, mc, inertia = 0.0, np.zeros(3), np.zeros((3, 3))
    parts = []
    for b in range(1, model.nbody):
        if in_leg(b) or model.body_mass[b] <= 0.0:
            continue
        m = model.body_mass[b]
        c = r0.T @ (data.xipos[b] - p0)
        r = r0.T @ data.ximat[b].reshape(3, 3)
        parts.append((m, c, r @ np.diag(model.body_inertia[b]) @ r.T))
        m_tot += m
        mc += m * c
    com = mc / m_tot
    for m, c, i_c in parts:
        d = c - com
        inertia += i_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return dict(mass=m_tot, pos=com, inertia=inertia)


def _add_box_mass(ub: dict, mass: float, pos, size) -> dict:
    """Combine an inertial with a uniform box (parallel-axis theorem)."""
    pos, size = np.asarray(pos, float), np.asarray(size, float)
    m_tot = ub["mass"] + mass
    com = (ub["mass"] * ub["pos"] + mass * pos) / m_tot
    i_box = mass / 12.0 * np.diag([size[1] ** 2 + size[2] ** 2, size[0] ** 2 + size[2] ** 2,
                                   size[0] ** 2 + size[1] ** 2])
    out = np.zeros((3, 3))
    for m, c, i_c in ((ub["mass"], ub["pos"], ub["inertia"]), (mass, pos, i_box)):
        d = c - com
        out += i_c + m * (d @ d * np.eye(3) - np.outer(d, d))
    return dict(mass=m_tot, pos=com, inertia=out)


def _leg_xml(links, joints, side: str, indent: str) -> list[str]:
    lines, closers = [], []
    ind = indent
    for name in LEG_CHAIN:
        jn = f"{side}_leg_{name}"
        j = joints[jn]
        child = j.find("child").get("link")
        xyz, rpy = _origin(j)
        assert np.allclose(rpy, 0.0), jn
        axis = [float(v) for v in j.find("axis").get("xyz").split()]
        lim = j.find("limit")
        inert = _inertial(links[child])
        lines.append(f'{ind}<body name="{child}" pos="{_f(xyz)}">')
        lines.append(f'{ind}  <inertial pos="{_f(inert["pos"])}" mass="{inert["mass"]:.9g}" '
                     f'fullinertia="{_f(inert["full"])}"/>')
        lines.append(f'{ind}  <joint name="{jn}" class="{name}" axis="{_f(axis)}" '
                     f'range="{float(lim.get("lower")):.9g} {float(lim.get("upper")):.9g}"/>')
        closers.append(f"{ind}</body>")
        ind += "  "
    # foot link: welded below the ankle-roll link; holds the F/T frame and the sole.
    jf = joints[f"{side}_leg_ft"]
    xyz, _ = _origin(jf)
    foot = f"{side}_leg_foot_link"
    inert = _inertial(links[foot])
    y_out = SOLE_Y_OUTBOARD if side == "l" else -SOLE_Y_OUTBOARD
    lines.append(f'{ind}<body name="{foot}" pos="{_f(xyz)}">')
    lines.append(f'{ind}  <inertial pos="{_f(inert["pos"])}" mass="{inert["mass"] - SOLE_PLATE_MASS:.9g}" '
                 f'fullinertia="{_f(inert["full"])}"/>')
    lines.append(f'{ind}  <site name="{side}_foot_ft" quat="0 1 0 0" size="0.01"/>')
    lines.append(f'{ind}  <site name="{side}_sole" pos="0 0 {SOLE_PLANE_Z}" size="0.005"/>')
    lines.append(f'{ind}  <geom name="{side}_foot_visual" class="visual" type="box" '
                 f'pos="0 {y_out:.9g} -0.02" size="{SOLE_SIZE[0] / 2:.9g} {SOLE_SIZE[1] / 2:.9g} 0.0075"/>')
    # the rubber sole: a plate hinged at the sole centre (pitch, roll springs), carrying the contacts
    lines.append(f'{ind}  <body name="{side}_sole_plate" pos="0 {y_out:.9g} {SOLE_PLANE_Z}">')
    lines.append(f'{ind}    <inertial pos="0 0 0.0075" mass="{SOLE_PLATE_MASS}" '
                 f'diaginertia="{_f([SOLE_PLATE_MASS * SOLE_SIZE[1] ** 2 / 12, SOLE_PLATE_MASS * SOLE_SIZE[0] ** 2 / 12, SOLE_PLATE_MASS * (SOLE_SIZE[0] ** 2 + SOLE_SIZE[1] ** 2) / 12])}"/>')
    for ax in ("pitch", "roll"):
        k_s = SOLE_STIFFNESS[ax]
        lines.append(f'{ind}    <joint name="{side}_sole_{ax}" type="hinge" axis="{SOLE_AXES[ax]}" '
                     f'stiffness="{k_s:.9g}" damping="{SOLE_LOSS * k_s / (2 * np.pi * SOLE_F_REF):.9g}" '
                     f'armature="{SOLE_ARMATURE}" frictionloss="0"/>')
    k = 0
    for sx in (1, -1):
        for sy in (1, -1):
            p = (sx * SOLE_SIZE[0] / 2, sy * SOLE_SIZE[1] / 2, SOLE_SPHERE_RADIUS)
            lines.append(f'{ind}    <geom name="{side}_sole_{k}" class="sole" pos="{_f(p)}"/>')
            k += 1
    lines.append(f"{ind}  </body>")
    lines.append(f"{ind}</body>")
    lines.extend(reversed(closers))
    return lines


def build(urdf: Path, variant: str) -> str:
    if variant not in ("nominal", "johnny5"):
        raise ValueError(f"variant must be 'nominal' or 'johnny5', got {variant!r}")
    links, joints = _urdf(urdf)
    ub = _upper_body_inertial(urdf)
    if variant == "johnny5":
        leg_mass = sum(_inertial(links[l])["mass"] for l in links
                       if "_leg_" in l and links[l].find("inertial") is not None)
        extra = JOHNNY5_MASS - ub["mass"] - leg_mass
        ub = _add_box_mass(ub, extra, JOHNNY5_BOX_POS, JOHNNY5_BOX_SIZE)
    i = ub["inertia"]
    full = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]
    imu_xyz, _ = _origin(joints["imu_fixed"])
    # standing height: the initial pose (ROBOTIS §3.3) puts the soles 0.63 + 0.093 m below the pelvis.
    sys.path.insert(0, str(HERE.parents[1]))
    from jaxwalk.kinematics import HIP_CENTRE_BELOW_PELVIS, INITIAL_COB_HEIGHT, initial_pose_angles

    q0 = initial_pose_angles()
    z0 = INITIAL_COB_HEIGHT + HIP_CENTRE_BELOW_PELVIS

    L = []
    L.append(f'<mujoco model="thormang3_{variant}">')
    L.append("  <!-- Generated by assets/thormang3/build_mjcf.py from the ROBOTIS THORMANG3 URDF")
    L.append("       (thormang3.real_inertia.urdf, BSD-3-Clause, see LICENSE.ROBOTIS-THORMANG-Common).")
    L.append("       Do not edit by hand: change the script and rebuild. -->")
    L.append('  <compiler angle="radian" autolimits="true"/>')
    L.append("  <option " + " ".join(f'{k}="{v}"' for k, v in OPTION.items()) + ">")
    L.append('    <flag eulerdamp="disable"/>')
    L.append("  </option>")
    L.append("  <custom>")
    L.append(f'    <numeric name="max_geom_pairs" data="{MJX_MAX_GEOM_PAIRS}"/>')
    L.append("  </custom>")
    L.append("  <default>")
    L.append(f'    <joint damping="{JOINT_DAMPING}" frictionloss="{JOINT_FRICTIONLOSS}"/>')
    L.append('    <geom contype="0" conaffinity="0" condim="3"/>')
    L.append('    <default class="visual"><geom group="2" rgba="0.6 0.6 0.65 1"/></default>')
    L.append(f'    <default class="sole"><geom type="sphere" size="{SOLE_SPHERE_RADIUS}" contype="1" '
             f'conaffinity="0" condim="3" friction="{FRICTION} 0.005 0.0001" group="3"/></default>')
    L.append(f'    <default class="terrain"><geom type="box" contype="0" conaffinity="1" condim="3" '
             f'friction="{FRICTION} 0.005 0.0001" rgba="0.55 0.5 0.45 1"/></default>')
    for name, s in SERVO.items():
        L.append(f'    <default class="{name}"><joint armature="{s["armature"]}"/>'
                 f'<position kp="{s["kp"]}" kv="{s["kv"]}" forcerange="{-s["torque"]} {s["torque"]}"/>'
                 f"</default>  <!-- {s['model']}, continuous {s['continuous']} N m -->")
    L.append("  </default>")
    L.append("  <worldbody>")
    L.append(f'    <geom name="floor" type="plane" size="0 0 0.05" contype="0" conaffinity="1" '
             f'friction="{FRICTION} 0.005 0.0001" rgba="0.8 0.8 0.8 1"/>')
    for k in range(N_TERRAIN_BOXES):
        L.append(f'    <geom name="terrain_{k}" class="terrain" pos="0 0 -10" size="0.1 0.1 0.1"/>')
    L.append(f'    <body name="pelvis_link" pos="0 0 {z0:.9g}">')
    L.append('      <freejoint name="root"/>')
    L.append(f'      <inertial pos="{_f(ub["pos"])}" mass="{ub["mass"]:.9g}" fullinertia="{_f(full)}"/>')
    L.append(f'      <site name="imu" pos="{_f(imu_xyz)}" quat="0 0 0 1" size="0.01"/>')
    L.append('      <site name="cob" pos="0 0 -0.093" size="0.01"/>')
    L.append('      <geom name="torso_visual" class="visual" type="box" pos="-0.01 0 0.25" size="0.1 0.16 0.2"/>')
    if variant == "johnny5":
        L.append(f'      <geom name="johnny5_payload" class="visual" type="box" pos="{_f(JOHNNY5_BOX_POS)}" '
                 f'size="{_f(np.asarray(JOHNNY5_BOX_SIZE) / 2)}" rgba="0.3 0.3 0.8 1"/>')
    for side in ("r", "l"):
        L.extend(_leg_xml(links, joints, side, "      "))
    L.append("    </body>")
    L.append("  </worldbody>")
    L.append("  <actuator>")
    for side in ("r", "l"):
        for name in LEG_CHAIN:
            jn = f"{side}_leg_{name}"
            lim = joints[jn].find("limit")
            L.append(f'    <position name="{jn}" joint="{jn}" class="{name}" '
                     f'ctrlrange="{float(lim.get("lower")):.9g} {float(lim.get("upper")):.9g}"/>')
    L.append("  </actuator>")
    L.append("  <sensor>")
    for side in ("r", "l"):
        L.append(f'    <force name="{side}_foot_force" site="{side}_foot_ft"/>')
        L.append(f'    <torque name="{side}_foot_torque" site="{side}_foot_ft"/>')
    L.append('    <framequat name="imu_quat" objtype="site" objname="imu"/>')
    L.append('    <gyro name="imu_gyro" site="imu"/>')
    L.append('    <accelerometer name="imu_acc" site="imu"/>')
    for side in ("r", "l"):
        for name in LEG_CHAIN:
            L.append(f'    <jointpos name="{side}_leg_{name}_pos" joint="{side}_leg_{name}"/>')
    L.append("  </sensor>")
    # keyframe: ROBOTIS initial pose, servos holding it. MuJoCo joint order = r leg, r sole (pitch,
    # roll), l leg, l sole: jaxwalk.robot.leg_qpos_adr() finds the legs.
    qpos = [0.0, 0.0, z0, 1.0, 0.0, 0.0, 0.0] + list(q0[:6]) + [0.0, 0.0] + list(q0[6:]) + [0.0, 0.0]
    L.append("  <keyframe>")
    L.append(f'    <key name="init" qpos="{_f(qpos)}" ctrl="{_f(q0)}"/>')
    L.append("  </keyframe>")
    L.append("</mujoco>")
    return "\n".join(L) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--urdf", type=Path, default=DEFAULT_URDF)
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args(argv)
    if not args.urdf.is_file():
        print(f"URDF not found: {args.urdf}", file=sys.stderr)
        return 2
    for variant in ("nominal", "johnny5"):
        path = args.out / f"thormang3_{variant}.xml"
        path.write_text(build(args.urdf, variant))
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
