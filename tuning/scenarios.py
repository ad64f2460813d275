"""The scenario mix a tuning job evaluates every candidate on.

A job names scenarios of :data:`jaxwalk.scenarios.SCENARIOS` (a footstep plan + the terrain it
was planned for, e.g. ``default_gait``, ``stairs_up_5cm``) and,
per scenario, the distributions of what is random about a rollout (thesis Sec. 6.1, 6.3.1, 6.4):

* ``sensor``: F/T noise, ~50 N bursts lasting up to ~1 s, shifts, IMU noise/bias/drift, latency
  and communication breakdowns (:class:`jaxwalk.randomize.SensorSpec`);
* ``model_errors``: total mass 40-48.5 kg, CoM offset, joint calibration offsets, servo gains,
  torque limits, friction (:class:`jaxwalk.randomize.ModelSpec`);
* ``terrain_error``: true minus planned terrain (+-2 cm heights, +-1 cm position);
* ``pushes``: horizontal pushes on the torso (:class:`jaxwalk.randomize.PushSpec`).

Each is ``"none"`` or ``"thesis"`` (the thesis magnitudes of :func:`jaxwalk.randomize.default_spec`);
``noise`` in a job is the shorthand that sets all four. ``ankle_kp_scale = [lo, hi]`` widens
the ankle servos' stiffness range on top of ``model_errors``
(:attr:`jaxwalk.randomize.ModelSpec.ankle_kp_scale`). :class:`ScenarioSet` is what the
evaluator receives: the entries in order, ``rollouts`` noise seeds each, so a candidate has
``R = sum(rollouts)`` rollouts laid out scenario-major (rollout ``r`` belongs to scenario
``rollout_scenario()[r]``). :meth:`ScenarioSet.rollout_entries` hands it to the library
(:func:`jaxwalk.sim.evaluate`) as ``(scenario name, WorldSpec, rollouts)`` entries.

This module imports only NumPy (and :mod:`jaxwalk.scenarios`, NumPy too); :func:`world_spec`
imports :mod:`jaxwalk.randomize` (JAX) lazily.
"""

from __future__ import annotations

from typing import NamedTuple, Optional, Tuple

import numpy as np

from jaxwalk import scenarios as SC
from jaxwalk.types import NOISE_LEVELS

LEVELS = NOISE_LEVELS  # a distribution's level (jaxwalk.types.Noise)
DISTRIBUTIONS = ("sensor", "model_errors", "terrain_error", "pushes")


def catalogue() -> dict:
    """The scenario library (:data:`jaxwalk.scenarios.SCENARIOS`): name -> ScenarioDef."""
    return SC.SCENARIOS


class ScenarioEntry(NamedTuple):
    """One scenario of a job's mix (hashable: usable as a static jit argument)."""

    name: str
    weight: float = 1.0  # share in the objective (normalised over the mix)
    rollouts: int = 1  # noise seeds per candidate
    sensor: str = "none"
    model_errors: str = "none"
    terrain_error: str = "none"
    pushes: str = "none"
    ankle_kp_scale: Optional[Tuple[float, float]] = None  # (lo, hi): ankle servo stiffness range (ModelSpec)


class ScenarioSet(NamedTuple):
    """The scenario mix handed to the evaluator (hashable)."""

    entries: Tuple[ScenarioEntry, ...]

    @property
    def n_rollouts(self) -> int:
        return int(sum(e.rollouts for e in self.entries))

    def rollout_scenario(self) -> np.ndarray:
        """(R,) int: scenario index of every rollout (scenario-major layout)."""
        return np.repeat(np.arange(len(self.entries)), [e.rollouts for e in self.entries])

    def rollout_weights(self) -> np.ndarray:
        """(R,) float64 summing to 1: scenario weight / its rollout count (weights normalised)."""
        w = np.array([e.weight for e in self.entries], np.float64)
        w = w / w.sum()
        n = np.array([e.rollouts for e in self.entries], np.float64)
        return (w / n)[self.rollout_scenario()]

    def with_rollouts(self, n: int) -> "ScenarioSet":
        """The same mix with ``n`` rollouts per scenario (the held-out evaluation)."""
        return ScenarioSet(tuple(e._replace(rollouts=int(n)) for e in self.entries))

    def rollout_entries(self) -> list:
        """``[(scenario name, WorldSpec, rollouts), ...]``: the mix as the library's rollout entries
        (:func:`jaxwalk.sim.build_rollouts`, :func:`jaxwalk.sim.evaluate`); imports JAX (:func:`world_spec`)."""
        return [(e.name, world_spec(e), e.rollouts) for e in self.entries]


def world_spec(entry: ScenarioEntry):
    """:class:`jaxwalk.randomize.WorldSpec` of an entry (:func:`jaxwalk.randomize.level_spec` of its
    levels): each distribution from the thesis spec (``"thesis"``) or the all-off spec (``"none"``).
    The terrain the plan was made for comes from the scenario (``jaxwalk.scenarios.get(name).terrain()``);
    ``terrain_error`` only decides whether the physics sees it perturbed (+-2 cm heights, +-1 cm position)."""
    from jaxwalk import randomize as RZ  # JAX boundary: importing tuning loads no JAX (randomize does)

    return RZ.level_spec(sensor=entry.sensor, model_errors=entry.model_errors, terrain_error=entry.terrain_error,
                         pushes=entry.pushes, ankle_kp_scale=entry.ankle_kp_scale)


def entry_from_dict(d: dict) -> ScenarioEntry:
    """A :class:`ScenarioEntry` from its JSON form (``describe``, report.json): lists back to tuples."""
    kw = {k: v for k, v in d.items() if k in ScenarioEntry._fields}
    if kw.get("ankle_kp_scale") is not None:
        kw["ankle_kp_scale"] = tuple(float(a) for a in kw["ankle_kp_scale"])
    return ScenarioEntry(**kw)


def describe(s: ScenarioSet) -> list:
    """JSON-able description of a mix."""
    return [dict(e._asdict(), description=catalogue()[e.name].description) for e in s.entries]

