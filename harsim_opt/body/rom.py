"""Range-of-motion checks: structured warnings, or an error in strict mode.

Spinal angles are checked as deviations from neutral standing, per joint (White & Panjabi
representative values) and per zone (the zone's summed deviation against the regional
totals, as the seed paper does with Kapandji's); the head joint and the limb joints are
checked against their anatomical ranges (zero = anatomical position). Tables in
:mod:`harsim_opt.anthropometry.rom`.
"""

from __future__ import annotations

import numpy as np

from ..anthropometry import head_limits, limb_limits, spine_level_limits, spine_zone_limits
from ..errors import RangeOfMotionError, RangeOfMotionWarning
from ..names import LEVELS, SIDES, SPINE_AXES, VERTEBRAE
from .posture import spine_angles, zone_joints
from .skeleton import DOF_INDEX, DOF_NAMES, Skeleton

_TOL = 1e-9


def _past(values: np.ndarray, lo, hi, joint: str, axis: str, out: list) -> None:
    """Append a warning for every posture whose value lies outside [lo, hi]."""
    for n in np.flatnonzero(values < lo - _TOL):
        out.append(RangeOfMotionWarning(joint, axis, float(values[n]), float(lo), int(n)))
    for n in np.flatnonzero(values > hi + _TOL):
        out.append(RangeOfMotionWarning(joint, axis, float(values[n]), float(hi), int(n)))


def check_rom(skeleton: Skeleton, q, *, strict: bool = False) -> list[RangeOfMotionWarning]:
    """Every joint angle of postures ``q (n, N_DOF)`` past its limit.

    Returns the warnings (empty when all is within range); with ``strict`` raises
    :class:`RangeOfMotionError` naming the first one instead.
    """
    q = np.atleast_2d(np.asarray(q, float))
    dev = spine_angles(q) - spine_angles(skeleton.neutral["standing"])  # (n, 25, 3)
    out: list[RangeOfMotionWarning] = []
    level_lim = spine_level_limits()
    for k in range(len(VERTEBRAE)):
        for a, axis in enumerate(SPINE_AXES):
            _past(dev[:, k, a], *level_lim[k, a], LEVELS[k], axis, out)
    for zone, lim in spine_zone_limits().items():
        total = dev[:, zone_joints(zone)].sum(axis=1)
        for a, axis in enumerate(SPINE_AXES):
            _past(total[:, a], *lim[a], f"{zone} zone", axis, out)
    head = head_limits()
    for a, axis in enumerate(SPINE_AXES):
        _past(dev[:, -1, a], *head[a], LEVELS[-1], axis, out)
    limbs = limb_limits()
    for name in DOF_NAMES:
        key, _, side = name.rpartition("_")
        if side in SIDES and key in limbs:
            _past(q[:, DOF_INDEX[name]], *limbs[key], f"{key.split('_')[0]}_{side}", key, out)
    if strict and out:
        raise RangeOfMotionError(f"posture {out[0].posture}: {out[0]} (strict mode)")
    return out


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
