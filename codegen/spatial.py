"""Spatial algebra, scalar-generic (thesis (2.3)–(2.12); Featherstone 2008 ch. 2).

Every function works on numpy object arrays whose entries are Python floats or ``casadi.SX`` scalars,
so the same code evaluates numerically and builds symbolic expressions. Constants stay Python floats
until they meet a symbol, and products with a literal 0 or ±1 are never formed: this is what keeps the
generated C small.

Ordering: spatial vectors are ``[linear; angular]`` (Pinocchio's, the public convention of docs/design.md
§3). The thesis writes them ``[angular; linear]`` (Featherstone); :data:`FEATHERSTONE_FROM_PINOCCHIO`
is the one permutation between the two, so the thesis' entries of (2.37), (3,5),(1,6),(2,4), become
here the lower-left block of the composite inertia.

Representations (sizes in brackets):
- a motion or force vector is a pair ``(lin [3], ang [3])``;
- a placement ``X = (R [3×3], p [3])`` maps child coordinates to parent ones, x_p = R x_c + p (2.3),
  and acts on motion vectors as ``ᵖX_c`` of (2.5);
- a spatial inertia is ``(m, h [3], I_o [3×3])`` with h = m·c and I_o the rotational inertia about the
  frame origin, the blocks of (2.6): I = [[m·1, −S(h)], [S(h), I_o]] in [linear; angular] order.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

FEATHERSTONE_FROM_PINOCCHIO = (3, 4, 5, 0, 1, 2)


# ---- scalars ---------------------------------------------------------------------------------------

def is_symbolic(x) -> bool:
    return isinstance(x, (ca.SX, ca.MX))


def cos(x):
    return ca.cos(x) if is_symbolic(x) else math.cos(x)


def sin(x):
    return ca.sin(x) if is_symbolic(x) else math.sin(x)


def lincomb(terms):
    """Σ coef·x over (float coef, scalar x) pairs, never forming 0·x or 1·x."""
    out = 0.0
    for coef, x in terms:
        if coef == 0.0:
            continue
        term = x if coef == 1.0 else (-x if coef == -1.0 else coef * x)
        out = term if (isinstance(out, float) and out == 0.0) else out + term
    return out


def vec(*xs) -> np.ndarray:
    return np.array(xs, dtype=object)


def scale(arr, x) -> np.ndarray:
    """arr · x entry by entry (ndarray * SX would turn into a casadi matrix)."""
    arr = np.asarray(arr, dtype=object)
    return np.array([e * x for e in arr.ravel()], dtype=object).reshape(arr.shape)


def zeros3() -> np.ndarray:
    return np.array([0.0, 0.0, 0.0], dtype=object)


def const(a) -> np.ndarray:
    """A numeric constant (vector or matrix) as an object array of Python floats."""
    return np.array(np.asarray(a, dtype=float).tolist(), dtype=object)


# ---- 3-D vectors and rotations ----------------------------------------------------------------------

def cross(a, b) -> np.ndarray:
    """a × b, i.e. S(a) b of (2.5)."""
    return vec(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def skew(a) -> np.ndarray:
    """S(a) with S(a) w = a × w (2.5)."""
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]], dtype=object)


def axis_rotation(axis, c, s) -> np.ndarray:
    """Rotation by the angle of cosine c, sine s about the constant unit ``axis`` (Rodrigues):
    R = a aᵀ + c (1 − a aᵀ) + s S(a), formed entry by entry so constant entries stay constant."""
    a = np.asarray(axis, dtype=float)
    aa = np.outer(a, a)
    K = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    R = np.empty((3, 3), dtype=object)
    for i in range(3):
        for j in range(3):
            R[i, j] = lincomb([(float(aa[i, j]), 1.0), (float((i == j) - aa[i, j]), c), (float(K[i, j]), s)])
            if not is_symbolic(R[i, j]):
                R[i, j] = float(R[i, j])
    return R


def _quaternion_product(a, b):
    """Hamilton product of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by + ay * bw + az * bx - ax * bz, aw * bz + az * bw + ax * by - ay * bx)


def rpy_rotation(rpy) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) for θ = [roll, pitch, yaw] (the convention of Θ in (3.36)), numeric.
    Composed as unit quaternions, then the quaternion's matrix (Pinocchio's rpyToMatrix does the same:
    the same bits for a yaw-only rotation, within 1e-15 otherwise)."""
    r, p, y = (0.5 * float(a) for a in rpy)
    q = _quaternion_product(_quaternion_product((math.cos(y), 0.0, 0.0, math.sin(y)),
                                                (math.cos(p), 0.0, math.sin(p), 0.0)),
                            (math.cos(r), math.sin(r), 0.0, 0.0))
    w, x, yq, z = q
    tx, ty, tz = 2.0 * x, 2.0 * yq, 2.0 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * yq, tz * yq, tz * z
    return np.array([[1.0 - (tyy + tzz), txy - twz, txz + twy],
                     [txy + twz, 1.0 - (txx + tzz), tyz - twx],
                     [txz - twy, tyz + twx, 1.0 - (txx + tyy)]])


def quaternion_rotation(x, y, z, w) -> np.ndarray:
    """Rotation matrix of the quaternion (x, y, z, w), the formula Eigen uses (exact for unit q)."""
    return np.array([
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)],
        [2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)],
        [2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)],
    ], dtype=object)


def inverse3(A) -> np.ndarray:
    """Inverse of a 3×3 matrix by its adjugate (used on I_G's rotational block in (2.44))."""
    C = np.empty((3, 3), dtype=object)
    for i in range(3):
        for j in range(3):
            r = [k for k in range(3) if k != i]
            c = [k for k in range(3) if k != j]
            C[j, i] = (-1.0) ** (i + j) * (A[r[0], c[0]] * A[r[1], c[1]] - A[r[0], c[1]] * A[r[1], c[0]])
    det = A[0, 0] * C[0, 0] + A[0, 1] * C[1, 0] + A[0, 2] * C[2, 0]
    return scale(C, 1.0 / det)


# ---- placements -------------------------------------------------------------------------------------

def placement(R, p):
    return (np.asarray(R, dtype=object), np.asarray(p, dtype=object))


def compose(X1, X2):
    """X1 ∘ X2: (R1 R2, R1 p2 + p1)."""
    return (X1[0] @ X2[0], X1[0] @ X2[1] + X1[1])


def act_point(X, x):
    return X[0] @ x + X[1]


def act_motion(X, m):
    """ᵖX_c m: a motion vector from child to parent coordinates (2.5)."""
    ang = X[0] @ m[1]
    return (X[0] @ m[0] + cross(X[1], ang), ang)


def inv_act_motion(X, m):
    """ᶜX_p m = (ᵖX_c)⁻¹ m: a motion vector from parent to child coordinates."""
    Rt = X[0].T
    return (Rt @ (m[0] - cross(X[1], m[1])), Rt @ m[1])


def act_force(X, f):
    """ᵖX_cᶠ f = ᶜX_pᵀ f: a force vector from child to parent coordinates."""
    lin = X[0] @ f[0]
    return (lin, X[0] @ f[1] + cross(X[1], lin))


def cross_motion(v, m):
    """v × m for motion vectors (2.12a)."""
    return (cross(v[1], m[0]) + cross(v[0], m[1]), cross(v[1], m[1]))


def cross_force(v, f):
    """v ×* f for a motion v and a force f (2.12b)."""
    return (cross(v[1], f[0]), cross(v[1], f[1]) + cross(v[0], f[0]))


def add(a, b):
    return (a[0] + b[0], a[1] + b[1])


# ---- spatial inertias -------------------------------------------------------------------------------

def inertia_from_body(mass: float, com, I_com):
    """(m, h, I_o) of a body of CoM ``com`` and rotational inertia ``I_com`` about it (2.6)."""
    c = np.asarray(com, dtype=float)
    I_o = np.asarray(I_com, dtype=float) + mass * (c @ c * np.eye(3) - np.outer(c, c))
    return (float(mass), const(mass * c), const(I_o))


def inertia_times_motion(I, m):
    """I·m, e.g. the momentum h_i = I_i v_i of (2.9): [m·lin − h × ang ; I_o·ang + h × lin]."""
    mass, h, I_o = I
    lin = mass * m[0] + cross(m[1], h) if mass != 0.0 else cross(m[1], h)
    return (lin, I_o @ m[1] + cross(h, m[0]))


def act_inertia(X, I):
    """ᵖI = ᵖX_cᶠ I ᶜX_p: an inertia from child to parent coordinates (2.8).

    With r' = R r + p for every mass point: h' = R h + m p and
    I_o' = R I_o Rᵀ + m[(p·p)1 − p pᵀ] + 2(p·Rh)1 − (Rh)pᵀ − p(Rh)ᵀ (only the upper triangle is formed)."""
    mass, h, I_o = I
    R, p = X
    Rh = R @ h
    RI = R @ I_o
    p_dot_Rh = p @ Rh
    p_dot_p = p @ p
    I_p = np.empty((3, 3), dtype=object)
    for i in range(3):
        for j in range(i, 3):
            e = RI[i, :] @ R[j, :] - (Rh[i] * p[j] + p[i] * Rh[j]) - mass * p[i] * p[j]
            if i == j:
                e = e + 2.0 * p_dot_Rh + mass * p_dot_p
            I_p[i, j] = I_p[j, i] = e
    return (mass, Rh + scale(p, mass), I_p)


def add_inertia(A, B):
    return (A[0] + B[0], A[1] + B[1], A[2] + B[2])
