"""``jaxwalk.export``: tuned gains -> files the robot loads, and back (``docs/robotis_params.md``).

Three formats (:data:`FORMATS`), each written into a directory ``out_dir``:

* ``"jaxwalk"`` -> ``jaxwalk_params.yaml``: schema-versioned (:data:`SCHEMA`, :data:`SCHEMA_VERSION`),
  every leaf of :class:`jaxwalk.params.Params` with its unit, safe bounds and description, the SI
  view of the ROBOTIS gains (:func:`robot_to_si`), the controller kind and the provenance (job,
  git revision, date, held-out score). The NumPy runtime (:mod:`jaxwalk.runtime`) loads it.
* ``"robotis"`` -> ``balance_param.yaml`` (exactly the 30 ``BalanceParam`` keys, doc §1-2),
  ``joint_feedback_gain.yaml`` (exactly the 24 keys, §3) and, when the feedforward differs from
  the file the robot ships (0.5, -0.5, 0, 0), ``balance_offset.yaml`` (4 keys, §4). Values in
  the robot's units (§2): force gains mm/N, torque gains rad/(N m), every D per 8 ms sample,
  cut-offs in Hz and > 0. The ROBOTIS loaders call ``doc[key].as<double>()`` on every key.
* ``"dynparam"`` -> ``step_control_module.yaml`` for ``rosrun dynamic_reconfigure dynparam load
  <ns>/step_control_module`` (thor-mang ``BalanceParameters.cfg``: the 30 keys + ``balance``, the
  cfg ranges of §2 enforced) and ``joint_feedback_gain.yaml`` (read by the ``walking_vis_upgrade``
  branch, §7).

Refusals (:class:`ExportError`, a ``ValueError``; nothing is written): a value outside its safe
bounds (:func:`jaxwalk.params.validate`) or NaN; in every format, a value outside its export
range (:func:`jaxwalk.limits.export_range`: the range it may be set to on the robot) and, unless
``force``, a gain above its measured stability onset's refusal threshold
(:func:`jaxwalk.limits.stability_findings`, :class:`StabilityError`; :func:`stability_warnings`
lists the findings, forced or not); for the ROBOTIS formats, any parameter the robot cannot
express: a controller other than ``robotis``, a cut-off <= 0, a mass / gravity / period /
saturation other than the C++ constants (§5, "needs a C++ change"), pitch-torque gains that
differ from the roll-torque ones while the simulated controller did not apply the ROBOTIS bug
(§5), a value float32 cannot carry, a balance-offset feedforward for thor-mang (removed there,
§7); and, unless ``overwrite``, an ``out_dir`` that already holds an export of the same format
(:func:`existing_export`). Loading refuses a file of an unknown schema or version.

Writing is atomic: everything is rendered and checked in memory, written into a temporary
directory next to ``out_dir``, then moved in with ``os.replace`` (a new ``out_dir`` is renamed in
one step; into an existing one each file is replaced atomically, a file of the same format that
this export no longer writes is removed, and other files are left alone). Files and directories
get the permissions of the umask (group-readable with the usual 022 or 002).

Host-side module: NumPy + PyYAML, no JAX.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any, NamedTuple, Optional

import numpy as np
import yaml

from jaxwalk import __version__
from jaxwalk import limits as L
from jaxwalk import params as P
from jaxwalk.types import CONTROLLERS, Controller

SCHEMA = "jaxwalk.params"
SCHEMA_VERSION = 1
FORMATS = ("jaxwalk", "robotis", "dynparam")
JAXWALK_FILE = "jaxwalk_params.yaml"
BALANCE_FILE = "balance_param.yaml"
JOINT_FILE = "joint_feedback_gain.yaml"
OFFSET_FILE = "balance_offset.yaml"
DYNPARAM_FILE = "step_control_module.yaml"
DEFAULTS = {"robotis": ("robotis", "robotis"), "thesis_start": ("thesis_start", "thesis")}  # name -> (preset, kind)

BP_KEYS = P.BalanceParam._fields
JF_KEYS = P.leaf_meta(("joint_feedback", "p")).yaml_key + P.leaf_meta(("joint_feedback", "d")).yaml_key
BO_KEYS = P.BalanceOffset._fields
SHIPPED_BALANCE_OFFSET = P.BalanceOffset(0.5, -0.5, 0.0, 0.0)  # the robot's balance_offset.yaml (§1.3)

# thor-mang BalanceParameters.cfg ranges (docs/robotis_params.md §2); one table: jaxwalk.limits
DYNPARAM_RANGES = {k: L.ROBOT_RANGES[("balance", k)] for k in BP_KEYS}
# the files each format owns in an export directory (an earlier export = any of them present)
FORMAT_FILES = {"jaxwalk": (JAXWALK_FILE,), "robotis": (BALANCE_FILE, JOINT_FILE, OFFSET_FILE),
                "dynparam": (DYNPARAM_FILE, JOINT_FILE)}

# The robot's fixed C++ behaviour (docs/robotis_params.md §5): a parameter set whose value
# differs cannot be expressed by the ROBOTIS files.
_ROBOT_FIXED = {("common", "mass"): P.ROBOTIS_MASS, ("common", "gravity"): 9.8, ("common", "dt"): 0.008}
_ROBOT_FIXED.update({("saturation", f): v for f, v in zip(P.Saturation._fields, P.Saturation())})
# groups a jaxwalk file may lack (written before they existed): their defaults, which change nothing
# (gait: the stair options, 0 = off)
_OPTIONAL_GROUPS = ("gait",)
_F32_MAX = float(np.finfo(np.float32).max)
_F32_TINY = float(np.finfo(np.float32).tiny)


class ExportError(ValueError):
    """A parameter set or file that cannot be exported / loaded (nothing was written)."""


class StabilityError(ExportError):
    """A gain exceeds its measured stability onset's refusal threshold (``force`` exports anyway)."""


class Provenance(NamedTuple):
    job: Optional[str] = None  # tuning job name / id
    git_revision: Optional[str] = None  # filled from the checkout when None
    date: Optional[str] = None  # ISO 8601 UTC, filled at export when None
    held_out_score: Optional[float] = None  # score on the held-out scenarios
    notes: Optional[str] = None


class Exported(NamedTuple):
    """What :func:`load` returns: the parameters and what the file says about them."""

    params: P.Params
    kind: str
    format: str
    provenance: dict


# --------------------------------------------------------------------------------------------- units
_D_SUFFIX = "_d_gain"


def robot_to_si(balance: P.BalanceParam, dt: float = 0.008) -> dict:
    """SI view of the 30 ROBOTIS values (§6.2): ``{key: (value, unit)}``.

    Force gains mm/N -> m/N (x 0.001); every per-sample D -> continuous D (``D_cont = D_sample Ts``,
    in unit s); gyro gains include the module's -0.1 and angle gains its -1 (the sign and scale of the
    correction actually applied); cut-offs stay in Hz; offsets are SI already.
    """
    out = {}
    for k in BP_KEYS:
        v = float(getattr(balance, k))
        if k.endswith("_cut_off_frequency"):
            out[k] = (v, "Hz")
            continue
        if not k.endswith("_gain"):
            out[k] = (v, P.leaf_meta(("balance", k)).unit)
            continue
        scale, unit = 1.0, ""
        if "_force_" in k:
            scale, unit = 1e-3, "m/N"
        elif "_torque_" in k:
            unit = "rad/(N m)"
        elif "_gyro_" in k:
            scale, unit = -0.1, "rad/(rad/s)"
        elif "_angle_" in k:
            scale, unit = -1.0, "rad/rad"
        if k.endswith(_D_SUFFIX):
            scale, unit = scale * dt, unit + " s"
        out[k] = (v * scale, unit)
    return out


def si_to_robot(si: dict, dt: float = 0.008) -> P.BalanceParam:
    """Inverse of :func:`robot_to_si` (``si``: ``{key: value}`` or ``{key: (value, unit)}``)."""
    ref = robot_to_si(P.BalanceParam(**{k: 1.0 for k in BP_KEYS}), dt)  # the scale of each key
    vals = {}
    for k in BP_KEYS:
        if k not in si:
            raise ExportError(f"SI balance parameters lack the key {k!r}")
        v = si[k][0] if isinstance(si[k], (tuple, list)) else si[k]
        vals[k] = float(v) / ref[k][0]
    return P.BalanceParam(**vals)


# --------------------------------------------------------------------------------------------- checks
def _f(x) -> float:
    return float(np.asarray(x, dtype=np.float64))


def _check_float32(name: str, v: float):
    if not math.isfinite(v):
        raise ExportError(f"{name} = {v!r} is not finite")
    if abs(v) > _F32_MAX or (v != 0.0 and abs(v) < _F32_TINY):
        raise ExportError(f"{name} = {v!r} cannot be carried by the robot's float32 message fields "
                          f"(|v| must be 0 or within [{_F32_TINY:.3g}, {_F32_MAX:.3g}])")


def stability_warnings(params: P.Params, kind: str = "robotis", force: bool = False) -> list:
    """One line per gain above a measured stability onset (:func:`jaxwalk.limits.stability_findings`),
    the refused ones first; ``[]`` when none. ``force``: the refused ones are exported anyway."""
    found = sorted(L.stability_findings(params, kind), key=lambda f: f.level != "refuse")
    pre = {"refuse": "warning: exported anyway (--force): " if force else "refused: ", "warn": "warning: "}
    return [pre[f.level] + f.message for f in found]


def check_exportable(params: P.Params, fmt: str, kind: str = "robotis", force: bool = False) -> P.Params:
    """Raise :class:`ExportError` if ``params`` cannot be written in format ``fmt`` (see module doc);
    :class:`StabilityError` for a gain above its onset's refusal threshold unless ``force``."""
    if fmt not in FORMATS:
        raise ExportError(f"unknown export format {fmt!r}; expected one of {FORMATS}")
    if kind not in CONTROLLERS:
        raise ExportError(f"unknown controller kind {kind!r}; expected one of {CONTROLLERS}")
    try:
        P.validate(params)
        L.check_export_ranges(params)
    except ValueError as e:
        raise ExportError(f"refusing to export: {e}") from None
    _check_format(params, fmt, kind)
    refused = [f for f in L.stability_findings(params, kind) if f.level == "refuse"]
    if refused and not force:
        raise StabilityError("; ".join(f.message for f in refused) + " (pass --force to export anyway)")
    return params


def _check_format(params: P.Params, fmt: str, kind: str) -> P.Params:
    """What the format ``fmt`` cannot carry (part of :func:`check_exportable`)."""
    if fmt == "jaxwalk":
        return params
    if kind != "robotis":
        raise ExportError(f"format {fmt!r} drives the ROBOTIS walking module, which runs only the 'robotis' "
                          f"balance controller; parameters for the {kind!r} controller cannot be expressed "
                          f"(export them with --format jaxwalk for the jaxwalk runtime)")
    for path, want in _ROBOT_FIXED.items():
        got = _f(getattr(getattr(params, path[0]), path[1]))
        if abs(got - want) > 1e-12 * max(1.0, abs(want)):
            unit = P.leaf_meta(path).unit
            raise ExportError(f"parameter {'.'.join(path)} = {got!r} [{unit}] cannot be expressed by the ROBOTIS "
                              f"files: the robot's walking module hard-codes {want!r} (a C++ change, "
                              f"docs/robotis_params.md §5)")
    for f in P.GaitOptions._fields:
        v = _f(getattr(params.gait, f))
        if v != 0.0:
            raise ExportError(f"parameter gait.{f} = {v!r} [{P.leaf_meta(('gait', f)).unit}] cannot be expressed by "
                              f"the ROBOTIS files: the ROBOTIS walking module has no stair options (jaxwalk's GPG "
                              f"only; export --format jaxwalk for the jaxwalk runtime)")
    bp = params.balance
    b = _f(params.common.pitch_torque_uses_roll_gains)
    for f in ("p", "d"):
        roll, pitch = _f(getattr(bp, f"foot_roll_torque_{f}_gain")), _f(getattr(bp, f"foot_pitch_torque_{f}_gain"))
        if b != 1.0 and pitch != roll:
            raise ExportError(f"balance.foot_pitch_torque_{f}_gain = {pitch!r} differs from "
                              f"balance.foot_roll_torque_{f}_gain = {roll!r} while common.pitch_torque_uses_roll_gains "
                              f"= {b!r}: the robot's setBalanceParam applies the roll-torque gains to the pitch-torque "
                              f"PD (docs/robotis_params.md §5), so these gains cannot be expressed")
    for k in BP_KEYS[21:]:
        v = _f(getattr(bp, k))
        if not v > 0.0:
            raise ExportError(f"balance.{k} = {v!r} Hz: the robot's cut-offs must be > 0 "
                              f"(<= 0 disables the filter and is not accepted for export)")
    for k, v in list(P.balance_param_yaml(params).items()) + list(P.joint_feedback_yaml(params).items()):
        _check_float32(k, v)
    if fmt == "dynparam":
        for k, (lo, hi) in DYNPARAM_RANGES.items():
            v = _f(getattr(bp, k))
            if not lo <= v <= hi:
                raise ExportError(f"balance.{k} = {v!r} is outside the thor-mang BalanceParameters.cfg range "
                                  f"[{lo}, {hi}] (docs/robotis_params.md §2)")
        bo = P.balance_offset_yaml(params)
        if any(v != 0.0 for v in bo.values()):
            raise ExportError(f"balance_offset = {bo} is non-zero: the thor-mang fork removed the balance-offset "
                              f"feedforward (docs/robotis_params.md §4, §7), so it cannot be expressed")
    else:
        for k, v in P.balance_offset_yaml(params).items():
            _check_float32(k, v)
    return params


# --------------------------------------------------------------------------------------------- render
def _git_revision() -> Optional[str]:
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent,
                             capture_output=True, text=True, timeout=5)
        rev = out.stdout.strip()
        if out.returncode != 0 or not rev:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=5)
        return rev + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def _provenance(prov) -> dict:
    if prov is None:
        prov = Provenance()
    elif isinstance(prov, dict):
        unknown = set(prov) - set(Provenance._fields)
        if unknown:
            raise ExportError(f"unknown provenance fields {sorted(unknown)}; expected {Provenance._fields}")
        prov = Provenance(**prov)
    d = prov._asdict()
    if d["git_revision"] is None:
        d["git_revision"] = _git_revision()
    if d["date"] is None:
        d["date"] = _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()
    if d["held_out_score"] is not None:
        d["held_out_score"] = float(d["held_out_score"])
        if not math.isfinite(d["held_out_score"]):
            raise ExportError(f"provenance held_out_score = {d['held_out_score']!r} is not finite")

    d["jaxwalk_version"] = __version__
    return d


def _leaf_value(v):
    a = np.asarray(v, dtype=np.float64)
    return float(a) if a.ndim == 0 else [float(x) for x in a.reshape(-1)]


def _dump(data, flow=None) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=flow, width=120, allow_unicode=True)


def _header(prov: dict, what: str) -> str:
    lines = [f"# {what}", "# written by jaxwalk.export; keys, units and ranges: docs/robotis_params.md "
                          "in the jaxwalk repository"]
    lines += [f"# {k}: {v}" for k, v in prov.items() if v is not None]
    return "\n".join(lines) + "\n"


def render(params: P.Params, fmt: str = "jaxwalk", kind: str = "robotis", provenance=None,
           balance_offset: Optional[bool] = None, force: bool = False) -> dict:
    """``{file name: text}`` of an export, after :func:`check_exportable` (nothing is written).

    ``balance_offset`` (robotis format): write ``balance_offset.yaml`` — ``None``: only when it
    differs from the file the robot ships. ``force``: export gains above their stability onset.
    """
    check_exportable(params, fmt, kind, force)
    prov = _provenance(provenance)
    if fmt == "jaxwalk":
        groups = {}
        for (g, f), v in P.leaf_paths(params):
            m = P.leaf_meta((g, f))
            groups.setdefault(g, {})[f] = {"value": _leaf_value(v), "unit": m.unit, "lower": float(m.lower),
                                           "upper": float(m.upper), "description": m.description}
        si = {k: {"value": v, "unit": u} for k, (v, u) in robot_to_si(params.balance, _f(params.common.dt)).items()}
        doc = {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "controller": Controller(kind).value,
               "provenance": prov, "parameters": groups, "si_view_of_balance": si}
        return {JAXWALK_FILE: _header(prov, "jaxwalk parameter file") + _dump(doc)}
    jf = _header(prov, "joint_feedback_gain.yaml: JointFeedBackGain (24 keys, rad/rad, D per 8 ms sample)")
    files = {JOINT_FILE: jf + _dump(P.joint_feedback_yaml(params), flow=False)}
    if fmt == "robotis":
        hdr = _header(prov, "balance_param.yaml: BalanceParam (30 keys; force gains mm/N, D per 8 ms sample, "
                            "cut-offs Hz)")
        files[BALANCE_FILE] = hdr + _dump(P.balance_param_yaml(params), flow=False)
        bo = P.balance_offset_yaml(params)
        write_bo = balance_offset if balance_offset is not None else (
            bo != P.balance_offset_yaml(P.Params(balance_offset=SHIPPED_BALANCE_OFFSET)))
        if write_bo:
            files[OFFSET_FILE] = _header(prov, "balance_offset.yaml (thormang3_walking_module/config; "
                                               "1.0 <-> 1.0 [deg])") + _dump(bo, flow=False)
        return files
    dyn = {"balance": True}
    dyn.update(P.balance_param_yaml(params))
    files[DYNPARAM_FILE] = _header(prov, "dynamic_reconfigure dump for <ns>/step_control_module "
                                         "(thor-mang BalanceParameters.cfg)") + _dump(dyn, flow=False)
    return files


# --------------------------------------------------------------------------------------------- write
def existing_export(out_dir, fmt: str) -> list:
    """The files of an earlier ``fmt`` export in ``out_dir`` (:data:`FORMAT_FILES`), sorted; ``[]`` if none."""
    d = Path(out_dir)
    if not d.is_dir():
        return []
    return sorted(n for n in FORMAT_FILES[fmt] if (d / n).exists())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_atomic(files: dict, out_dir, stale=()) -> list:
    out = Path(out_dir).resolve()
    if out.exists() and not out.is_dir():
        raise ExportError(f"output path {out} exists and is not a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.tmp-", dir=out.parent))
    os.chmod(tmp, 0o777 & ~_umask())  # mkdtemp makes it 0700: the export dir would not be group-readable
    try:
        for name, text in files.items():
            with open(tmp / name, "w") as fh:
                fh.write(text)
                fh.flush()
                os.fsync(fh.fileno())
        if not out.exists():
            os.replace(tmp, out)  # one atomic rename: the directory appears complete
            return [out / n for n in files]
        for name in files:
            os.replace(tmp / name, out / name)  # each file swapped atomically, other files untouched
        for name in stale:  # a file of the same format this export does not write (it would be read back)
            if name not in files and (out / name).exists():
                os.unlink(out / name)
        return [out / n for n in files]
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)


def export(params: P.Params, out_dir, fmt: str = "jaxwalk", kind: str = "robotis", provenance=None,
           balance_offset: Optional[bool] = None, force: bool = False, overwrite: bool = False) -> list:
    """Check, render and atomically write an export into ``out_dir``; returns the written paths.

    ``params``: a :class:`jaxwalk.params.Params` (e.g. a tuning result); ``fmt`` in :data:`FORMATS`;
    ``kind``: the controller the parameters were tuned for; ``provenance``: :class:`Provenance` or
    dict (git revision and date are filled in when missing). Raises :class:`ExportError` (and
    writes nothing) for parameters the format cannot carry, :class:`StabilityError` for a gain
    above its stability onset unless ``force``, and an ``ExportError`` when ``out_dir`` already
    holds an export of this format (:func:`existing_export`) unless ``overwrite``.
    """
    files = render(params, fmt, kind, provenance, balance_offset, force)
    old = existing_export(out_dir, fmt)
    if old and not overwrite:
        raise ExportError(f"{out_dir} already holds a {fmt} export ({', '.join(old)}): pass --overwrite to "
                          "replace it, or choose another --out")
    return _write_atomic(files, out_dir, stale=FORMAT_FILES[fmt])


def export_defaults(name: str, out_dir, fmt: str = "jaxwalk", provenance=None, force: bool = False,
                    overwrite: bool = False) -> list:
    """Export a built-in preset: ``robotis`` (ROBOTIS OPC values) or ``thesis_start`` (the thesis BC's
    starting point: Table E.7 gains + jaxwalk's guesses for the E.8 loops, :func:`jaxwalk.params.default_params`)."""
    if name not in DEFAULTS:
        raise ExportError(f"unknown defaults {name!r}; expected one of {tuple(DEFAULTS)}")
    preset, kind = DEFAULTS[name]
    prov = _provenance(provenance)
    if prov.get("job") is None:
        prov["job"] = f"defaults:{name}"
    prov.pop("jaxwalk_version", None)
    return export(P.default_params(preset), out_dir, fmt, kind, prov, force=force, overwrite=overwrite)


# --------------------------------------------------------------------------------------------- load
def _read_yaml(path: Path) -> Any:
    try:
        with open(path) as fh:
            return yaml.safe_load(fh)
    except yaml.YAMLError as e:
        raise ExportError(f"{path}: malformed YAML ({' '.join(str(e).split())})") from None
    except UnicodeDecodeError:
        raise ExportError(f"{path}: not a text (YAML) file") from None
    except OSError as e:
        raise ExportError(f"{path}: cannot read it ({e.strerror or e})") from None


def _number(path, key, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ExportError(f"{path}: {key} = {v!r} is not a number")
    return float(v)


def _flat(path: Path, keys, extra_ok=()) -> dict:
    doc = _read_yaml(path)
    if not isinstance(doc, dict):
        raise ExportError(f"{path}: expected a flat YAML map of numbers, got {type(doc).__name__}")
    missing = [k for k in keys if k not in doc]
    if missing:
        raise ExportError(f"{path}: missing keys {missing} (the ROBOTIS loaders need every key)")
    unknown = [k for k in doc if k not in keys and k not in extra_ok]
    if unknown:
        raise ExportError(f"{path}: unknown keys {unknown}")
    return {k: _number(path, k, doc[k]) for k in keys}


def _params_from_jaxwalk(path: Path, doc) -> Exported:
    if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
        raise ExportError(f"{path}: not a jaxwalk parameter file (schema = {doc.get('schema') if isinstance(doc, dict) else None!r}, "
                          f"expected {SCHEMA!r})")
    ver = doc.get("schema_version")
    if ver != SCHEMA_VERSION:
        raise ExportError(f"{path}: unknown schema_version {ver!r}; this jaxwalk reads version {SCHEMA_VERSION}")
    kind = doc.get("controller")
    if kind not in CONTROLLERS:
        raise ExportError(f"{path}: controller = {kind!r}; expected one of {CONTROLLERS}")
    groups = doc.get("parameters")
    if not isinstance(groups, dict):
        raise ExportError(f"{path}: 'parameters' must be a map of parameter groups")
    unknown = set(groups) - set(P.Params._fields)
    if unknown:
        raise ExportError(f"{path}: unknown parameter groups {sorted(unknown)}")
    default = P.Params()
    out = []
    for g in P.Params._fields:
        cls = type(getattr(default, g))
        entries = groups.get(g)
        if entries is None and g in _OPTIONAL_GROUPS:  # files written before the group existed: its defaults
            out.append(getattr(default, g))
            continue
        if not isinstance(entries, dict):
            raise ExportError(f"{path}: parameter group {g!r} is missing")
        bad = set(entries) - set(cls._fields)
        if bad:
            raise ExportError(f"{path}: unknown parameters {sorted(f'{g}.{b}' for b in bad)}")
        vals = []
        for f in cls._fields:
            e = entries.get(f)
            if not isinstance(e, dict) or "value" not in e:
                raise ExportError(f"{path}: parameter {g}.{f} is missing")
            shape = np.shape(getattr(default, g)._asdict()[f])
            v = e["value"]
            if isinstance(v, list):
                arr = np.array([_number(path, f"{g}.{f}", x) for x in v], dtype=np.float64)
                if arr.shape != shape:
                    raise ExportError(f"{path}: {g}.{f} has shape {arr.shape}, expected {shape}")
                vals.append(arr)
            else:
                if shape != ():
                    raise ExportError(f"{path}: {g}.{f} must be a list of shape {shape}")
                vals.append(_number(path, f"{g}.{f}", v))
        out.append(cls(*vals))
    params = P.Params(*out)
    try:
        P.validate(params)
    except ValueError as e:
        raise ExportError(f"{path}: {e}") from None
    return Exported(params, kind, "jaxwalk", dict(doc.get("provenance") or {}))


def load_robotis(out_dir, base: P.Params = None) -> P.Params:
    """Parameters from ROBOTIS files in ``out_dir`` (``balance_param.yaml``, ``joint_feedback_gain.yaml``,
    optional ``balance_offset.yaml``); the rest from ``base`` (default: the ``robotis`` preset, i.e.
    the robot's fixed behaviour and shipped balance offset)."""
    d = Path(out_dir)
    base = P.default_params("robotis") if base is None else base
    bp = _flat(d / BALANCE_FILE, BP_KEYS)
    jf = _flat(d / JOINT_FILE, JF_KEYS)
    params = base._replace(
        balance=P.BalanceParam(**bp),
        joint_feedback=P.JointFeedback(p=np.array([jf[k] for k in JF_KEYS[:12]]),
                                       d=np.array([jf[k] for k in JF_KEYS[12:]])))
    if (d / OFFSET_FILE).exists():
        params = params._replace(balance_offset=P.BalanceOffset(**_flat(d / OFFSET_FILE, BO_KEYS)))
    return params


def load_dynparam(out_dir, base: P.Params = None) -> P.Params:
    """Parameters from a thor-mang dynparam export (``step_control_module.yaml`` [+ ``joint_feedback_gain.yaml``]);
    the balance offset is zero (removed in the fork), the rest from ``base`` (default ``robotis`` preset)."""
    d = Path(out_dir)
    base = P.default_params("robotis") if base is None else base
    bp = _flat(d / DYNPARAM_FILE, BP_KEYS, extra_ok=("balance", "groups"))
    params = base._replace(balance=P.BalanceParam(**bp), balance_offset=P.BalanceOffset())
    if (d / JOINT_FILE).exists():
        jf = _flat(d / JOINT_FILE, JF_KEYS)
        params = params._replace(joint_feedback=P.JointFeedback(p=np.array([jf[k] for k in JF_KEYS[:12]]),
                                                                d=np.array([jf[k] for k in JF_KEYS[12:]])))
    return params


def load(path) -> Exported:
    """Load an export: a ``jaxwalk_params.yaml`` file, or a directory holding one of the three formats."""
    p = Path(path)
    if p.is_dir():
        if (p / JAXWALK_FILE).exists():
            p = p / JAXWALK_FILE
        elif (p / BALANCE_FILE).exists():
            return Exported(load_robotis(p), "robotis", "robotis", {})
        elif (p / DYNPARAM_FILE).exists():
            return Exported(load_dynparam(p), "robotis", "dynparam", {})
        else:
            raise ExportError(f"{p}: no {JAXWALK_FILE}, {BALANCE_FILE} or {DYNPARAM_FILE} in this directory")
    if not p.is_file():
        raise ExportError(f"{p}: no such parameter file")
    return _params_from_jaxwalk(p, _read_yaml(p))


def load_params(path) -> P.Params:
    """:func:`load` returning only the parameters."""
    return load(path).params


def params_equal(a: P.Params, b: P.Params) -> bool:
    """Exact (bitwise float64) equality of every leaf."""
    return all(np.array_equal(np.asarray(va, np.float64), np.asarray(vb, np.float64))
               for (_, va), (_, vb) in zip(P.leaf_paths(a), P.leaf_paths(b)))


__all__ = ["SCHEMA", "SCHEMA_VERSION", "FORMATS", "ExportError", "Provenance", "Exported", "robot_to_si",
           "si_to_robot", "check_exportable", "render", "export", "export_defaults", "load", "load_params",
           "load_robotis", "load_dynparam", "params_equal", "DYNPARAM_RANGES", "StabilityError",
           "stability_warnings", "existing_export", "FORMAT_FILES"]
