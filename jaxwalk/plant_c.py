"""MuJoCo C plant of the leg servos: one 8 ms control tick of physics, as :func:`jaxwalk.sim.rollout`
steps MJX, so the experiments that step MuJoCo C (``experiments/mjx_vs_c.py``,
``experiments/robot_standin.py``) run the same servo model as the batched rollouts
(:attr:`jaxwalk.sim.SimConfig.servo`).

* ``servo = "spring"``: MuJoCo position actuators (ROBOTIS's Gazebo stiffness, the old model). Tick k
  writes ``ctrl[:12] = q_cmd_k`` and steps; the command acts in the tick it was computed (no latency).
* ``servo = "dynamixel" | "dynamixel_soft"``: :func:`dynamixel_model` turns the 12 leg actuators into
  torque motors (as :func:`jaxwalk.sim.dynamixel_model` does on the mjx.Model) and every physics
  substep runs :func:`jaxwalk.servo.servo_step` on NumPy arrays. The goal on the bus in tick k is the
  command computed in tick k-1 (the keyframe's ``ctrl`` in tick 0; ROBOTIS's sync-write latency,
  :data:`jaxwalk.servo.COMMAND_DELAY_TICKS`):

.. math::

    g_k = q^{cmd}_{k-1}\\ (g_0 = \\mathrm{ctrl}_{key}),\\qquad
    \\text{per substep: } (s, \\tau) \\leftarrow \\mathrm{servo\\_step}(s, g_k, q, \\dot q),\\
    \\mathrm{ctrl}_{0:12} = \\tau,\\ \\mathrm{mj\\_step}

The servo runs at the physics rate (``dt = model.opt.timestep``, ``n_substeps = 8 ms / dt``): 2 ms x 4
in MJX and in the MuJoCo C model as loaded; the stand-in's 1 ms x 8 runs it at 1 ms.

The world's model errors (``jaxwalk.randomize.ModelErrors``) act as in MJX: apply them to the MjModel
first (``jaxwalk.randomize.apply_world``, position-servo fields), then build the plant with
``errors=world.model``: ``kp_scale`` scales the position loop, ``kv_scale`` the velocity PI,
``torque_scale`` the torque limit, and ``joint_offset`` is the servo's calibration error.

The plant itself imports NumPy and MuJoCo only (no JAX).
"""

from __future__ import annotations

from typing import Optional

import mujoco
import numpy as np

from jaxwalk import robot
from jaxwalk import servo as SV

DT = 0.008  # s, control tick (jaxwalk.sim.DT)
SERVOS = SV.SERVO_MODELS  # jaxwalk.sim.SERVOS


def check_servo(servo: str) -> str:
    if servo not in SERVOS:
        raise ValueError(f"servo={servo!r}: expected one of {SERVOS}")
    return servo


def dynamixel_model(model, errors=None, variant: str = "dynamixel") -> SV.ServoParams:
    """Turn an MjModel's 12 leg actuators into the Dynamixel's torque motors, **in place** (gain 1, no
    bias, control and force ranges = the servo's torque limit), and return the servo constants
    (float64) with the world's errors applied: the NumPy/MuJoCo C copy of
    :func:`jaxwalk.sim.dynamixel_model` (``tests/test_plant_c.py`` keeps the two equal).

    ``errors``: a ``jaxwalk.randomize.ModelErrors`` (``kp_scale``, ``kv_scale``, ``torque_scale``) or
    ``None`` (no errors)."""
    s0 = SV.default_servo(variant=variant)
    sp = SV.ServoParams(*[np.asarray(a, np.float64) for a in s0])
    if errors is not None:
        kp, kv, ts = (np.asarray(getattr(errors, k), np.float64) for k in ("kp_scale", "kv_scale", "torque_scale"))
        sp = sp._replace(kpp=sp.kpp * kp, kvp=sp.kvp * kv, kvi=sp.kvi * kv, tau_lim=sp.tau_lim * ts)
    rng = np.stack([-sp.tau_lim, sp.tau_lim], axis=-1)
    model.actuator_gainprm[:SV.N, 0] = 1.0
    model.actuator_biasprm[:SV.N, :3] = 0.0
    model.actuator_ctrlrange[:SV.N] = rng
    model.actuator_forcerange[:SV.N] = rng
    return sp


class Plant:
    """The leg servos and physics of one robot in MuJoCo C, ticked every 8 ms.

    ``Plant(model, servo, errors=None)`` (converts ``model`` in place for a Dynamixel servo), then
    ``reset(data)`` once the state of ``data`` is set (keyframe, height), then ``tick(data, q_cmd)``
    per control tick. Exposes ``servo``, ``params`` (:class:`jaxwalk.servo.ServoParams`, Dynamixel
    only), ``state`` (:class:`jaxwalk.servo.ServoState`: motor position, integrator, overload state,
    ``tripped``), ``goal`` (the goal on the bus in the next tick), :attr:`tripped` and
    :attr:`trip_tick` (the first tick after which a servo had shut down, or ``None``).
    """

    def __init__(self, model, servo: str = "spring", errors=None, n_substeps: Optional[int] = None):
        self.model = model
        self.servo = check_servo(servo)
        self.dynamixel = servo != "spring"
        dt = float(model.opt.timestep)
        n = int(round(DT / dt)) if n_substeps is None else int(n_substeps)
        if n < 1 or (n_substeps is None and abs(n * dt - DT) > 1e-12):
            raise ValueError(f"timestep={dt} s must divide the {DT} s tick (or pass n_substeps)")
        self.n_substeps = n
        # = robot.leg_qpos_adr / leg_dof_adr (the rubber sole's joints sit between the legs), without JAX
        self.q_adr = np.array([model.joint(j).qposadr[0] for j in robot.LEG_JOINTS])
        self.v_adr = np.array([model.joint(j).dofadr[0] for j in robot.LEG_JOINTS])
        self.params = dynamixel_model(model, errors, servo) if self.dynamixel else None
        off = None if errors is None else getattr(errors, "joint_offset", None)
        self.offset = np.zeros(SV.N) if off is None else np.asarray(off, np.float64)
        self.state, self.goal, self.ticks, self.trip_tick = None, None, 0, None

    def reset(self, data, q_goal0=None):
        """Start from the state in ``data`` (qpos set): the servo's motor side at the joints, the goal
        on the bus ``q_goal0`` (default: the keyframe's ``ctrl``), ``ctrl`` as :func:`jaxwalk.sim.rollout`
        starts it (the goal for the position actuators, 0 for the torque motors); then ``mj_forward``."""
        q0 = np.array(self.model.key_ctrl[0]) if q_goal0 is None else np.asarray(q_goal0, np.float64)
        if self.dynamixel:
            data.ctrl[:] = 0.0
            self.state = SV.servo_init(np.array(data.qpos[self.q_adr]))
            self.goal = np.array(q0[:SV.N], np.float64)
        else:
            data.ctrl[:] = q0
        self.ticks, self.trip_tick = 0, None
        mujoco.mj_forward(self.model, data)

    def tick(self, data, q_cmd, xfrc_applied=None):
        """One 8 ms control tick: the command ``q_cmd`` (12,) of this tick, ``n_substeps`` ``mj_step``.
        ``xfrc_applied`` (nbody, 6): the tick's external wrenches (pushes), else left as is."""
        m = self.model
        if xfrc_applied is not None:
            data.xfrc_applied[:] = xfrc_applied
        if not self.dynamixel:
            data.ctrl[:SV.N] = q_cmd
            for _ in range(self.n_substeps):
                mujoco.mj_step(m, data)
        else:
            if self.state is None:
                raise RuntimeError("Plant.reset(data) before the first tick")
            goal, dt = self.goal, float(m.opt.timestep)  # the goal sync-written at this cycle's start
            for _ in range(self.n_substeps):
                self.state, tau = SV.servo_step(self.state, goal, data.qpos[self.q_adr], data.qvel[self.v_adr],
                                                self.params, dt, self.offset)
                data.ctrl[:SV.N] = tau
                mujoco.mj_step(m, data)
            self.goal = np.array(q_cmd[:SV.N], np.float64)  # sync-written next cycle
        self.ticks += 1
        if self.trip_tick is None and self.tripped.any():
            self.trip_tick = self.ticks - 1

    @property
    def tripped(self) -> np.ndarray:
        """(12,) bool: servos that shut down on overload (always False for the spring)."""
        if self.state is None:
            return np.zeros(SV.N, bool)
        return np.asarray(self.state.tripped, bool)

    def tripped_joints(self) -> list:
        return [robot.LEG_JOINTS[j] for j in np.flatnonzero(self.tripped)]
