"""Tuning job files: TOML schema, parsing and validation (host side, NumPy only).

A job (see ``tuning/jobs/*.toml`` and :data:`SCHEMA_DOC`) names the leaves to search with their
bounds and scale, the scenario mix, the controller and the preset the other leaves come from, the
objective and constraints, the optimizer and its budget, the seeds and the held-out evaluation.

Every key is checked: an unknown key, a wrong type or a value out of range is refused with a
:class:`JobError` listing every problem by key path, value and allowed range, e.g.
``search[0].upper = 5.0 is outside the safe range [0.0, 2.0] of balance.foot_roll_gyro_p_gain``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Optional, Tuple

import numpy as np

from jaxwalk import metrics as M
from jaxwalk import params as JP
from jaxwalk.limits import effective_path, export_range
from jaxwalk.model_file import ModelFileError, is_model_file
from jaxwalk.model_file import load as load_model_file
from jaxwalk.servo import DEFAULT_SERVO, SERVO_MODELS
from jaxwalk.types import AUTO_PHYSICS, PHYSICS, Controller, default_physics
from tuning import scenarios as MIX

CONTROLLERS = (Controller.ROBOTIS.value, Controller.THESIS.value)  # the controllers a job tunes
ROBOTS = ("nominal", "johnny5")
SCALES = ("linear", "log")
MODES = ("lexicographic", "weighted")
GOALS = ("max", "min")
OPTIMIZERS = ("cmaes", "sep_cmaes", "snes", "openai_es", "gradient")  # tuning.optimizers.KINDS
BOUNDARY = ("reflect", "clip")
DTYPES = ("float32", "float64")
AGGREGATES = ("mean", "max", "min", "rate")
DERIVED_METRICS = ("success_rate", "fall_rate")
BOOL_FIELDS = ("success",)
INT_FIELDS = ("failure",)
METRICS = DERIVED_METRICS + tuple(f for f in M.Outcome._fields if f not in BOOL_FIELDS + INT_FIELDS)
# default direction and per-rollout value imputed to a failed rollout (fall, stop, NaN): roughly the
# worst value a walking rollout can show, so "failed" is never better than "walked badly"
DEFAULT_GOAL = {"success_rate": "max", "fall_rate": "min", "min_zmp_margin": "max", "distance": "max",
                "duration": "max", "fall_time": "max"}
DEFAULT_FAIL_VALUE = {"min_zmp_margin": -0.11, "cob_rms_error": 0.1, "peak_landing_fz": 2000.0,
                      "peak_torque": 300.0, "time_at_torque_limit": 10.0, "time_over_continuous": 10.0,
                      "time_tipping": 10.0, "distance": 0.0, "duration": 0.0, "max_tilt": 0.5, "fall_time": 0.0}
BASELINES = ("robotis", "ppc", "thor_mang", "zero", "thesis_start")


class JobError(ValueError):
    """A job file that cannot run; the message lists every problem."""


# ------------------------------------------------------------------------------------------ schema
@dataclass(frozen=True)
class SearchParam:
    path: str  # "group.field" or "group.field[i]" for the 12-joint arrays
    lower: float
    upper: float
    scale: str = "linear"
    init: Optional[float] = None  # initial value; None: the preset's value, clipped into the bounds
    beyond_export_range: bool = False  # True: the bounds may leave the leaf's export range (jaxwalk.limits)


@dataclass(frozen=True)
class Term:
    metric: str
    goal: str
    weight: float = 1.0  # weighted mode: sum_i weight_i * sign_i * value_i / scale_i
    scale: float = 1.0
    tolerance: float = 0.0  # lexicographic mode: values are compared after rounding to this step
    fail_value: Optional[float] = None  # per-rollout value of a failed rollout


@dataclass(frozen=True)
class Constraint:
    metric: str
    max: float
    aggregate: str = "mean"  # over the rollouts of a candidate; "rate": fraction with metric > threshold
    threshold: float = 0.0


@dataclass(frozen=True)
class Objective:
    mode: str = "lexicographic"
    terms: Tuple[Term, ...] = ()


@dataclass(frozen=True)
class Optimizer:
    kind: str = "cmaes"
    generations: int = 10
    population: int = 16
    sigma0: float = 0.25  # initial step size in the normalised [0, 1]^d space
    learning_rate: float = 0.05  # openai_es / gradient (optax.adam); cmaes, sep_cmaes and snes do not use it
    boundary: str = "reflect"  # repair of samples outside [0, 1]^d
    fd_check_every: int = 1  # gradient: finite-difference check every k steps (0: never)
    fd_epsilon: float = 1e-3  # normalised units
    fd_rtol: float = 0.05
    fd_atol: float = 1e-6


@dataclass(frozen=True)
class HeldOut:
    rollouts: int = 8  # per scenario
    seed: int = 1_000_003
    baselines: Tuple[str, ...] = BASELINES


@dataclass(frozen=True)
class Job:
    name: str
    controller: str
    preset: str
    search: Tuple[SearchParam, ...]
    scenarios: MIX.ScenarioSet
    objective: Objective
    constraints: Tuple[Constraint, ...] = ()
    optimizer: Optimizer = Optimizer()
    heldout: HeldOut = HeldOut()
    robot: str = "johnny5"
    servo: str = DEFAULT_SERVO  # leg servo model (jaxwalk.sim.SimConfig.servo; gradient jobs: "spring")
    sole: str = "rubber"  # foot sole model (jaxwalk.robot.load_model)
    physics: str = "jax"  # MJX backend (jaxwalk.sim.SimConfig.physics; gradient jobs: "jax")
    seed: int = 0
    dtype: str = "float32"
    description: str = ""
    robot_sha256: str = ""  # sha256 of a calibrated model file (robot = "DIR/model.yaml"): its content is the job's

    def to_dict(self) -> dict:
        d = asdict(self)
        if not d["robot_sha256"]:  # a named variant: older jobs' fingerprints stay valid
            del d["robot_sha256"]
        # unset ankle_kp_scale / beyond_export_range are left out: fingerprints (and checkpoints) of older
        # jobs stay valid
        d["search"] = [{k: v for k, v in s.items() if not (k == "beyond_export_range" and not v)} for s in d["search"]]
        d["scenarios"] = [{k: v for k, v in e._asdict().items() if not (k == "ankle_kp_scale" and v is None)}
                          for e in self.scenarios.entries]
        if d["servo"] == "spring":  # the default: older jobs' fingerprints stay valid
            del d["servo"]
        if d["sole"] == "rigid":  # the sole older jobs ran on: their fingerprints stay valid, and a job that
            del d["sole"]         # now runs on the rubber sole does not resume their checkpoints
        if d["physics"] == "jax":  # the default: older jobs' fingerprints stay valid; a warp run resumes only warp
            del d["physics"]
        return d

    @property
    def generation_batch(self) -> int:
        """Rollouts of one generation: candidates (1 in gradient mode) x the mix's rollouts. The sim
        evaluator runs every batch, the held-out comparison too, in device calls of this size."""
        per_gen = 1 if self.optimizer.kind == "gradient" else self.optimizer.population
        return per_gen * self.scenarios.n_rollouts

    def fingerprint(self) -> str:
        """sha256 of the canonical JSON of the job (a checkpoint only resumes the same job). The
        ``beyond_export_range`` flags are left out: they allow bounds, they change no search."""
        d = self.to_dict()
        d["search"] = [{k: v for k, v in s.items() if k != "beyond_export_range"} for s in d["search"]]
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


SCHEMA_DOC = """\
name = "str"                       # required
description = "str"                # optional
controller = "robotis" | "thesis"
preset = "robotis" | "ppc" | "thor_mang" | "thesis_start" | "zero"   # source of the un-searched leaves
robot = "johnny5" | "nominal" | "DIR/model.yaml"   # MJCF variant (default johnny5) or a calibrated model file
                                   # (jaxwalk calibrate; relative to the working directory): its base variant, sole
                                   # and servo, the model randomisation centred on the fitted values
servo = "spring" | "dynamixel" | "dynamixel_mid" | "dynamixel_soft"   # leg servo (default dynamixel_mid; gradient jobs spring)
sole = "rubber" | "rigid"          # foot sole (default rubber: compliant pitch/roll; rigid = the old sole)
physics = "auto" | "jax" | "warp"  # MJX backend (default auto: warp on a GPU with warp-lang, else jax; gradient
                                   # jobs jax; warp = MuJoCo Warp, no gradients; jaxwalk tune --physics)
seed = int >= 0                    # every generation's key = fold_in(fold_in(key(seed), 0), generation)
dtype = "float32" | "float64"      # dtype of the Params handed to the evaluator

[[search]]                         # >= 1, distinct paths
path = "balance.foot_roll_gyro_p_gain"   # any leaf "group.field"; joint arrays "joint_feedback.p[3]"
lower = float  upper = float       # inside the leaf's export range (jaxwalk.limits.export_range: what the
                                   # robot may be set to), lower < upper
beyond_export_range = true         # optional: lets lower/upper leave the export range, up to the simulator's
                                   # safe bounds (jaxwalk.params.leaf_meta); a winner out there is not exported
scale = "linear" | "log"           # log needs lower > 0
init = float                       # optional, in [lower, upper]; default: preset value clipped

[[scenarios]]                      # >= 1
name = one of jaxwalk.scenarios.SCENARIOS ("default_gait", "stairs_up_5cm", ...)
weight = float > 0                 # default 1
rollouts = int in [1, 4096]        # noise seeds per candidate per generation (default 1)
noise = "none" | "thesis"          # shorthand for the four below (default "none")
sensor = model_errors = terrain_error = pushes = "none" | "thesis"
ankle_kp_scale = [lo, hi]          # optional: ankle servo stiffness factor, 0 < lo <= hi <= 4 (kv x sqrt)

[objective]
mode = "lexicographic" | "weighted"
[[objective.terms]]                # >= 1, first = most important
metric = "success_rate" | "fall_rate" | any float field of jaxwalk.metrics.Outcome
goal = "max" | "min"               # default by metric
weight = float >= 0   scale = float > 0   tolerance = float >= 0   fail_value = float

[[constraints]]                    # optional
metric = as objective terms   max = float   aggregate = "mean" | "max" | "min" | "rate"   threshold = float

[optimizer]
kind = "cmaes" | "sep_cmaes" | "snes" | "openai_es" | "gradient"   # ES kinds run on evosax (tuning.optimizers)
generations = int in [1, 100000]   population = int in [2, 100000] (openai_es: even)
sigma0 = float in (0, 1]   learning_rate = float in (0, 10]   boundary = "reflect" | "clip"
fd_check_every = int >= 0   fd_epsilon = float in (0, 0.1]   fd_rtol = float > 0   fd_atol = float >= 0

[heldout]
rollouts = int in [1, 100000] (per scenario)   seed = int >= 0   baselines = [preset, ...]
"""


# ------------------------------------------------------------------------------------------ parsing
class _Reader:
    """Pops keys from TOML tables, recording every problem with its key path."""

    def __init__(self):
        self.errors: list = []

    def err(self, msg: str):
        self.errors.append(msg)

    def table(self, parent: dict, key: str, path: str, required=False) -> dict:
        v = parent.pop(key, None)
        if v is None:
            if required:
                self.err(f"{path}: required table is missing")
            return {}
        if not isinstance(v, dict):
            self.err(f"{path} = {v!r} must be a table")
            return {}
        return v

    def array_of_tables(self, parent: dict, key: str, path: str, required=False) -> list:
        v = parent.pop(key, None)
        if v is None:
            if required:
                self.err(f"{path}: required array of tables [[{path}]] is missing")
            return []
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            self.err(f"{path} = {v!r} must be an array of tables [[{path}]]")
            return []
        if required and not v:
            self.err(f"{path}: needs at least one entry")
        return v

    def get(self, d: dict, key: str, path: str, kind, default=..., choices=None, lo=None, hi=None,
            lo_open=False, hi_open=False):
        p = f"{path}.{key}" if path else key
        if key not in d:
            if default is ...:
                self.err(f"{p}: required key is missing")
                return None
            return default
        v = d.pop(key)
        if kind is float and isinstance(v, int) and not isinstance(v, bool):
            v = float(v)
        if isinstance(v, bool) and kind is not bool or not isinstance(v, kind):
            self.err(f"{p} = {v!r} must be of type {kind.__name__}")
            return default if default is not ... else None
        if kind is float and not math.isfinite(v):
            self.err(f"{p} = {v!r} must be finite")
            return default if default is not ... else None
        if choices is not None and v not in choices:
            self.err(f"{p} = {v!r} is not allowed; expected one of {list(choices)}")
            return default if default is not ... else None
        if lo is not None and (v < lo or (lo_open and v == lo)) or hi is not None and (v > hi or (hi_open and v == hi)):
            rng = f"{'(' if lo_open else '['}{lo if lo is not None else '-inf'}, {hi if hi is not None else 'inf'}{')' if hi_open else ']'}"
            self.err(f"{p} = {v!r} is outside the allowed range {rng}")
            return default if default is not ... else None
        return v

    def leftover(self, d: dict, path: str, allowed):
        for k in d:
            self.err(f"{(path + '.') if path else ''}{k}: unknown key (allowed: {', '.join(allowed)})")


def parse_path(path: str):
    """``"group.field"`` or ``"group.field[i]"`` -> ``((group, field), index or None)``; KeyError naming it."""
    s = path.strip()
    index = None
    if s.endswith("]") and "[" in s:
        s, idx = s[:-1].split("[", 1)
        if not idx.isdigit():
            raise KeyError(f"index in {path!r} must be a non-negative integer")
        index = int(idx)
    parts = tuple(s.split("."))
    if len(parts) != 2 or parts not in JP.METADATA:
        known = ", ".join(".".join(p) for p in list(JP.METADATA)[:6])
        raise KeyError(f"{path!r} is not a parameter leaf (paths look like {known}, ...; see jaxwalk.params.METADATA)")
    shape = np.shape(getattr(getattr(JP.Params(), parts[0]), parts[1]))
    if shape and index is None:
        raise KeyError(f"{path!r} is an array leaf of shape {shape}: name one element, e.g. {path}[0]")
    if not shape and index is not None:
        raise KeyError(f"{path!r}: {'.'.join(parts)} is a scalar leaf, it takes no index")
    if shape and not 0 <= index < shape[0]:
        raise KeyError(f"{path!r}: index {index} is outside [0, {shape[0] - 1}]")
    return parts, index


def _search(r: _Reader, tables: list, preset: Optional[str]) -> tuple:
    out, seen = [], set()
    base = JP.default_params(preset) if preset in JP.PRESETS else None
    for i, t in enumerate(tables):
        p = f"search[{i}]"
        t = dict(t)
        path = r.get(t, "path", p, str)
        lower = r.get(t, "lower", p, float)
        upper = r.get(t, "upper", p, float)
        scale = r.get(t, "scale", p, str, "linear", choices=SCALES)
        init = r.get(t, "init", p, float, None)
        beyond = r.get(t, "beyond_export_range", p, bool, False)
        r.leftover(t, p, ("path", "lower", "upper", "scale", "init", "beyond_export_range"))
        if path is None:
            continue
        try:
            parts, index = parse_path(path)
        except KeyError as e:
            r.err(f"{p}.path: {e.args[0]}")
            continue
        if path in seen:
            r.err(f"{p}.path = {path!r} is searched twice")
        seen.add(path)
        if base is not None and index is None and tuple(effective_path(base, parts)) != tuple(parts):
            # a leaf the controller never reads: CMA-ES would random-walk it and the export would show a
            # value the robot ignores (the ROBOTIS pitch-torque PD takes the roll-torque gains)
            r.err(f"{p}.path = {path!r} has no effect: preset {preset!r} keeps common.pitch_torque_uses_roll_gains "
                  f"= 1 (the ROBOTIS setBalanceParam bug the robot runs, docs/robotis_params.md §5), so the "
                  f"controller applies {'.'.join(effective_path(base, parts))} in its place: search that leaf")
        if lower is None or upper is None:
            continue
        meta = JP.leaf_meta(parts)
        elo, ehi, esrc = export_range(parts)
        for k, v in (("lower", lower), ("upper", upper)):
            if not meta.lower <= v <= meta.upper:
                r.err(f"{p}.{k} = {v!r} is outside the safe range [{meta.lower}, {meta.upper}] [{meta.unit}] "
                      f"of {'.'.join(parts)} (jaxwalk.params.leaf_meta)")
            elif not beyond and not elo <= v <= ehi:
                r.err(f"{p}.{k} = {v!r} is outside the export range [{elo!r}, {ehi!r}] [{meta.unit}] of "
                      f"{'.'.join(parts)} ({esrc}): set beyond_export_range = true to search past it")
        if not lower < upper:
            r.err(f"{p}: lower = {lower!r} must be < upper = {upper!r}")
        if scale == "log" and not lower > 0:
            r.err(f"{p}: scale = 'log' needs lower > 0, got lower = {lower!r}")
        if init is not None and not lower <= init <= upper:
            r.err(f"{p}.init = {init!r} is outside the search bounds [{lower}, {upper}]")
        out.append(SearchParam(path, lower, upper, scale, init, bool(beyond)))
    if base is not None:
        _check_hysteresis(r, out, base)
    return tuple(out)


def _check_hysteresis(r: _Reader, search, base):
    """thesis.swinging_threshold must stay above thesis.landing_threshold for every candidate."""
    rng = {s.path: (s.lower, s.upper) for s in search}
    sw = rng.get("thesis.swinging_threshold", (float(base.thesis.swinging_threshold),) * 2)
    la = rng.get("thesis.landing_threshold", (float(base.thesis.landing_threshold),) * 2)
    if not sw[0] > la[1]:
        r.err(f"search: thesis.swinging_threshold (lowest {sw[0]} N) must stay above thesis.landing_threshold "
              f"(highest {la[1]} N) for every candidate: make the ranges disjoint")


def _scenarios(r: _Reader, tables: list) -> MIX.ScenarioSet:
    out = []
    keys = ("name", "weight", "rollouts", "noise", "ankle_kp_scale") + MIX.DISTRIBUTIONS
    for i, t in enumerate(tables):
        p = f"scenarios[{i}]"
        t = dict(t)
        name = r.get(t, "name", p, str, choices=tuple(MIX.catalogue()))
        weight = r.get(t, "weight", p, float, 1.0, lo=0.0, lo_open=True)
        rollouts = r.get(t, "rollouts", p, int, 1, lo=1, hi=4096)
        noise = r.get(t, "noise", p, str, "none", choices=MIX.LEVELS)
        dist = {k: r.get(t, k, p, str, noise, choices=MIX.LEVELS) for k in MIX.DISTRIBUTIONS}
        ankle = _ankle_range(r, t, p)
        r.leftover(t, p, keys)
        if name is not None:
            out.append(MIX.ScenarioEntry(name, weight, rollouts, **dist, ankle_kp_scale=ankle))
    return MIX.ScenarioSet(tuple(out))


def _ankle_range(r: _Reader, t: dict, path: str):
    """``ankle_kp_scale = [lo, hi]`` of a scenario table, or None."""
    if "ankle_kp_scale" not in t:
        return None
    from jaxwalk.randomize import ANKLE_KP_SCALE_MAX  # JAX boundary: only jobs that use the key load JAX

    v = t.pop("ankle_kp_scale")
    ok = isinstance(v, list) and len(v) == 2 and all(isinstance(a, (int, float)) and not isinstance(a, bool) for a in v)
    if not ok or not (0.0 < v[0] <= v[1] <= ANKLE_KP_SCALE_MAX):
        r.err(f"{path}.ankle_kp_scale = {v!r} must be [lo, hi] with 0 < lo <= hi <= {ANKLE_KP_SCALE_MAX}")
        return None
    return (float(v[0]), float(v[1]))


def _objective(r: _Reader, t: dict) -> Objective:
    t = dict(t)
    mode = r.get(t, "mode", "objective", str, "lexicographic", choices=MODES)
    terms = []
    for i, tt in enumerate(r.array_of_tables(t, "terms", "objective.terms", required=True)):
        p = f"objective.terms[{i}]"
        tt = dict(tt)
        metric = r.get(tt, "metric", p, str, choices=METRICS)
        goal = r.get(tt, "goal", p, str, DEFAULT_GOAL.get(metric, "min"), choices=GOALS)
        weight = r.get(tt, "weight", p, float, 1.0, lo=0.0)
        scale = r.get(tt, "scale", p, float, 1.0, lo=0.0, lo_open=True)
        tol = r.get(tt, "tolerance", p, float, 0.0, lo=0.0)
        fail = r.get(tt, "fail_value", p, float, None)
        r.leftover(tt, p, ("metric", "goal", "weight", "scale", "tolerance", "fail_value"))
        if metric is not None and fail is None and metric not in DERIVED_METRICS + tuple(DEFAULT_FAIL_VALUE):
            r.err(f"{p}: metric {metric!r} has no default fail_value: give the value a failed rollout counts as")
        if metric is not None:
            terms.append(Term(metric, goal, weight, scale, tol, fail))
    r.leftover(t, "objective", ("mode", "terms"))
    if mode == "weighted" and terms and not any(tm.weight > 0 for tm in terms):
        r.err("objective.terms: weighted mode needs at least one term with weight > 0")
    return Objective(mode, tuple(terms))


def _constraints(r: _Reader, tables: list) -> tuple:
    out = []
    for i, t in enumerate(tables):
        p = f"constraints[{i}]"
        t = dict(t)
        metric = r.get(t, "metric", p, str, choices=METRICS)
        mx = r.get(t, "max", p, float)
        agg = r.get(t, "aggregate", p, str, "mean", choices=AGGREGATES)
        thr = r.get(t, "threshold", p, float, 0.0)
        r.leftover(t, p, ("metric", "max", "aggregate", "threshold"))
        if metric is not None and mx is not None:
            out.append(Constraint(metric, mx, agg, thr))
    return tuple(out)


def _optimizer(r: _Reader, t: dict) -> Optimizer:
    t = dict(t)
    p = "optimizer"
    o = Optimizer(
        kind=r.get(t, "kind", p, str, "cmaes", choices=OPTIMIZERS),
        generations=r.get(t, "generations", p, int, 10, lo=1, hi=100000),
        population=r.get(t, "population", p, int, 16, lo=2, hi=100000),
        sigma0=r.get(t, "sigma0", p, float, 0.25, lo=0.0, hi=1.0, lo_open=True),
        learning_rate=r.get(t, "learning_rate", p, float, 0.05, lo=0.0, hi=10.0, lo_open=True),
        boundary=r.get(t, "boundary", p, str, "reflect", choices=BOUNDARY),
        fd_check_every=r.get(t, "fd_check_every", p, int, 1, lo=0),
        fd_epsilon=r.get(t, "fd_epsilon", p, float, 1e-3, lo=0.0, hi=0.1, lo_open=True),
        fd_rtol=r.get(t, "fd_rtol", p, float, 0.05, lo=0.0, lo_open=True),
        fd_atol=r.get(t, "fd_atol", p, float, 1e-6, lo=0.0))
    r.leftover(t, p, tuple(Optimizer.__dataclass_fields__))
    if o.kind == "openai_es" and o.population % 2:
        r.err(f"optimizer.population = {o.population} must be even for openai_es (antithetic pairs)")
    return o


def _heldout(r: _Reader, t: dict) -> HeldOut:
    t = dict(t)
    p = "heldout"
    rollouts = r.get(t, "rollouts", p, int, 8, lo=1, hi=100000)
    seed = r.get(t, "seed", p, int, 1_000_003, lo=0)
    bl = t.pop("baselines", list(BASELINES))
    if not isinstance(bl, list) or any(b not in JP.PRESETS for b in bl):
        r.err(f"heldout.baselines = {bl!r} must be a list of presets from {list(JP.PRESETS)}")
        bl = list(BASELINES)
    r.leftover(t, p, ("rollouts", "seed", "baselines"))
    return HeldOut(rollouts, seed, tuple(bl))


TOP_KEYS = ("name", "description", "controller", "preset", "robot", "servo", "sole", "physics", "seed", "dtype", "search", "scenarios",
            "objective", "constraints", "optimizer", "heldout")


def job_from_dict(d: dict) -> Job:
    """Validate a parsed TOML document; :class:`JobError` lists every problem."""
    if not isinstance(d, dict):
        raise JobError(f"a job must be a TOML table, got {type(d).__name__}")
    d = dict(d)
    r = _Reader()
    name = r.get(d, "name", "", str)
    description = r.get(d, "description", "", str, "")
    controller = r.get(d, "controller", "", str, choices=CONTROLLERS)
    preset = r.get(d, "preset", "", str, choices=JP.PRESETS)
    sole_given, servo_given = "sole" in d, "servo" in d
    robot = r.get(d, "robot", "", str, "johnny5")
    cal = None
    if isinstance(robot, str) and is_model_file(robot):
        try:
            cal = load_model_file(robot)  # a calibrated model (jaxwalk calibrate --out DIR: DIR/model.yaml)
        except ModelFileError as e:
            r.err(f"robot = {robot!r}: {e}")
    elif robot is not None and robot not in ROBOTS:
        r.err(f"robot = {robot!r}: expected one of {', '.join(ROBOTS)} or a calibrated model file (*.yaml, "
              "jaxwalk calibrate)")
    servo = r.get(d, "servo", "", str, None, choices=SERVO_MODELS)  # None: the default, set below
    sole = r.get(d, "sole", "", str, "rubber", choices=("rubber", "rigid"))
    if cal is not None:  # the calibrated model's sole and servo unless the job names the same ones
        if sole_given and sole != cal.sole:
            r.err(f"sole = {sole!r}: the model file {robot} was calibrated on the {cal.sole!r} sole")
        if servo_given and servo != cal.servo:
            r.err(f"servo = {servo!r}: the model file {robot} was calibrated with servo {cal.servo!r}")
        sole, servo = cal.sole, cal.servo
    physics = r.get(d, "physics", "", str, AUTO_PHYSICS, choices=PHYSICS + (AUTO_PHYSICS,))
    seed = r.get(d, "seed", "", int, 0, lo=0, hi=2**31 - 1)
    dtype = r.get(d, "dtype", "", str, "float32", choices=DTYPES)
    search = _search(r, r.array_of_tables(d, "search", "search", required=True), preset)
    scen = _scenarios(r, r.array_of_tables(d, "scenarios", "scenarios", required=True))
    objective = _objective(r, r.table(d, "objective", "objective", required=True))
    constraints = _constraints(r, r.array_of_tables(d, "constraints", "constraints"))
    optimizer = _optimizer(r, r.table(d, "optimizer", "optimizer"))
    heldout = _heldout(r, r.table(d, "heldout", "heldout"))
    r.leftover(d, "", TOP_KEYS)
    if servo is None:  # gradients need the spring servo (the Dynamixel encoder's rounding has no derivative)
        servo = "spring" if optimizer.kind == "gradient" else DEFAULT_SERVO
    if servo != "spring" and optimizer.kind == "gradient":
        r.err(f"servo = {servo!r} with optimizer.kind = 'gradient': gradients need servo = 'spring' (the Dynamixel "
              "encoder quantisation has zero derivative)")
    if physics == AUTO_PHYSICS:  # the default: warp on a GPU with warp-lang, jax for gradients and on CPU
        physics = default_physics(optimizer.kind == "gradient")
    if physics_error(physics, optimizer.kind):
        r.err(physics_error(physics, optimizer.kind))
    if r.errors:
        raise JobError("invalid tuning job:\n  " + "\n  ".join(r.errors))
    return Job(name=name, controller=controller, preset=preset, search=search, scenarios=scen,
               objective=objective, constraints=constraints, optimizer=optimizer, heldout=heldout,
               robot=robot, servo=servo, sole=sole, physics=physics or "jax", seed=seed, dtype=dtype,
               description=description, robot_sha256=cal.sha256 if cal is not None else "")


def physics_error(physics, optimizer_kind: str):
    """One line if ``physics`` cannot run a job with ``optimizer_kind``, else None (an unknown name is
    the reader's choices error; None passes here)."""
    if physics == "warp" and optimizer_kind == "gradient":
        return ("physics = 'warp' with optimizer.kind = 'gradient': gradients need physics = 'jax' (MJX-Warp has "
                "no derivatives, mujoco doc/mjx.rst)")
    return None


def with_physics(job: Job, physics: str) -> Job:
    """``job`` on another MJX backend (``jaxwalk tune --physics``); :class:`JobError` of one line for an
    unknown name or a gradient job on Warp."""
    if physics not in PHYSICS + (AUTO_PHYSICS,):
        raise JobError(f"--physics {physics!r}: expected one of {', '.join(PHYSICS + (AUTO_PHYSICS,))}")
    if physics == AUTO_PHYSICS:
        physics = default_physics(job.optimizer.kind == "gradient")
    err = physics_error(physics, job.optimizer.kind)
    if err:
        raise JobError(err.replace("physics = 'warp'", "--physics warp", 1))
    return dataclasses.replace(job, physics=physics)


def loads(text: str) -> Job:
    try:
        d = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise JobError(f"job is not valid TOML: {e}") from None
    return job_from_dict(d)


def load(path) -> Job:
    """Parse and validate a job file; :class:`JobError` names the file and every problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise JobError(f"cannot read job file {path}: {e}") from None
    try:
        return loads(text)
    except JobError as e:
        raise JobError(f"{path}: {e}") from None


def replace(job: Job, **sections) -> Job:
    """A copy of ``job`` with dataclass fields replaced (``optimizer={"generations": 2}`` merges)."""
    kw = {}
    for k, v in sections.items():
        cur = getattr(job, k)
        kw[k] = dataclasses.replace(cur, **v) if isinstance(v, dict) and dataclasses.is_dataclass(cur) else v
    return dataclasses.replace(job, **kw)

