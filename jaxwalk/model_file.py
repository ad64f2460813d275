"""Calibrated model files (issue #21): ``jaxwalk calibrate`` writes ``DIR/model.yaml``; jobs
(``robot = "DIR/model.yaml"``), ``jaxwalk model --model`` and ``jaxwalk simulate --model`` read it.

The file names its base model (MJCF variant, sole, servo variant), every fitted constant with its
value, 1-sigma uncertainty, unit and whether the logs identify it, the fit's residuals and the logs'
fingerprints (sha256). :meth:`CalibratedModel.model_spec` turns it into the tuning's model
randomisation (:class:`jaxwalk.randomize.ModelSpec`): centred on the fitted values, with the fitted
spread where the constant is identified (a uniform range of half-width ``sqrt(3) sigma``, whose standard
deviation is ``sigma``), the base spec's spread where it is not (or where the spec has none).
What the tuning's worlds do not carry (yet): the soles' damping factor (the worlds scale it with the
stiffness), the backlash, the latency (jaxwalk.servo's one tick) and the sensor constants (F/T scale and
offsets, gyro bias: the robot re-calibrates them every run, ``docs/recording.md``); the file keeps them.

Host-side module: PyYAML, no JAX.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import yaml

FORMAT = "jaxwalk-calibrated-model-1"
SUFFIXES = (".yaml", ".yml")
SPREAD = math.sqrt(3.0)  # half-width of a uniform range with standard deviation 1
GROUP_JOINTS = {"hip": (0, 1, 2, 6, 7, 8), "knee": (3, 9), "ankle": (4, 5, 10, 11)}  # jaxwalk.calibrate.GROUPS


class ModelFileError(ValueError):
    """A model file that cannot be used: one line naming the file and the field."""


def is_model_file(name: str) -> bool:
    return isinstance(name, str) and name.lower().endswith(SUFFIXES)


def sha256_file(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclass(frozen=True)
class CalibratedModel:
    path: str
    variant: str
    sole: str
    servo: str
    constants: dict  # name -> {"value": [..], "sigma": [..] | None, "identified": bool, "unit": str}
    sha256: str
    doc: dict = field(default_factory=dict, compare=False)

    def value(self, name: str, default=None):
        c = self.constants.get(name)
        return default if c is None else [float(v) for v in c["value"]]

    def identified(self, name: str) -> bool:
        c = self.constants.get(name)
        return bool(c and c.get("identified") and c.get("sigma") is not None)

    def sigma(self, name: str):
        c = self.constants.get(name)
        return None if c is None or c.get("sigma") is None else [float(v) for v in c["sigma"]]

    def servo_scale(self) -> tuple:
        """(12,) the fitted servo-loop factor of every leg joint (1 where its group was not fitted)."""
        out = [1.0] * 12
        for grp, idx in GROUP_JOINTS.items():
            v = self.value(f"servo_{grp}")
            for j in idx:
                out[j] = v[0] if v else 1.0
        return tuple(out)

    def model_spec(self, spec, total_mass: float):
        """``spec`` (a :class:`jaxwalk.randomize.ModelSpec`) centred on this model (module docstring).
        ``total_mass``: the base MJCF's total mass [kg] (the trunk mass is fitted as a difference)."""
        kw = {}
        groups = [g for g in GROUP_JOINTS if f"servo_{g}" in self.constants]
        if groups:
            kw["servo_scale"] = self.servo_scale()
            if all(self.identified(f"servo_{g}") for g in GROUP_JOINTS) and spec.kp_scale[1] > spec.kp_scale[0]:
                rel = max(self.sigma(f"servo_{g}")[0] / self.value(f"servo_{g}")[0] for g in GROUP_JOINTS)
                kw["kp_scale"] = kw["kv_scale"] = (math.exp(-SPREAD * rel), math.exp(SPREAD * rel))
        if "trunk_mass" in self.constants:
            m = total_mass + self.value("trunk_mass")[0]
            if self.identified("trunk_mass") and spec.mass_total is not None:
                h = SPREAD * self.sigma("trunk_mass")[0]
                kw["mass_total"] = (m - h, m + h)
            elif spec.mass_total is None:
                kw["mass_total"] = (m, m)
            else:
                lo, hi = spec.mass_total
                kw["mass_total"] = (m - 0.5 * (hi - lo), m + 0.5 * (hi - lo))
        if "com_offset" in self.constants:
            kw["com_offset_centre"] = tuple(self.value("com_offset"))
            if self.identified("com_offset") and any(a > 0 for a in spec.com_offset):
                kw["com_offset"] = tuple(SPREAD * s for s in self.sigma("com_offset"))
        if "sole_k" in self.constants:
            k = self.value("sole_k")[0]
            lo, hi = spec.sole_stiffness_scale
            if self.identified("sole_k") and hi > lo:
                rel = self.sigma("sole_k")[0] / k
                kw["sole_stiffness_scale"] = (k * math.exp(-SPREAD * rel), k * math.exp(SPREAD * rel))
            else:
                kw["sole_stiffness_scale"] = (k * lo, k * hi)
        return spec._replace(**kw)


def load(path) -> CalibratedModel:
    """Read and check a model file; :class:`ModelFileError` names the file and the problem."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise ModelFileError(f"model file {path}: {e.strerror or e}") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ModelFileError(f"model file {path}: not valid YAML ({' '.join(str(e).split())[:120]})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ModelFileError(f"model file {path}: format must be {FORMAT!r} (written by jaxwalk calibrate), got "
                             f"{(doc or {}).get('format') if isinstance(doc, dict) else type(doc).__name__!r}")
    base = doc.get("base") or {}
    for k, choices in (("variant", ("nominal", "johnny5")), ("sole", ("rubber", "rigid")),
                       ("servo", ("dynamixel", "dynamixel_mid", "dynamixel_soft"))):
        if base.get(k) not in choices:
            raise ModelFileError(f"model file {path}: base.{k} = {base.get(k)!r}: expected one of {', '.join(choices)}")
    consts = doc.get("constants")
    if not isinstance(consts, dict) or not consts:
        raise ModelFileError(f"model file {path}: 'constants' must be a non-empty table")
    for name, c in consts.items():
        if not isinstance(c, dict) or not isinstance(c.get("value"), list) or not all(
                isinstance(v, (int, float)) and math.isfinite(v) for v in c["value"]):
            raise ModelFileError(f"model file {path}: constants.{name}.value must be a list of finite numbers")
    return CalibratedModel(path=str(p), variant=base["variant"], sole=base["sole"], servo=base["servo"],
                           constants=consts, sha256=sha256_file(p), doc=doc)


def dump(doc: dict, path) -> Path:
    p = Path(path)
    p.write_text(yaml.safe_dump(doc, sort_keys=False, width=120))
    return p
