"""Rotations: quaternions, ZYX roll-pitch-yaw and 3x3 matrices, written once for JAX and NumPy.

The one home of rotation maths in jaxwalk, in the spirit of MJX's ``_src/math.py``: small pure
functions that every block imports (sensors, terrain, the closed loop, kinematics, the balance
preprocessing). Each takes NumPy or JAX inputs and works in the inputs' namespace
(:mod:`jaxwalk.xp`), so the NumPy runtime on the robot's PC runs the same lines without JAX.

Conventions (MuJoCo's):

* A quaternion is ``q = (w, x, y, z)``, scalar first, in the last axis (..., 4). A unit ``q``
  rotates body (local) axes to world axes, ``v_world = R(q) v_body``, as MuJoCo's ``xquat``,
  ``geom_quat`` and the ``framequat`` sensor.
* Products are Hamilton's: ``R(a b) = R(a) R(b)`` (``b`` first, then ``a``), as ``mju_mulQuat``.
* Roll-pitch-yaw ``(r, p, y)`` [rad] is the ZYX convention of ROBOTIS' ``getRotation4d``:
  ``R = Rz(y) Ry(p) Rx(r)``; extraction gives ``p`` in ``[-pi/2, pi/2]``.
* The ``*_c`` functions take and return tuples of components: a quaternion's 4, a matrix's 9
  entries, row-major ``(m00, m01, m02, m10, ..., m22)``: Python floats in the NumPy runtime (a
  3x3 NumPy op costs ~1-3 us, the written-out product on floats ~1 us), (...)-arrays under JAX
  (the same element-wise operations; XLA may round the sums of products differently from its own
  matmul in the last ulp). The matrix functions are these, stacked.

Tests: ``tests/test_rotation.py`` checks each function against MuJoCo C (``mju_mulQuat``,
``mju_rotVecQuat``, ``mju_quat2Mat``, ``mju_negQuat``, ``mju_mat2Quat``) and SciPy's
``Rotation`` on random inputs, on the NumPy and the JAX path.
"""

from __future__ import annotations

import numpy as np

from jaxwalk.xp import components, cos_sin_components, fast_namespace, namespace


# ---------------------------------------------------------------- quaternions (w, x, y, z)
def quat_mul(a, b):
    r"""Hamilton product ``a b`` of quaternions (..., 4) (``mju_mulQuat``).

    .. math::

        a b = \begin{pmatrix}
          a_w b_w - a_x b_x - a_y b_y - a_z b_z \\
          a_w b_x + a_x b_w + a_y b_z - a_z b_y \\
          a_w b_y - a_x b_z + a_y b_w + a_z b_x \\
          a_w b_z + a_x b_y - a_y b_x + a_z b_w
        \end{pmatrix},
        \qquad R(a b) = R(a)\,R(b)

    (dimensionless). The rotation ``b`` acts first: ``quat_mul(q_drift, q)`` applies a world-frame
    drift after ``q``, ``quat_mul(q, q_noise)`` a body-frame noise before it.
    """
    xp = fast_namespace(a, b)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return xp.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_conj(q):
    r"""Conjugate ``q* = (w, -x, -y, -z)`` (``mju_negQuat``): the inverse rotation of a unit ``q``,
    :math:`R(q^*) = R(q)^T`."""
    xp = fast_namespace(q)
    return xp.stack([q[..., 0], -q[..., 1], -q[..., 2], -q[..., 3]], axis=-1)


def quat_normalize(q):
    r""":math:`q / \lVert q \rVert` over the last axis (no guard: ``q`` must be non-zero)."""
    xp = namespace(q)
    return q / xp.linalg.norm(q, axis=-1, keepdims=True)


def quat_rotate(q, v):
    r"""``R(q) v`` for a unit quaternion (..., 4) and vectors (..., 3) (``mju_rotVecQuat``).

    With :math:`q = (w, \mathbf{u})`:

    .. math::

        R(q)\,\mathbf{v} = \mathbf{v} + 2\,\mathbf{u} \times (\mathbf{u} \times \mathbf{v} + w\,\mathbf{v})

    (``v`` in any unit; the result in the same unit).
    """
    xp = fast_namespace(q, v)
    u, w = q[..., 1:], q[..., 0:1]
    return v + 2.0 * xp.cross(u, xp.cross(u, v) + w * v)


def quat_from_rotvec(v):
    r"""Unit quaternion of a rotation vector :math:`\boldsymbol\theta` (..., 3) [rad], exact down to 0.

    .. math::

        q = \left(\cos\tfrac{\theta}{2},\ \frac{\sin(\theta/2)}{\theta}\,\boldsymbol\theta\right),
        \qquad \theta = \lVert\boldsymbol\theta\rVert,
        \qquad \frac{\sin(\theta/2)}{\theta} = \tfrac12 \operatorname{sinc}\!\left(\frac{\theta}{2\pi}\right)

    with NumPy's normalised :math:`\operatorname{sinc} x = \sin(\pi x) / (\pi x)`, 1 at 0. The values
    are smooth at :math:`\boldsymbol\theta = 0`; the JAX derivative at exactly 0 is NaN (that of the
    norm), so differentiate only where :math:`\theta > 0`.
    """
    xp = namespace(v)
    a = xp.linalg.norm(v, axis=-1, keepdims=True)
    return xp.concatenate([xp.cos(a / 2), 0.5 * xp.sinc(a / (2 * xp.pi)) * v], axis=-1)


def quat_to_mat(q):
    r"""Rotation matrices (..., 3, 3) of quaternions (..., 4), normalised first (``mju_quat2Mat``
    of :math:`q / \lVert q \rVert`).

    .. math::

        R(q) = \begin{pmatrix}
          1 - 2(y^2 + z^2) & 2(xy - wz) & 2(xz + wy) \\
          2(xy + wz) & 1 - 2(x^2 + z^2) & 2(yz - wx) \\
          2(xz - wy) & 2(yz + wx) & 1 - 2(x^2 + y^2)
        \end{pmatrix}

    Column ``j`` is body axis ``j`` in world axes (dimensionless).
    """
    xp = namespace(q)
    q = quat_normalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return xp.stack([
        xp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        xp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        xp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def quat_to_mat_row2_c(q):
    r"""The third row :math:`(R_{20}, R_{21}, R_{22})` of :func:`quat_to_mat` for a unit ``q`` (not
    normalised), on its 4 components ``(w, x, y, z)``: the world's ``z`` axis in body axes, all a
    roll and a pitch need (:func:`row2_to_roll_pitch_c`).

    .. math::

        (R_{20}, R_{21}, R_{22}) = \bigl(2(xz - wy),\ 2(yz + wx),\ 1 - 2(x^2 + y^2)\bigr)
    """
    w, x, y, z = q
    return 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)


def quat_to_roll_pitch(q):
    r"""ZYX roll and pitch [rad] of a unit quaternion (..., 4), in closed form.

    .. math::

        r = \operatorname{atan2}\bigl(2(wx + yz),\ 1 - 2(x^2 + y^2)\bigr), \qquad
        p = \arcsin\bigl(\operatorname{clip}(2(wy - zx), -1, 1)\bigr)

    The same angles as :func:`matrix_to_rpy` of :func:`quat_to_mat` up to rounding (``arcsin``
    here, ``atan2`` of the third row there). Returns ``(roll, pitch)``, each (...).
    """
    xp = namespace(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = xp.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = xp.arcsin(xp.clip(2 * (w * y - z * x), -1.0, 1.0))
    return roll, pitch


def mat_to_quat(m):
    r"""Unit quaternion (..., 4) of rotation matrices (..., 3, 3) (``mju_mat2Quat`` up to the sign
    of ``q``, which both ``q`` and ``-q`` share).

    Shepperd's method: of

    .. math::

        4w^2 = 1 + m_{00} + m_{11} + m_{22}, \quad 4x^2 = 1 + m_{00} - m_{11} - m_{22}, \quad
        4y^2 = 1 - m_{00} + m_{11} - m_{22}, \quad 4z^2 = 1 - m_{00} - m_{11} + m_{22}

    the largest gives its component (taken positive), the off-diagonal sums the other three, e.g.
    for ``z``:

    .. math::

        z = \tfrac12\sqrt{1 - m_{00} - m_{11} + m_{22}}, \quad
        x = \frac{m_{02} + m_{20}}{4z}, \quad y = \frac{m_{12} + m_{21}}{4z}, \quad
        w = \frac{m_{10} - m_{01}}{4z}

    Each square is floored at 1e-12 before its root, so no branch divides by 0 (the selected
    one is >= 1).
    """
    xp = fast_namespace(m)
    m00, m01, m02 = m[..., 0, 0], m[..., 0, 1], m[..., 0, 2]
    m10, m11, m12 = m[..., 1, 0], m[..., 1, 1], m[..., 1, 2]
    m20, m21, m22 = m[..., 2, 0], m[..., 2, 1], m[..., 2, 2]
    tw = 1.0 + m00 + m11 + m22
    tx = 1.0 + m00 - m11 - m22
    ty = 1.0 - m00 + m11 - m22
    tz = 1.0 - m00 - m11 + m22
    bw = xp.sqrt(xp.maximum(tw, 1e-12)) / 2.0  # w branch
    qw = (bw, (m21 - m12) / (4.0 * bw), (m02 - m20) / (4.0 * bw), (m10 - m01) / (4.0 * bw))
    bx = xp.sqrt(xp.maximum(tx, 1e-12)) / 2.0  # x branch
    qx = ((m21 - m12) / (4.0 * bx), bx, (m01 + m10) / (4.0 * bx), (m02 + m20) / (4.0 * bx))
    by = xp.sqrt(xp.maximum(ty, 1e-12)) / 2.0  # y branch
    qy = ((m02 - m20) / (4.0 * by), (m01 + m10) / (4.0 * by), by, (m12 + m21) / (4.0 * by))
    bz = xp.sqrt(xp.maximum(tz, 1e-12)) / 2.0  # z branch
    qz = ((m10 - m01) / (4.0 * bz), (m02 + m20) / (4.0 * bz), (m12 + m21) / (4.0 * bz), bz)
    use_w = (tw >= tx) & (tw >= ty) & (tw >= tz)
    use_x = (tx >= ty) & (tx >= tz)
    use_y = ty >= tz
    return xp.stack([xp.where(use_w, a, xp.where(use_x, b, xp.where(use_y, c, d)))
                     for a, b, c, d in zip(qw, qx, qy, qz)], axis=-1)


# ---------------------------------------------------------------- elementary rotations, ZYX roll-pitch-yaw
def rot_x(a):
    r""":math:`R_x(a) = \begin{pmatrix} 1 & 0 & 0 \\ 0 & \cos a & -\sin a \\ 0 & \sin a & \cos a \end{pmatrix}`,
    ``a`` [rad] (...) -> (..., 3, 3)."""
    xp = fast_namespace(a)
    c, s, o, z = xp.cos(a), xp.sin(a), xp.ones_like(a), xp.zeros_like(a)
    return xp.stack([o, z, z, z, c, -s, z, s, c], axis=-1).reshape(xp.shape(a) + (3, 3))


def rot_y(a):
    r""":math:`R_y(a) = \begin{pmatrix} \cos a & 0 & \sin a \\ 0 & 1 & 0 \\ -\sin a & 0 & \cos a \end{pmatrix}`,
    ``a`` [rad] (...) -> (..., 3, 3)."""
    xp = fast_namespace(a)
    c, s, o, z = xp.cos(a), xp.sin(a), xp.ones_like(a), xp.zeros_like(a)
    return xp.stack([c, z, s, z, o, z, -s, z, c], axis=-1).reshape(xp.shape(a) + (3, 3))


def rot_z(a):
    r""":math:`R_z(a) = \begin{pmatrix} \cos a & -\sin a & 0 \\ \sin a & \cos a & 0 \\ 0 & 0 & 1 \end{pmatrix}`,
    ``a`` [rad] (...) -> (..., 3, 3)."""
    xp = fast_namespace(a)
    c, s, o, z = xp.cos(a), xp.sin(a), xp.ones_like(a), xp.zeros_like(a)
    return xp.stack([c, -s, z, s, c, z, z, z, o], axis=-1).reshape(xp.shape(a) + (3, 3))


def rpy_to_matrix(rpy):
    r"""``R = Rz(yaw) Ry(pitch) Rx(roll)`` for ``rpy = (roll, pitch, yaw)`` [rad], shape (..., 3)
    (entries in :func:`rpy_to_matrix_c`)."""
    xp = fast_namespace(rpy)
    rpy = xp.asarray(rpy)
    m = xp.stack(rpy_to_matrix_c(rpy), axis=-1)
    return m.reshape((3, 3) if rpy.ndim == 1 else rpy.shape[:-1] + (3, 3))


def matrix_to_rpy(m):
    """Inverse of :func:`rpy_to_matrix` (pitch in [-pi/2, pi/2]; formulas in :func:`matrix_to_rpy_c`)."""
    xp = fast_namespace(m)
    return xp.stack(matrix_to_rpy_c(matrix_components(m)), axis=-1)


# ---------------------------------------------------------------- rotations on components (9 entries, row-major)
def rpy_to_matrix_c(rpy):
    r""":func:`rpy_to_matrix` on components: ``rpy`` (..., 3) or 3 components -> 9 entries (row-major).

    With :math:`c_\ast = \cos\ast`, :math:`s_\ast = \sin\ast` of roll :math:`r`, pitch :math:`p`,
    yaw :math:`y` [rad]:

    .. math::

        R_z(y) R_y(p) R_x(r) = \begin{pmatrix}
          c_y c_p & c_y s_p s_r - s_y c_r & c_y s_p c_r + s_y s_r \\
          s_y c_p & s_y s_p s_r + c_y c_r & s_y s_p c_r - c_y s_r \\
          -s_p & c_p s_r & c_p c_r
        \end{pmatrix}
    """
    (cr, cp, cy), (sr, sp, sy) = cos_sin_components(rpy, 3)
    return (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr)


def matrix_components(m):
    """The 9 entries (row-major) of a (..., 3, 3) matrix; a tuple is taken as the entries already."""
    if type(m) is tuple:
        return m
    if type(m) is np.ndarray and m.shape == (3, 3) and m.dtype == np.float64:
        return tuple(m.ravel().tolist())  # Python floats (jaxwalk.xp.components)
    return components(m.reshape(m.shape[:-2] + (9,)), 9)


def matrix_of(m9):
    """The (..., 3, 3) matrix of 9 entries (inverse of :func:`matrix_components`)."""
    xp = fast_namespace(m9)
    m = xp.stack(m9, axis=-1)
    return m.reshape(m.shape[:-1] + (3, 3))


def row2_to_roll_pitch_c(m20, m21, m22):
    r"""ZYX roll and pitch [rad] from the third row of a rotation matrix (ROBOTIS ``convertRotationToRPY``).

    .. math::

        r = \operatorname{atan2}(m_{21}, m_{22}), \qquad
        p = \operatorname{atan2}\!\left(-m_{20}, \sqrt{m_{21}^2 + m_{22}^2}\right)
        \in [-\tfrac{\pi}{2}, \tfrac{\pi}{2}]
    """
    xp = fast_namespace(m20, m21, m22)
    roll = xp.arctan2(m21, m22)
    pitch = xp.arctan2(-m20, xp.sqrt(m21 * m21 + m22 * m22))  # not **: a Python float ** raises on overflow
    return roll, pitch


def matrix_to_rpy_c(m):
    r""":func:`matrix_to_rpy` on the 9 entries: ``(roll, pitch, yaw)`` [rad] (pitch in [-pi/2, pi/2]).

    Roll and pitch as :func:`row2_to_roll_pitch_c`, and

    .. math::

        y = \operatorname{atan2}(m_{10}, m_{00})
    """
    m00, _, _, m10, _, _, m20, m21, m22 = m
    roll, pitch = row2_to_roll_pitch_c(m20, m21, m22)
    xp = fast_namespace(m00, m10)
    yaw = xp.arctan2(m10, m00)
    return roll, pitch, yaw


def matmul_c(a, b):
    r""":math:`C = A B` on the 9 entries of each (row-major in, row-major out):
    :math:`C_{ij} = A_{i0} B_{0j} + A_{i1} B_{1j} + A_{i2} B_{2j}`, summed left to right."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    b00, b01, b02, b10, b11, b12, b20, b21, b22 = b
    return (a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21, a00 * b02 + a01 * b12 + a02 * b22,
            a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21, a10 * b02 + a11 * b12 + a12 * b22,
            a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21, a20 * b02 + a21 * b12 + a22 * b22)


def matmul_tn_c(a, b):
    """``A^T B`` on the 9 entries of each: :func:`matmul_c` of the transposed entries (the same
    products and sums, term for term)."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    return matmul_c((a00, a10, a20, a01, a11, a21, a02, a12, a22), b)


def matvec_t_c(a, v):
    r""":math:`A^T \mathbf{v}` on the 9 entries of ``A`` and 3 components of ``v``:
    :math:`(A^T v)_j = A_{0j} v_0 + A_{1j} v_1 + A_{2j} v_2`."""
    a00, a01, a02, a10, a11, a12, a20, a21, a22 = a
    v0, v1, v2 = v
    return (a00 * v0 + a10 * v1 + a20 * v2, a01 * v0 + a11 * v1 + a21 * v2, a02 * v0 + a12 * v1 + a22 * v2)
