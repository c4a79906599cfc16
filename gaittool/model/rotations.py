"""Small rotation helpers, batched over leading axes (scipy.spatial.transform conventions).

All matrices rotate column vectors: v_parent = R @ v_child.
"""
from __future__ import annotations

import numpy as np


def axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about a fixed unit ``axis`` (3,) by ``angle`` (...,) rad (Rodrigues)."""
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    principal = np.flatnonzero(np.abs(a) == 1.0)
    if principal.size == 1:   # a coordinate axis (most joints): fill cos and sin directly
        k = int(principal[0])
        th = np.asarray(angle, float) * a[k]
        c, s = np.cos(th), np.sin(th)
        i, j = (k + 1) % 3, (k + 2) % 3
        R = np.zeros(th.shape + (3, 3))
        R[..., k, k] = 1.0
        R[..., i, i] = c
        R[..., j, j] = c
        R[..., i, j] = -s
        R[..., j, i] = s
        return R
    th = np.asarray(angle, float)[..., None, None]
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (3,), broadcasting; faster than np.cross for small batches."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def rot_x(a):
    return axis_angle(np.array([1.0, 0, 0]), a)


def rot_y(a):
    return axis_angle(np.array([0, 1.0, 0]), a)


def rot_z(a):
    return axis_angle(np.array([0, 0, 1.0]), a)


def frame_from_axes(x=None, y=None, z=None, *, primary: str, secondary: str) -> np.ndarray:
    """Right-handed orthonormal frame (..., 3, 3) (columns X, Y, Z) from two approximate axes.

    ``primary`` is kept exactly; ``secondary`` is made orthogonal to it; the third follows
    from the right-hand rule. E.g. primary="z", secondary="y": Z exact, X = Y x Z, Y = Z x X.
    """
    v = {"x": x, "y": y, "z": z}
    p = _unit(v[primary])
    s = _unit(v[secondary])
    order = "xyz"
    third = ({"x", "y", "z"} - {primary, secondary}).pop()
    # cyclic order: if (primary, secondary) is cyclic (x->y, y->z, z->x) then third = p x s
    cyclic = (order.index(secondary) - order.index(primary)) % 3 == 1
    t = _unit(np.cross(p, s) if cyclic else np.cross(s, p))
    s = np.cross(t, p) if cyclic else np.cross(p, t)
    axes = {primary: p, secondary: s, third: t}
    return np.stack([axes["x"], axes["y"], axes["z"]], axis=-1)


def _unit(v):
    v = np.asarray(v, float)
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / n


def euler_yxz(R: np.ndarray) -> np.ndarray:
    """Angles (a, b, c) with R = Ry(a) Rx(b) Rz(c); (..., 3). Gimbal lock at b = +-90 deg."""
    # R = Ry(a) Rx(b) Rz(c): R[1,2] = -sin b, R[0,2] = sin a cos b, R[2,2] = cos a cos b,
    # R[1,0] = cos b sin c, R[1,1] = cos b cos c
    b = np.arcsin(np.clip(-R[..., 1, 2], -1, 1))
    a = np.arctan2(R[..., 0, 2], R[..., 2, 2])
    c = np.arctan2(R[..., 1, 0], R[..., 1, 1])
    return np.stack([a, b, c], axis=-1)


def euler_zxy(R: np.ndarray) -> np.ndarray:
    """Angles (c, b, a) with R = Rz(c) Rx(b) Ry(a); (..., 3) as (z, x, y)."""
    # R = Rz(c) Rx(b) Ry(a): R[2,1] = sin b, R[2,0] = -cos b sin a, R[2,2] = cos b cos a,
    # R[0,1] = -sin c cos b, R[1,1] = cos c cos b
    b = np.arcsin(np.clip(R[..., 2, 1], -1, 1))
    a = np.arctan2(-R[..., 2, 0], R[..., 2, 2])
    c = np.arctan2(-R[..., 0, 1], R[..., 1, 1])
    return np.stack([c, b, a], axis=-1)
