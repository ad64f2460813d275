"""jaxwalk.rotation against MuJoCo C and SciPy on random inputs, NumPy and JAX paths; one home for rotations."""

import ast
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaxwalk import rotation as R

jax = pytest.importorskip("jax")
jnp = jax.numpy

ROOT = Path(__file__).resolve().parents[1]
N = 40
TOL = 1e-12


@pytest.fixture(params=["numpy", "jax"])
def xp(request):
    """The array namespace under test: NumPy float64, or jax.numpy with x64 on."""
    if request.param == "numpy":
        yield np
    else:
        with jax.enable_x64(True):
            yield jnp


def _unit_quats(rng, n=N):
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _rpy(rng, n=N):
    return np.stack([rng.uniform(-np.pi, np.pi, n), rng.uniform(-1.5, 1.5, n), rng.uniform(-np.pi, np.pi, n)], -1)


def _c(fn, *args):
    """MuJoCo C function ``fn(res, *args)`` per row, result rows stacked."""
    out = []
    for row in zip(*args):
        res = np.zeros(9 if fn is mujoco.mju_quat2Mat else (3 if fn is mujoco.mju_rotVecQuat else 4))
        fn(res, *[np.ascontiguousarray(a, dtype=np.float64) for a in row])
        out.append(res)
    return np.array(out)


def _same_rotation(qa, qb, tol=TOL):
    """Quaternions equal up to the sign (q and -q are one rotation)."""
    qa, qb = np.asarray(qa), np.asarray(qb)
    sign = np.where(np.sum(qa * qb, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    np.testing.assert_allclose(qa * sign, qb, atol=tol, rtol=0)


# ------------------------------------------------------------------------------ quaternions
def test_quat_mul_and_conj_match_mujoco(xp):
    rng = np.random.default_rng(0)
    a, b = _unit_quats(rng), 2.0 * _unit_quats(rng)  # the product is bilinear: b need not be unit
    got = R.quat_mul(xp.asarray(a), xp.asarray(b))
    np.testing.assert_allclose(np.asarray(got), _c(mujoco.mju_mulQuat, a, b), atol=TOL, rtol=0)
    np.testing.assert_allclose(np.asarray(R.quat_mul(xp.asarray(a[0]), xp.asarray(b[0]))), _c(mujoco.mju_mulQuat, a, b)[0],
                               atol=TOL, rtol=0)  # a single (4,) pair
    np.testing.assert_array_equal(np.asarray(R.quat_conj(xp.asarray(a))), _c(mujoco.mju_negQuat, a))
    # R(a b) = R(a) R(b), and q q* = identity
    np.testing.assert_allclose(np.asarray(R.quat_to_mat(R.quat_mul(xp.asarray(a), xp.asarray(b)))),
                               np.asarray(R.quat_to_mat(xp.asarray(a)) @ R.quat_to_mat(xp.asarray(b))), atol=1e-12)
    ident = np.asarray(R.quat_mul(xp.asarray(a), R.quat_conj(xp.asarray(a))))
    np.testing.assert_allclose(ident, np.tile([1.0, 0, 0, 0], (N, 1)), atol=1e-15)


def test_quat_rotate_and_quat_to_mat_match_mujoco(xp):
    rng = np.random.default_rng(1)
    q, v = _unit_quats(rng), rng.normal(size=(N, 3))
    np.testing.assert_allclose(np.asarray(R.quat_rotate(xp.asarray(q), xp.asarray(v))), _c(mujoco.mju_rotVecQuat, v, q),
                               atol=TOL, rtol=0)
    np.testing.assert_allclose(np.asarray(R.quat_rotate(xp.asarray(q[3]), xp.asarray(v[3]))),
                               _c(mujoco.mju_rotVecQuat, v, q)[3], atol=TOL, rtol=0)
    want = _c(mujoco.mju_quat2Mat, q).reshape(N, 3, 3)
    np.testing.assert_allclose(np.asarray(R.quat_to_mat(xp.asarray(q))), want, atol=TOL, rtol=0)
    # quat_to_mat normalises first: a scaled quaternion is the same rotation
    np.testing.assert_allclose(np.asarray(R.quat_to_mat(xp.asarray(3.0 * q))), want, atol=TOL, rtol=0)
    # its third row on components, for unit quaternions
    row2 = R.quat_to_mat_row2_c(tuple(xp.asarray(q.T)))
    np.testing.assert_allclose(np.stack([np.asarray(r) for r in row2], -1), want[:, 2, :], atol=TOL, rtol=0)


def test_quat_from_rotvec_matches_scipy_down_to_zero(xp):
    rng = np.random.default_rng(2)
    v = rng.normal(size=(N, 3)) * rng.uniform(0.0, 3.0, (N, 1))  # |v| < pi mostly: w > 0 as SciPy
    v = np.vstack([v, 1e-9 * v[:3], np.zeros((1, 3))])
    want = Rotation.from_rotvec(v).as_quat(scalar_first=True)
    _same_rotation(np.asarray(R.quat_from_rotvec(xp.asarray(v))), want)
    np.testing.assert_array_equal(np.asarray(R.quat_from_rotvec(xp.zeros(3))), [1.0, 0.0, 0.0, 0.0])


def test_mat_to_quat_matches_mujoco_on_every_branch(xp):
    rng = np.random.default_rng(3)
    q = _unit_quats(rng)
    # rotations close to pi about x, y, z and to the identity: each of Shepperd's four branches
    near = np.array([[0.02, 1.0, 0.01, -0.03], [0.01, 0.03, 1.0, 0.02], [-0.02, 0.01, 0.03, 1.0], [1.0, 0.02, -0.01, 0.03]])
    q = np.vstack([q, near / np.linalg.norm(near, axis=-1, keepdims=True)])
    m = _c(mujoco.mju_quat2Mat, q).reshape(-1, 3, 3)
    got = np.asarray(R.mat_to_quat(xp.asarray(m)))
    want = np.array([_c(mujoco.mju_mat2Quat, [mi.ravel()])[0] for mi in m])
    _same_rotation(got, want, tol=1e-12)
    _same_rotation(got, q, tol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(got, axis=-1), 1.0, atol=1e-14)
    # one (3, 3) matrix at a time as well (the NumPy runtime's scalar path)
    for k in (0, len(q) - 4, len(q) - 3, len(q) - 2, len(q) - 1):
        _same_rotation(np.asarray(R.mat_to_quat(xp.asarray(m[k]))), q[k], tol=1e-12)


def test_quat_to_roll_pitch_matches_scipy(xp):
    rng = np.random.default_rng(4)
    rpy = _rpy(rng)
    q = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_quat(scalar_first=True)  # R = Rz(yaw) Ry(pitch) Rx(roll)
    roll, pitch = R.quat_to_roll_pitch(xp.asarray(q))
    np.testing.assert_allclose(np.asarray(roll), rpy[:, 0], atol=1e-9)
    np.testing.assert_allclose(np.asarray(pitch), rpy[:, 1], atol=1e-9)


# ------------------------------------------------------------------------------ roll-pitch-yaw and matrices
def test_rpy_to_matrix_matches_scipy_and_mujoco(xp):
    rng = np.random.default_rng(5)
    rpy = _rpy(rng)
    want = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    got = np.asarray(R.rpy_to_matrix(xp.asarray(rpy)))
    np.testing.assert_allclose(got, want, atol=TOL, rtol=0)
    np.testing.assert_allclose(np.asarray(R.rpy_to_matrix(xp.asarray(rpy[0]))), want[0], atol=TOL, rtol=0)
    # MuJoCo: extrinsic X, Y, Z (roll, pitch, yaw) = intrinsic z, y, x
    for k in range(5):
        quat = np.zeros(4)
        mujoco.mju_euler2Quat(quat, rpy[k], "XYZ")
        np.testing.assert_allclose(got[k], _c(mujoco.mju_quat2Mat, [quat])[0].reshape(3, 3), atol=TOL, rtol=0)
    # elementary rotations: R = Rz Ry Rx
    prod = R.rot_z(xp.asarray(rpy[:, 2])) @ R.rot_y(xp.asarray(rpy[:, 1])) @ R.rot_x(xp.asarray(rpy[:, 0]))
    np.testing.assert_allclose(np.asarray(prod), want, atol=TOL, rtol=0)


def test_matrix_to_rpy_inverts_rpy_to_matrix(xp):
    rng = np.random.default_rng(6)
    rpy = _rpy(rng)
    m = Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()
    np.testing.assert_allclose(np.asarray(R.matrix_to_rpy(xp.asarray(m))), rpy, atol=1e-9)
    np.testing.assert_allclose(np.asarray(R.matrix_to_rpy(xp.asarray(m[0]))), rpy[0], atol=1e-9)
    roll, pitch = R.row2_to_roll_pitch_c(*(xp.asarray(m[:, 2, j]) for j in range(3)))
    np.testing.assert_allclose(np.asarray(roll), rpy[:, 0], atol=1e-9)
    np.testing.assert_allclose(np.asarray(pitch), rpy[:, 1], atol=1e-9)


def test_component_functions_on_python_floats_equal_the_array_path():
    """The NumPy runtime's path: 9 entries as Python floats give the same values as the arrays."""
    rng = np.random.default_rng(7)
    a_rpy, b_rpy, v = _rpy(rng, 2), _rpy(rng, 2), rng.normal(size=3)
    a, b = R.rpy_to_matrix(a_rpy[0]), R.rpy_to_matrix(b_rpy[0])
    a9, b9 = R.matrix_components(a), R.matrix_components(b)
    assert all(type(x) is float for x in a9)
    assert R.rpy_to_matrix_c(tuple(a_rpy[0].tolist())) == a9
    np.testing.assert_allclose(R.matrix_of(R.matmul_c(a9, b9)), a @ b, atol=1e-15)
    np.testing.assert_allclose(R.matrix_of(R.matmul_tn_c(a9, b9)), a.T @ b, atol=1e-15)
    np.testing.assert_allclose(R.matvec_t_c(a9, tuple(v)), a.T @ v, atol=1e-15)
    np.testing.assert_allclose(R.matrix_to_rpy_c(a9), R.matrix_to_rpy(a), atol=0, rtol=0)
    # a quaternion's roll/pitch on floats
    q = Rotation.from_euler("ZYX", a_rpy[0, ::-1]).as_quat(scalar_first=True)
    roll, pitch = R.row2_to_roll_pitch_c(*R.quat_to_mat_row2_c(tuple(q.tolist())))
    np.testing.assert_allclose([roll, pitch], a_rpy[0, :2], atol=1e-12)


def test_jit_and_vmap():
    rng = np.random.default_rng(8)
    a, b, v = (jnp.asarray(x, jnp.float32) for x in (_unit_quats(rng), _unit_quats(rng), rng.normal(size=(N, 3))))
    f = jax.jit(jax.vmap(lambda a, b, v: R.quat_rotate(R.quat_mul(a, b), v)))
    want = _c(mujoco.mju_rotVecQuat, np.asarray(v, float), _c(mujoco.mju_mulQuat, np.asarray(a, float), np.asarray(b, float)))
    np.testing.assert_allclose(np.asarray(f(a, b, v)), want, atol=1e-5)


# ------------------------------------------------------------------------------ one home
# functions that are rotation maths by name: only jaxwalk/rotation.py may define them
ROTATION_NAMES = {"quat_mul", "quat_rot", "quat_rotate", "quat_conj", "quat_inv", "quat_to_mat", "quat_to_matrix",
                  "mat_to_quat", "matrix_to_quat", "rotvec_to_quat", "quat_from_rotvec", "quat_normalize", "tilt",
                  "quat_to_roll_pitch", "rpy_to_matrix", "rpy_to_matrix_c", "matrix_to_rpy", "matrix_to_rpy_c",
                  "rot_x", "rot_y", "rot_z", "rx_ry", "euler_to_quat", "quat_to_euler", "matmul_c"}
# named like rotation maths but allowed elsewhere, each with the reason
ALLOWED = {
    ("jaxwalk/balance/preprocess.py", "body_roll_pitch_quat"): "the imu_link mounting (Rz(pi)), built on rotation",
    ("jaxwalk/replay.py", "_quat_to_mat"): "calls rotation.quat_to_mat (through terrain) on float64",
    ("jaxwalk/replay.py", "_wxyz_to_xyzw"): "component order for rerun, no maths",
    ("jaxwalk/terrain.py", "_identity_quats"): "a constant (1, 0, 0, 0) per box",
    ("jaxwalk/gait/footsteps.py", "_rot_z"): "a planar rotation of (x, y) by the yaw, not the 3x3 Rz",
    ("jaxwalk/calibrate.py", "imu_site_quat"): "reads the imu site's mounting from the MjModel, no maths",
    ("jaxwalk/calibrate.py", "_foot_level_quat"): "leg kinematics in MuJoCo C (mj_kinematics), the maths by "
                                                   "rotation.quat_conj and mujoco's mju_* functions",
}


def test_no_other_module_defines_rotation_maths():
    found, quat_named = [], []
    for path in sorted((ROOT / "jaxwalk").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == "jaxwalk/rotation.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            name = node.name.lstrip("_")
            if (rel, node.name) in ALLOWED:
                continue
            if name in ROTATION_NAMES:
                found.append(f"{rel}:{node.name}")
            elif "quat" in name:
                quat_named.append(f"{rel}:{node.name}")
    assert not found, f"rotation maths outside jaxwalk/rotation.py: {found}"
    assert not quat_named, f"quaternion functions outside jaxwalk/rotation.py (move them there): {quat_named}"
    here = {(p.relative_to(ROOT).as_posix(), n.name) for p in (ROOT / "jaxwalk").rglob("*.py")
            for n in ast.walk(ast.parse(p.read_text())) if isinstance(n, ast.FunctionDef)}
    assert set(ALLOWED) <= here, f"stale ALLOWED entries: {set(ALLOWED) - here}"


def test_rotation_imports_without_jax():
    code = "import sys, jaxwalk.rotation; print('jax' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "False"
