"""The NumPy-only walking controller for the robot's PC (DESIGN.md: "the controller runs in two places").

::

    rt = Runtime.from_file("export_dir/jaxwalk_params.yaml")     # or Runtime(params, kind)
    rt.load_plan(jaxwalk.gait.straight_walk(n_steps=10))          # reference generated once (NumPy)
    while True:                                                   # every 8 ms
        q_cmd, status = rt.step(measurements, t)                  # t: s since the plan start
        send(q_cmd)                                               # 12 joint positions, ROBOTIS order

Start-up: ticks at ``t < 0`` are the robot standing in the initial pose on the plan's first
reference while the new gains and offsets blend in, as SetBalanceParam does on the robot
(``startup`` s, default the ROBOTIS 2 s; :mod:`jaxwalk.balance.startup`); call :meth:`Runtime.step`
from ``t = -startup`` to get it, exactly as the simulator runs every rollout. A caller that starts
at ``t = 0`` gets the gains at once (``updating_duration`` 0).

Per tick: the plan's GaitReference at ``round(t / dt)`` (held at the final stance after the plan),
in S_robot (:func:`jaxwalk.gait.to_robot_frame`), goes with the readings into
:func:`jaxwalk.balance.control_tick` — the same function the JAX simulator runs, here with NumPy
arrays (``jaxwalk.xp``). No JAX module is imported.

Stops (latched; the last command is held, thesis Sec. 4.3): the controller's fall detection
(|roll| or |pitch| > ``safety.fall_angle``, Sec. 4.3.2) and communication-breakdown detection (IMU
or an F/T sensor frozen for ``safety.freeze_time``, Sec. 4.3.3), switched on by ``safety=True``
whatever the parameter file says (the ROBOTIS preset has them off because the ROBOTIS stack has
none); and, in the runtime itself, a non-finite or mis-shaped reading, time going backwards, or
no call for longer than ``freeze_time`` (the control loop itself broke down).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Optional

import numpy as np

from jaxwalk.balance import control_tick, init_state
from jaxwalk.balance.startup import UPDATING_DURATION, blend_factor, startup_params
from jaxwalk.export import load
from jaxwalk.gait.generator import GaitConfig, to_robot_frame
from jaxwalk.gait.numpy_generator import generate_numpy
from jaxwalk.params import Params, as_arrays, validate
from jaxwalk.types import CONTROLLERS, Controller, GaitReference, Measurements
from jaxwalk.xp import python_scalars

N_JOINTS = 12


class Status(NamedTuple):
    """What one tick did."""

    tick: int  # reference tick used
    t: float  # s, time passed to step()
    step_index: int  # current step of the plan
    phase: int  # controller phase (ROBOTIS 0-8 / thesis Table 4.1)
    stopped: bool  # latched safety stop: the command is the held last one
    fall: bool
    comm_break: bool
    ik_hold: bool  # IK unreachable this tick: previous command kept
    saturated: bool
    plan_done: bool  # past the end of the plan (final stance held)
    reason: str  # why the runtime stopped ("" while running)


def _scalar_leaves(params: Params) -> Params:
    """0-d parameter leaves as Python floats: the same float64 values, the scalar type of the
    controller's components (:func:`jaxwalk.xp.components`). Arithmetic on a 0-d array costs ~1 us,
    on a NumPy scalar ~0.07 us, on two Python floats ~0.03 us, and a Python float times a NumPy
    scalar ~0.08 us; the controller does ~1000 per tick. (Python floats raise on a division by
    zero: every parameter divisor has a positive lower bound in :func:`jaxwalk.params.validate`.)"""
    return Params(*[g._replace(**{f: float(v) for f, v in zip(g._fields, g) if np.ndim(v) == 0})
                    for g in params])


def _split_ticks(ref: GaitReference) -> list:
    """Per-tick GaitReference list (Python floats, ints and bools where the field is a scalar: the
    scalar kinds of the controller's components, :func:`jaxwalk.xp.components`)."""
    n = len(ref.t)
    cols = []
    for f in ref:
        if f is None:
            cols.append([None] * n)
            continue
        a = np.asarray(f)
        if a.ndim == 1:
            cols.append(a.astype(np.float64).tolist() if a.dtype.kind == "f" else a.tolist())
        else:
            cols.append([np.ascontiguousarray(a[k]) for k in range(n)])
    return [GaitReference(*row) for row in zip(*cols)]


class Runtime:
    """One robot, real time, NumPy. See the module docstring."""

    def __init__(self, params: Params, kind: Controller | str = Controller.ROBOTIS,
                 gait_config: Optional[GaitConfig] = None, safety: bool = True, startup: float = UPDATING_DURATION):
        if kind not in CONTROLLERS:
            raise ValueError(f"unknown controller kind {kind!r}; expected one of {CONTROLLERS}")
        validate(params)
        if safety:
            params = params._replace(safety=params.safety._replace(fall_enable=1.0, comm_enable=1.0))
        self.params = _scalar_leaves(as_arrays(params))
        self.kind = kind
        self.dt = float(self.params.common.dt)
        if not 0.0 <= float(startup) <= 10.0:
            raise ValueError(f"startup={startup} s: must be in [0, 10]")
        self.startup = float(startup)
        self.gait_config = gait_config or GaitConfig(variant="robotis" if kind == "robotis" else "thesis")
        if abs(self.gait_config.dt - self.dt) > 1e-12:
            raise ValueError(f"gait_config.dt = {self.gait_config.dt} s differs from common.dt = {self.dt} s")
        # the GPG's stair options of the export (params.gait, searched by a tuning job): the plan's reference
        # takes them as the simulator did; a gait_config with its own non-zero options as well is refused
        g = self.params.gait
        self.gait_options = g if any(float(getattr(g, f)) != 0.0 for f in g._fields) else None
        cfg_opts = {f: getattr(self.gait_config, f) for f in g._fields if getattr(self.gait_config, f) != 0.0}
        if self.gait_options is not None and cfg_opts:
            raise ValueError(f"stair options twice: the parameters' gait group and gait_config {cfg_opts}: give them once")
        self.freeze_time = float(self.params.safety.freeze_time) if safety else math.inf
        self.refs: list = []
        self.ref_robot: Optional[GaitReference] = None
        self.reset()

    @classmethod
    def from_file(cls, path, **kw) -> "Runtime":
        """A runtime from an export (:func:`jaxwalk.export.load`): its parameters and controller kind."""
        ex = load(path)
        kw.setdefault("kind", ex.kind)
        return cls(ex.params, **kw)

    # ------------------------------------------------------------------ plan
    def plan_reference(self, plan, n_ticks: Optional[int] = None) -> GaitReference:
        """The plan's reference in S_global (NumPy GPG with this runtime's gait config and stair options)."""
        return generate_numpy(plan, self.gait_config, n_ticks, options=self.gait_options)

    def load_plan(self, plan, n_ticks: Optional[int] = None) -> GaitReference:
        """Generate the plan's reference once (NumPy :func:`generate_numpy`), refuse an infeasible plan,
        and restart the controller. Returns the S_robot reference (leading time axis)."""
        ref = self.plan_reference(plan, n_ticks)
        if bool(np.any(ref.infeasible)):
            raise ValueError("footstep plan is infeasible (jaxwalk.gait.check_plan / swing planning, thesis 3.4.2): "
                             "run jaxwalk.gait.validate_plan(plan) for the offending step")
        self.ref_robot = to_robot_frame(ref)
        self.refs = _split_ticks(self.ref_robot)
        self.reset()
        return self.ref_robot

    def reset(self, q0=None):
        """Forget the controller state; the next :meth:`step` re-initialises it from its readings."""
        self._state = None
        self._q0 = None if q0 is None else np.asarray(q0, np.float64)
        self._q_hold = None
        self._t_prev = None
        self._reason = ""

    # ------------------------------------------------------------------ tick
    _READINGS = (("ft_r", 6), ("ft_l", 6), ("imu_quat", 4), ("imu_gyro", 3), ("joint_pos", N_JOINTS))

    def _check(self, meas: Measurements, t: float) -> str:
        vals = []
        for name, n in self._READINGS:
            v = getattr(meas, name)
            if (v.shape if type(v) is np.ndarray else np.shape(v)) != (n,):
                return f"sensor reading {name} has shape {np.shape(v)}, expected ({n},)"
            vals.append(v)
        x = np.concatenate(vals)
        if np.count_nonzero(np.isfinite(x)) != x.size:  # one test for all readings; then find the culprit
            for (name, _), v in zip(self._READINGS, vals):
                if not np.all(np.isfinite(v)):
                    return f"sensor reading {name} is not finite: {v}"
        if not math.isfinite(t):
            return f"time t = {t} is not finite"
        if self._t_prev is not None:
            if t < self._t_prev - 1e-9:
                return f"time went backwards: t = {t} s after {self._t_prev} s"
            if t - self._t_prev > self.freeze_time + 1e-9:
                return (f"communication breakdown: no tick for {t - self._t_prev:.3f} s "
                        f"(> freeze_time {self.freeze_time} s)")
        return ""

    def _status(self, k, t, diag=None, plan_done=False) -> Status:
        r = self.refs[k]
        if diag is None:
            return Status(k, t, int(r.step_index), -1, True, False, self._reason.startswith("communication"),
                          False, False, plan_done, self._reason)
        return Status(k, t, int(r.step_index), int(diag.phase), bool(diag.stopped), bool(diag.fall),
                      bool(diag.comm_break), bool(diag.ik_hold), bool(diag.saturated), plan_done, self._reason)

    def step(self, meas: Measurements, t: float):
        """One 8 ms tick: ``(readings, time since the plan start [s]) -> (q_cmd (12,), Status)``;
        ``t < 0``: the start-up (module docstring)."""
        if not self.refs:
            raise RuntimeError("no footstep plan loaded: call Runtime.load_plan(plan) first")
        t = float(t)
        n = len(self.refs)
        k = min(max(int(round(t / self.dt)), 0), n - 1)
        plan_done = t / self.dt > n - 1
        if not self._reason:
            self._reason = self._check(meas, t)
        if self._reason:  # runtime-level stop: hold the last command
            if self._q_hold is None:
                self._q_hold = np.asarray(meas.joint_pos, np.float64).copy() if self._q0 is None else self._q0
            return self._q_hold.copy(), self._status(k, t, plan_done=plan_done)
        self._t_prev = t
        ref = self.refs[k]
        meas = meas._replace(t=t)
        if self._state is None:
            # 0-d state leaves as Python scalars, as the parameters (_scalar_leaves)
            self._state = python_scalars(init_state(self.params, ref, meas, q0=self._q0))
        params = self.params
        if t < 0.0 and self.startup > 0.0:  # start-up blend (bit-identical to self.params once finished)
            params = startup_params(params, blend_factor(t, self.startup, self.dt))
        self._state, q, diag = control_tick(self._state, ref, meas, params, self.kind)
        self._q_hold = q
        if bool(diag.stopped):
            self._reason = "fall detected" if bool(diag.fall) else (
                "communication breakdown: a sensor is frozen" if bool(diag.comm_break) else "safety stop")
        return np.array(q, dtype=np.float64), self._status(k, t, diag, plan_done)

    @property
    def stopped(self) -> bool:
        return bool(self._reason)

    @property
    def n_ticks(self) -> int:
        return len(self.refs)
