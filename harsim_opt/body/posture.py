"""Explicit postures: spine by zone, head, limbs, the scapulohumeral rhythm, grounding.

The spine is posed as in the seed paper (sec. 3): for each zone (lumbar, thoracic,
cervical) one sagittal, one frontal and one axial angle, spread over the zone's joints
equally (the paper: "the same value of the intervertebral angle is applied to all
vertebrae of that zone") or in proportion to each joint's range of motion, on top of the
neutral alignment. Angles in rad.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..anthropometry import scapulohumeral_ratio, spine_level_limits
from ..errors import InputError
from ..names import LEVELS, SIDES, SPINE_AXES, VERTEBRAE, ZONES
from .skeleton import DOF_INDEX, SPINE_DOF0, Skeleton

SPREAD_MODES = ("equal", "rom")


def zone_joints(zone: str) -> np.ndarray:
    """Indices (into VERTEBRAE / the first 24 LEVELS) of the joints of a spinal zone."""
    if zone not in ZONES:
        raise InputError("zone", zone, f"must be one of {', '.join(ZONES)}")
    return np.array([VERTEBRAE.index(v) for v in ZONES[zone]])


def spread_zone(angle, zone: str, axis: str, mode: str = "equal") -> np.ndarray:
    """Split zone angles ``angle`` (any shape, rad) over the zone's joints: ``(..., k)``.

    ``equal`` gives each joint ``angle / k``; ``rom`` gives each joint a share
    proportional to its range of motion in the direction of the angle (flexion uses the
    upper limits, extension the lower ones). The shares always sum to ``angle``.
    """
    idx = zone_joints(zone)
    if axis not in SPINE_AXES:
        raise InputError("axis", axis, f"must be one of {', '.join(SPINE_AXES)}")
    angle = np.asarray(angle, float)[..., None]
    if mode == "equal":
        return np.broadcast_to(angle / len(idx), angle.shape[:-1] + (len(idx),)).copy()
    if mode != "rom":
        raise InputError("spread", mode, f"must be one of {', '.join(SPREAD_MODES)}")
    limits = spine_level_limits()[idx, SPINE_AXES.index(axis)]  # (k, 2) lower, upper
    span = np.where(angle >= 0, limits[:, 1], -limits[:, 0])
    return angle * span / span.sum(axis=-1, keepdims=True)


def set_spine_zones(q: np.ndarray, zones: Mapping[str, tuple[float, float, float]],
                    mode: str = "equal") -> np.ndarray:
    """Add zone angles ``{zone: (sagittal, frontal, axial)}`` (rad) to postures ``q``.

    Sagittal is flexion (+) / extension (-), frontal lateral bending (+ right), axial
    rotation (+ left); they are added to whatever ``q`` holds (normally the neutral).
    """
    q = np.array(q, float)
    for zone, angles in zones.items():
        idx = zone_joints(zone)
        if len(angles) != 3:
            raise InputError(f"spine.{zone}", angles,
                             "must be three angles: sagittal, frontal, axial")
        for a, axis in enumerate(SPINE_AXES):
            share = spread_zone(angles[a], zone, axis, mode)
            q[..., SPINE_DOF0 + 3 * idx + a] += share
    return q


def scapulohumeral_split(elevation) -> tuple[np.ndarray, np.ndarray]:
    """Split a humerothoracic arm elevation (rad) into (glenohumeral, scapulothoracic).

    Uses the constant ratio of :func:`harsim_opt.anthropometry.scapulohumeral_ratio`
    (Braman et al. 2009: 2.3 glenohumeral to 1 scapular upward rotation while raising).
    """
    ratio = scapulohumeral_ratio().raising
    elevation = np.asarray(elevation, float)
    scapular = elevation / (1.0 + ratio)
    return elevation - scapular, scapular


def set_arm_elevation(q: np.ndarray, side: str, elevation: float,
                      plane: str = "abduction") -> np.ndarray:
    """Raise one arm by ``elevation`` (rad) in the frontal (``abduction``) or sagittal
    (``flexion``) plane with the scapulohumeral rhythm.

    The scapula's upward rotation turns about the antero-posterior axis, so the split is
    exact in the frontal plane; in the sagittal plane the arm's elevation is reproduced
    by the glenohumeral share only approximately.
    """
    if side not in SIDES:
        raise InputError("side", side, f"must be one of {', '.join(SIDES)}")
    if plane not in ("abduction", "flexion"):
        raise InputError("plane", plane, "must be 'abduction' or 'flexion'")
    q = np.array(q, float)
    gh, st = scapulohumeral_split(elevation)
    q[..., DOF_INDEX[f"scapular_upward_rotation_{side}"]] = st
    q[..., DOF_INDEX[f"shoulder_{plane}_{side}"]] = gh
    return q


def set_joints(q: np.ndarray, angles: Mapping[str, float]) -> np.ndarray:
    """Set named DOFs (``DOF_NAMES``, e.g. ``knee_flexion_l``) to values (rad or m)."""
    q = np.array(q, float)
    for name, value in angles.items():
        if name not in DOF_INDEX:
            raise InputError("joint", name, "must be a DOF name such as 'knee_flexion_l' "
                             "or 'L4/L5_flexion' (see harsim_opt.body.DOF_NAMES)")
        q[..., DOF_INDEX[name]] = value
    return q


def spine_angles(q: np.ndarray) -> np.ndarray:
    """Per-joint spine angles ``(..., 25, 3)`` (L5/S1 ... C0/C1; flexion, lateral, axial)."""
    q = np.asarray(q, float)
    return q[..., SPINE_DOF0:SPINE_DOF0 + 3 * len(LEVELS)].reshape(q.shape[:-1] + (25, 3))


def ground(skeleton: Skeleton, q: np.ndarray, *, sitting_height: float | None = None
           ) -> np.ndarray:
    """Translate postures so the lowest heel or toe point touches the floor (z = 0) and the
    heels' midpoint lies above the origin; with ``sitting_height`` (m) the ischia rest at
    that height instead (the feet then hang or press as posed)."""
    from .kinematics import landmark, pose

    q = np.array(q, float)
    p = pose(skeleton, q)
    heels = [landmark(skeleton, p, f"heel_{s}") for s in SIDES]
    toes = [landmark(skeleton, p, f"toe_{s}") for s in SIDES]
    mid = 0.5 * (heels[0] + heels[1])
    if sitting_height is None:
        low = np.min(np.stack([h[:, 2] for h in heels + toes]), axis=0)
        dz = -low
    else:
        isch = [landmark(skeleton, p, f"ischium_{s}") for s in SIDES]
        dz = sitting_height - np.minimum(isch[0][:, 2], isch[1][:, 2])
    shift = np.stack([-mid[:, 0], -mid[:, 1], dz], axis=-1)
    base = [DOF_INDEX[n] for n in ("base_x", "base_y", "base_z")]
    q2 = q.reshape(-1, q.shape[-1])
    q2[:, base] += shift
    return q2.reshape(q.shape)
