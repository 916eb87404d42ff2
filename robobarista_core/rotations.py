"""Unit-quaternion maths. Quaternions are ``(x, y, z, w)``, angles in radians.

All functions are pure and vectorised over leading axes.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def as_quaternions(q: ArrayLike) -> FloatArray:
    """``q``: (..., 4) in (x, y, z, w) order, as float64."""
    array = np.asarray(q, dtype=np.float64)
    if array.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4), got {array.shape}")
    return array


def normalize(q: ArrayLike) -> FloatArray:
    """Scale quaternions (..., 4) to unit norm."""
    array = as_quaternions(q)
    return array / np.linalg.norm(array, axis=-1, keepdims=True)


def multiply(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Hamilton product ``a ⊗ b`` of quaternions (..., 4): rotation b, then a."""
    a = as_quaternions(a)
    b = as_quaternions(b)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def conjugate(q: ArrayLike) -> FloatArray:
    """Inverse of unit quaternions (..., 4)."""
    array = as_quaternions(q).copy()
    array[..., :3] *= -1.0
    return array


def angle_between(a: ArrayLike, b: ArrayLike) -> FloatArray:
    """Rotation angle in radians, in [0, π], between quaternions (..., 4).

    ``4·atan2(‖a − b‖, ‖a + b‖)`` of the normalised quaternions, with b's sign
    chosen so that a·b >= 0 (``q`` and ``−q`` are one rotation): exactly 0 for
    equal rotations and accurate at small angles, where ``2·acos(|a·b|)`` is not.
    """
    qa = normalize(a)
    qb = normalize(b)
    sign = np.where(np.sum(qa * qb, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    qb = qb * sign
    return 4.0 * np.arctan2(np.linalg.norm(qa - qb, axis=-1), np.linalg.norm(qa + qb, axis=-1))


def slerp(a: ArrayLike, b: ArrayLike, t: ArrayLike) -> FloatArray:
    """Spherical linear interpolation from ``a`` (4,) to ``b`` (4,) at fractions ``t`` (K,).

    Takes the shorter arc. Returns (K, 4) unit quaternions.
    """
    qa = normalize(a)
    qb = normalize(b)
    fractions = np.atleast_1d(np.asarray(t, dtype=np.float64))[:, None]
    dot = float(np.dot(qa, qb))
    if dot < 0.0:
        qb = -qb
        dot = -dot
    if dot > 0.9995:
        # Nearly the same rotation: lerp then normalise is exact to rounding.
        return normalize(qa + fractions * (qb - qa))
    theta = np.arccos(dot)
    sin_theta = np.sin(theta)
    wa = np.sin((1.0 - fractions) * theta) / sin_theta
    wb = np.sin(fractions * theta) / sin_theta
    return normalize(wa * qa + wb * qb)


def to_matrix(q: ArrayLike) -> FloatArray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    x, y, z, w = np.moveaxis(normalize(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def from_matrix(R: ArrayLike) -> FloatArray:
    """Unit quaternions (..., 4) of rotation matrices (..., 3, 3), with w >= 0."""
    m = np.asarray(R, dtype=np.float64)
    if m.shape[-2:] != (3, 3):
        raise ValueError(f"rotation matrices must have shape (..., 3, 3), got {m.shape}")
    flat = m.reshape(-1, 3, 3)
    out = np.empty((flat.shape[0], 4))
    for k, r in enumerate(flat):
        trace = r[0, 0] + r[1, 1] + r[2, 2]
        if trace > 0:
            s = 2.0 * np.sqrt(trace + 1.0)
            out[k] = [
                (r[2, 1] - r[1, 2]) / s,
                (r[0, 2] - r[2, 0]) / s,
                (r[1, 0] - r[0, 1]) / s,
                0.25 * s,
            ]
        elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
            s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
            out[k] = [
                0.25 * s,
                (r[0, 1] + r[1, 0]) / s,
                (r[0, 2] + r[2, 0]) / s,
                (r[2, 1] - r[1, 2]) / s,
            ]
        elif r[1, 1] > r[2, 2]:
            s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
            out[k] = [
                (r[0, 1] + r[1, 0]) / s,
                0.25 * s,
                (r[1, 2] + r[2, 1]) / s,
                (r[0, 2] - r[2, 0]) / s,
            ]
        else:
            s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
            out[k] = [
                (r[0, 2] + r[2, 0]) / s,
                (r[1, 2] + r[2, 1]) / s,
                0.25 * s,
                (r[1, 0] - r[0, 1]) / s,
            ]
    out = normalize(out)
    out[out[:, 3] < 0] *= -1.0
    return out.reshape((*m.shape[:-2], 4))


def from_axis_angle(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Quaternions (..., 4) rotating by ``angle`` radians about unit ``axis`` (..., 3)."""
    unit = np.asarray(axis, dtype=np.float64)
    unit = unit / np.linalg.norm(unit, axis=-1, keepdims=True)
    half = 0.5 * np.asarray(angle, dtype=np.float64)[..., None]
    return np.concatenate([unit * np.sin(half), np.cos(half)], axis=-1)


def rotate(q: ArrayLike, v: ArrayLike) -> FloatArray:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    return np.einsum("...ij,...j->...i", to_matrix(q), np.asarray(v, dtype=np.float64))
