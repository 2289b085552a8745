"""Quaternion algebra on numpy arrays and torch tensors alike.

Convention, used across rootmotion: a quaternion is the last axis of an array, of length 4,
in the order (w, x, y, z), unit norm, Hamilton product, active rotation of column vectors
(``qrot(q, v) == R(q) @ v``). Angles are radians unless a name says degrees. Euler orders
are strings of three distinct axes such as ``"ZXY"``: intrinsic rotations applied in that
order, so ``R = R_Z @ R_X @ R_Y`` (the BVH convention). scipy's ``Rotation`` uses
(x, y, z, w) by default: convert at the boundary only.

Every function takes a numpy array or a torch tensor and returns the same kind, so the
same code computes features for a file (numpy) and losses in training (torch).
"""

from __future__ import annotations

from typing import Any

import numpy as np

Array = Any  # np.ndarray | torch.Tensor

_AXES = {"X": 0, "Y": 1, "Z": 2}


def _xp(array: Array):
    """The array namespace (numpy or torch) that ``array`` belongs to."""
    if type(array).__module__.startswith("torch"):
        import torch

        return torch
    return np


def _like(value, array: Array):
    """``value`` as an array of the same kind, dtype and device as ``array``."""
    xp = _xp(array)
    if xp is np:
        return np.asarray(value, dtype=array.dtype)
    return xp.as_tensor(value, dtype=array.dtype, device=array.device)


def identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions of the given batch shape."""
    q = np.zeros((*shape, 4))
    q[..., 0] = 1.0
    return q


def multiply(a: Array, b: Array) -> Array:
    """Hamilton product ``a * b``: rotate by ``b`` first, then by ``a``."""
    xp = _xp(a)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return xp.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def conjugate(q: Array) -> Array:
    """The inverse of a unit quaternion."""
    return q * _like([1.0, -1.0, -1.0, -1.0], q)


def normalize(q: Array, eps: float = 1e-12) -> Array:
    xp = _xp(q)
    norm = xp.sqrt((q * q).sum(axis=-1))[..., None]
    return q / xp.clip(norm, eps, None)


def rotate(q: Array, v: Array) -> Array:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    xp = _xp(v)
    w, u = q[..., :1], q[..., 1:]
    t = 2.0 * xp.cross(u, v, axis=-1) if xp is np else 2.0 * xp.linalg.cross(u, v, dim=-1)
    cross_ut = xp.cross(u, t, axis=-1) if xp is np else xp.linalg.cross(u, t, dim=-1)
    return v + w * t + cross_ut


def from_axis_angle(rotvec: Array) -> Array:
    """Quaternions from rotation vectors (axis times angle in radians), as AMASS stores poses."""
    xp = _xp(rotvec)
    angle = xp.sqrt((rotvec * rotvec).sum(axis=-1))[..., None]
    half = 0.5 * angle
    # sin(half)/angle -> 0.5 as angle -> 0; the Taylor branch avoids 0/0.
    small = angle < 1e-6
    safe = xp.where(small, xp.ones_like(angle), angle)
    scale = xp.where(small, 0.5 - angle * angle / 48.0, xp.sin(half) / safe)
    return xp.concatenate([xp.cos(half), rotvec * scale], axis=-1)


def to_axis_angle(q: Array) -> Array:
    """Rotation vectors (angle in [0, pi]) from quaternions."""
    xp = _xp(q)
    q = q * xp.where(q[..., :1] < 0, -1.0, 1.0)
    sin_half = xp.sqrt((q[..., 1:] ** 2).sum(axis=-1))[..., None]
    angle = 2.0 * xp.arctan2(sin_half, q[..., :1])
    small = sin_half < 1e-6
    scale = xp.where(small, 2.0 + angle * angle / 12.0, angle / xp.where(small, xp.ones_like(sin_half), sin_half))
    return q[..., 1:] * scale


def about_axis(axis: str, angle: Array) -> Array:
    """Quaternions rotating by ``angle`` (radians, any shape) about the X, Y or Z axis."""
    xp = _xp(angle)
    half = 0.5 * angle
    zero = xp.zeros_like(half)
    parts = [zero, zero, zero]
    parts[_AXES[axis]] = xp.sin(half)
    return xp.stack([xp.cos(half), *parts], axis=-1)


def _check_order(order: str) -> str:
    order = order.upper()
    if len(order) != 3 or set(order) - set(_AXES) or len(set(order)) != 3:
        raise ValueError(f"Euler order must be three distinct axes of XYZ, got {order!r}")
    return order


def from_euler(angles: Array, order: str) -> Array:
    """Quaternions from intrinsic Euler angles (..., 3) in radians, ``angles[..., i]`` about ``order[i]``."""
    order = _check_order(order)
    # the product of the three axis rotations, written out, components first in memory
    # (BVH reading spends its time here)
    a, b, c = (_AXES[axis] for axis in order)
    sign = 1 if order in ("XYZ", "YZX", "ZXY") else -1  # s: e_a x e_b = s e_c
    xp = _xp(angles)
    half = xp.moveaxis(angles, -1, 0) * 0.5
    (ca, cb, cc), (sa, sb, sc) = xp.cos(half), xp.sin(half)
    cacb, sasb, sacb, casb = ca * cb, sa * sb, sa * cb, ca * sb
    parts = [None] * 4
    # w = cacb cc - s sasb sc, v_a = sacb cc + s casb sc, v_b = casb cc - s sacb sc, v_c = cacb sc + s sasb cc
    for component, first, second, minus in ((0, cacb * cc, sasb * sc, True), (1 + a, sacb * cc, casb * sc, False),
                                            (1 + b, casb * cc, sacb * sc, True), (1 + c, cacb * sc, sasb * cc, False)):
        if minus == (sign > 0):  # in place: no more temporaries than needed
            first -= second
        else:
            first += second
        parts[component] = first
    return xp.moveaxis(xp.stack(parts), 0, -1)


def to_matrix(q: Array) -> Array:
    """Rotation matrices (..., 3, 3) from unit quaternions."""
    xp = _xp(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return xp.stack([xp.stack(row, axis=-1) for row in rows], axis=-2)


def to_euler(q: Array, order: str) -> Array:
    """Intrinsic Euler angles (..., 3) in radians, the inverse of :func:`from_euler`.

    The middle angle lies in [-pi/2, pi/2]; at gimbal lock the last angle is set to zero.
    """
    order = _check_order(order)
    xp = _xp(q)
    i, j, k = (_AXES[a] for a in order)
    sign = 1.0 if (j - i) % 3 == 1 else -1.0  # even (cyclic) or odd permutation of XYZ
    m = to_matrix(normalize(q))
    sin_middle = xp.clip(sign * m[..., i, k], -1.0, 1.0)
    # atan2 keeps full precision near +-90 degrees, where arcsin does not.
    middle = xp.arctan2(sin_middle, xp.sqrt(m[..., i, i] ** 2 + m[..., i, j] ** 2))
    first = xp.arctan2(-sign * m[..., j, k], m[..., k, k])
    last = xp.arctan2(-sign * m[..., i, j], m[..., i, i])
    locked = xp.abs(sin_middle) > 1.0 - 1e-10
    first_locked = xp.arctan2(sign * m[..., k, j], m[..., j, j])
    first = xp.where(locked, first_locked, first)
    last = xp.where(locked, xp.zeros_like(last), last)
    return xp.stack([first, middle, last], axis=-1)


def slerp(q0: Array, q1: Array, t: Array) -> Array:
    """Spherical interpolation from ``q0`` to ``q1`` by fractions ``t`` (shape broadcastable to q[..., 0])."""
    xp = _xp(q0)
    dot = (q0 * q1).sum(axis=-1)
    q1 = q1 * xp.where(dot < 0, -1.0, 1.0)[..., None]  # the short way round
    dot = xp.clip(xp.abs(dot), 0.0, 1.0)
    theta = xp.arccos(dot)[..., None]
    sin_theta = xp.sin(theta)
    t = t[..., None]
    near = sin_theta < 1e-6
    safe = xp.where(near, xp.ones_like(sin_theta), sin_theta)
    w0 = xp.where(near, 1.0 - t, xp.sin((1.0 - t) * theta) / safe)
    w1 = xp.where(near, t, xp.sin(t * theta) / safe)
    return normalize(w0 * q0 + w1 * q1)


def make_continuous(q: Array, axis: int = 0) -> Array:
    """Flip signs along ``axis`` (time) so consecutive quaternions lie in one hemisphere.

    q and -q are the same rotation; a network fed raw file output sees jumps between them.
    """
    xp = _xp(q)
    q_t = xp.moveaxis(q, axis, 0)
    dots = (q_t[1:] * q_t[:-1]).sum(axis=-1)
    flips = xp.where(dots < 0, -1.0, 1.0)
    flips = xp.cumprod(flips, axis=0) if xp is np else xp.cumprod(flips, dim=0)
    signs = xp.concatenate([xp.ones_like(q_t[:1, ..., 0]), flips], axis=0)
    return xp.moveaxis(q_t * signs[..., None], 0, axis)
