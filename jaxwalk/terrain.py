"""Terrains as 8 box geoms: flat, stairs, plateau, slope, rough blocks (thesis Ch. 7).

The MJCF has 8 box geoms ``terrain_0..terrain_7`` (contype 0, conaffinity 1) parked at z = -10.
A terrain is a :class:`Terrain` of per-box ``pos`` (8, 3), ``size`` (8, 3) half-sizes and
``quat`` (8, 4), so one compiled MJX model serves a batch of different terrains: the batched
fields are ``geom_pos``, ``geom_size`` and ``geom_quat`` (MJX's box collision builds the box from
``geom_size`` and the ``geom_xpos/xmat`` that kinematics computes from ``geom_pos/geom_quat``
each step), plus ``geom_rbound``/``geom_aabb`` that the broad phases read
(:func:`apply_terrain`). The floor plane stays at z = 0 under the start position.

Conventions: the robot walks along +x from x = 0; boxes span ``y in [-TERRAIN_HALF_WIDTH,
TERRAIN_HALF_WIDTH]`` and reach ``DEPTH`` below the floor, so their tops are the only surfaces
a foot can touch; each box's top face is its local +z face (tilts < 45 deg). Nested boxes are
allowed (stairs): the surface is the highest top face over a point (:func:`height_at`).

All functions take NumPy or JAX inputs (``jaxwalk.xp``) and are pure; generators accept traced
parameters (``n_steps`` included), so they work under jit/vmap.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import mujoco
import numpy as np

from jaxwalk.robot import element_names
from jaxwalk.rotation import quat_to_mat  # noqa: F401 (also imported from here: jaxwalk.replay)
from jaxwalk.xp import namespace

Array = Any

N_BOXES = 8
PARK_Z = -10.0  # m, z of a parked (unused) box, as in the MJCF
PARK_SIZE = 0.1  # m, half-size of a parked box
DEPTH = 0.1  # m, boxes reach this far below the floor
TERRAIN_HALF_WIDTH = 1.0  # m
SOLE_LENGTH, SOLE_WIDTH = 0.22, 0.15  # m, THORMANG3 sole rectangle (thormang3/README.md)
SOLE_LATERAL_OFFSET = 0.014  # m, sole-rectangle centre outboard of the ankle axis
FLAT, STAIRS, PLATEAU, SLOPE, ROUGH = 0, 1, 2, 3, 4
KINDS = ("flat", "stairs", "plateau", "slope", "rough")
TERRAIN_GEOMS = tuple(f"terrain_{i}" for i in range(N_BOXES))


class Terrain(NamedTuple):
    """The 8 terrain boxes of one rollout (world frame)."""

    pos: Array  # (8, 3) m, box centres
    size: Array  # (8, 3) m, half-sizes
    quat: Array  # (8, 4) wxyz


class TerrainParams(NamedTuple):
    """Parameters of one rollout's terrain (all kinds; ``kind`` selects). Scalars unless noted."""

    kind: Array  # int32: FLAT, STAIRS, PLATEAU, SLOPE, ROUGH
    start_x: Array  # m, x of the first edge
    rise: Array  # m, stairs step rise / plateau height
    tread: Array  # m, stairs tread depth
    n_steps: Array  # int32, stairs steps up (<= 8)
    top_length: Array  # m, length of the top landing (stairs/slope) or of the plateau
    descend: Array  # 0/1: stairs/slope go back down symmetrically after the top
    grade: Array  # slope dz/dx (0.1 = 10 %)
    slope_length: Array  # m, horizontal length of a ramp
    block_length: Array  # m, rough block size along x
    block_width: Array  # m, rough block size along y (2 lanes: y in [-w, 0] and [0, w])
    block_heights: Array  # (8,) m, rough block top heights (rows along x, [right, left] lanes)
    n_rows: Array  # int32, rough block rows (<= 4)


def terrain_params(kind="flat", **kw) -> TerrainParams:
    """Host-side constructor with defaults (thesis Sec. 7.4: 5 cm rises, 25 cm treads) and checks."""
    if isinstance(kind, str):
        if kind not in KINDS:
            raise ValueError(f"unknown terrain kind {kind!r}; expected one of {KINDS}")
        kind = KINDS.index(kind)
    d = dict(kind=kind, start_x=0.4, rise=0.05, tread=0.25, n_steps=3, top_length=0.5, descend=0,
             grade=0.1, slope_length=1.0, block_length=0.3, block_width=0.2,
             block_heights=np.zeros(N_BOXES), n_rows=4)
    unknown = set(kw) - set(d)
    if unknown:
        raise ValueError(f"unknown terrain parameters {sorted(unknown)}")
    d.update(kw)
    ints = ("kind", "n_steps", "n_rows")
    tp = TerrainParams(**{k: np.asarray(v, np.int32 if k in ints else np.float32) for k, v in d.items()})
    check_terrain_params(tp)
    return tp


def check_terrain_params(tp: TerrainParams) -> None:
    """Clear errors for concrete parameters that cannot be built with 8 boxes."""
    a = {k: np.asarray(v) for k, v in tp._asdict().items()}
    if np.any((a["kind"] < 0) | (a["kind"] >= len(KINDS))):
        raise ValueError(f"terrain kind {a['kind']} must lie in [0, {len(KINDS) - 1}]")
    if np.any((a["n_steps"] < 1) | (a["n_steps"] > N_BOXES)):
        raise ValueError(f"n_steps = {a['n_steps']} must lie in [1, {N_BOXES}]")
    if np.any((a["n_rows"] < 1) | (a["n_rows"] > N_BOXES // 2)):
        raise ValueError(f"n_rows = {a['n_rows']} must lie in [1, {N_BOXES // 2}]")
    for k in ("tread", "top_length", "slope_length", "block_length", "block_width"):
        if np.any(a[k] <= 0):
            raise ValueError(f"{k} = {a[k]} m must be > 0")
    if np.any(np.abs(a["grade"]) >= 1.0):
        raise ValueError(f"grade = {a['grade']} must satisfy |grade| < 1 (45 deg, thesis 4.2.7)")
    if np.any(a["rise"] < 0) or np.any(a["block_heights"] < 0):
        raise ValueError(f"rise = {a['rise']} and block_heights must be >= 0 (ascending terrain; "
                         "the floor at z = 0 is under the start)")


# ------------------------------------------------------------------------------- builders

def _stack3(xp, a, b, c):
    a, b, c = xp.broadcast_arrays(*(xp.asarray(v, dtype=float) for v in (a, b, c)))
    return xp.stack([a, b, c], axis=-1)


def _flat_box(xp, x0, x1, top, y0, y1, active):
    """Axis-aligned box from x0..x1, y0..y1, z = -DEPTH..top; parked where not active."""
    pos = _stack3(xp, (x0 + x1) / 2, (y0 + y1) / 2, (top - DEPTH) / 2)
    size = _stack3(xp, (x1 - x0) / 2, (y1 - y0) / 2, (top + DEPTH) / 2)
    return _park(xp, pos, size, active)


def _park(xp, pos, size, active):
    act = xp.asarray(active)[..., None]
    pos = xp.where(act, pos, xp.asarray([0.0, 0.0, PARK_Z]))
    size = xp.where(act, size, xp.asarray([PARK_SIZE] * 3))
    return pos, size


def _identity_quats(xp, n):
    return xp.broadcast_to(xp.asarray([1.0, 0.0, 0.0, 0.0]), (n, 4)) * xp.ones((n, 1))


def flat(xp=np) -> Terrain:
    """No boxes: the floor plane only."""
    i = xp.arange(N_BOXES)
    pos, size = _park(xp, xp.zeros((N_BOXES, 3)), xp.zeros((N_BOXES, 3)), i < 0)
    return Terrain(pos, size, _identity_quats(xp, N_BOXES))


def stairs(rise, tread, n_steps, start_x, top_length, descend=0.0) -> Terrain:
    """Stairs up: step i (0-based) has its front edge at ``start_x + i tread`` and its top at
    ``(i + 1) rise``; the last step is the top landing of length ``top_length``. With
    ``descend = 1`` the same stairs go back down after the landing. Nested boxes (box i spans to
    the far end), so ``n_steps`` boxes make the whole staircase. Thesis Sec. 7.4: 5, 10, 15 cm
    rises with 25 cm treads.
    """
    xp = namespace(rise, tread, n_steps, start_x, top_length, descend)
    i = xp.arange(N_BOXES)
    x0 = start_x + i * tread
    top_end = start_x + (n_steps - 1) * tread + top_length
    x1 = top_end + descend * (n_steps - 1 - i) * tread
    pos, size = _flat_box(xp, x0, x1, (i + 1) * rise, -TERRAIN_HALF_WIDTH, TERRAIN_HALF_WIDTH,
                          i < n_steps)
    return Terrain(pos, size, _identity_quats(xp, N_BOXES))


def plateau(height, length, start_x) -> Terrain:
    """A plateau of ``height`` and ``length`` from ``start_x`` (thesis Fig. 7.4: 5 cm): one step up,
    one down."""
    xp = namespace(height, length, start_x)
    one = xp.ones_like(xp.asarray(height, dtype=float))
    return stairs(height, one, 1, start_x, length, one)


def _ramp(xp, x0, grade, length, sign):
    """Tilted box whose top face runs from (x0, z0) over ``length`` in x, rising with ``grade``
    (sign +1) or falling (sign -1); returns pos, size, quat (rotation about y)."""
    th = xp.arctan(grade)
    rise = grade * length
    z0 = xp.where(sign > 0, 0.0, rise)
    phi = -sign * th  # R_y(phi) maps local +z to the top-face normal
    n_x, n_z = xp.sin(phi), xp.cos(phi)
    half_t = (rise + DEPTH + 0.1) / 2  # thick enough to reach below the floor
    mid_x, mid_z = x0 + length / 2, z0 + sign * rise / 2
    pos = _stack3(xp, mid_x - half_t * n_x, 0.0 * mid_x, mid_z - half_t * n_z)
    size = _stack3(xp, length / (2 * xp.cos(th)), TERRAIN_HALF_WIDTH + 0.0 * th, half_t)
    z = 0.0 * phi
    quat = xp.stack([xp.cos(phi / 2), z, xp.sin(phi / 2), z], axis=-1)
    return pos, size, quat


def slope(grade, slope_length, start_x, top_length, descend=0.0) -> Terrain:
    """A ramp of ``grade`` (dz/dx) over ``slope_length`` from ``start_x``, a flat top of
    ``top_length``, and (``descend = 1``) a ramp back down. 3 boxes."""
    xp = namespace(grade, slope_length, start_x, top_length, descend)
    p0, s0, q0 = _ramp(xp, start_x, grade, slope_length, 1.0)
    top = grade * slope_length
    x1 = start_x + slope_length
    p1, s1 = _flat_box(xp, x1, x1 + top_length, top, -TERRAIN_HALF_WIDTH, TERRAIN_HALF_WIDTH, True)
    p2, s2, q2 = _ramp(xp, x1 + top_length, grade, slope_length, -1.0)
    p2, s2 = _park(xp, p2, s2, descend > 0.5)
    n = N_BOXES - 3
    pp, sp = _park(xp, xp.zeros((n, 3)), xp.zeros((n, 3)), xp.arange(n) < 0)
    ident = xp.asarray([1.0, 0.0, 0.0, 0.0])
    pos = xp.concatenate([xp.stack([p0, p1, p2]), pp])
    size = xp.concatenate([xp.stack([s0, s1, s2]), sp])
    quat = xp.concatenate([xp.stack([q0, ident * xp.ones_like(q0), q2]), _identity_quats(xp, n)])
    return Terrain(pos, size, quat)


def rough(block_heights, block_length, block_width, start_x, n_rows=4) -> Terrain:
    """Rough blocks: ``n_rows`` rows along x from ``start_x``, each of a right (y in [-w, 0]) and
    a left (y in [0, w]) block; block ``2 r + j`` (row r, lane j = 0 right / 1 left) has its top
    at ``block_heights[2 r + j]``. Beyond the blocks the floor continues."""
    xp = namespace(block_heights, block_length, block_width, start_x, n_rows)
    i = xp.arange(N_BOXES)
    row, lane = i // 2, i % 2
    x0 = start_x + row * block_length
    y0 = xp.where(lane == 0, -block_width, 0.0)
    pos, size = _flat_box(xp, x0, x0 + block_length, xp.asarray(block_heights), y0,
                          y0 + block_width, row < n_rows)
    return Terrain(pos, size, _identity_quats(xp, N_BOXES))


def rough_heights(key, max_height, n=N_BOXES):
    """Block heights ~ U(0, max_height) from a jax.random key."""
    import jax  # JAX boundary: jaxwalk.terrain is host-side NumPy (the scenario library, tuning import it)

    return jax.random.uniform(key, (n,), minval=0.0, maxval=max_height)


def make_terrain(tp: TerrainParams) -> Terrain:
    """The terrain of ``tp.kind`` (all kinds are built, one is selected: traceable ``kind``)."""
    xp = namespace(*tp)
    cands = [
        flat(xp),
        stairs(tp.rise, tp.tread, tp.n_steps, tp.start_x, tp.top_length, tp.descend),
        plateau(tp.rise, tp.top_length, tp.start_x),
        slope(tp.grade, tp.slope_length, tp.start_x, tp.top_length, tp.descend),
        rough(tp.block_heights, tp.block_length, tp.block_width, tp.start_x, tp.n_rows),
    ]
    kind = xp.asarray(tp.kind)
    return Terrain(*[
        sum(xp.where(kind == k, xp.asarray(c[f], dtype=float), 0.0) for k, c in enumerate(cands))
        for f in range(3)
    ])


def perturb(terrain: Terrain, dz, dx=0.0) -> Terrain:
    """The true terrain of a planned one: box i raised by ``dz[i]`` (thesis Sec. 2: the terrain is
    known only to the centimetre range), everything shifted by ``dx`` along x. Parked boxes stay."""
    xp = namespace(*terrain, dz, dx)
    parked = terrain.pos[..., 2] < PARK_Z / 2
    off = xp.stack([dx + 0.0 * xp.asarray(dz), 0.0 * xp.asarray(dz), xp.asarray(dz)], axis=-1)
    return terrain._replace(pos=terrain.pos + xp.where(parked[..., None], 0.0, off))


# ------------------------------------------------------------------------------- queries

def surface_at(terrain: Terrain, x, y):
    """(height, index) of the top surface over (x, y): the highest box top face containing the
    point's vertical, or the floor (height 0, index -1). Broadcasts over x, y."""
    xp = namespace(*terrain, x, y)
    x = xp.asarray(x, dtype=float)[..., None]
    y = xp.asarray(y, dtype=float)[..., None]
    R = quat_to_mat(terrain.quat)  # (8, 3, 3)
    n = R[..., :, 2]  # top-face normals (8, 3)
    c, s = terrain.pos, terrain.size
    dxw, dyw = x - c[..., 0], y - c[..., 1]
    z = c[..., 2] + (s[..., 2] - n[..., 0] * dxw - n[..., 1] * dyw) / n[..., 2]
    dzw = z - c[..., 2]
    lx = R[..., 0, 0] * dxw + R[..., 1, 0] * dyw + R[..., 2, 0] * dzw
    ly = R[..., 0, 1] * dxw + R[..., 1, 1] * dyw + R[..., 2, 1] * dzw
    inside = (xp.abs(lx) <= s[..., 0]) & (xp.abs(ly) <= s[..., 1]) & (c[..., 2] > PARK_Z / 2)
    zc = xp.where(inside, z, -xp.inf)
    best = xp.max(zc, axis=-1)
    idx = xp.argmax(zc, axis=-1)
    on_floor = best <= 0.0
    return xp.where(on_floor, 0.0, best), xp.where(on_floor, -1, idx)


def height_at(terrain: Terrain, x, y):
    """Top-surface height [m] under (x, y) (floor = 0). Broadcasts over x, y."""
    return surface_at(terrain, x, y)[0]


def foothold_ok(terrain: Terrain, x, y, yaw=0.0, lateral_offset=0.0, margin=0.0,
                half_length=SOLE_LENGTH / 2, half_width=SOLE_WIDTH / 2, n=(9, 7)):
    """Whether a planned foothold lies wholly on one planar surface, and that surface's height.

    The sole rectangle (0.22 x 0.15 m, grown by ``margin`` on every side) is centred at
    ``(x, y) + Rz(yaw) (0, lateral_offset)`` (``lateral_offset = -0.014`` right foot, ``+0.014``
    left for the sole-centre offset of THORMANG3 when (x, y) is the ankle projection). The
    rectangle is sampled on an ``n[0] x n[1]`` grid (edges and corners included); ok when every
    sample lies on the same face (a convex planar face containing the corners contains the
    rectangle). Returns ``(ok, height at the centre)``; broadcasts over x, y, yaw.
    """
    xp = namespace(*terrain, x, y, yaw)
    x, y, yaw = (xp.asarray(v, dtype=float) for v in (x, y, yaw))
    u = xp.linspace(-1.0, 1.0, n[0])[:, None] * (half_length + margin)
    v = xp.linspace(-1.0, 1.0, n[1])[None, :] * (half_width + margin)
    u, v = (u + 0 * v).reshape(-1), (v + 0 * u).reshape(-1)
    v = v + lateral_offset
    cy, sy = xp.cos(yaw)[..., None], xp.sin(yaw)[..., None]
    px = x[..., None] + cy * u - sy * v
    py = y[..., None] + sy * u + cy * v
    _, idx = surface_at(terrain, px, py)
    ok = xp.all(idx == idx[..., :1], axis=-1)
    cx = x + (-xp.sin(yaw)) * lateral_offset
    cyy = y + xp.cos(yaw) * lateral_offset
    return ok, height_at(terrain, cx, cyy)


# ------------------------------------------------------------------------------- model fields

def terrain_geom_ids(model) -> np.ndarray:
    """Geom ids of ``terrain_0..7`` in an MjModel or mjx.Model."""
    names = element_names(model, "geom")
    missing = [g for g in TERRAIN_GEOMS if g not in names]
    if missing:
        raise ValueError(f"model has no terrain geoms {missing}")
    return np.array([names.index(g) for g in TERRAIN_GEOMS])


def terrain_fields(model, terrain: Terrain) -> dict:
    """The geom fields of ``model`` with the terrain boxes set: ``geom_pos``, ``geom_size``,
    ``geom_quat``, ``geom_rbound`` (= |size|, broad phase) and ``geom_aabb`` (local box).
    Works on MjModel (NumPy, returns copies) and mjx.Model (JAX)."""
    ids = terrain_geom_ids(model)
    xp = namespace(model.geom_pos, *terrain)
    pos, size, quat = (xp.asarray(a) for a in terrain)
    if xp is np:
        out = {k: np.array(getattr(model, k)) for k in
               ("geom_pos", "geom_size", "geom_quat", "geom_rbound", "geom_aabb")}
        out["geom_pos"][ids], out["geom_size"][ids], out["geom_quat"][ids] = pos, size, quat
        out["geom_rbound"][ids] = np.linalg.norm(size, axis=-1)
        out["geom_aabb"][ids] = np.concatenate([np.zeros_like(size), size], -1)
        return out
    dt = model.geom_pos.dtype
    return dict(
        geom_pos=model.geom_pos.at[ids].set(pos.astype(dt)),
        geom_size=model.geom_size.at[ids].set(size.astype(dt)),
        geom_quat=model.geom_quat.at[ids].set(quat.astype(dt)),
        geom_rbound=model.geom_rbound.at[ids].set(xp.linalg.norm(size, axis=-1).astype(dt)),
        # (centre, half-size): (ngeom, 6) in MJX-JAX, (ngeom, 2, 3) in MJX-Warp
        geom_aabb=model.geom_aabb.at[ids].set(xp.concatenate([xp.zeros_like(size), size], -1).reshape(
            (-1,) + model.geom_aabb.shape[1:]).astype(dt)),
    )


def apply_terrain(model, terrain: Terrain):
    """``model`` with the terrain boxes placed: an mjx.Model (pure, vmappable over ``terrain``),
    or an MjModel (modified in place and returned, for MuJoCo C checks and replays).

    MuJoCo C's midphase uses a bounding-volume tree of the world body's geoms built at compile
    time (``bvh_aabb``), which moved boxes make stale (no contact at all with them), so for an
    MjModel the midphase is disabled (``mjDSBL_MIDPHASE``; the broad phase reads the refreshed
    ``geom_aabb``/``geom_rbound``). MJX has no midphase."""
    f = terrain_fields(model, terrain)
    if isinstance(model.geom_pos, np.ndarray):
        disable_midphase(model)
        for k, v in f.items():
            getattr(model, k)[:] = v
        return model
    return model.tree_replace(f)


def disable_midphase(model) -> None:
    """Turn MuJoCo C's static midphase BVH off (needed after moving world geoms)."""
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
