"""Closed loop in MJX: GPG -> sensors with faults -> balance control -> IK -> servos -> physics.

One pure rollout, ``rollout(params, scenario, key, cfg, mx) -> (Outcome, Log | None)``, is a
``lax.scan`` over 8 ms control ticks (thesis Fig. 2.1/4.1) with ``cfg.n_substeps`` MJX steps per
tick. Per tick:

1. the gait reference of the tick (the whole plan is generated once per rollout by
   :func:`jaxwalk.gait.generate`, thesis Ch. 3) and its S_robot form;
2. the true sensor readings (:func:`jaxwalk.robot.true_measurements`) through the fault model
   (:func:`jaxwalk.sensors.sensor_step`);
3. the balance controller and the per-tick path to joint commands
   (:func:`jaxwalk.balance.control_tick`: corrections -> IK -> joint feedback);
4. servo targets and push forces into MJX, ``n_substeps`` physics steps.

A rollout that diverges (NaN/inf, |qacc| > ``cfg.max_qacc``), falls (tilt > ``cfg.fall_tilt``
or pelvis lower than ``cfg.fall_height`` above the lowest sole) or hits a safety stop is marked
failed and **frozen** (its state stops changing, its metrics stop accumulating), so it never
poisons its neighbours in the batch or the optimiser.

Batching: :func:`simulate` vmaps over any mix of gains, scenarios and noise seeds and shards the
batch across all devices (``jax.sharding``, 1-D mesh ``"batch"``): the local ones, or with
``jax.distributed`` every process's (:mod:`jaxwalk.distributed`, ``docs/scaling.md``).
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from pathlib import Path
from typing import Callable, NamedTuple, Optional

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from mujoco import mjx

from jaxwalk import balance, gait, model_file, randomize, replay, robot, sensors
from jaxwalk import params as P
from jaxwalk import scenarios as SC
from jaxwalk import servo as SV
from jaxwalk import terrain as T
from jaxwalk.autodiff import reverse_mode_solver
from jaxwalk.balance import startup as su
from jaxwalk.distributed import barrier
from jaxwalk.metrics import (
    FAIL_DIVERGED,
    FAIL_FALL,
    FAIL_INFEASIBLE,
    FAIL_NONE,
    FAIL_OVERLOAD,
    FAIL_SAFETY_STOP,
    TIP_MARGIN,
    Outcome,
)
from jaxwalk.rotation import quat_mul, quat_rotate, quat_to_mat, quat_to_roll_pitch
from jaxwalk.types import (
    CONTROLLERS,
    LEFT_SWING,
    NOISE_LEVELS,
    RIGHT_SWING,
    Controller,
    Noise,
    Physics,
    check_physics,
)

DT = 0.008
SERVOS = SV.SERVO_MODELS  # "spring" and jaxwalk.servo.VARIANTS
MAX_STARTUP = 60.0  # s: the SetBalanceParam blend (reality check (e) stretches it to 40 s for a slow CoM shift)
SOLE_HALF_LENGTH, SOLE_HALF_WIDTH, SOLE_OUTBOARD = T.SOLE_LENGTH / 2, T.SOLE_WIDTH / 2, T.SOLE_LATERAL_OFFSET
# Warp's contact and constraint buffers (MJX-JAX sizes them from the model: 32 contacts, 152 rows). Per world:
# the JAX budget + 50 % (assumption: MuJoCo Warp shares naconmax across worlds, and a world over it loses
# contacts with a printed overflow warning); njmax = 4 pyramid rows per contact + the JAX impl's 24 other rows.
WARP_CONTACTS_PER_WORLD = 48
WARP_NJMAX = 4 * WARP_CONTACTS_PER_WORLD + 24


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """Static configuration of a batch of rollouts (hashable: a jit static argument)."""

    controller: Controller = Controller.ROBOTIS  # a string is taken as its Controller
    gait: gait.GaitConfig = gait.GaitConfig(variant="robotis")
    n_ticks: int = 1
    n_substeps: int = 4  # 2 ms physics steps per 8 ms tick
    log: bool = False
    fall_tilt: float = 0.5  # rad, |roll| or |pitch| of the pelvis
    fall_height: float = 0.45  # m, pelvis above the lowest sole
    max_qacc: float = 1e6  # divergence threshold
    landing_window: float = 0.2  # s after the planned touch-down for the peak landing force
    # s of start-up before the plan: the robot stands in the initial pose while the gains blend in
    # (SetBalanceParam's quintic, jaxwalk.balance.startup); 0 applies them at t = 0 (updating_duration 0)
    startup: float = 2.0
    # leg servos: "spring" = MuJoCo position actuators with ROBOTIS's Gazebo stiffness (the old model);
    # "dynamixel" = the H54 cascade of jaxwalk.servo per substep, 8 ms command latency, overload shutdown;
    # "dynamixel_mid" / "dynamixel_soft" = the same with the loops x0.7 / x0.5 (jaxwalk.servo.VARIANTS)
    servo: str = SV.DEFAULT_SERVO
    # the GPG's stair options from each rollout's params.gait (jaxwalk.params.GaitOptions: a search over
    # them gives every candidate its own reference) instead of the static gait config's fields
    gait_from_params: bool = False
    # MJX physics backend (jaxwalk.types.Physics): "jax" or "warp" (MuJoCo Warp; no gradients). The model
    # passed with this config must be put with the same impl (jaxwalk.robot.put_model(model, physics))
    physics: Physics = Physics.JAX

    @property
    def startup_ticks(self) -> int:
        return int(round(self.startup / DT))

    def __post_init__(self):
        if self.controller not in CONTROLLERS:
            raise ValueError(f"controller={self.controller!r}: expected one of {CONTROLLERS}")
        object.__setattr__(self, "controller", Controller(self.controller))
        if self.n_ticks < 1 or self.n_substeps < 1:
            raise ValueError(f"n_ticks={self.n_ticks}, n_substeps={self.n_substeps}: both must be >= 1")
        if self.servo not in SERVOS:
            raise ValueError(f"servo={self.servo!r}: expected one of {SERVOS}")
        object.__setattr__(self, "physics", check_physics(self.physics))
        if not (0.0 <= self.startup <= MAX_STARTUP) or abs(self.startup / DT - round(self.startup / DT)) > 1e-9:
            raise ValueError(f"startup={self.startup} s: must be a multiple of {DT} s in [0, {MAX_STARTUP:g}]")


class RolloutInputs(NamedTuple):
    """Per-rollout inputs (a pytree: every leaf gets the batch axis): a scenario's plan and start
    (:mod:`jaxwalk.scenarios`) in one sampled world."""

    plan: gait.FootstepPlan
    world: object  # jaxwalk.randomize.WorldParams (faults, model errors, terrain, pushes)
    z0: object  # m, start height of the stance above the floor
    tilt0: object = None  # (2,) rad, initial roll/pitch of the whole robot about its soles (tests, pushes)


class Log(NamedTuple):
    """Per-tick trajectory log of one rollout (leading axis: ticks), S_global / world frame.

    Row k is control tick k: its inputs and outputs (``ref``, ``ft_*``, ``imu_*``, ``q_cmd``,
    ``diag``) belong to the tick's sample at ``k DT``, so ``ft_meas - ft_true`` is exactly the
    calibration and fault model of that sample; the physics after the tick's substeps (``qpos``,
    ``xpos``, ``cob``, ``com``, ``cop``, ``grf``, ``torque``) to ``t = (k + 1) DT``. The sensor
    sample of tick k+1 and ``grf`` of row k come from the same MuJoCo forward pass.
    """

    t: object
    alive: object
    qpos: object  # (19,)
    xpos: object  # (nbody, 3) body positions
    xquat: object  # (nbody, 4)
    cob: object  # (3,) true CoB (pelvis 'cob' site), plan frame
    com: object  # (3,) true whole-body CoM, plan frame
    ref: object  # GaitReference of the tick (S_global)
    ft_true: object  # (2, 6) right, left (sensor frame)
    ft_meas: object  # (2, 6) after the fault model
    imu_true: object  # (10,) quat, gyro, acc
    imu_meas: object  # (10,)
    cop: object  # (2, 3) true CoP of each foot from the contact forces, plan frame (nan when unloaded)
    grf: object  # (2,) N, total normal contact force on each sole
    q_cmd: object  # (12,)
    torque: object  # (12,) actuator forces
    diag: object  # jaxwalk.balance Diagnostics


def controller_gait(controller: str, gait_variant: Optional[str] = None) -> gait.GaitConfig:
    """GPG of a controller: ROBOTIS GPG for ``robotis``, the thesis GPG for ``thesis`` and ``open_loop``
    (the thesis' own Gazebo tests ran its GPG without balance control, Sec. 7)."""
    v = gait_variant or ("robotis" if controller == "robotis" else "thesis")
    return gait.GaitConfig(variant=v)


def default_params(controller: str):
    return P.default_params(P.controller_preset(controller))


# ------------------------------------------------------------------------------------ one rollout
def _contact_cop(m, d, sole_geoms, sole_pos, sole_mat, side_sign):
    """True CoP of one foot from MJX's contact forces: the normal-force-weighted mean of its sole
    contacts (world), the total normal force, and the signed distance of the CoP to the sole
    edge in the foot frame (> 0 inside; sole centre 0.014 m outboard)."""
    c = d._impl.contact
    addr = np.asarray(c.efc_address)  # static layout: 2 (condim - 1) pyramid rows per contact
    rows = addr[:, None] + np.arange(4)[None, :]
    fn = jnp.sum(d._impl.efc_force[rows], axis=1)  # pyramidal: normal force = sum of edge forces
    mine = jnp.any(jnp.isin(c.geom, jnp.asarray(sole_geoms)), axis=1) & (c.dist <= 0.0)
    w = jnp.where(mine, jnp.maximum(fn, 0.0), 0.0)
    total = jnp.sum(w)
    cop = jnp.sum(w[:, None] * c.pos, axis=0) / jnp.maximum(total, 1e-9)
    p = sole_mat.T @ (cop - sole_pos)
    margin = jnp.minimum(SOLE_HALF_LENGTH - jnp.abs(p[0]),
                         SOLE_HALF_WIDTH - jnp.abs(p[1] - side_sign * SOLE_OUTBOARD))
    return cop, total, margin


def _wrench_cop(d, body, sole_pos, sole_mat, side_sign):
    """The same three from the contact wrench on the sole body (``cfrc_ext``), for the Warp backend,
    whose contact list is shared by all worlds of a batch (a world cannot pick its rows cheaply).

    ``cfrc_ext[body]`` = (torque, force) about ``subtree_com[root]``; moved to the sole site and put in
    the sole frame (z up), the CoP on the sole plane is ``x = -tau_y / f_z``, ``y = tau_x / f_z``. It
    equals the contact-weighted mean of :func:`_contact_cop` when the contact points lie on the sole
    plane; it differs by the friction forces' moment arm (contact points ~ half the penetration below)
    and by contacts inside the margin with ``dist > 0``, which it counts."""
    w = d._impl.cfrc_ext[body]
    f = w[3:]
    tau = w[:3] + jnp.cross(d.subtree_com[1] - sole_pos, f)  # about the sole site (root body 1, the pelvis)
    fs, ts = sole_mat.T @ f, sole_mat.T @ tau
    total = jnp.maximum(fs[2], 0.0)
    fz = jnp.maximum(fs[2], 1e-9)
    x, y = -ts[1] / fz, ts[0] / fz
    cop = sole_pos + sole_mat @ jnp.stack([x, y, 0.0 * x])
    margin = jnp.minimum(SOLE_HALF_LENGTH - jnp.abs(x), SOLE_HALF_WIDTH - jnp.abs(y - side_sign * SOLE_OUTBOARD))
    return cop, total, margin


_WARP_SOURCE = {}  # id(mjx.Model) -> its MjModel: MJX-Warp's make_data needs the MjModel


def put_model(model, physics: str = "jax"):
    """The mjx.Model of ``model`` for ``physics`` (:func:`jaxwalk.robot.put_model`), remembered for
    :func:`initial_data` (Warp's ``make_data`` takes the MjModel, not the mjx.Model)."""
    mx = robot.put_model(model, physics)
    if mx.impl.value == Physics.WARP:
        _WARP_SOURCE[id(mx)] = (model, mx)  # mx kept alive: its id stays unique
    return mx


_TEMPLATES = {}


def initial_data(mx, n_worlds: int = 1):
    """``mjx.Data`` to start a rollout from (call inside the traced function: large buffers are made
    there, not embedded as constants). JAX: ``mjx.make_data(mx)``. Warp: ``make_data`` of the MjModel
    with contact buffers for ``n_worlds`` worlds (``naconmax`` counts all worlds of one Warp call, i.e.
    one vmapped batch on one device)."""
    if mx.impl.value != Physics.WARP:
        return mjx.make_data(mx)
    if id(mx) not in _WARP_SOURCE:
        raise ValueError("physics='warp': the model was not made by jaxwalk.sim.put_model(model, 'warp')")
    k = (id(mx), int(n_worlds))
    if k not in _TEMPLATES:
        model = _WARP_SOURCE[id(mx)][0]
        with jax.ensure_compile_time_eval():  # concrete arrays even when called while tracing
            d = mjx.make_data(model, impl="warp", naconmax=int(n_worlds) * WARP_CONTACTS_PER_WORLD, njmax=WARP_NJMAX,
                              device=jax.local_devices()[0])
            _TEMPLATES[k] = jax.tree.map(np.asarray, d)

    def leaf(x):  # a constant buffer (zeros, -1) is made in the program, the others embedded (small)
        flat = x.reshape(-1)
        return jnp.full(x.shape, flat[0], x.dtype) if flat.size and np.all(flat == flat[0]) else jnp.asarray(x)

    return jax.tree.map(leaf, _TEMPLATES[k])


def _static_geom_poses(m, d):
    """``d`` with the poses of the world body's geoms (floor, terrain boxes) from the model ``m``.

    MuJoCo Warp treats geoms on the world body as static: their ``geom_xpos`` / ``geom_xmat`` are computed
    once, in ``make_data``, and never again (``mujoco_warp/_src/smooth.py`` kinematics), so terrain boxes
    moved in ``geom_pos`` / ``geom_quat`` (the worlds' terrain and its errors) would stay where the MJCF has
    them. The world body sits at the origin: the pose is the model's own."""
    ids = np.flatnonzero(np.asarray(m.geom_bodyid) == 0)  # static: the layout
    return d.replace(geom_xpos=d.geom_xpos.at[ids].set(m.geom_pos[ids]),
                     geom_xmat=d.geom_xmat.at[ids].set(jax.vmap(quat_to_mat)(m.geom_quat[ids])))


def dynamixel_model(m, errors, variant: str = "dynamixel"):
    """``(ServoParams, model)`` for ``servo = "dynamixel"``: the leg actuators become torque motors
    (gain 1, no bias, control and force ranges = the servo's torque limit) that
    :func:`jaxwalk.servo.servo_step` drives per substep. The world's servo errors act on the loops:
    ``kp_scale`` on the position loop, ``kv_scale`` on the velocity PI, ``torque_scale`` on the limit;
    ``joint_offset`` is passed to the servo as its calibration error."""
    s0 = SV.default_servo(variant=variant)
    f32 = m.actuator_gainprm.dtype
    sp = SV.ServoParams(*[jnp.asarray(a, f32) for a in s0])
    sp = sp._replace(kpp=sp.kpp * errors.kp_scale, kvp=sp.kvp * errors.kv_scale, kvi=sp.kvi * errors.kv_scale,
                     tau_lim=sp.tau_lim * errors.torque_scale)
    rng = jnp.stack([-sp.tau_lim, sp.tau_lim], axis=-1).astype(f32)
    m = m.tree_replace({
        "actuator_gainprm": m.actuator_gainprm.at[:SV.N, 0].set(1.0),
        "actuator_biasprm": m.actuator_biasprm.at[:SV.N, :3].set(0.0),
        "actuator_ctrlrange": m.actuator_ctrlrange.at[:SV.N].set(rng),
        "actuator_forcerange": m.actuator_forcerange.at[:SV.N].set(rng)})
    return sp, m


def uses_gait_params(params) -> bool:
    """Host-side: whether concrete ``params`` (a batch too) carry non-zero stair options in ``params.gait``,
    so a run of them needs ``SimConfig.gait_from_params`` (else the options would be ignored)."""
    return any(bool(np.any(np.asarray(v) != 0.0)) for v in params.gait)


def reference(params, scenario: RolloutInputs, cfg: SimConfig) -> gait.GaitReference:
    """A rollout's gait reference (S_global, ``cfg.n_ticks``): the GPG of ``cfg.gait`` on the scenario's
    plan, with the stair options of ``params.gait`` where ``cfg.gait_from_params`` (pure; vmap it)."""
    return gait.generate(scenario.plan, cfg.gait, cfg.n_ticks, options=params.gait if cfg.gait_from_params else None)


def rollout(params, scenario: RolloutInputs, key, cfg: SimConfig, mx, n_worlds: int = 1):
    """One closed-loop rollout; pure (vmap/jit it). Returns ``(Outcome, Log or None)``.

    The first ``cfg.startup`` s (plan time ``[-startup, 0)``) are the robot's start-up: it stands on
    the plan's first reference while SetBalanceParam blends the gains and offsets in
    (:mod:`jaxwalk.balance.startup`); metrics count it (a robot that shakes or falls while the gains
    come on has failed), the log keeps only the plan's ticks, and times are plan times.

    Every random draw of a rollout comes from its world record (``scenario.world``: sensor key,
    model errors, terrain error, pushes), so the rollout is replayed exactly from that record;
    ``key`` is accepted for the batched signature and not used.

    ``mx`` must be put with ``cfg.physics`` (:func:`put_model`). ``n_worlds``: rollouts in one vmapped
    batch (Warp sizes its shared contact buffer by it; :func:`batched_rollout` passes it).
    """
    if mx.impl.value != cfg.physics:
        raise ValueError(f"physics={cfg.physics.value!r} but the model was put with impl={mx.impl.value!r}: "
                         "use jaxwalk.sim.put_model(model, physics)")
    warp = cfg.physics == Physics.WARP
    world = scenario.world
    m = randomize.apply_world(mx, world)
    dyn = cfg.servo != "spring"
    if dyn:
        sp, m = dynamixel_model(m, world.model, cfg.servo)
    ref_g = reference(params, scenario, cfg)
    ref_r = gait.to_robot_frame(ref_g)
    nbody = mx.nbody
    pelvis = 1

    # initial state: the ROBOTIS initial pose on the start stance (keyframe 0), raised by z0
    d = initial_data(mx, n_worlds)
    if warp:
        d = _static_geom_poses(m, d)
    qpos0 = jnp.asarray(mx.key_qpos[0]).at[2].add(scenario.z0)
    if scenario.tilt0 is not None:  # rotate the robot about the point between its soles
        r, p_ = scenario.tilt0[0], scenario.tilt0[1]
        qr = jnp.stack([jnp.cos(r / 2), jnp.sin(r / 2), 0.0 * r, 0.0 * r])
        qp = jnp.stack([jnp.cos(p_ / 2), 0.0 * p_, jnp.sin(p_ / 2), 0.0 * p_])
        q = quat_mul(qr, qp)
        h = qpos0[2] - scenario.z0
        pivot = jnp.stack([0.0 * h, 0.0 * h, scenario.z0])
        pos = pivot + quat_rotate(q, qpos0[:3] - pivot)
        qpos0 = qpos0.at[:3].set(pos).at[3:7].set(quat_mul(q, qpos0[3:7]))
    q_key = jnp.asarray(mx.key_ctrl[0])
    d = d.replace(qpos=qpos0, ctrl=0.0 * q_key if dyn else q_key)
    d = mjx.forward(m, d)
    ids = _ids()
    soles0 = d.site_xpos[jnp.array([ids["r_sole"], ids["l_sole"]])]
    offset = jnp.mean(soles0, axis=0) - 0.5 * (ref_g.rf_pos[0] + ref_g.lf_pos[0])  # world - plan frame

    s_state = sensors.sensor_init(world.sensor, world.sensor_key)
    ref0 = jax.tree.map(lambda x: x[0], ref_r)
    true0 = robot.true_measurements(d.sensordata, 0.0)
    c_state = balance.init_state(params, ref=ref0, meas=true0, q0=q_key)
    q_legs, v_legs = robot.leg_qpos_adr(mx), robot.leg_dof_adr(mx)  # static: the sole's joints sit between the legs
    sv0 = (SV.servo_init(qpos0[q_legs], jnp), q_key[:SV.N]) if dyn else None  # servo state, goal on the bus
    infeasible = jnp.asarray(ref_g.infeasible[0], bool)

    lim = m.actuator_forcerange[:, 1]
    cont = jnp.asarray(robot.CONTINUOUS_TORQUE)
    f32 = d.qpos.dtype
    inf = jnp.asarray(jnp.inf, f32)
    acc0 = dict(alive=~infeasible, failure=jnp.where(infeasible, FAIL_INFEASIBLE, FAIL_NONE).astype(jnp.int32),
                fall_time=jnp.where(infeasible, 0.0, inf).astype(f32), min_margin=inf, err2=jnp.zeros((), f32),
                n_alive=jnp.zeros((), f32), peak_land=jnp.zeros((), f32), peak_tau=jnp.zeros((), f32),
                t_limit=jnp.zeros((), f32), t_cont=jnp.zeros((), f32), t_tip=jnp.zeros((), f32),
                max_tilt=jnp.zeros((), f32))

    n_su = cfg.startup_ticks

    def tick(carry, k):
        d, s_state, c_state, acc, sv = carry
        t = (k - n_su) * DT  # plan time (< 0: start-up)
        kp = jnp.maximum(k - n_su, 0)  # the start-up holds the plan's first reference
        ref_k = jax.tree.map(lambda x: x[kp], ref_r)
        refg_k = jax.tree.map(lambda x: x[kp], ref_g)
        p_k = su.startup_params(params, su.blend_factor(t, cfg.startup, DT)) if n_su else params
        true = robot.true_measurements(d.sensordata, t)
        s_state2, meas = sensors.sensor_step(s_state, true, world.sensor, k)
        c_state2, q_cmd, diag = balance.control_tick(c_state, ref_k, meas, p_k, cfg.controller)
        xfrc = randomize.xfrc_applied(world.pushes, t, nbody)
        if dyn:
            # the goal sync-written at this cycle's start is the one computed last cycle (8 ms latency)
            sv_state, goal = sv
            off = world.model.joint_offset

            def substep(_, c):
                dd, ss = c
                ss, tau = SV.servo_step(ss, goal, dd.qpos[q_legs], dd.qvel[v_legs], sp, m.opt.timestep, off)
                return mjx.step(m, dd.replace(ctrl=dd.ctrl.at[:SV.N].set(tau.astype(f32)))), ss

            d_new, sv_new = jax.lax.fori_loop(0, cfg.n_substeps, substep,
                                              (d.replace(xfrc_applied=xfrc.astype(f32)), sv_state))
            sv2 = (sv_new, q_cmd[:SV.N].astype(f32))
        else:
            d_in = d.replace(ctrl=q_cmd.astype(f32), xfrc_applied=xfrc.astype(f32))
            d_new = jax.lax.fori_loop(0, cfg.n_substeps, lambda _, dd: mjx.step(m, dd), d_in)
            sv2 = sv

        finite = (jnp.all(jnp.isfinite(d_new.qpos)) & jnp.all(jnp.isfinite(d_new.qvel))
                  & jnp.all(jnp.abs(d_new.qacc) < cfg.max_qacc))
        roll, pitch = quat_to_roll_pitch(d_new.qpos[3:7])
        tilt = jnp.maximum(jnp.abs(roll), jnp.abs(pitch))
        sole_z = jnp.minimum(d_new.site_xpos[ids["r_sole"], 2], d_new.site_xpos[ids["l_sole"], 2])
        fell = (tilt > cfg.fall_tilt) | (d_new.qpos[2] - sole_z < cfg.fall_height)
        stop = diag.stopped if cfg.controller != "open_loop" else jnp.zeros((), bool)
        overload = jnp.any(sv2[0].tripped) if dyn else jnp.zeros((), bool)
        alive = acc["alive"]
        fail_now = alive & (~finite | fell | stop | overload)
        code = jnp.where(~finite, FAIL_DIVERGED, jnp.where(fell, FAIL_FALL, jnp.where(
            overload, FAIL_OVERLOAD, FAIL_SAFETY_STOP))).astype(jnp.int32)
        keep = alive & finite  # a diverged state is never taken; a fallen one is taken once, then frozen
        # Data.where: Warp's buffers shared by the batch (contacts) are not per-rollout leaves
        d_next = d_new.where(~keep, d)
        s_next = jax.tree.map(lambda a, b: jnp.where(alive, a, b), s_state2, s_state)
        c_next = jax.tree.map(lambda a, b: jnp.where(alive, a, b), c_state2, c_state)
        sv_next = jax.tree.map(lambda a, b: jnp.where(keep, a, b), sv2, sv) if dyn else sv
        live = alive & ~fail_now

        # ---- metrics (only while alive)
        sx, sm = d_next.site_xpos, d_next.site_xmat
        if warp:
            cop_r, fn_r, mr = _wrench_cop(d_new, ids["r_body"], sx[ids["r_sole"]], sm[ids["r_sole"]], -1.0)
            cop_l, fn_l, ml = _wrench_cop(d_new, ids["l_body"], sx[ids["l_sole"]], sm[ids["l_sole"]], 1.0)
        else:
            cop_r, fn_r, mr = _contact_cop(m, d_new, ids["r_geoms"], sx[ids["r_sole"]], sm[ids["r_sole"]], -1.0)
            cop_l, fn_l, ml = _contact_cop(m, d_new, ids["l_geoms"], sx[ids["l_sole"]], sm[ids["l_sole"]], 1.0)
        in_ssp = (t >= refg_k.ssp_start) & (t < refg_k.ssp_end)
        ssp_r = in_ssp & (refg_k.moving_foot == LEFT_SWING) & (fn_r > 50.0)  # right foot supports
        ssp_l = in_ssp & (refg_k.moving_foot == RIGHT_SWING) & (fn_l > 50.0)
        margin = jnp.where(ssp_r, mr, jnp.where(ssp_l, ml, inf))
        landing = (t >= refg_k.ssp_end) & (t < refg_k.ssp_end + cfg.landing_window)
        fz_land = jnp.maximum(jnp.where(landing & (refg_k.moving_foot == RIGHT_SWING), fn_r, 0.0),
                              jnp.where(landing & (refg_k.moving_foot == LEFT_SWING), fn_l, 0.0))
        cob_true = d_next.site_xpos[ids["cob"]] - offset
        # tracking of the CoB the robot commands: the reference plus the manual adjustment the
        # controller adds in S_robot (yaw of the CoB), not the balance loops' corrections
        ox, oy = su.manual_offset(p_k)
        cy, sy = jnp.cos(refg_k.cob_rpy[2]), jnp.sin(refg_k.cob_rpy[2])
        cob_cmd = refg_k.cob_pos + jnp.stack([cy * ox - sy * oy, sy * ox + cy * oy, 0.0 * ox])
        err = cob_true - cob_cmd
        tau = jnp.abs(d_next.actuator_force)
        at_lim = jnp.any(tau >= lim - 1e-3)
        over_cont = jnp.any(tau > cont)
        w = live.astype(f32)
        acc2 = dict(
            alive=live, failure=jnp.where(fail_now, code, acc["failure"]),
            fall_time=jnp.where(fail_now, t + DT, acc["fall_time"]),
            min_margin=jnp.where(live, jnp.minimum(acc["min_margin"], margin), acc["min_margin"]),
            err2=acc["err2"] + w * jnp.sum(err * err), n_alive=acc["n_alive"] + w,
            peak_land=jnp.where(live, jnp.maximum(acc["peak_land"], fz_land), acc["peak_land"]),
            peak_tau=jnp.where(live, jnp.maximum(acc["peak_tau"], jnp.max(tau)), acc["peak_tau"]),
            t_limit=acc["t_limit"] + w * at_lim * DT, t_cont=acc["t_cont"] + w * over_cont * DT,
            t_tip=acc["t_tip"] + w * (margin < TIP_MARGIN) * DT,
            max_tilt=jnp.where(live, jnp.maximum(acc["max_tilt"], tilt), acc["max_tilt"]),
        )
        out = None
        if cfg.log:
            subtree_com = d_next.subtree_com[pelvis] - offset
            out = Log(t=t + DT, alive=live, qpos=d_next.qpos, xpos=d_next.xpos, xquat=d_next.xquat,
                      cob=cob_true, com=subtree_com, ref=refg_k,
                      ft_true=jnp.stack([true.ft_r, true.ft_l]), ft_meas=jnp.stack([meas.ft_r, meas.ft_l]),
                      imu_true=jnp.concatenate([true.imu_quat, true.imu_gyro, true.imu_acc]),
                      imu_meas=jnp.concatenate([meas.imu_quat, meas.imu_gyro, meas.imu_acc]),
                      cop=jnp.stack([jnp.where(fn_r > 20.0, cop_r - offset, jnp.nan),
                                     jnp.where(fn_l > 20.0, cop_l - offset, jnp.nan)]),
                      grf=jnp.stack([fn_r, fn_l]),
                      q_cmd=q_cmd, torque=d_next.actuator_force, diag=diag)
        return (d_next, s_next, c_next, acc2, sv_next), out

    (d_end, _, _, acc, _), log = jax.lax.scan(tick, (d, s_state, c_state, acc0, sv0), jnp.arange(n_su + cfg.n_ticks))
    if log is not None and n_su:
        log = jax.tree.map(lambda x: x[n_su:], log)
    start = qpos0[:2]
    goal = 0.5 * (ref_g.rf_pos[-1, :2] + ref_g.lf_pos[-1, :2]) - 0.5 * (ref_g.rf_pos[0, :2] + ref_g.lf_pos[0, :2])
    direction = goal / jnp.maximum(jnp.linalg.norm(goal), 1e-9)
    moved = d_end.qpos[:2] - start
    distance = jnp.where(jnp.linalg.norm(goal) > 1e-6, jnp.dot(moved, direction), jnp.linalg.norm(moved))
    outcome = Outcome(
        success=acc["alive"], failure=acc["failure"], fall_time=acc["fall_time"], min_zmp_margin=acc["min_margin"],
        cob_rms_error=jnp.sqrt(acc["err2"] / jnp.maximum(acc["n_alive"], 1.0)),
        peak_landing_fz=acc["peak_land"], peak_torque=acc["peak_tau"], time_at_torque_limit=acc["t_limit"],
        distance=distance, duration=acc["n_alive"] * DT - cfg.startup, max_tilt=acc["max_tilt"],
        time_over_continuous=acc["t_cont"], time_tipping=acc["t_tip"])
    return outcome, log


_IDS = {}


def _ids():
    """Static site ids of the MJCF (the same for both variants)."""
    if not _IDS:
        model = robot.load_model("johnny5")
        for n in ("r_sole", "l_sole", "r_foot_ft", "l_foot_ft", "cob", "imu"):
            _IDS[n] = model.site(n).id
        for side in ("r", "l"):
            _IDS[f"{side}_geoms"] = np.array([model.geom(f"{side}_sole_{k}").id for k in range(4)])
            bodies = set(model.geom_bodyid[_IDS[f"{side}_geoms"]])
            assert len(bodies) == 1, bodies  # the sole spheres sit on one body (sole plate or foot)
            _IDS[f"{side}_body"] = int(bodies.pop())
    return _IDS


# ------------------------------------------------------------------------------------ batches
def build_rollouts(entries, key, model, n_steps=None, t_end=None, world_index=None):
    """Rollout inputs for a mix of scenarios: ``entries`` = [(scenario name, WorldSpec, count), ...].

    Plans are padded to a common length; rollout ``r`` (scenario-major order) gets the world
    ``sample_world(spec, fold_in(key, world_index[r]))`` (``world_index`` default ``r``) of its entry's
    spec, with its terrain set to the
    scenario's (what the plan was made for) and the scenario's deterministic pushes. Returns
    ``(RolloutInputs batch, n_ticks, scenario name per rollout)``.
    """
    defs = [SC.get(nm) for nm, _, _ in entries]
    counts = [int(c) for _, _, c in entries]
    if any(c < 1 for c in counts):
        raise ValueError(f"rollout counts {counts} must all be >= 1")
    stacked = gait.stack_plans([d.plan() for d in defs], n_steps=n_steps, t_end=t_end)
    n_ticks = gait.plan_ticks(stacked)
    idx = np.repeat(np.arange(len(defs)), counts)
    key = jax.random.PRNGKey(key) if isinstance(key, int) else key
    widx = np.arange(len(idx)) if world_index is None else np.asarray(world_index)
    if widx.shape != idx.shape:
        raise ValueError(f"world_index has {widx.shape[0] if widx.ndim else 0} entries, the entries have {len(idx)} rollouts")
    worlds, start = [], 0
    for (_, spec, c) in entries:
        randomize.check_spec(spec)
        ii = jnp.asarray(widx[start:start + c])
        worlds.append(jax.vmap(lambda i, spec=spec: randomize.sample_world(spec, jax.random.fold_in(key, i), model))(ii))
        start += c
    worlds = jax.tree.map(lambda *xs: jnp.concatenate(xs), *worlds)
    terr = [d.terrain() for d in defs]
    # stack the few distinct terrains, then gather: one op per leaf whatever the batch (a stack of
    # one operand per rollout compiled a B-operand concatenate per leaf: minutes at B = 16384)
    worlds = worlds._replace(terrain=jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs])[idx], *terr))
    pushes = worlds.pushes
    for j, dfn in enumerate(defs):
        if dfn.pushes:
            t, dur, force, h = (jnp.asarray(a, jnp.float32) for a in SC.push_record(dfn.pushes, pushes.t.shape[1]))
            sel = jnp.asarray(idx == j)
            pushes = pushes._replace(t=jnp.where(sel[:, None], t, pushes.t),
                                     duration=jnp.where(sel[:, None], dur, pushes.duration),
                                     force=jnp.where(sel[:, None, None], force, pushes.force),
                                     height=jnp.where(sel[:, None], h, pushes.height))
    worlds = worlds._replace(pushes=pushes)
    plan_b = jax.tree.map(lambda x: jnp.asarray(x)[idx], stacked)
    z0 = jnp.asarray(np.array([d.z0 for d in defs], np.float32)[idx])
    tilt0 = jnp.zeros((len(idx), 2), jnp.float32)
    return RolloutInputs(plan=plan_b, world=worlds, z0=z0, tilt0=tilt0), n_ticks, [defs[i].name for i in idx]


def noise_spec(noise: Noise | str):
    """The WorldSpec of a noise level: ``"none"`` (all faults off) or ``"thesis"`` (thesis magnitudes)."""
    if noise not in NOISE_LEVELS:
        raise ValueError(f"noise={noise!r}: expected one of {NOISE_LEVELS}")
    return randomize.none_spec() if noise == "none" else randomize.default_spec()


def make_scenarios(names, noise: str, n: int, seed: int, model=None, n_steps=None, t_end=None, calibrated=None):
    """``n`` rollouts cycling over ``names`` with worlds from the noise spec; world i from
    ``fold_in(PRNGKey(seed), i)``. Returns ``(RolloutInputs batch, n_ticks, names per rollout)``.
    ``calibrated``: a :class:`jaxwalk.model_file.CalibratedModel` the model errors centre on."""
    spec = noise_spec(noise)
    if n < 1:
        raise ValueError(f"batch={n} must be >= 1")
    names = [names] if isinstance(names, str) else list(names)
    model = robot.load_model("johnny5") if model is None else model
    if calibrated is not None:
        spec = calibrated_entries([("", spec, 1)], calibrated, model)[0][1]
    scen, n_ticks, per = build_rollouts([(nm, spec, 1) for nm in names], jax.random.PRNGKey(seed), model,
                                        n_steps, t_end) if n == len(names) else (None, None, None)
    if scen is None:  # cycle: rollout i runs names[i % len(names)], world from fold_in(key, i)
        order = [names[i % len(names)] for i in range(n)]
        scen, n_ticks, per = _cycled(order, spec, seed, model, n_steps, t_end)
    return scen, n_ticks, per


def _cycled(order, spec, seed, model, n_steps, t_end):
    uniq = list(dict.fromkeys(order))
    # rollout i's world from fold_in(key, i), i its position in the cycling order, so that a world does not
    # depend on the batch size (scenario-major positions would: the k-th rollout of the second scenario
    # sat at count(first) + k)
    widx = np.concatenate([np.flatnonzero(np.array(order) == nm) for nm in uniq])
    scen, n_ticks, per = build_rollouts([(nm, spec, order.count(nm)) for nm in uniq], jax.random.PRNGKey(seed),
                                        model, n_steps, t_end, world_index=widx)
    # build_rollouts is scenario-major; permute back to the cycling order
    pos = {nm: list(np.flatnonzero(np.array(per) == nm)) for nm in uniq}
    perm = np.array([pos[nm].pop(0) for nm in order])
    return jax.tree.map(lambda x: jnp.asarray(x)[perm], scen), n_ticks, list(order)


_MODELS = {}


def _model(variant: str, sole: str = "rubber", physics: str = "jax"):
    physics = check_physics(physics)
    if (variant, sole, physics) not in _MODELS:
        m = robot.load_model(variant, sole=sole)
        _MODELS[variant, sole, physics] = (m, put_model(m, physics))
    return _MODELS[variant, sole, physics]


def resolve_robot(robot_name: str):
    """``(MJCF variant, CalibratedModel or None)`` of a ``robot``: a variant name (``"johnny5"``) or a model
    file written by ``jaxwalk calibrate`` (:mod:`jaxwalk.model_file`)."""
    if model_file.is_model_file(robot_name):
        cal = model_file.load(robot_name)
        return cal.variant, cal
    return robot_name, None


def calibrated_entries(entries, cal, model) -> list:
    """Rollout entries whose model randomisation is centred on a calibrated model (``cal``; None: as given)."""
    if cal is None:
        return list(entries)
    total = float(np.sum(np.asarray(model.body_mass)))
    return [(n, spec._replace(model=cal.model_spec(spec.model, total)), c) for n, spec, c in entries]


def _robot_rollouts(robot_name, sole, physics, scenarios, key):
    """``(model, mx, RolloutInputs, n_ticks, names)`` of :func:`evaluate` / :func:`record_rollouts`."""
    variant, cal = resolve_robot(robot_name)
    if cal is not None and cal.sole != sole:
        raise ValueError(f"robot {robot_name}: calibrated on the {cal.sole!r} sole, asked to run sole={sole!r}")
    model, mx = _model(variant, sole, physics)
    scen, n_ticks, names = build_rollouts(calibrated_entries(rollout_entries(scenarios), cal, model), key, model)
    return model, mx, scen, n_ticks, names


def rollout_entries(mix) -> list:
    """The ``[(scenario name, WorldSpec, count), ...]`` entries of :func:`build_rollouts` from ``mix``:
    such a list itself, or an object that gives it by ``mix.rollout_entries()`` (an application's
    scenario mix, e.g. a tuning job's; the library does not know its type)."""
    fn = getattr(mix, "rollout_entries", None)
    return list(fn() if callable(fn) else mix)


def evaluate(params_batch, scenarios, key, *, controller: str, robot: str = "johnny5", differentiable: bool = False,
             chunk: Optional[int] = None, progress: Optional[Callable[[int, int], None]] = None,
             servo: Optional[str] = None, sole: str = "rubber", physics: str = "jax",
             gait_from_params: bool = False):
    """Every candidate on the same rollouts (the tuning evaluator: ``tuning.evaluators.sim_evaluator``).

    ``params_batch``: Params with a leading candidate axis P on every leaf; ``scenarios``: the
    rollout entries ``[(scenario name, WorldSpec, count), ...]`` of :func:`build_rollouts` (or a mix
    that gives them, :func:`rollout_entries`; R rollouts, scenario-major); ``key``: the worlds' key (the
    same key gives every candidate the same R worlds: common random numbers). Returns an
    :class:`Outcome` of (P, R) arrays. ``differentiable=True``: ``params_batch`` is one Params
    (no candidate axis) and the result a scalar loss of the push response (see :func:`event_loss`).

    ``chunk``: rollouts per device call. The P*R rollouts run in calls of exactly ``chunk``
    (the last one padded with copies of the last rollout, dropped afterwards), so every call has
    one shape and reuses one compiled program: the tuning runner sets it to its generation's
    batch, and the held-out comparison (more candidates and rollouts) then costs no second
    compilation (~100 s on a GPU). ``None``: one call of P*R. ``progress(done, total)``: called
    after each device call with the rollouts done so far (of P*R). ``gait_from_params``: each
    candidate's ``params.gait`` sets the GPG's stair options (a job that searches ``gait.*`` leaves).
    ``physics``: the MJX backend
    (:attr:`SimConfig.physics`); gradients need ``"jax"``.
    """
    servo = ("spring" if differentiable else SV.DEFAULT_SERVO) if servo is None else servo
    physics = check_physics(physics)
    if differentiable and physics != Physics.JAX:
        raise ValueError(f"physics={physics.value!r}: gradient evaluation needs physics='jax' (MJX-Warp has no "
                         "derivatives, mujoco doc/mjx.rst)")
    model, mx, scen, n_ticks, _ = _robot_rollouts(robot, sole, physics, scenarios, key)
    cfg = SimConfig(controller=controller, gait=controller_gait(controller), n_ticks=n_ticks, servo=servo,
                    physics=physics, gait_from_params=gait_from_params or uses_gait_params(params_batch))
    if differentiable and servo != "spring":
        # the encoder's rounding and the servo's clips have no useful derivative: gradients stay on the spring
        raise ValueError(f"servo={servo!r}: gradient evaluation needs servo='spring' (the Dynamixel encoder "
                         "quantisation has zero derivative)")
    if differentiable:
        return event_loss(params_batch, scen, cfg, mx)
    P = int(np.shape(jax.tree.leaves(params_batch)[0])[0])
    R = int(scen.z0.shape[0])
    flat_p = jax.tree.map(lambda x: jnp.repeat(jnp.asarray(x, jnp.float32), R, axis=0), params_batch)
    flat_s = jax.tree.map(lambda x: jnp.tile(jnp.asarray(x), (P,) + (1,) * (jnp.ndim(x) - 1)), scen)
    keys = jnp.tile(jax.random.split(jax.random.PRNGKey(0), R), (P, 1))
    N = P * R
    c = N if chunk is None else int(chunk)
    if c < 1:
        raise ValueError(f"chunk={chunk}: must be >= 1 rollouts per device call")
    n_calls = -(-N // c)
    pad = n_calls * c - N
    args = (flat_p, flat_s, keys)
    if pad:
        args = jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)]), args)
    fn = batched_rollout(cfg, mx)
    outs = []
    for i in range(n_calls):
        part = jax.tree.map(lambda x: x[i * c:(i + 1) * c], args)
        _before_call(cfg, mx, part)
        outs.append(gather(fn(*shard(part, c))[0]))
        if progress is not None:
            progress(min((i + 1) * c, N), N)
    out = jax.tree.map(lambda *xs: np.concatenate(xs)[:N], *outs)
    return jax.tree.map(lambda x: np.asarray(x).reshape((P, R) + np.shape(x)[1:]), out)


EVENT_PRE_S = 0.2  # s before an event whose mean deviation is the loss's baseline (assumption: longer than a tick, shorter than a push gap)
EVENT_RECOVERY_S = 1.0  # s after the last push's end that the loss still counts (assumption: about a stand push's recovery in jaxwalk's rollouts; not from the thesis)


def event_windows(pushes, plan_ticks: int, pre_s: float = EVENT_PRE_S, recovery_s: float = EVENT_RECOVERY_S):
    """The gradient loss's windows from the rollouts' push records (``randomize.Pushes``, leaves (R, MAX_PUSHES)),
    in plan time with the gains on at t = 0. A rollout with a push (force > 0): baseline ``[t1 - pre_s, t1)``
    before its first push ``t1``, loss window ``[t1, t_end + recovery_s)`` after its last push's end ``t_end``.
    A rollout without one: baseline ``[0, pre_s)``, window ``[pre_s, pre_s + recovery_s)``. Returns NumPy
    ``(a, t1, b)`` of shape (R,) [s] and the static tick count (the last window's end, at most ``plan_ticks``)."""
    t = np.asarray(pushes.t, np.float64)
    on = np.linalg.norm(np.asarray(pushes.force, np.float64), axis=-1) > 0.0
    has = on.any(axis=1)
    t1 = np.where(has, np.min(np.where(on, t, np.inf), axis=1), pre_s)
    t_end = np.where(has, np.max(np.where(on, t + np.asarray(pushes.duration, np.float64), -np.inf), axis=1), pre_s)
    a, b = np.maximum(t1 - pre_s, 0.0), t_end + recovery_s
    n_ticks = int(min(plan_ticks, int(np.ceil(np.max(b) / DT))))
    return a, t1, b, n_ticks


def event_loss(params, scen, cfg: SimConfig, mx, pre_s: float = EVENT_PRE_S, recovery_s: float = EVENT_RECOVERY_S):
    r"""Differentiable loss of one parameter set: the response to the rollouts' pushes (the gradient mode's loss).

    Gains on at t = 0 (no start-up: the 2 s stand would only add ticks before the events). Per rollout, with the
    windows of :func:`event_windows` (baseline :math:`B = [t_1 - 0.2\,\mathrm{s}, t_1)`, window
    :math:`W = [t_1, t_{end} + 1\,\mathrm{s})`), the CoB tracking error :math:`e_k = c_k - c^{ref}_k` (true CoB
    minus the reference, plan frame, m) and the pelvis roll/pitch :math:`\theta_k` (rad):

    .. math::
        L_r = \frac{1}{|W|}\sum_{k \in W} \bigl|e_k - \bar e_B\bigr|^2 + \bigl|\theta_k - \bar\theta_B\bigr|^2,
        \qquad L = \operatorname{mean}_r L_r \quad [\mathrm{m^2} + \mathrm{rad^2}]

    The baseline means :math:`\bar e_B, \bar\theta_B` remove the constant offsets (the standing tracking error,
    the manual CoB offset, a tilted stance) so that :math:`L` measures the push response only, and the horizon
    ends ``recovery_s`` after the last push, so the loss covers its events. Gradients flow through MJX physics
    (``jax.grad``, :func:`jaxwalk.autodiff.reverse_mode_solver`). A scenario without pushes gets the windows of
    :func:`event_windows` (the settling after t = 0.2 s)."""
    if cfg.physics != Physics.JAX:
        raise ValueError(f"physics={cfg.physics.value!r}: gradients need physics='jax' (MJX-Warp has no derivatives)")
    a, t1, b, n_ticks = event_windows(scen.world.pushes, cfg.n_ticks, pre_s, recovery_s)
    cfg_s = dataclasses.replace(cfg, n_ticks=n_ticks, startup=0.0, log=True)
    R = int(scen.z0.shape[0])
    p = broadcast_params(params, R)
    with reverse_mode_solver(int(mx.opt.iterations)):  # jax.grad passes MJX's Newton solve (jaxwalk.autodiff)
        _, log = jax.vmap(lambda pp, s: rollout(pp, s, None, cfg_s, mx))(p, scen)
    e = log.cob - log.ref.cob_pos  # (R, T, 3)
    th = jnp.stack(quat_to_roll_pitch(log.qpos[..., 3:7]), axis=-1)  # (R, T, 2)
    return jnp.mean(event_response(e, th, a, t1, b))


def event_response(e, th, a, t1, b):
    """Per rollout, :func:`event_loss`'s :math:`L_r` from the CoB error ``e`` (R, T, 3) [m] and roll/pitch ``th``
    (R, T, 2) [rad] at ticks ``k DT``, baseline ``[a, t1)``, window ``[t1, b)`` (NumPy (R,) [s])."""
    e, th = jnp.asarray(e), jnp.asarray(th)
    tk = (np.arange(e.shape[1]) * DT)[None]  # (1, T)
    base = jnp.asarray((tk >= a[:, None]) & (tk < t1[:, None]), e.dtype)  # (R, T)
    win = jnp.asarray((tk >= t1[:, None]) & (tk < b[:, None]), e.dtype)

    def dev2(x):
        mean_b = jnp.sum(base[..., None] * x, axis=1) / jnp.maximum(jnp.sum(base, axis=1), 1.0)[:, None]
        return jnp.sum((x - mean_b[:, None]) ** 2, axis=-1)

    return jnp.sum(win * (dev2(e) + dev2(th)), axis=1) / jnp.maximum(jnp.sum(win, axis=1), 1.0)


def _mesh():
    """The 1-D mesh ``"batch"`` over every device: this process's, or with ``jax.distributed``
    (:mod:`jaxwalk.distributed`) every process's (``jax.devices()`` is global there)."""
    return Mesh(np.array(jax.devices()), ("batch",))


_UNEVEN = set()


def shard(tree, n: int):
    """Place a batch (leading axis ``n``) across all devices (of every process) when ``n`` divides evenly.

    With several processes every process holds the whole batch (the same values: the same seed) and
    gives each of its devices its slice (``jax.make_array_from_callback``): nothing is sent. A batch
    that does not divide stays on this process's default device: every process then runs all of it.
    """
    nd = jax.device_count()
    multi = jax.process_count() > 1
    if nd == 1 or n % nd:
        if multi and nd > 1 and n not in _UNEVEN:
            _UNEVEN.add(n)
            warnings.warn(f"a batch of {n} rollouts does not divide over the {nd} devices of the "
                          f"{jax.process_count()} processes: every process runs all of it", stacklevel=2)
        return tree
    mesh = _mesh()

    def put(x):
        spec = PartitionSpec() if np.ndim(x) == 0 or np.shape(x)[0] != n else PartitionSpec("batch", *([None] * (np.ndim(x) - 1)))
        if multi:
            xh = np.asarray(x)
            return jax.make_array_from_callback(xh.shape, NamedSharding(mesh, spec), lambda idx: xh[idx])
        return jax.device_put(jax.numpy.asarray(x), NamedSharding(mesh, spec))

    return jax.tree.map(put, tree)


_GATHER = {}


def gather(tree):
    """NumPy copy of a device result on every process. Arrays sharded over several processes' devices
    are first replicated to every device (one all-gather: the only bytes a generation sends)."""
    leaves = jax.tree.leaves(tree)
    if all(getattr(x, "is_fully_addressable", True) for x in leaves):
        return jax.device_get(tree)

    # this process's share done first (dispatch is asynchronous), then wait for the others' (they may
    # still be compiling or simulating): the all-gather itself would give up on a late peer
    jax.block_until_ready(tree)
    barrier("gather")
    mesh = _mesh()
    if mesh not in _GATHER:
        _GATHER[mesh] = jax.jit(lambda t: t, out_shardings=NamedSharding(mesh, PartitionSpec()))
    rep = _GATHER[mesh](tree)
    return jax.tree.map(lambda x: np.asarray(x.addressable_data(0)), rep)


_COMPILED = {}
compile_notice: Optional[Callable[[], None]] = None  # called before a call that compiles (the CLI prints)
_CALLED = set()


def _before_call(cfg: SimConfig, mx, args):
    """Call :data:`compile_notice` when ``batched_rollout(cfg, mx)(*args)`` has not run with these
    shapes and dtypes in this process (i.e. jit compiles, or loads from the persistent cache)."""
    sig = (cfg, id(mx), tuple((np.shape(x), str(getattr(x, "dtype", type(x)))) for x in jax.tree.leaves(args)))
    if sig not in _CALLED:
        _CALLED.add(sig)
        if compile_notice is not None:
            compile_notice()


def _on_batch_axis(x, mesh) -> bool:
    sh = getattr(x, "sharding", None)
    return (getattr(sh, "mesh", None) == mesh and len(getattr(sh, "spec", ())) > 0
            and sh.spec[0] == "batch" and sh.num_devices > 1)


def batched_rollout(cfg: SimConfig, mx):
    """``jit(vmap(rollout))`` over (params, scenario, key) with a leading batch axis on each.
    A batch that :func:`shard` laid over the mesh runs as ``jit(shard_map(vmap(rollout)))``: every
    device vmaps its own slice and the program holds no collective. (Partitioned by plain ``jit``,
    it all-reduced the vmapped constraint-solver loops' conditions and all-gathered MJX's collision
    top-k across the devices in every physics step: across hosts, network round trips per step.)
    Each device still runs its vmapped loops until its own slowest rollout is done; a finished
    rollout's values do not change in the extra iterations, so the outcome is the same.
    """
    k = (cfg, id(mx))
    if k not in _COMPILED:
        def one(p, s, key):  # the batch (this device's slice under shard_map) sizes Warp's contact buffer
            n = int(key.shape[0])
            return jax.vmap(lambda p, s, key: rollout(p, s, key, cfg, mx, n))(p, s, key)

        _COMPILED[k] = (one, jax.jit(one), {})
    one, plain, per_device = _COMPILED[k]

    def call(p, s, key):
        args = (p, s, key)
        mesh = getattr(getattr(key, "sharding", None), "mesh", None)
        if mesh is None or not _on_batch_axis(key, mesh):
            return plain(*args)
        leaves, tree = jax.tree.flatten(args)
        specs = tuple(PartitionSpec("batch") if _on_batch_axis(x, mesh) else PartitionSpec() for x in leaves)
        if (mesh, tree, specs) not in per_device:
            per_device[mesh, tree, specs] = jax.jit(jax.shard_map(
                one, mesh=mesh, in_specs=jax.tree.unflatten(tree, specs), out_specs=PartitionSpec("batch"), check_vma=False))
        return per_device[mesh, tree, specs](*args)

    return call


def broadcast_params(params, n: int):
    return jax.tree.map(lambda x: jnp.broadcast_to(jnp.asarray(x, jnp.float32), (n,) + np.shape(x)), params)


def simulate(scenario_names, controller="robotis", noise="none", batch=1, seed=0, params=None,
             gait_variant=None, log=False, model=None, chunk=None, progress=None, n_ticks=None, startup=None,
             servo=SV.DEFAULT_SERVO, sole="rubber", gait_config=None, physics="jax", robot_name="johnny5"):
    """Run ``batch`` rollouts; returns ``(Outcome as NumPy, Log or None, info dict)``.

    ``params``: a :class:`jaxwalk.params.Params` (broadcast to the batch) or one with a leading
    batch axis; default: the controller's defaults. ``chunk``: rollouts per device call (progress
    is reported after each chunk through ``progress(done, total)``). ``n_ticks``: simulate only the
    first ``n_ticks`` 8 ms ticks of the plan (default: the whole plan). ``startup``: s of start-up
    before the plan (default :attr:`SimConfig.startup`, the robot's 2 s blend). ``servo``: ``"spring"`` or
    ``"dynamixel"`` (:attr:`SimConfig.servo`). ``sole``: ``"rubber"`` or ``"rigid"``
    (:func:`jaxwalk.robot.load_model`; ignored when ``model`` is given). ``info["scenarios"]`` is the
    RolloutInputs batch (terrain, worlds; for :func:`jaxwalk.replay.write_rrd`). ``gait_config``: a
    :class:`jaxwalk.gait.GaitConfig` instead of the controller's (``gait_variant``), e.g. with the stair
    options of a tuned gait. ``physics``: ``"jax"`` or ``"warp"`` (:attr:`SimConfig.physics`). ``robot_name``: the
    MJCF variant or a calibrated model file (:func:`resolve_robot`: its base variant, the worlds centred on it).
    """
    if gait_config is not None and gait_variant is not None:
        raise ValueError("give gait_variant or gait_config, not both")
    physics = check_physics(physics)
    variant, cal = resolve_robot(robot_name)
    model, mx = _model(variant, sole, physics) if model is None else (model, put_model(model, physics))
    scen, plan_ticks, names = make_scenarios(scenario_names, noise, batch, seed, model, calibrated=cal)
    if n_ticks is not None and not 1 <= int(n_ticks) <= plan_ticks:
        raise ValueError(f"n_ticks={n_ticks}: must be in [1, {plan_ticks}] (the plan's ticks)")
    n_ticks = plan_ticks if n_ticks is None else int(n_ticks)
    gcfg = controller_gait(controller, gait_variant) if gait_config is None else gait_config
    params = default_params(controller) if params is None else params
    cfg = SimConfig(controller=controller, gait=gcfg, n_ticks=n_ticks, log=log, servo=servo, physics=physics,
                    gait_from_params=uses_gait_params(params), **({} if startup is None else {"startup": float(startup)}))
    leaf0 = jax.tree.leaves(params)[0]
    if np.ndim(leaf0) == np.ndim(jax.tree.leaves(P.default_params("robotis"))[0]):
        P.validate(params)
        params_b = broadcast_params(params, batch)
    else:
        params_b = params
    keys = jax.random.split(jax.random.PRNGKey(seed + 7919), batch)
    fn = batched_rollout(cfg, mx)
    chunk = batch if chunk is None else max(1, min(chunk, batch))
    outs, logs = [], []
    t0 = time.perf_counter()
    for s in range(0, batch, chunk):
        sl = lambda x: x[s:s + chunk]  # noqa: E731
        args = (jax.tree.map(sl, params_b), jax.tree.map(sl, scen), keys[s:s + chunk])
        n = args[2].shape[0]
        _before_call(cfg, mx, args)
        out, lg = fn(*shard(args, n))
        outs.append(gather(out))
        if log:
            logs.append(gather(lg))
        if progress:
            progress(min(s + chunk, batch), batch)
    wall = time.perf_counter() - t0
    cat = lambda *xs: np.concatenate(xs)  # noqa: E731
    outcome = jax.tree.map(cat, *outs)
    lg = jax.tree.map(cat, *logs) if log else None
    info = dict(n_ticks=n_ticks, sim_seconds=n_ticks * DT + cfg.startup, startup=cfg.startup, servo=cfg.servo,
                physics=cfg.physics.value,
                sole=robot.sole_of(model),
                wall_seconds=wall, names=names,
                devices=[str(d) for d in jax.devices()], controller=controller, noise=noise, cfg=cfg,
                scenarios=jax.device_get(scen))
    return outcome, lg, info


def summary(outcome: Outcome, info: dict, scenario: str, batch: int) -> dict:
    """The ``--json`` record of ``jaxwalk simulate``."""
    o = outcome
    ok = np.asarray(o.success, bool)
    finite_margin = np.asarray(o.min_zmp_margin)[np.isfinite(o.min_zmp_margin)]
    return {
        "scenario": scenario, "controller": info["controller"], "noise": info["noise"], "batch": int(batch),
        "success_rate": float(ok.mean()), "fall_rate": float(np.mean(np.asarray(o.failure) == FAIL_FALL)),
        "safety_stop_rate": float(np.mean(np.asarray(o.failure) == FAIL_SAFETY_STOP)),
        "diverged_rate": float(np.mean(np.asarray(o.failure) == FAIL_DIVERGED)),
        "median_min_zmp_margin_m": float(np.median(finite_margin)) if finite_margin.size else None,
        "max_impact_N": float(np.max(o.peak_landing_fz)),
        "median_cob_rms_error_m": float(np.median(o.cob_rms_error)),
        "median_distance_m": float(np.median(o.distance)),
        "max_peak_torque_Nm": float(np.max(o.peak_torque)),
        "mean_time_at_torque_limit_s": float(np.mean(o.time_at_torque_limit)),
        "mean_time_over_continuous_s": float(np.mean(o.time_over_continuous)),
        "mean_time_tipping_s": float(np.mean(o.time_tipping)),
        "sim_seconds": float(info["sim_seconds"]), "wall_seconds": float(info["wall_seconds"]),
        "devices": info["devices"], "servo": info.get("servo", "spring"), "sole": info.get("sole", "rigid"),
        "overload_rate": float(np.mean(np.asarray(o.failure) == FAIL_OVERLOAD)),
        "physics": info.get("physics", "jax"),
    }


def record_rollouts(params, scenarios, key, rollouts: dict, out_dir, *, controller: str, robot: str = "johnny5",
                    return_outcome: bool = False, progress=None, servo: str = SV.DEFAULT_SERVO, sole: str = "rubber",
                    physics: str = "jax"):
    """Rerun chosen rollouts of an :func:`evaluate` batch with the log on and write a rerun file.

    ``rollouts``: {label: rollout index r} into the (scenario-major) batch that
    ``evaluate(..., scenarios, key)`` simulated for one candidate (``scenarios``: the same rollout
    entries or mix, :func:`rollout_entries`); ``params``: that candidate's
    Params. Writes ``out_dir/replay.rrd`` (:func:`jaxwalk.replay.write_rrd`) and returns its path
    (with ``return_outcome``: ``(path, Outcome of the re-run rollouts)``). The entities are named
    after the labels and the batch indices (``/best_rollout_12``); ``progress(k, n, label)`` after
    each rollout written.
    """
    model, mx, scen, n_ticks, names = _robot_rollouts(robot, sole, physics, scenarios, key)
    labels = list(rollouts)
    idx = np.array([int(rollouts[k]) for k in labels])
    R = int(scen.z0.shape[0])
    if np.any((idx < 0) | (idx >= R)):
        raise ValueError(f"rollout indices {idx.tolist()} outside [0, {R})")
    sel = jax.tree.map(lambda x: jnp.asarray(x)[idx], scen)
    cfg = SimConfig(controller=controller, gait=controller_gait(controller), n_ticks=n_ticks, log=True, servo=servo,
                    physics=physics, gait_from_params=uses_gait_params(params))
    leaf = jax.tree.leaves(params)[0]
    pb = broadcast_params(jax.tree.map(lambda x: np.asarray(x)[0] if np.ndim(leaf) > 0 and np.shape(x)[:1] == (1,)
                                       else np.asarray(x), params), len(idx))
    keys = jax.random.split(jax.random.PRNGKey(0), len(idx))
    _before_call(cfg, mx, (pb, sel, keys))
    out, log = jax.device_get(batched_rollout(cfg, mx)(pb, sel, keys))
    info = dict(n_ticks=n_ticks, controller=controller, noise="job", names=[names[i] for i in idx],
                scenarios=jax.device_get(sel))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "replay.rrd"
    replay.write_rrd(path, log, info, indices=list(range(len(idx))), numbers=[int(i) for i in idx],
                     labels=[f"{k} (#{i})" for k, i in zip(labels, idx)], outcome=out, scenarios=info["scenarios"],
                     progress=progress)
    return (path, out) if return_outcome else path
