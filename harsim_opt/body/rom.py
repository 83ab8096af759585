"""Range-of-motion checks: structured warnings, or an error in strict mode.

Spinal angles are checked as deviations from neutral standing, per joint (White & Panjabi
representative values) and per zone (the zone's summed deviation against the regional
totals, as the seed paper does with Kapandji's); the head joint and the limb joints are
checked against their anatomical ranges (zero = anatomical position), and hip flexion
also against the hamstrings' knee-dependent limit (:func:`coupled_limits`). Tables in
:mod:`harsim_opt.anthropometry.rom`.
"""

from __future__ import annotations

import numpy as np

from ..anthropometry import (
    hamstring_limit,
    head_limits,
    limb_limits,
    spine_level_limits,
    spine_zone_limits,
)
from ..errors import RangeOfMotionError, RangeOfMotionWarning
from ..names import LEVELS, SIDES, SPINE_AXES, VERTEBRAE
from .posture import spine_angles, zone_joints
from .skeleton import DOF_INDEX, DOF_NAMES, Skeleton

_TOL = 1e-9


def _past(values: np.ndarray, lower: np.ndarray, upper: np.ndarray, names, out: list
          ) -> None:
    """Append a warning for every entry of ``values (n, k)`` outside its bounds ``(k,)``;
    ``names[k]`` is the (joint, axis) of column k."""
    low, high = values < lower - _TOL, values > upper + _TOL
    for n, k in np.argwhere(low | high):
        limit = lower[k] if low[n, k] else upper[k]
        out.append(RangeOfMotionWarning(*names[k], float(values[n, k]), float(limit), int(n)))


def _limb_columns() -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """DOF indices, bounds and (joint, axis) names of the limb DOFs that have a range."""
    limbs = limb_limits()
    cols, lo, hi, names = [], [], [], []
    for name in DOF_NAMES:
        key, _, side = name.rpartition("_")
        if side in SIDES and key in limbs:
            cols.append(DOF_INDEX[name])
            lo.append(limbs[key][0])
            hi.append(limbs[key][1])
            names.append((f"{key.split('_')[0]}_{side}", key))
    return np.array(cols), np.array(lo), np.array(hi), names


def check_rom(skeleton: Skeleton, q, *, strict: bool = False) -> list[RangeOfMotionWarning]:
    """Every joint angle of postures ``q (n, N_DOF)`` past its limit.

    Returns the warnings (empty when all is within range); with ``strict`` raises
    :class:`RangeOfMotionError` naming the first one instead.
    """
    q = np.atleast_2d(np.asarray(q, float))
    n = q.shape[0]
    dev = spine_angles(q) - spine_angles(skeleton.neutral["standing"])  # (n, 25, 3)
    out: list[RangeOfMotionWarning] = []
    level = spine_level_limits()  # (24, 3, 2)
    _past(dev[:, :24].reshape(n, -1), level[..., 0].ravel(), level[..., 1].ravel(),
          [(LEVELS[k], a) for k in range(len(VERTEBRAE)) for a in SPINE_AXES], out)
    zones = spine_zone_limits()
    totals = np.concatenate([dev[:, zone_joints(z)].sum(axis=1) for z in zones], axis=1)
    lim = np.concatenate([zones[z] for z in zones])  # (3 zones x 3 axes, 2)
    _past(totals, lim[:, 0], lim[:, 1], [(f"{z} zone", a) for z in zones for a in SPINE_AXES],
          out)
    head = head_limits()
    _past(dev[:, -1], head[:, 0], head[:, 1], [(LEVELS[-1], a) for a in SPINE_AXES], out)
    cols, lo, hi, names = _limb_columns()
    _past(q[:, cols], lo, hi, names, out)
    A, b, labels = coupled_limits()
    slack = q @ A.T - b  # > 0: past the limit
    for n, k in np.argwhere(slack > _TOL):
        joint, axis, dof = labels[k]
        value = q[n, DOF_INDEX[dof]]
        out.append(RangeOfMotionWarning(joint, axis, float(value), float(value - slack[n, k]),
                                        int(n)))
    if strict and out:
        raise RangeOfMotionError(f"posture {out[0].posture}: {out[0]} (strict mode)")
    return out


def coupled_limits() -> tuple[np.ndarray, np.ndarray, list[tuple[str, str, str]]]:
    """Limits that join two DOFs, as ``A q <= b``: ``A (m, N_DOF)``, ``b (m,)`` rad, and
    per row the (joint, axis) of its warning and the DOF it limits.

    One row per leg: hip flexion - slope x knee flexion <= the straight-leg limit
    (:func:`harsim_opt.anthropometry.hamstring_limit`).
    """
    ham = hamstring_limit()
    A = np.zeros((len(SIDES), len(DOF_NAMES)))
    labels = []
    for i, side in enumerate(SIDES):
        A[i, DOF_INDEX[f"hip_flexion_{side}"]] = 1.0
        A[i, DOF_INDEX[f"knee_flexion_{side}"]] = -ham.slope
        labels.append((f"hip_{side}", "hip_flexion with the hamstrings (knee-dependent)",
                       f"hip_flexion_{side}"))
    return A, np.full(len(SIDES), ham.straight), labels


def dof_limits(skeleton: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """Per-DOF bounds ``(lower, upper)`` of shape ``(N_DOF,)``, rad (or m), for posture
    prediction: spinal joints as neutral standing plus their per-level range, the head
    joint likewise, limb joints their anatomical range; the floating base is unbounded.
    Zone totals are not box bounds: they are checked by :func:`check_rom`.
    """
    lower = np.full(len(DOF_NAMES), -np.inf)
    upper = np.full(len(DOF_NAMES), np.inf)
    neutral = spine_angles(skeleton.neutral["standing"])  # (25, 3)
    level = np.concatenate([spine_level_limits(), head_limits()[None]])  # (25, 3, 2)
    first = DOF_INDEX[f"{LEVELS[0]}_{SPINE_AXES[0]}"]
    span = slice(first, first + 3 * len(LEVELS))
    lower[span] = (neutral + level[..., 0]).ravel()
    upper[span] = (neutral + level[..., 1]).ravel()
    limbs = limb_limits()
    for i, name in enumerate(DOF_NAMES):
        key, _, side = name.rpartition("_")
        if side in SIDES and key in limbs:
            lower[i], upper[i] = limbs[key]
    return lower, upper
