"""Where the eyes look: the eye point on the head, the normal line of sight and the soft
posture-prediction term that keeps a point in comfortable view.

A worker looks at the work. A task with ``look_at`` adds a soft cost: the direction from
the eyes to that point, measured in the head's sight frame, may deviate from the normal
line of sight by :data:`EYE_ROTATION` up, down or sideways at no cost (the eyes turn in
the orbit); beyond that the excess angle costs ``½ w excess²`` (``Settings.gaze_weight``,
per rad²), so that head, neck and trunk bring the work into view. Without it the trunk is
free to lean back at a table (the discomfort of leaning back is small and the reach grows
with it) while the head stays upright and looks over the work.

Frames: the head segment's frame (:mod:`harsim_opt.body`); the sight frame's axes are,
in head coordinates, the normal line of sight, left and up, fixed in the neutral standing
posture, where the head is upright (Frankfurt plane taken as horizontal). Angles in rad.
"""

from __future__ import annotations

import numpy as np

from ..body import Skeleton, pose
from .bodyparts import BodyPoint

#: The normal line of sight, below the Frankfurt-plane horizontal of an upright head, rad:
#: about 15 deg (Pheasant & Haslegrave 2006, Bodyspace, 3rd ed., ch. on vision).
NORMAL_SIGHT_LINE = np.radians(15.0)
#: How far the eyes turn from the normal line of sight without discomfort, up, down and
#: sideways, rad: about 15 deg (Pheasant & Haslegrave 2006, idem).
EYE_ROTATION = np.radians(15.0)
#: The eyes' distance in front of the vertex, as a fraction of the head length (glabella
#: to the back of the head). **Model assumption**: the vertex lies about above the ear
#: (tragion), the eyes some 7 cm in front of it in a 19 cm head.
EYE_FORWARD = 0.4


def eye_point(skeleton: Skeleton) -> tuple[BodyPoint, np.ndarray]:
    """The point midway between the eyes on the head, and the sight frame ``(3, 3)`` in
    head coordinates (columns: normal line of sight, left, up).

    In neutral standing the eyes lie ``sitting height - eye height sitting`` (ANSUR II)
    below the vertex and :data:`EYE_FORWARD` head lengths in front of it."""
    from ..anthropometry import dimensions

    dims = dimensions(skeleton.subject)
    seg, vertex_local = skeleton.landmarks["vertex"]
    frame = pose(skeleton, skeleton.neutral["standing"][None]).frames[0, seg]
    vertex = frame[:3, :3] @ vertex_local + frame[:3, 3]
    eyes = vertex + np.array([EYE_FORWARD * dims.head_length, 0.0,
                              -(dims.sitting_height - dims.eye_height_sitting)])
    c, s = np.cos(NORMAL_SIGHT_LINE), np.sin(NORMAL_SIGHT_LINE)
    sight_world = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # columns
    return (BodyPoint("eyes", "head", frame[:3, :3].T @ (eyes - frame[:3, 3]), 0.0),
            frame[:3, :3].T @ sight_world)


def gaze_angles(u: np.ndarray) -> np.ndarray:
    """Angles (rad) of a direction ``u`` in sight coordinates from the normal line of
    sight: ``[down, left]``."""
    return np.array([np.arctan2(-u[2], u[0]), np.arctan2(u[1], u[0])])


def gaze_term(head_rotation: np.ndarray, sight: np.ndarray, eyes: np.ndarray,
              look_at: np.ndarray, J_eyes: np.ndarray, J_rotation: np.ndarray,
              tolerance: float = EYE_ROTATION) -> tuple[np.ndarray, np.ndarray]:
    """The gaze cost's residual ``(2,)`` (rad: how far the view angles exceed
    ``tolerance``) and its Jacobian ``(2, n)``.

    ``J_eyes (3, n)`` is the eye point's linear Jacobian (m per unit of the variables),
    ``J_rotation (3, n)`` the head's angular one (world axes, rad per unit)."""
    R = head_rotation
    v = R.T @ (look_at - eyes)  # head coordinates
    u = sight.T @ v
    # d v = -Rᵀ J_eyes dz + v × ω_head (ω in head coordinates): a world point seen from
    # a frame that turns by ω moves by -ω × v
    dv = -R.T @ J_eyes + _skew(v) @ (R.T @ J_rotation)
    du = sight.T @ dv
    down = np.array([u[2], 0.0, -u[0]]) / (u[0] ** 2 + u[2] ** 2)
    left = np.array([-u[1], u[0], 0.0]) / (u[0] ** 2 + u[1] ** 2)
    angles = gaze_angles(u)
    excess = angles - np.clip(angles, -tolerance, tolerance)
    gain = (excess != 0.0).astype(float)
    return excess, gain[:, None] * (np.vstack([down, left]) @ du)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
