"""Reality checks: what the thesis saw the real Johnny #5 do, simulated on one model variant.

Each :class:`Check` is one documented observation of the real robot, cited by section, with the
pass threshold written beside it. :func:`run` simulates every rollout the checks need for one
servo model (``"spring"`` or ``"dynamixel"``, :attr:`jaxwalk.sim.SimConfig.servo`), in three
batches (one compiled program each: the ROBOTIS controller on its GPG, the same GPG without the
swap motion, the thesis controller), no sensor faults, and returns one result per check. A check
passes or fails on the physics; a threshold is never moved to make it pass.

Gain sets: ``OPC`` = the ROBOTIS OPC ``balance_param.yaml`` (preset ``robotis``), ``E.7`` = the
thor-mang / thesis Table E.7 gains Johnny #5 walked with (preset ``thor_mang``, Sec. 6.4.3, 7.2).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxwalk import gait, randomize, robot, sim
from jaxwalk import terrain as T
from jaxwalk.balance.startup import blend_factor
from jaxwalk.metrics import FAIL_OVERLOAD, FAILURE_NAMES
from jaxwalk.params import as_arrays, default_params

DT = 0.008
STILL_FZ_STD = 30.0  # N: a still stand; the noise-free open loop stands at 0.1 N, the shaking 40-60 Hz chatter 140-280 N
STILL_TORQUE_TIME = 0.5  # s at the torque limit or above the continuous rating: "the servos do not sit at their limit"


class Check(NamedTuple):
    id: str
    section: str
    observation: str
    threshold: str
    evaluate: Callable  # (results dict) -> (measured text, passed bool)


def _plans():
    """The plans the checks use (name -> FootstepPlan)."""
    return {"stand": gait.stand(10.0),
            "default_gait": gait.straight_walk(n_steps=10, length=0.1, step_time=1.0, dsp_ratio=0.2),
            # thesis 7.3: 0.25 m steps at ROBOTIS' fixed 1 s step time
            "big_steps_1s": gait.straight_walk(n_steps=8, length=0.25, step_time=1.0, dsp_ratio=0.2, validate=False)}


def _gains():
    opc, e7 = default_params("robotis"), default_params("thor_mang")
    z = default_params("zero")
    no_gyro = e7._replace(balance=e7.balance._replace(foot_roll_gyro_p_gain=0.0, foot_pitch_gyro_p_gain=0.0))
    no_xy = opc._replace(balance=opc.balance._replace(foot_x_force_p_gain=0.0, foot_y_force_p_gain=0.0))
    # thesis 6.4.2 test 4: the CoM moved to the right until the robot falls over (Fig. 6.12: ~50 s). The
    # start-up blend, stretched to SHIFT_TIME, is the slow shift: the CoB goes from 0 to SHIFT_Y, past the
    # right sole's outer edge (0.093 + 0.014 + 0.075 = 0.182 m), so the robot either trips a knee or falls.
    # The CoB limit is raised from the ROBOTIS 0.05 m, which would stop the shift.
    shift = z._replace(balance=z.balance._replace(cob_y_offset_m=SHIFT_Y), saturation=z.saturation._replace(cob_xyz=0.25))
    return dict(opc=opc, e7=e7, e7_no_gyro=no_gyro, opc_no_xy=no_xy, shift=shift)


SHIFT_Y, SHIFT_TIME = -0.22, 40.0  # m, s: test 4's slow sideways CoM shift (the stretched start-up blend)

# (label, plan, gains) of the ROBOTIS-controller batch
_ROBOTIS_RUNS = (("stand_opc", "stand", "opc"), ("stand_e7", "stand", "e7"), ("stand_e7_no_gyro", "stand", "e7_no_gyro"),
                 ("walk_opc", "default_gait", "opc"), ("walk_e7", "default_gait", "e7"),
                 ("walk_opc_no_xy", "default_gait", "opc_no_xy"), ("big_opc", "big_steps_1s", "opc"))
_ZMP_SHIFTS = ((0.0, 0.0), (0.02, 0.0), (-0.02, 0.0), (0.0, 0.03), (0.0, -0.03))  # m, CoB offsets (tests 1-2)


def _batch(labels_plans_params, controller, gait_cfg, servo, model, mx, seed=0, startup=None):
    """One batched closed loop (no faults) with the log on; returns (Outcome, Log) as NumPy."""
    plans = [p for _, p, _ in labels_plans_params]
    stacked = gait.stack_plans(plans)
    n_ticks = gait.plan_ticks(stacked)
    spec = randomize.none_spec()
    n = len(plans)
    worlds = jax.vmap(lambda i: randomize.sample_world(spec, jax.random.fold_in(jax.random.PRNGKey(seed), i), model))(
        jnp.arange(n))

    flat = T.terrain_params("flat")
    worlds = worlds._replace(terrain=jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * n), flat))
    scen = sim.RolloutInputs(plan=jax.tree.map(jnp.asarray, stacked), world=worlds, z0=jnp.zeros(n, jnp.float32),
                        tilt0=jnp.zeros((n, 2), jnp.float32))
    pb = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x, jnp.float32) for x in xs]),
                      *[as_arrays(p, np.float32) for _, _, p in labels_plans_params])
    cfg = sim.SimConfig(controller=controller, gait=gait_cfg, n_ticks=n_ticks, log=True, servo=servo,
                        **({} if startup is None else {"startup": startup}))
    keys = jax.random.split(jax.random.PRNGKey(0), n)
    out, log = jax.device_get(sim.batched_rollout(cfg, mx)(pb, scen, keys))
    return jax.tree.map(np.asarray, out), jax.tree.map(np.asarray, log)


# model name -> (servo, sole). The old model is "spring" (ideal spring servos, rigid sole).
MODELS = {
    "spring": ("spring", "rigid"), "dynamixel": ("dynamixel", "rigid"), "dynamixel_soft": ("dynamixel_soft", "rigid"),
    "spring+sole": ("spring", "rubber"), "dynamixel+sole": ("dynamixel", "rubber"),
    "dynamixel_mid+sole": ("dynamixel_mid", "rubber"), "dynamixel_soft+sole": ("dynamixel_soft", "rubber"),
}


def model_of(name: str):
    """(servo, sole) of a reality-check model name; ValueError names the value and the choices."""
    if name not in MODELS:
        raise ValueError(f"model {name!r}: expected one of {', '.join(MODELS)}")
    return MODELS[name]


def simulate_all(name: str, progress=None) -> dict:
    """Every rollout the checks need, for one model (:data:`MODELS`): ``{label: (Outcome row, Log row)}``."""
    servo, sole = model_of(name)
    model, mx = sim._model("johnny5", sole)
    plans, gains = _plans(), _gains()
    say = progress or (lambda msg: None)
    res = {}
    rob = [(lab, plans[pl], gains[g]) for lab, pl, g in _ROBOTIS_RUNS]
    say(f"reality [{name}]: ROBOTIS controller, {len(rob)} rollouts (compiling the closed loop first)")
    out, log = _batch(rob, "robotis", sim.controller_gait("robotis"), servo, model, mx)
    for i, (lab, _, _) in enumerate(rob):
        res[lab] = (_row(out, i), _row(log, i))
    say(f"reality [{name}]: the slow sideways CoM shift of test 4 ({SHIFT_TIME:.0f} s)")
    out, log = _batch([("shift", gait.stand(2.0), gains["shift"])], "robotis", sim.controller_gait("robotis"), servo,
                      model, mx, startup=SHIFT_TIME)
    res["shift"] = (_row(out, 0), _row(log, 0))
    say(f"reality [{name}]: ROBOTIS controller without the swap motion")

    g_noswap = dataclasses.replace(sim.controller_gait("robotis"), cob_swap=False)
    out, log = _batch([("walk_opc_noswap", plans["default_gait"], gains["opc"])], "robotis", g_noswap, servo, model, mx)
    res["walk_opc_noswap"] = (_row(out, 0), _row(log, 0))
    say(f"reality [{name}]: ZMP estimation while the CoB is moved (thesis controller, loops off)")
    th = default_params("thesis_start")
    zero_bp = default_params("zero").balance
    th0 = th._replace(balance=zero_bp, thesis=th.thesis._replace(dsp_fz_p=0.0, impact_d=0.0, impact_k=0.0, zmp_p=0.0),
                      joint_feedback=th.joint_feedback._replace(p=0.0 * th.joint_feedback.p))
    runs = [(f"zmp_{x:+.2f}_{y:+.2f}", gait.stand(6.0),
             th0._replace(balance=zero_bp._replace(cob_x_offset_m=x, cob_y_offset_m=y))) for x, y in _ZMP_SHIFTS]
    out, log = _batch(runs, "thesis", sim.controller_gait("thesis"), servo, model, mx)
    for i, (lab, _, _) in enumerate(runs):
        res[lab] = (_row(out, i), _row(log, i))
    return res


def _row(tree, i):
    return jax.tree.map(lambda x: x[i], tree)


# ------------------------------------------------------------------------------------------ measures
def _still(res, lab):
    o, lg = res[lab]
    fz = lg.grf[-625:, 0]  # last 5 s
    return float(fz.std()), float(o.time_at_torque_limit), float(o.time_over_continuous), bool(o.success)


def _stand_and_walk(stand, walk):
    def ev(res):
        fz, lim, cont, ok = _still(res, stand)
        wo, _ = res[walk]
        passed = ok and fz < STILL_FZ_STD and lim < STILL_TORQUE_TIME and bool(wo.success)
        return (f"stand: Fz std {fz:.1f} N, {lim:.2f} s at limit, {cont:.2f} s over continuous, "
                f"{'ok' if ok else 'failed'}; default_gait {'walks' if wo.success else 'fails'}"), passed
    return ev


def _imu_unstable(res):
    fz_ref, lim_ref, _, ok_ref = _still(res, "stand_e7")
    fz, lim, _, ok = _still(res, "stand_e7_no_gyro")
    gyro = float(np.std(res["stand_e7_no_gyro"][1].imu_meas[-625:, 4:6]))
    stable_ref = ok_ref and fz_ref < STILL_FZ_STD and lim_ref < STILL_TORQUE_TIME  # the gyro loop is what stabilises
    passed = stable_ref and ((not ok) or fz > max(STILL_FZ_STD, 2.0 * fz_ref))
    return (f"gyro gains 0: Fz std {fz:.1f} N, {'ok' if ok else 'failed'}; with the gyro: Fz std {fz_ref:.1f} N, "
            f"{'ok' if ok_ref else 'failed'}; gyro std {gyro:.3f} rad/s"), passed


def _big_steps_fail(res):
    o, _ = res["big_opc"]

    return f"0.25 m x 1 s steps: {'succeeds' if o.success else FAILURE_NAMES[int(o.failure)] + f' at {float(o.fall_time):.1f} s'}", \
        not bool(o.success)


def _overload_before_fall(res):
    o, _ = res["shift"]
    t_f = float(o.fall_time)  # plan time: < 0 inside the stretched start-up (the shift)
    at = "" if o.success else f" at CoB y {1e3 * SHIFT_Y * float(blend_factor(t_f, SHIFT_TIME, 0.008)):+.0f} mm"
    return (f"CoB shifted to {1e3 * SHIFT_Y:+.0f} mm over {SHIFT_TIME:.0f} s: {FAILURE_NAMES[int(o.failure)]}{at}; "
            f"peak servo torque {float(o.peak_torque):.0f} N m, {float(o.time_over_continuous):.1f} s over the continuous "
            "rating"), \
        int(o.failure) == FAIL_OVERLOAD


ZMP_TOL, ZMP_TOL_EDGE = 0.005, 0.010  # m (Sec. 6.4.2: "about 5 mm and about 1 cm near the limits")


def _zmp_follows(res):
    errs, zmps = [], []
    for x, y in _ZMP_SHIFTS:
        o, lg = res[f"zmp_{x:+.2f}_{y:+.2f}"]
        zmp = lg.diag.zmp_est[-125:, :2].mean(axis=0)  # S_robot, last 1 s
        # commanded CoB in S_robot: the robot frame origin is the feet middle at the CoB height
        cmd = np.array([x, y])
        errs.append(float(np.linalg.norm(zmp - cmd)))
        zmps.append(zmp - cmd)
    rel = [float(np.linalg.norm(z - zmps[0])) for z in zmps]  # the shifts' tracking, the constant offset removed
    near = [e for (x, y), e in zip(_ZMP_SHIFTS, errs) if abs(y) > 0.0]
    centre = [e for (x, y), e in zip(_ZMP_SHIFTS, errs) if y == 0.0]
    passed = max(centre) <= ZMP_TOL and max(near) <= ZMP_TOL_EDGE
    off = 1e3 * zmps[0]
    return (f"|ZMP_est - CoB_cmd| {', '.join(f'{1e3 * e:.1f}' for e in errs)} mm; at the unshifted stand the ZMP "
            f"sits ({off[0]:+.1f}, {off[1]:+.1f}) mm from the commanded CoB; shifts tracked to "
            f"{', '.join(f'{1e3 * e:.1f}' for e in rel[1:])} mm"), passed


KNEE_LAG_MIN = 0.5 * np.pi / 180  # rad: "not strong enough to reach the command" (Fig. 6.3) = a visible lag


def _knee_lag(res):
    def lag(lab):
        o, lg = res[lab]
        r = lg.ref
        ssp = (r.t >= r.ssp_start) & (r.t < r.ssp_end) & (r.moving_foot != 0)
        sup = np.where(r.moving_foot == 2, 3, 9)  # the support knee: right (3) while the left swings
        e = np.abs(lg.q_cmd[np.arange(len(sup)), sup] - lg.qpos[np.arange(len(sup)), robot.leg_qpos_cols(lg.qpos.shape[-1])[sup]])
        return float(np.mean(e[ssp])) if ssp.any() else 0.0
    a, b = lag("walk_opc_noswap"), lag("walk_opc")
    return f"support knee lag in SSP: {np.degrees(a):.2f} deg without swap, {np.degrees(b):.2f} deg with", \
        a > KNEE_LAG_MIN and a > 1.5 * b


XY_FORCE_DIFF = 0.01  # m: "no noticeable difference" (Sec. 6.2.2) = CoB paths within 1 cm


def _xy_force(res):
    a, la = res["walk_opc"]
    b, lb = res["walk_opc_no_xy"]
    d = float(np.max(np.linalg.norm(la.cob[:, :2] - lb.cob[:, :2], axis=1)))
    return f"default_gait with / without the Fx, Fy PDs: CoB paths {1e3 * d:.1f} mm apart, both " \
           f"{'walk' if a.success and b.success else 'do not both walk'}", bool(a.success and b.success and d < XY_FORCE_DIFF)


def _dsp_contact(res):
    o, lg = res["walk_e7"]
    r = lg.ref
    dsp = (r.moving_foot != 0) & ((r.t < r.ssp_start) | (r.t >= r.ssp_end))
    off = (lg.grf[:, 0] < 20.0) | (lg.grf[:, 1] < 20.0)
    frac = float(np.mean(off[dsp])) if dsp.any() else 0.0
    return f"E.7 default_gait: a foot below 20 N in {100 * frac:.1f} % of the DSP ticks", frac > 0.0


CHECKS = (
    Check("a", "6.4.3, 7.2", "the ROBOTIS BC at the Table E.7 / thor-mang gains stands still and walks default_gait",
          f"stand: Fz std < {STILL_FZ_STD:g} N, < {STILL_TORQUE_TIME:g} s at the torque limit, no failure; walk succeeds",
          _stand_and_walk("stand_e7", "walk_e7")),
    Check("b", "6.4.3, 7.2", "the same at the ROBOTIS OPC gains", "as (a)", _stand_and_walk("stand_opc", "walk_opc")),
    Check("c", "6.4.3", "the ROBOTIS IMU control is unstable with its velocity (gyro) gain at 0: the ankles oscillate",
          f"E.7 with its gyro gains stands still (as (a)), and with gyro P 0 fails or has Fz std > max({STILL_FZ_STD:g} N, "
          "2 x that with the gyro)", _imu_unstable),
    Check("d", "7.3", "0.25 m steps at the fixed 1 s step time fail with the ROBOTIS BC", "the walk fails", _big_steps_fail),
    Check("e", "6.4.2 test 4", "shifting the CoM sideways onto one foot ends in a knee overload shutdown before a fall",
          "failure = overload_shutdown", _overload_before_fall),
    Check("f", "6.4.2 tests 1-2", "standing, the estimated ZMP follows the commanded CoM within ~5 mm (~1 cm near the edge)",
          f"centre shifts <= {1e3 * ZMP_TOL:g} mm, sideways (near the edge) <= {1e3 * ZMP_TOL_EDGE:g} mm", _zmp_follows),
    Check("g", "6.2.1, Fig. 6.3", "without the swap motion the support knee lags its command in SSP",
          f"mean SSP lag without swap > {np.degrees(KNEE_LAG_MIN):.1f} deg and > 1.5 x with swap", _knee_lag),
    Check("h", "6.2.2", "the horizontal-force PDs make no noticeable difference to the walk",
          f"both walk, CoB paths within {1e3 * XY_FORCE_DIFF:g} mm", _xy_force),
    Check("i", "7.2", "in the DSP the feet do not always stay in contact with the ground",
          "a foot below 20 N in some DSP ticks", _dsp_contact),
)


def run(name: str, progress=None) -> list:
    """Simulate and evaluate every check on one model (:data:`MODELS`): ``[{id, section, observation,
    threshold, measured, passed}]``."""
    res = simulate_all(name, progress)
    out = []
    for c in CHECKS:
        measured, passed = c.evaluate(res)
        out.append(dict(id=c.id, section=c.section, observation=c.observation, threshold=c.threshold,
                        measured=measured, passed=bool(passed)))
    return out


def table(results: dict) -> str:
    """Text table: each check's observation, then one line per model."""
    lines = []
    models = list(results)
    for k, c in enumerate(CHECKS):
        lines.append(f"({c.id}) thesis {c.section}: {c.observation}")
        lines.append(f"    pass if: {c.threshold}")
        for m in models:
            r = results[m][k]
            lines.append(f"    {m:19} {'PASS' if r['passed'] else 'FAIL'}  {r['measured']}")
    for m in models:
        lines.append(f"{m}: {sum(r['passed'] for r in results[m])} of {len(CHECKS)} checks pass")
    return "\n".join(lines)
