"""Robot logs for calibration (issue #21): THORMANG3's ROS 1 bags, CSV and NPZ, as one
time-aligned :class:`RobotLog` on the 8 ms control tick.

What the robot publishes (ROBOTIS master; the sources are listed at the end of this docstring)
and which :class:`RobotLog` channel each topic gives:

* ``q_goal`` <- ``/robotis/goal_joint_states`` (``sensor_msgs/JointState``, 8 ms): robotis_controller's
  goal position of every joint; for the 12 leg joints while the walking module drives them, its
  ``out_angle_rad_`` (IK + joint feedback, ROBOTIS_STACK §1.2).
* ``q_present``, ``dq_present`` <- ``/robotis/present_joint_states`` (``sensor_msgs/JointState``
  position and velocity, 8 ms): the same controller, same cycle and stamp.
* ``ft_right``, ``ft_left`` <- ``/robotis/sensor/ft_{right,left}_foot/scaled``
  (``geometry_msgs/WrenchStamped``, frame ``{r,l}_foot_ft_link``, 8 ms): the feet F/T module through
  ``ati_ft_sensor``; the scaled wrench the walking module uses (§5.7).
* ``imu_quat``, ``gyro``, ``accel`` <- ``/robotis/sensor/imu/imu`` (``sensor_msgs/Imu``, 4 ms): the
  MicroStrain 3DM-GX4 driver (§2.2).
* ``q_ik`` (optional) <- ``/robotis/walking/walking_joint_states``
  (``thormang3_walking_module_msgs/WalkingJointStatesStamped``, 8 ms, only while the walking module
  is enabled; ``WALKING_TUNE`` is defined in its header): ``*_goal_*`` = the IK angles before the
  joint feedback.

The F/T messages are ``geometry_msgs/WrenchStamped`` (``ati_ft_sensor`` advertises that type),
not a ROBOTIS message; ``thormang3_feet_ft_module_msgs/BothWrench`` on
``/robotis/feet_ft/both_ft_value`` appears only during the ``ft_air``/``ft_gnd`` calibration and
is not a log input. ROBOTIS_STACK.md names the IMU and walking topics (§6.3) but not the F/T,
goal and present topics: those come from the sources below.

Conventions of :class:`RobotLog` (those of :class:`jaxwalk.types.Measurements`, so the simulator
and the log compare channel for channel): SI units, angles in rad, joints in
:data:`jaxwalk.kinematics.LEG_JOINTS` order; wrenches ``[Fx, Fy, Fz, Tx, Ty, Tz]`` the ankle
exerts on the foot in the z-down ``*_foot_ft_link`` frame (a loaded foot reads Fz > 0, as the
robot's sensors do, §5.7), exactly what the scaled topic carries; ``imu_quat`` wxyz rotating
``imu_link`` axes to a z-up world; ``gyro`` [rad/s] and ``accel`` [m/s^2, specific force] in
``imu_link`` axes, as the message carries them (the walking module uses ``-angular_velocity.x``,
``-angular_velocity.y`` as roll and pitch rates, §5.2: :func:`jaxwalk.balance.preprocess.gyro_roll_pitch`).
The MicroStrain filter reports its orientation against a z-down reference, which the walking
module undoes with Rx(pi) (§5.2), so by default ``imu_quat = Rx(pi) * q_msg``
(``imu_reference: z_down`` in a mapping; ``z_up`` takes the message quaternion as it is).

Time alignment: every topic is stamped by the robot (``header.stamp``; the bag's record time only
where every stamp of a topic is zero). The log's ticks are 8 ms apart, anchored on the first
``present_joint_states`` stamp inside the window that all channels cover, ``t = 0`` there
(``meta["t0_ns"]`` is its ROS time). Each channel is interpolated linearly onto the ticks (the
quaternion by normalised linear interpolation on a sign-continuous series); a tick whose nearest
sample of some channel is more than :data:`RESAMPLE_TOLERANCE` away is refused.

Refusals (:class:`LogError`, one line naming the topic or column; a time ``t = ...`` in it counts from
the earliest stamp read): a missing topic or column,
stamps that do not increase, a topic slower than the tick, dropped samples (a gap longer than
``max_gap_periods`` x the topic's median period), and values whose size betrays a unit or
convention problem (joint angles beyond 2 pi or outside the URDF range, F/T beyond the walking
module's clip or never loaded, gyro beyond :data:`GYRO_MAX` or not matching the quaternion's rate,
joint velocities not matching the positions' rate, accelerations whose size is not g, quaternions
that are not unit or show the robot upside down).

Sources (read at these commits, facts only): ROBOTIS-GIT/ROBOTIS-Framework 288e048a
``robotis_controller/src/robotis_controller/robotis_controller.cpp`` (goal/present joint states,
published together every cycle with one stamp); ROBOTIS-GIT/ROBOTIS-THORMANG-MPC 0a905880
``thormang3_feet_ft_module/src/feet_force_torque_sensor_module.cpp`` (F/T topics and frame ids),
``ati_ft_sensor/src/ati_force_torque_sensor_twe.cpp`` (WrenchStamped, stamped each cycle),
``thormang3_walking_module/src/walking_module.cpp`` (IMU subscription, walking_joint_states),
branch develop 66bb8fda ``thormang3_imu_3dm_gx4/{launch/imu.launch, src/imu_3dm_gx4.cpp}`` (250 Hz,
remap to ``/robotis/sensor/imu/imu``, accel = g-units x 9.80665); ROBOTIS-GIT/ROBOTIS-THORMANG-msgs
d6315a5e ``WalkingJointStatesStamped.msg``.

Host-side module: NumPy, PyYAML and (for bags) ``rosbags``; no JAX.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from jaxwalk.kinematics import JOINT_LOWER, JOINT_UPPER, LEG_JOINTS
from jaxwalk.rotation import quat_conj, quat_mul
from jaxwalk.types import Measurements

# ---------------------------------------------------------------- constants with their sources
TICK = 0.008  # s, ROBOTIS control_cycle (THORMANG3.robot, ROBOTIS_STACK §1.4, §2.2; thesis App. E T_s)
TICK_NS = 8_000_000
N_JOINTS = len(LEG_JOINTS)
DEFAULT_T0_NS = 1_600_000_000 * 10**9  # ROS time of t = 0 when a log has no t0_ns (arbitrary: assumption)
# A topic slower than this cannot fill the 8 ms tick without interpolating over a missing sample:
# assumption, 1.25 ticks (jitter of a 125 Hz topic stays far below it).
MAX_PERIOD = 1.25 * TICK
# Dropped samples: a gap longer than this many median periods (assumption: one lost sample, 2 periods,
# plus half a period of jitter; two lost in a row are refused).
MAX_GAP_PERIODS = 2.5
# A tick must have a real sample of every channel this close (assumption: half the longest gap
# MAX_GAP_PERIODS lets through at the 8 ms period, so inside the window the gap check implies it).
RESAMPLE_TOLERANCE = 0.5 * MAX_GAP_PERIODS * TICK
# Unit checks
JOINT_ABS_MAX = 2.0 * math.pi  # rad: a leg angle beyond one turn is in degrees (issue #21)
JOINT_RANGE_MARGIN = 0.1  # rad beyond the URDF range (kinematics.JOINT_LOWER/UPPER): assumption
ROBOTIS_MASS = 42.533  # kg, the walking module's calcTotalMass (ROBOTIS_STACK §1.5)
GRAVITY = 9.80665  # m/s^2, the IMU driver's kEarthGravity (imu_3dm_gx4.cpp)
FORCE_CLIP = 2000.0  # N, |F| clip of the walking module's process() (§1.5): beyond it, not newtons
TORQUE_CLIP = 300.0  # N m, |T| clip (§1.5)
# The busiest foot must carry at least this at some time (99th percentile of |Fz|): a quarter of its
# standing share of the ROBOTIS mass at the walking module's g = 9.8 (§1.5; the quarter is an assumption);
# below it the force is in kN or the foot never loaded.
FZ_PEAK_MIN = 0.25 * ROBOTIS_MASS * 9.8 / 2.0
GYRO_MAX = 10.0  # rad/s, 99th percentile of |gyro|: a pelvis turning faster is falling (assumption)
ACCEL_NORM_RANGE = (0.5 * GRAVITY, 2.0 * GRAVITY)  # median |accel| of a robot on its feet ~ g (assumption)
QUAT_NORM_TOL = 0.01  # | |q| - 1 | (assumption)
UPRIGHT_MAX = 0.5 * math.pi  # rad, median |roll| or |pitch| of the pelvis beyond it: upside down (assumption)
# Rate checks (gyro against the quaternion's rate, joint velocity against the positions' rate):
RATE_RATIO_RANGE = (0.5, 2.0)  # least-squares ratio; deg/s gives 57.3, rpm 9.55 (assumption)
RATE_LAG = 0.040  # s, differences over this lag average the sensor noise (assumption)
RATE_MOTION_MIN = 0.02  # rad/s RMS: less motion than this and the ratio is not tested (assumption)

CHANNELS = ("q_goal", "q_present", "dq_present", "ft_right", "ft_left", "imu_quat", "gyro", "accel")
OPTIONAL_CHANNELS = ("q_ik",)
FT_AXES = ("fx", "fy", "fz", "tx", "ty", "tz")
COLUMNS = {
    **{ch: LEG_JOINTS for ch in ("q_goal", "q_present", "dq_present", "q_ik")},
    "ft_right": FT_AXES, "ft_left": FT_AXES,
    "imu_quat": ("w", "x", "y", "z"), "gyro": ("x", "y", "z"), "accel": ("x", "y", "z"),
}
UNITS = {"q_goal": "rad", "q_present": "rad", "dq_present": "rad/s", "q_ik": "rad", "ft_right": "N, N m",
         "ft_left": "N, N m", "imu_quat": "wxyz", "gyro": "rad/s", "accel": "m/s^2"}

# Topic keys of a mapping file -> default ROBOTIS topic, the channels it gives, its nominal period.
TOPICS = {
    "q_goal": "/robotis/goal_joint_states",
    "q_present": "/robotis/present_joint_states",
    "ft_right": "/robotis/sensor/ft_right_foot/scaled",
    "ft_left": "/robotis/sensor/ft_left_foot/scaled",
    "imu": "/robotis/sensor/imu/imu",
    "q_ik": "/robotis/walking/walking_joint_states",
}
NEEDED_FOR = {"q_goal": "q_goal", "q_present": "q_present and dq_present", "ft_right": "ft_right",
              "ft_left": "ft_left", "imu": "imu_quat, gyro and accel", "q_ik": "q_ik"}
EXPECTED_PERIOD = {"q_goal": TICK, "q_present": TICK, "ft_right": TICK, "ft_left": TICK,
                   "imu": 0.004, "q_ik": TICK}  # IMU: imu_rate 250 Hz (§2.2, imu.launch)
FT_FRAMES = {"ft_right": "r_foot_ft_link", "ft_left": "l_foot_ft_link"}  # feet_force_torque_sensor_module.cpp

JOINT_STATE = "sensor_msgs/msg/JointState"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"
IMU = "sensor_msgs/msg/Imu"
WALKING_JOINT_STATES = "thormang3_walking_module_msgs/msg/WalkingJointStatesStamped"
# The fields of WalkingJointStatesStamped: Header, then {r,l}_goal_<joint> and {r,l}_present_<joint>
# (float32), joint = hip_y, hip_r, hip_p, kn_p, an_p, an_r (ROBOTIS-THORMANG-msgs d6315a5e).
_WJS_JOINTS = ("hip_y", "hip_r", "hip_p", "kn_p", "an_p", "an_r")


def _wjs_fields(kind: str) -> tuple:
    return tuple(f"{s}_{kind}_{j}" for s in ("r", "l") for j in _WJS_JOINTS)


WALKING_JOINT_STATES_MSG = "Header header\n" + "".join(
    f"float32 {f}\n" for f in _wjs_fields("goal") + _wjs_fields("present"))
SUPPORTED_TYPES = {"q_goal": (JOINT_STATE, WALKING_JOINT_STATES), "q_present": (JOINT_STATE, WALKING_JOINT_STATES),
                   "q_ik": (WALKING_JOINT_STATES, JOINT_STATE), "ft_right": (WRENCH_STAMPED,),
                   "ft_left": (WRENCH_STAMPED,), "imu": (IMU,)}


class LogError(ValueError):
    """A log that cannot be used: one line naming the topic (or column), the gap or the unit."""


class ImuReference(IntEnum):
    """World reference of the bag's IMU quaternion."""

    Z_DOWN = 0  # MicroStrain filter, undone by Rx(pi) as in the walking module (§5.2)
    Z_UP = 1  # already z-up: taken as it is


class DqSource(IntEnum):
    """Where ``dq_present`` comes from."""

    VELOCITY = 0  # the JointState velocity field (finite differences where the field is empty)
    DIFFERENCE = 1  # always finite differences of q_present on the ticks


# ---------------------------------------------------------------- the log
@dataclass(frozen=True, eq=False)
class RobotLog:
    """Time-aligned robot channels on the 8 ms control tick (conventions: module docstring).

    ``T`` ticks; every array is float64.
    """

    t: np.ndarray  # (T,) s, 0 at the first tick, TICK apart
    q_goal: np.ndarray  # (T, 12) rad, LEG_JOINTS order: the joint command the walking module sends
    q_present: np.ndarray  # (T, 12) rad, measured joint positions
    dq_present: np.ndarray  # (T, 12) rad/s, measured joint velocities
    ft_right: np.ndarray  # (T, 6) Fx, Fy, Fz [N], Tx, Ty, Tz [N m], r_foot_ft_link (z down, loaded Fz > 0)
    ft_left: np.ndarray  # (T, 6) l_foot_ft_link
    imu_quat: np.ndarray  # (T, 4) wxyz, imu_link axes -> z-up world
    gyro: np.ndarray  # (T, 3) rad/s, imu_link axes
    accel: np.ndarray  # (T, 3) m/s^2, imu_link axes, specific force
    q_ik: Optional[np.ndarray] = None  # (T, 12) rad, IK angles before the joint feedback, if recorded
    meta: dict = field(default_factory=dict)  # source, t0_ns, per-topic rates and gaps, ... (JSON-able)

    def __post_init__(self):
        t = np.asarray(self.t, np.float64)
        if t.ndim != 1:
            raise LogError(f"RobotLog.t has shape {t.shape}: expected (T,)")
        object.__setattr__(self, "t", t)
        for name in CHANNELS + OPTIONAL_CHANNELS:
            v = getattr(self, name)
            if v is None and name in OPTIONAL_CHANNELS:
                continue
            v = np.asarray(v, np.float64)
            want = (t.shape[0], len(COLUMNS[name]))
            if v.shape != want:
                raise LogError(f"RobotLog.{name} has shape {v.shape}: expected {want}")
            object.__setattr__(self, name, v)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def duration(self) -> float:
        """Seconds from the first to the last tick."""
        return float(self.t[-1] - self.t[0]) if len(self) else 0.0

    def channels(self) -> dict:
        """``{name: array}`` of the channels present (``q_ik`` only if recorded)."""
        out = {name: getattr(self, name) for name in CHANNELS}
        if self.q_ik is not None:
            out["q_ik"] = self.q_ik
        return out

    def measurements(self):
        """The log as :class:`jaxwalk.types.Measurements` with a leading time axis (joint_pos = q_present)."""
        return Measurements(t=self.t, ft_r=self.ft_right, ft_l=self.ft_left, imu_quat=self.imu_quat,
                            imu_gyro=self.gyro, imu_acc=self.accel, joint_pos=self.q_present)


# ---------------------------------------------------------------- mapping file
@dataclass(frozen=True)
class Mapping:
    """Topic names and joint names of a log that differ from the ROBOTIS defaults.

    YAML, every key optional::

        topics:            # key -> topic (keys: q_goal q_present ft_right ft_left imu q_ik)
          imu: /thor_mang/sensor/imu/raw
          q_ik: null       # do not read it even if the bag has the default topic
        joints:            # name in the log -> jaxwalk name (LEG_JOINTS)
          r_hip_yaw: r_leg_hip_y
        frames:            # expected header.frame_id of the F/T topics
          ft_right: r_foot_ft_link
        imu_reference: z_down   # or z_up
        dq_present: velocity    # or difference
        max_gap_periods: 2.5

    A topic named under ``topics`` is required, ``q_ik`` included.
    """

    topics: dict
    joints: dict  # log name -> LEG_JOINTS name
    frames: dict
    imu_reference: ImuReference = ImuReference.Z_DOWN
    dq_present: DqSource = DqSource.VELOCITY
    max_gap_periods: float = MAX_GAP_PERIODS
    optional: frozenset = frozenset({"q_ik"})

    def joint_name(self, name: str) -> str:
        """The log's name of the jaxwalk joint ``name``."""
        for k, v in self.joints.items():
            if v == name:
                return k
        return name


_MAPPING_KEYS = ("topics", "joints", "frames", "imu_reference", "dq_present", "max_gap_periods")


def load_mapping(src=None) -> Mapping:
    """A :class:`Mapping` from ``None`` (the ROBOTIS defaults), a dict, a ``Mapping`` or a YAML file."""
    if isinstance(src, Mapping):
        return src
    where = "mapping"
    if isinstance(src, (str, Path)):
        where = f"mapping {src}"
        try:
            src = yaml.safe_load(Path(src).read_text()) or {}
        except OSError as e:
            raise LogError(f"{where}: {e.strerror or e}") from None
        except yaml.YAMLError as e:
            raise LogError(f"{where}: not YAML ({' '.join(str(e).split())})") from None
    src = {} if src is None else src
    if not isinstance(src, dict):
        raise LogError(f"{where}: expected a map of {', '.join(_MAPPING_KEYS)}")
    for k in src:
        if k not in _MAPPING_KEYS:
            raise LogError(f"{where}: unknown key {k!r}; expected one of {', '.join(_MAPPING_KEYS)}")
    topics, optional = dict(TOPICS), {"q_ik"}
    for k, v in _submap(src, "topics", where).items():
        if k not in TOPICS:
            raise LogError(f"{where}: unknown topic key {k!r}; expected one of {', '.join(TOPICS)}")
        if v is None:  # switch an optional topic off
            if k not in optional:
                raise LogError(f"{where}: topic {k} cannot be switched off: needed for {NEEDED_FOR[k]}")
            del topics[k]
            continue
        topics[k] = _normalize_topic(str(v))
        optional.discard(k)
    joints = {}
    for k, v in _submap(src, "joints", where).items():
        if v not in LEG_JOINTS:
            raise LogError(f"{where}: joint {k!r} maps to {v!r}, not a leg joint ({', '.join(LEG_JOINTS)})")
        if v in joints.values():
            raise LogError(f"{where}: two log joints map to {v}")
        joints[str(k)] = v
    frames = dict(FT_FRAMES)
    for k, v in _submap(src, "frames", where).items():
        if k not in FT_FRAMES:
            raise LogError(f"{where}: unknown frames key {k!r}; expected ft_right or ft_left")
        frames[k] = str(v)
    try:
        ref = ImuReference[str(src.get("imu_reference", "z_down")).upper()]
        dq = DqSource[str(src.get("dq_present", "velocity")).upper()]
    except KeyError as e:
        raise LogError(f"{where}: {e.args[0].lower()!r} is not a choice (imu_reference: z_down | z_up; "
                       "dq_present: velocity | difference)") from None
    try:
        k = float(src.get("max_gap_periods", MAX_GAP_PERIODS))
    except (TypeError, ValueError):
        k = float("nan")
    if not k > 1.0:
        raise LogError(f"{where}: max_gap_periods {src.get('max_gap_periods')!r} must be a number > 1")
    return Mapping(topics=topics, joints=joints, frames=frames, imu_reference=ref, dq_present=dq,
                   max_gap_periods=k, optional=frozenset(optional))


def _submap(src: dict, key: str, where: str) -> dict:
    v = src.get(key) or {}
    if not isinstance(v, dict):
        raise LogError(f"{where}: {key} must be a map, not {type(v).__name__}")
    return v


def _normalize_topic(name: str) -> str:
    """The topic name as rosbags reports it (duplicate and trailing slashes removed)."""
    return ("/" if name.startswith("/") else "") + "/".join(p for p in name.split("/") if p)


# ---------------------------------------------------------------- quaternions (wxyz), NumPy
def _qmul(a, b):
    aw, ax, ay, az = np.moveaxis(np.asarray(a), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def _qconj(q):
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


_RX_PI = np.array([0.0, 1.0, 0.0, 0.0])  # Rx(pi), wxyz


def _imu_from_msg(q_wxyz, ref: ImuReference):
    """Bag quaternion (wxyz) -> ``imu_quat``: ``Rx(pi) * q`` for a z-down reference."""
    q = np.asarray(q_wxyz, np.float64)
    if ref == ImuReference.Z_UP:
        return q.copy()
    return quat_mul(np.broadcast_to(_RX_PI, q.shape), q)


def _imu_to_msg(q_wxyz, ref: ImuReference):
    """Inverse of :func:`_imu_from_msg`: ``Rx(pi)^-1 * q`` (= ``Rx(-pi) * q``)."""
    q = np.asarray(q_wxyz, np.float64)
    if ref == ImuReference.Z_UP:
        return q.copy()
    return quat_mul(np.broadcast_to(quat_conj(_RX_PI), q.shape), q)


def _sign_continuous(q):
    """Flip signs so consecutive quaternions lie in one hemisphere (q and -q are one rotation)."""
    q = np.array(q, np.float64)
    if len(q) > 1:
        s = np.sign(np.sum(q[1:] * q[:-1], axis=-1))
        s[s == 0] = 1.0
        q[1:] *= np.cumprod(s)[:, None]
    return q


def _rotvec(q):
    """Rotation vector of unit quaternions (wxyz), angle in [0, pi]."""
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    ang = 2.0 * np.arctan2(s, q[..., 0])
    k = np.where(s > 1e-12, ang / np.maximum(s, 1e-12), 2.0)
    return v * k[..., None]


def _roll_pitch(q):
    """Pelvis roll and pitch (ZYX) from ``imu_quat`` (as :func:`jaxwalk.balance.preprocess.imu_roll_pitch`)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    m20, m21, m22 = -(2 * (x * z - w * y)), -(2 * (y * z + w * x)), 1 - 2 * (x * x + y * y)
    return np.arctan2(m21, m22), np.arctan2(-m20, np.sqrt(m21 * m21 + m22 * m22))


# ---------------------------------------------------------------- streams: one source, its stamps
@dataclass
class _Stream:
    key: str  # topic key (TOPICS) or channel group of a file
    source: str  # what an error names: the topic, or the file and column
    t_ns: np.ndarray  # int64 stamps
    values: dict  # channel -> (N, k) float64
    msgtype: str = ""
    frame_ids: tuple = ()
    stamps: str = "header"  # "header" or "record" (every header stamp was 0)


def _fmt_t(ns, ref_ns) -> str:
    return f"t = {(int(ns) - int(ref_ns)) * 1e-9:.3f} s"


def _check_stamps(s: _Stream, ref_ns: int, k: float) -> dict:
    """Monotonic stamps, rate, dropped samples; returns the stream's timing facts."""
    t = s.t_ns
    if t.shape[0] < 2:
        raise LogError(f"missing topic {s.source}: needed for {NEEDED_FOR.get(s.key, s.key)} "
                       f"(only {t.shape[0]} message)")
    dt = np.diff(t)
    bad = np.nonzero(dt <= 0)[0]
    if bad.size:
        i = int(bad[0])
        how = "before" if dt[i] < 0 else "at the same time as"
        raise LogError(f"non-monotonic stamps on {s.source}: message {i + 1} ({_fmt_t(t[i + 1], ref_ns)}) is "
                       f"stamped {how} message {i} ({_fmt_t(t[i], ref_ns)}); {bad.size} such "
                       f"message{'s' if bad.size > 1 else ''}")
    period = float(np.median(dt)) * 1e-9
    if period > MAX_PERIOD:
        exp = EXPECTED_PERIOD.get(s.key)
        expected = f", expected {1.0 / exp:.0f} Hz" if exp else ""
        raise LogError(f"{s.source}: one message every {period * 1e3:.1f} ms ({1.0 / period:.1f} Hz{expected}), "
                       f"slower than the {TICK * 1e3:.0f} ms control tick (limit {MAX_PERIOD * 1e3:.0f} ms): "
                       "recorded through a throttle or a slow link?")
    gaps = np.nonzero(dt * 1e-9 > k * period)[0]
    if gaps.size:
        i = int(gaps[0])
        longest = float(np.max(dt[gaps])) * 1e-6
        raise LogError(f"dropped samples on {s.source}: a gap of {dt[i] * 1e-6:.1f} ms at {_fmt_t(t[i], ref_ns)} "
                       f"(after message {i}), more than {k:g} x its {period * 1e3:.1f} ms period; {gaps.size} "
                       f"such gap{'s' if gaps.size > 1 else ''}, the longest {longest:.1f} ms")
    return {"source": s.source, "type": _short_type(s.msgtype), "messages": int(t.shape[0]),
            "period_ms": period * 1e3, "max_gap_ms": float(np.max(dt)) * 1e-6,
            "expected_period_ms": EXPECTED_PERIOD[s.key] * 1e3 if s.key in EXPECTED_PERIOD else None,
            "first_ns": int(t[0]), "last_ns": int(t[-1]), "stamps": s.stamps,
            **({"frame_id": list(s.frame_ids)} if s.frame_ids else {})}


def _short_type(msgtype: str) -> str:
    return msgtype.replace("/msg/", "/")


def _p99(x):
    return float(np.percentile(np.abs(x), 99)) if x.size else 0.0


def _rate_ratio(t_ns, pos_rate_fn, measured):
    """Least-squares ratio of a measured rate to the rate of its position signal over RATE_LAG.

    ``pos_rate_fn(i, j)`` gives the (N', k) rate from sample i to sample j; ``measured`` (N, k).
    Returns (ratio, rms of the position rate), ratio None when the motion is below RATE_MOTION_MIN.
    """
    period = float(np.median(np.diff(t_ns))) * 1e-9
    lag = max(1, int(round(RATE_LAG / period)))
    n = t_ns.shape[0]
    if n <= lag:
        return None, 0.0
    i, j = np.arange(n - lag), np.arange(lag, n)
    d = pos_rate_fn(i, j)
    c = np.cumsum(np.concatenate([np.zeros((1, measured.shape[1])), measured]), axis=0)
    m = (c[j + 1] - c[i]) / (lag + 1)  # mean of the measured rate over samples i..j
    rms = float(np.sqrt(np.mean(d * d)))
    if rms < RATE_MOTION_MIN:
        return None, rms
    return float(np.sum(m * d) / np.sum(d * d)), rms


def _ratio_hint(r):
    if r < 0:
        return "sign flipped?"
    for v, unit in ((180.0 / math.pi, "deg/s"), (60.0 / (2 * math.pi), "rpm"), (2 * math.pi, "rev/s")):
        if abs(r / v - 1.0) < 0.25:
            return f"{unit}?"
    return "wrong unit or frame?"


def _check_units(s: _Stream, ref_ns: int, frames: dict):
    """Refuse values whose size betrays a unit or convention problem (module docstring)."""
    t = s.t_ns
    for ch, v in s.values.items():
        if not np.all(np.isfinite(v)):
            i, j = np.argwhere(~np.isfinite(v))[0]
            raise LogError(f"{s.source}: {ch} {COLUMNS[ch][j]} is {v[i, j]} at {_fmt_t(t[i], ref_ns)}")
        if ch in ("q_goal", "q_present", "q_ik"):
            a = np.abs(v)
            i, j = np.unravel_index(int(np.argmax(a)), a.shape)
            if a[i, j] > JOINT_ABS_MAX:
                raise LogError(f"{s.source}: {ch} {LEG_JOINTS[j]} reads {v[i, j]:.4g} at {_fmt_t(t[i], ref_ns)}, "
                               f"beyond +-2 pi = {JOINT_ABS_MAX:.3f} rad: degrees?")
            lo, hi = JOINT_LOWER - JOINT_RANGE_MARGIN, JOINT_UPPER + JOINT_RANGE_MARGIN
            out = (v < lo) | (v > hi)
            if out.any():
                i, j = np.argwhere(out)[0]
                raise LogError(f"{s.source}: {ch} {LEG_JOINTS[j]} reads {v[i, j]:+.3f} rad at {_fmt_t(t[i], ref_ns)}, "
                               f"outside its URDF range [{JOINT_LOWER[j]:+.3f}, {JOINT_UPPER[j]:+.3f}] rad by more "
                               f"than {JOINT_RANGE_MARGIN} rad: joint map (left/right, sign) or offset wrong?")
        elif ch in ("ft_right", "ft_left"):
            fz, tq = _p99(v[:, 2]), _p99(v[:, 3:])
            if fz > FORCE_CLIP:
                raise LogError(f"{s.source}: {ch} |Fz| reaches {fz:.4g} (99th percentile), beyond the walking "
                               f"module's {FORCE_CLIP:.0f} N clip: not newtons (grams-force?)")
            if fz < FZ_PEAK_MIN:
                raise LogError(f"{s.source}: {ch} |Fz| reaches only {fz:.4g} (99th percentile), below "
                               f"{FZ_PEAK_MIN:.0f} N "
                               f"(a quarter of a foot's standing share of {ROBOTIS_MASS} kg): kN, or the foot never "
                               "loaded?")
            if tq > TORQUE_CLIP:
                raise LogError(f"{s.source}: {ch} torque reaches {tq:.4g} (99th percentile), beyond the walking "
                               f"module's {TORQUE_CLIP:.0f} N m clip: N mm?")
            want = frames.get(ch)
            bad = [f for f in s.frame_ids if f and f != want]
            if want and bad:
                raise LogError(f"{s.source}: frame_id {bad[0]!r}, expected {want!r} for {ch}: topics swapped? "
                               "(set frames: in a mapping file if the robot names it so)")
        elif ch == "imu_quat":
            norm = np.linalg.norm(v, axis=1)
            i = int(np.argmax(np.abs(norm - 1.0)))
            if abs(norm[i] - 1.0) > QUAT_NORM_TOL:
                raise LogError(f"{s.source}: orientation has norm {norm[i]:.4g} at {_fmt_t(t[i], ref_ns)}, not a unit "
                               f"quaternion (tolerance {QUAT_NORM_TOL}): orientation not filled in?")
            roll, pitch = _roll_pitch(v)
            r, p = float(np.median(np.abs(roll))), float(np.median(np.abs(pitch)))
            if max(r, p) > UPRIGHT_MAX:
                raise LogError(f"{s.source}: the orientation puts the pelvis at a median |roll| {r:.2f} rad, |pitch| "
                               f"{p:.2f} rad (limit {UPRIGHT_MAX:.2f}): upside down, so the quaternion's reference "
                               "is not the one assumed (set imu_reference: z_up or z_down in a mapping file)")
        elif ch == "gyro":
            g = _p99(np.linalg.norm(v, axis=1))
            if g > GYRO_MAX:
                raise LogError(f"{s.source}: |angular_velocity| reaches {g:.4g} (99th percentile), beyond "
                               f"{GYRO_MAX:.0f} rad/s: deg/s?")
            q = _sign_continuous(s.values["imu_quat"])

            def q_rate(i, j):
                return _rotvec(_qmul(_qconj(q[i]), q[j])) / ((t[j] - t[i]) * 1e-9)[:, None]

            ratio, rms = _rate_ratio(t, q_rate, v)
            if ratio is not None and not RATE_RATIO_RANGE[0] <= ratio <= RATE_RATIO_RANGE[1]:
                raise LogError(f"{s.source}: angular_velocity is {ratio:.3g} x the rate of the orientation (limits "
                               f"{RATE_RATIO_RANGE[0]} .. {RATE_RATIO_RANGE[1]}, {rms:.2f} rad/s RMS of motion): "
                               f"{_ratio_hint(ratio)}")
        elif ch == "accel":
            a = float(np.median(np.linalg.norm(v, axis=1)))
            if not ACCEL_NORM_RANGE[0] <= a <= ACCEL_NORM_RANGE[1]:
                raise LogError(f"{s.source}: |linear_acceleration| has a median of {a:.4g}, expected about g = "
                               f"{GRAVITY} m/s^2 (limits {ACCEL_NORM_RANGE[0]:.2f} .. {ACCEL_NORM_RANGE[1]:.2f}): "
                               f"{'in g?' if a < ACCEL_NORM_RANGE[0] else 'not m/s^2?'}")
        elif ch == "dq_present":
            q = s.values["q_present"]

            def q_diff(i, j):
                return (q[j] - q[i]) / ((t[j] - t[i]) * 1e-9)[:, None]

            ratio, rms = _rate_ratio(t, q_diff, v)
            if ratio is not None and not RATE_RATIO_RANGE[0] <= ratio <= RATE_RATIO_RANGE[1]:
                raise LogError(f"{s.source}: velocity is {ratio:.3g} x the rate of the positions (limits "
                               f"{RATE_RATIO_RANGE[0]} .. {RATE_RATIO_RANGE[1]}, {rms:.2f} rad/s RMS of motion): "
                               f"{_ratio_hint(ratio)} (dq_present: difference in a mapping file ignores the field)")


# ---------------------------------------------------------------- resampling onto the tick
def _grid(streams: list, anchor_key: str, ref_ns: int) -> np.ndarray:
    """Ticks (int64 ns) over the window every stream covers, anchored on ``anchor_key``'s stamps."""
    start = max(int(s.t_ns[0]) for s in streams)
    end = min(int(s.t_ns[-1]) for s in streams)
    if end - start < TICK_NS:
        first = max(streams, key=lambda s: int(s.t_ns[0]))
        last = min(streams, key=lambda s: int(s.t_ns[-1]))
        raise LogError(f"the topics overlap for only {max(end - start, 0) * 1e-6:.1f} ms: {first.source} starts at "
                       f"{_fmt_t(first.t_ns[0], ref_ns)}, {last.source} ends at {_fmt_t(last.t_ns[-1], ref_ns)}")
    a = next(s for s in streams if s.key == anchor_key).t_ns
    anchor = int(a[np.searchsorted(a, start)])
    return anchor + TICK_NS * np.arange((end - anchor) // TICK_NS + 1, dtype=np.int64)


def _interp(s: _Stream, grid: np.ndarray, tolerance: float, ref_ns: int) -> dict:
    """Every channel of ``s`` interpolated onto ``grid`` (linear; quaternions normalised, sign-continuous),
    refusing a tick farther than ``tolerance`` from every sample."""
    idx = np.searchsorted(s.t_ns, grid)
    before = np.abs(grid - s.t_ns[np.clip(idx - 1, 0, None)])
    after = np.abs(s.t_ns[np.clip(idx, None, len(s.t_ns) - 1)] - grid)
    near = np.minimum(before, after)
    k = int(np.argmax(near))
    if near[k] > tolerance * 1e9:
        raise LogError(f"{s.source}: no sample within {tolerance * 1e3:.1f} ms of the tick at "
                       f"{_fmt_t(grid[k], ref_ns)} (nearest {near[k] * 1e-6:.1f} ms away): resampling tolerance")
    x, xg = (s.t_ns - grid[0]) * 1e-9, (grid - grid[0]) * 1e-9
    out = {}
    for ch, v in s.values.items():
        if ch == "imu_quat":
            v = _sign_continuous(v)
        r = np.stack([np.interp(xg, x, v[:, c]) for c in range(v.shape[1])], axis=1)
        if ch == "imu_quat":
            r /= np.linalg.norm(r, axis=1, keepdims=True)
        out[ch] = r
    return out


def _assemble(streams, mapping: Mapping, source: str, tolerance: float, extra_meta=None) -> RobotLog:
    """Check every stream, put the channels on the ticks of the window the required ones cover.

    An optional stream (``q_ik``) that fails a check or does not cover that window (the walking module
    publishes it only while it is enabled) is left out, with the reason in ``meta["left_out"]``.
    """
    ref_ns = min(int(s.t_ns[0]) for s in streams)
    timing, left_out = {}, {}
    required = [s for s in streams if s.key not in mapping.optional]
    for s in required:
        timing[s.source] = _check_stamps(s, ref_ns, mapping.max_gap_periods)
        _check_units(s, ref_ns, mapping.frames)
    grid = _grid(required, "q_present", ref_ns)
    t = (grid - grid[0]) * 1e-9
    ch = {}
    for s in required:
        ch.update(_interp(s, grid, tolerance, ref_ns))
    for s in streams:
        if s.key in mapping.optional:
            try:
                info = _check_stamps(s, ref_ns, mapping.max_gap_periods)
                _check_units(s, ref_ns, mapping.frames)
                if s.t_ns[0] > grid[0] + tolerance * 1e9 or s.t_ns[-1] < grid[-1] - tolerance * 1e9:
                    raise LogError(f"{s.source} covers {_fmt_t(s.t_ns[0], ref_ns)} .. {_fmt_t(s.t_ns[-1], ref_ns)} "
                                   f"of the window {_fmt_t(grid[0], ref_ns)} .. {_fmt_t(grid[-1], ref_ns)}")
                ch.update(_interp(s, grid, tolerance, ref_ns))
                timing[s.source] = info
            except LogError as e:
                left_out[s.source] = str(e)
    dq_source = "velocity"
    if "dq_present" not in ch:
        ch["dq_present"] = np.gradient(ch["q_present"], t, axis=0) if len(t) > 1 else np.zeros_like(ch["q_present"])
        dq_source = "difference"
    roll, pitch = _roll_pitch(ch["imu_quat"])
    meta = {
        "source": source, "t0_ns": int(grid[0]), "tick_s": TICK, "ticks": int(len(t)),
        "topics": timing, "dq_source": dq_source, "imu_reference": mapping.imu_reference.name.lower(),
        "resample_tolerance_s": tolerance, "max_gap_periods": mapping.max_gap_periods,
        "median_roll_pitch_rad": [float(np.median(roll)), float(np.median(pitch))],
        **({"left_out": left_out} if left_out else {}),
        **(extra_meta or {}),
    }
    return RobotLog(t=t, q_goal=ch["q_goal"], q_present=ch["q_present"], dq_present=ch["dq_present"],
                    ft_right=ch["ft_right"], ft_left=ch["ft_left"], imu_quat=ch["imu_quat"], gyro=ch["gyro"],
                    accel=ch["accel"], q_ik=ch.get("q_ik"), meta=meta)


# ---------------------------------------------------------------- ROS 1 bags
IMU_FRAME = "imu_link"  # imu.launch frame_id default


def typestore():
    """A rosbags typestore: the ROS 1 Noetic types plus ``WalkingJointStatesStamped``."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore  # bags only: rosbags

    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg(WALKING_JOINT_STATES_MSG, WALKING_JOINT_STATES))
    return ts


def _stamp_ns(msg) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class _JointPicker:
    """Picks the 12 leg joints, in LEG_JOINTS order, out of JointState messages by name."""

    def __init__(self, topic: str, key: str, mapping: Mapping):
        self.topic, self.key = topic, key
        self.names = [mapping.joint_name(j) for j in LEG_JOINTS]
        self._cache = {}

    def index(self, names) -> np.ndarray:
        names = tuple(names)
        idx = self._cache.get(names)
        if idx is None:
            pos = {n: i for i, n in enumerate(names)}
            for n in self.names:
                if n not in pos:
                    shown = ", ".join(names[:6]) + (", ..." if len(names) > 6 else "")
                    raise LogError(f"{self.topic}: joint {n} missing (needed for {self.key}); the message names "
                                   f"{len(names)} joints: {shown}")
            idx = self._cache[names] = np.array([pos[n] for n in self.names])
        return idx


def _bag_streams(reader, m: Mapping) -> list:
    info = reader.topics
    wanted = {k: top for k, top in m.topics.items()}
    have = {top for top, ti in info.items() if ti.msgcount > 0}
    missing = [k for k, top in wanted.items() if k not in m.optional and top not in have]
    if missing:
        k = missing[0]
        more = ("; also missing: " + ", ".join(f"{wanted[x]} ({NEEDED_FOR[x]})" for x in missing[1:])
                if missing[1:] else "")
        listed = sorted(have)
        shown = ", ".join(listed[:8]) + (f", ... ({len(listed)} in all)" if len(listed) > 8 else "")
        raise LogError(f"missing topic {wanted[k]}: needed for {NEEDED_FOR[k]}{more} "
                       f"(the bag has: {shown or 'no messages'})")
    ts = typestore()
    from rosbags.typesys import get_types_from_msg  # bags only: rosbags

    groups = {}
    for k, top in wanted.items():
        if top in have:
            groups.setdefault(top, []).append(k)
    streams = []
    for top, keys in groups.items():
        conns = [c for c in reader.connections if c.topic == top]
        types = {c.msgtype for c in conns}
        if len(types) > 1:
            raise LogError(f"{top}: recorded with {len(types)} message types ({', '.join(sorted(types))})")
        msgtype = types.pop()
        for k in keys:
            if msgtype not in SUPPORTED_TYPES[k]:
                raise LogError(f"{top}: message type {_short_type(msgtype)} cannot give {NEEDED_FOR[k]}; expected "
                               + " or ".join(_short_type(x) for x in SUPPORTED_TYPES[k]))
        if msgtype not in ts.types:
            ts.register(get_types_from_msg(conns[0].msgdef.data, msgtype))
        streams += _read_topic(reader, ts, conns, top, msgtype, keys, m)
    return streams


def _read_topic(reader, ts, conns, top, msgtype, keys, m: Mapping) -> list:
    stamps, records, frames = [], [], set()
    rows = {k: [] for k in ("q", "dq", "ft", "quat", "gyro", "acc", "goal", "present")}
    pickers = {k: _JointPicker(top, k, m) for k in keys}
    picker = next(iter(pickers.values()))
    want_dq = "q_present" in keys and m.dq_present == DqSource.VELOCITY
    dq_ok = want_dq
    for conn, rec_ns, raw in reader.messages(connections=conns):
        msg = ts.deserialize_ros1(raw, conn.msgtype)
        stamps.append(_stamp_ns(msg))
        records.append(int(rec_ns))
        if msgtype == JOINT_STATE:
            idx = picker.index(msg.name)
            rows["q"].append(np.asarray(msg.position, np.float64)[idx])
            if dq_ok:
                if len(msg.velocity) == len(msg.name):
                    rows["dq"].append(np.asarray(msg.velocity, np.float64)[idx])
                else:
                    dq_ok = False
        elif msgtype == WALKING_JOINT_STATES:
            rows["goal"].append([getattr(msg, f) for f in _wjs_fields("goal")])
            rows["present"].append([getattr(msg, f) for f in _wjs_fields("present")])
        elif msgtype == WRENCH_STAMPED:
            w = msg.wrench
            rows["ft"].append([w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z])
            frames.add(msg.header.frame_id)
        elif msgtype == IMU:
            o, g, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
            rows["quat"].append([o.w, o.x, o.y, o.z])
            rows["gyro"].append([g.x, g.y, g.z])
            rows["acc"].append([a.x, a.y, a.z])
    t_ns = np.asarray(stamps, np.int64)
    how = "header"
    if t_ns.size and not np.any(t_ns):
        t_ns, how = np.asarray(records, np.int64), "record"

    def arr(name, width):
        return np.asarray(rows[name], np.float64).reshape(-1, width)

    out = []
    for k in keys:
        if msgtype == JOINT_STATE:
            values = {k: arr("q", N_JOINTS)}
            if k == "q_present" and dq_ok and rows["dq"]:
                values["dq_present"] = arr("dq", N_JOINTS)
        elif msgtype == WALKING_JOINT_STATES:
            values = {k: arr("present" if k == "q_present" else "goal", N_JOINTS)}
        elif msgtype == WRENCH_STAMPED:
            values = {k: arr("ft", 6)}
        else:
            values = {"imu_quat": _imu_from_msg(arr("quat", 4), m.imu_reference), "gyro": arr("gyro", 3),
                      "accel": arr("acc", 3)}
        out.append(_Stream(key=k, source=top, t_ns=t_ns, values=values, msgtype=msgtype,
                           frame_ids=tuple(sorted(frames)), stamps=how))
    return out


def read_bag(path, mapping=None, *, tolerance: float = RESAMPLE_TOLERANCE) -> RobotLog:
    """A ROS 1 bag of the robot -> :class:`RobotLog` (validated, on the 8 ms tick).

    ``mapping``: a :class:`Mapping`, a dict or a YAML file for topic and joint names other than the
    ROBOTIS defaults (:data:`TOPICS`). Raises :class:`LogError` on a log that cannot be used.
    """
    from rosbags.rosbag1 import Reader, ReaderError  # bags only: rosbags

    m = load_mapping(mapping)
    path = Path(path)
    if not path.is_file():
        raise LogError(f"{path}: no such file")
    try:
        with Reader(path) as reader:
            streams = _bag_streams(reader, m)
    except ReaderError as e:
        raise LogError(f"{path}: not a readable ROS 1 bag ({' '.join(str(e).split())})") from None
    return _assemble(streams, m, str(path), tolerance)


def bag_messages(log: RobotLog, mapping=None) -> list:
    """The messages :func:`write_bag` writes: ``[(topic, msgtype, record_ns, msg), ...]`` in time order.

    Each message is stamped (``header.stamp``) and recorded at ``meta["t0_ns"] + t``. Edit the list
    (drop, restamp, scale) and write it with :func:`write_bag_messages` to make faulty bags.
    """
    m = load_mapping(mapping)
    ts = typestore()
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    V3, Q = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"]
    used = {}
    for k, top in m.topics.items():
        if k == "q_ik" and log.q_ik is None:
            continue
        if top in used:
            raise LogError(f"write_bag: {used[top]} and {k} share topic {top}; one message type per topic")
        used[top] = k
    t0 = int(log.meta.get("t0_ns", DEFAULT_T0_NS))
    stamps = t0 + np.round(log.t * 1e9).astype(np.int64)
    names = [m.joint_name(j) for j in LEG_JOINTS]
    quat = _imu_to_msg(log.imu_quat, m.imu_reference)
    zeros9 = np.zeros(9)
    out = []
    for top, k in used.items():
        for i, ns in enumerate(stamps):
            ns = int(ns)
            hdr = Header(seq=i, stamp=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000),
                         frame_id=m.frames.get(k, IMU_FRAME if k == "imu" else ""))
            if k in ("q_goal", "q_present"):
                msg = T[JOINT_STATE](header=hdr, name=list(names), position=np.array(getattr(log, k)[i]),
                                     velocity=np.array(log.dq_present[i]) if k == "q_present" else np.zeros(0),
                                     effort=np.zeros(0))
                typ = JOINT_STATE
            elif k == "q_ik":
                vals = dict(zip(_wjs_fields("goal") + _wjs_fields("present"),
                                np.concatenate([log.q_ik[i], log.q_present[i]]).astype(np.float32).tolist()))
                msg, typ = T[WALKING_JOINT_STATES](header=hdr, **vals), WALKING_JOINT_STATES
            elif k in ("ft_right", "ft_left"):
                w = getattr(log, k)[i]
                msg = T[WRENCH_STAMPED](header=hdr, wrench=T["geometry_msgs/msg/Wrench"](
                    force=V3(x=w[0], y=w[1], z=w[2]), torque=V3(x=w[3], y=w[4], z=w[5])))
                typ = WRENCH_STAMPED
            else:
                q, g, a = quat[i], log.gyro[i], log.accel[i]
                msg = T[IMU](header=hdr, orientation=Q(x=q[1], y=q[2], z=q[3], w=q[0]), orientation_covariance=zeros9,
                             angular_velocity=V3(x=g[0], y=g[1], z=g[2]), angular_velocity_covariance=zeros9,
                             linear_acceleration=V3(x=a[0], y=a[1], z=a[2]), linear_acceleration_covariance=zeros9)
                typ = IMU
            out.append((top, typ, ns, msg))
    out.sort(key=lambda x: x[2])
    return out


def write_bag_messages(path, messages, *, overwrite: bool = False) -> Path:
    """Write ``[(topic, msgtype, record_ns, msg), ...]`` (:func:`bag_messages`) as a ROS 1 bag."""
    from rosbags.rosbag1 import Writer  # bags only: rosbags

    path = _writable(path, overwrite)
    ts = typestore()
    conns = {}
    with Writer(path) as w:
        for top, typ, ns, msg in messages:
            c = conns.get(top)
            if c is None:
                c = conns[top] = w.add_connection(top, typ, typestore=ts)
            w.write(c, int(ns), ts.serialize_ros1(msg, typ))
    return path


def write_bag(log: RobotLog, path, mapping=None, *, overwrite: bool = False) -> Path:
    """Write ``log`` as a ROS 1 bag with the robot's topics and message types (:data:`TOPICS`, or
    ``mapping``'s): every channel at every tick, stamped ``meta["t0_ns"] + t``. The log is written as
    it is (no checks): :func:`read_bag` checks it."""
    return write_bag_messages(path, bag_messages(log, mapping), overwrite=overwrite)


def _writable(path, overwrite: bool) -> Path:
    path = Path(path)
    if path.exists():
        if not overwrite:
            raise LogError(f"{path} exists (overwrite=True replaces it)")
        path.unlink()
    return path


# ---------------------------------------------------------------- CSV and NPZ
def _file_streams(path: Path, t_s: np.ndarray, arrays: dict, t0_ns: int) -> tuple:
    """Streams of a file whose channels share one time column."""
    t_ns = t0_ns + np.round(np.asarray(t_s, np.float64) * 1e9).astype(np.int64)
    groups = {"q_goal": ("q_goal",), "q_present": ("q_present", "dq_present"), "ft_right": ("ft_right",),
              "ft_left": ("ft_left",), "imu": ("imu_quat", "gyro", "accel"), "q_ik": ("q_ik",)}
    streams = []
    for key, chans in groups.items():
        values = {ch: arrays[ch] for ch in chans if ch in arrays}
        if values:
            streams.append(_Stream(key=key, source=f"{path.name} {'/'.join(values)}", t_ns=t_ns, values=values))
    clock = _Stream(key="t", source=f"{path.name} column t", t_ns=t_ns, values={})
    return streams, clock


def _assemble_file(path: Path, t_s, arrays: dict, meta: dict, mapping, tolerance) -> RobotLog:
    m = load_mapping(mapping)
    t0 = int(meta.get("t0_ns", DEFAULT_T0_NS))
    streams, clock = _file_streams(path, t_s, arrays, t0)
    _check_stamps(clock, int(clock.t_ns[0]) if clock.t_ns.size else 0, m.max_gap_periods)
    extra = {"origin": meta} if meta else {}
    return _assemble(streams, m, str(path), tolerance, extra)


def write_npz(log: RobotLog, path, *, overwrite: bool = False) -> Path:
    """``log`` as an NPZ: ``t`` and one array per channel (:data:`CHANNELS`, ``q_ik`` if recorded), plus
    ``meta`` (JSON text)."""
    path = _writable(path, overwrite)
    with open(path, "wb") as f:
        np.savez(f, t=log.t, meta=np.array(json.dumps(log.meta)), **log.channels())
    return path


def read_npz(path, mapping=None, *, tolerance: float = RESAMPLE_TOLERANCE) -> RobotLog:
    """An NPZ with the channels of :class:`RobotLog` (same names, shapes and conventions) -> a checked
    :class:`RobotLog`, resampled onto the 8 ms tick if its ``t`` is not."""
    path = Path(path)
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        raise LogError(f"{path}: not a readable NPZ ({' '.join(str(e).split())})") from None
    with z:
        names = set(z.files)
        for ch in ("t",) + CHANNELS:
            if ch not in names:
                if ch == "dq_present":
                    continue
                raise LogError(f"missing array {ch} in {path.name}: needed for {ch}")
        arrays = {ch: np.asarray(z[ch], np.float64) for ch in CHANNELS + OPTIONAL_CHANNELS if ch in names}
        t = np.asarray(z["t"], np.float64)
        meta = json.loads(str(z["meta"])) if "meta" in names else {}
    for ch, v in arrays.items():
        want = (t.shape[0], len(COLUMNS[ch]))
        if v.shape != want:
            raise LogError(f"{path.name}: array {ch} has shape {v.shape}, expected {want}")
    return _assemble_file(path, t, arrays, meta, mapping, tolerance)


def csv_columns(channels=CHANNELS) -> list:
    """CSV header: ``t`` then ``<channel>.<component>`` (joints by LEG_JOINTS name, F/T fx..tz,
    quaternion w x y z, gyro/accel x y z)."""
    return ["t"] + [f"{ch}.{c}" for ch in channels for c in COLUMNS[ch]]


def write_csv(log: RobotLog, path, *, overwrite: bool = False) -> Path:
    """``log`` as CSV: a ``# jaxwalk.logs meta {json}`` line, the :func:`csv_columns` header, one row per
    tick (shortest round-trip float text)."""
    path = _writable(path, overwrite)
    chans = log.channels()
    data = np.concatenate([log.t[:, None]] + list(chans.values()), axis=1)
    with open(path, "w", newline="") as f:
        f.write(f"# jaxwalk.logs meta {json.dumps(log.meta)}\n")
        w = csv.writer(f)
        w.writerow(csv_columns(tuple(chans)))
        for row in data.tolist():
            w.writerow([repr(v) for v in row])
    return path


def read_csv(path, mapping=None, *, tolerance: float = RESAMPLE_TOLERANCE) -> RobotLog:
    """A CSV with the :func:`csv_columns` header (extra columns ignored; ``dq_present`` and ``q_ik``
    optional; joint names through ``mapping``'s ``joints``) -> a checked :class:`RobotLog`."""
    m = load_mapping(mapping)
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise LogError(f"{path}: {e.strerror or e}") from None
    meta, lines = {}, []
    for line in text.splitlines():
        if line.startswith("#"):
            if line.startswith("# jaxwalk.logs meta ") and not meta:
                meta = json.loads(line[len("# jaxwalk.logs meta "):])
            continue
        if line.strip():
            lines.append(line)
    rows = list(csv.reader(lines))
    if not rows:
        raise LogError(f"{path}: no header row")
    header = [h.strip() for h in rows[0]]
    col = {h: i for i, h in enumerate(header)}
    if "t" not in col:
        raise LogError(f"missing column t in {path.name}: needed for the time of every row")
    try:
        data = np.array([[float(v) for v in r] for r in rows[1:]], np.float64).reshape(-1, len(header))
    except ValueError as e:
        bad = next(i for i, r in enumerate(rows[1:]) if len(r) != len(header) or not _all_float(r))
        raise LogError(f"{path.name} row {bad + 1}: {' '.join(str(e).split())}") from None
    arrays = {}
    for ch in CHANNELS + OPTIONAL_CHANNELS:
        names = [f"{ch}.{m.joint_name(c) if c in LEG_JOINTS else c}" for c in COLUMNS[ch]]
        there = [n in col for n in names]
        if not any(there) and ch in ("dq_present", "q_ik"):
            continue
        if not all(there):
            raise LogError(f"missing column {names[there.index(False)]} in {path.name}: needed for {ch}")
        arrays[ch] = data[:, [col[n] for n in names]]
    return _assemble_file(path, data[:, col["t"]], arrays, meta, m, tolerance)


def _all_float(r) -> bool:
    try:
        [float(v) for v in r]
    except ValueError:
        return False
    return True


# ---------------------------------------------------------------- any format, and the check
READERS = {".bag": read_bag, ".csv": read_csv, ".npz": read_npz}


def read_log(path, mapping=None, *, tolerance: float = RESAMPLE_TOLERANCE) -> RobotLog:
    """:func:`read_bag`, :func:`read_csv` or :func:`read_npz` by the file's suffix."""
    path = Path(path)
    reader = READERS.get(path.suffix.lower())
    if reader is None:
        raise LogError(f"{path}: unknown log format {path.suffix!r} (expected .bag, .csv or .npz)")
    return reader(path, mapping, tolerance=tolerance)


def write_log(log: RobotLog, path, mapping=None, *, overwrite: bool = False) -> Path:
    """:func:`write_bag`, :func:`write_csv` or :func:`write_npz` by the file's suffix."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".bag":
        return write_bag(log, path, mapping, overwrite=overwrite)
    if suffix == ".csv":
        return write_csv(log, path, overwrite=overwrite)
    if suffix == ".npz":
        return write_npz(log, path, overwrite=overwrite)
    raise LogError(f"{path}: unknown log format {path.suffix!r} (expected .bag, .csv or .npz)")


def summary(log: RobotLog) -> str:
    """What ``python -m jaxwalk.logs check`` prints: the topics (rate, gaps) and the channels."""
    meta = log.meta
    lines = [f"{meta.get('source', 'log')}: {len(log)} ticks of {TICK * 1e3:.0f} ms = {log.duration:.2f} s "
             f"(t0 = {meta.get('t0_ns', 0) * 1e-9:.3f} s ROS time)"]
    topics = meta.get("topics", {})
    if topics:
        lines.append(f"  {'topic':<44} {'msgs':>7} {'rate Hz':>8} {'expected':>8} {'max gap ms':>10}  type")
        for src, info in topics.items():
            exp = info.get("expected_period_ms")
            lines.append(f"  {src:<44} {info['messages']:>7} {1e3 / info['period_ms']:>8.1f} "
                         f"{(f'{1e3 / exp:.0f}' if exp else '-'):>8} {info['max_gap_ms']:>10.1f}  "
                         f"{info.get('type') or '-'}" + ("  (record time: header stamps are 0)"
                                                         if info.get("stamps") == "record" else ""))
    lines.append(f"  {'channel':<12} {'shape':<10} {'unit':<8} range")
    for name, v in log.channels().items():
        extra = f"  Fz [{v[:, 2].min():+.4g} .. {v[:, 2].max():+.4g}] N" if name.startswith("ft_") else ""
        lines.append(f"  {name:<12} {str(v.shape):<10} {UNITS[name]:<8} [{v.min():+.4g} .. {v.max():+.4g}]{extra}")
    for src, why in meta.get("left_out", {}).items():
        lines.append(f"  left out (optional): {src}: {why}")
    rp = meta.get("median_roll_pitch_rad")
    dq_from = "velocity field" if meta.get("dq_source") == "velocity" else "positions (finite differences)"
    lines.append(f"  dq_present from the {dq_from}"
                 f"; IMU reference {meta.get('imu_reference', '?')}"
                 + (f"; median pelvis roll {rp[0]:+.3f} rad, pitch {rp[1]:+.3f} rad" if rp else ""))
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m jaxwalk.logs check LOG [--mapping M]`` / ``convert LOG OUT [--mapping M] [--overwrite]``.

    Exit status 0 for a usable log, 2 with one line on stderr for one that is not.
    """
    ap = argparse.ArgumentParser(prog="python -m jaxwalk.logs",
                                 description="Check or convert a THORMANG3 log (ROS 1 .bag, .csv, .npz).")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="read and check a log; print its topics, rates, gaps and channels")
    c.add_argument("log")
    c.add_argument("--mapping", help="YAML file with topic / joint names other than the ROBOTIS defaults")
    v = sub.add_parser("convert", help="read and check a log, write it as .bag, .csv or .npz")
    v.add_argument("log")
    v.add_argument("out")
    v.add_argument("--mapping")
    v.add_argument("--overwrite", action="store_true")
    args = ap.parse_args(argv)
    try:
        log = read_log(args.log, args.mapping)
        if args.cmd == "check":
            print(summary(log))
            print(f"OK: {len(log)} ticks, {log.duration:.2f} s")
        else:
            out = write_log(log, args.out, None if Path(args.out).suffix.lower() != ".bag" else args.mapping,
                            overwrite=args.overwrite)
            print(f"wrote {out} ({len(log)} ticks, {log.duration:.2f} s)")
    except (LogError, OSError) as e:
        msg = f"{e.filename}: {e.strerror or e}" if isinstance(e, OSError) and e.filename else str(e)
        print(f"python -m jaxwalk.logs {args.cmd}: {' '.join(msg.split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
