"""Batched forward kinematics of a :class:`Skeleton`: segment frames, centres of mass,
landmarks, spine geometry for the FEM, and point Jacobians.

All functions take postures ``q`` of shape ``(n, N_DOF)`` (a single ``(N_DOF,)`` posture is
promoted) and return arrays with a leading posture axis. World frame as in
:mod:`harsim_opt.body.skeleton`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..names import SEGMENTS
from .dh import forward, point_jacobian
from .skeleton import N_DOF, SEGMENT_INDEX, Skeleton


def as_postures(q) -> np.ndarray:
    """Validate postures: shape ``(n, N_DOF)`` of finite floats (a 1-D posture is promoted)."""
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != N_DOF:
        raise InputError("posture", f"array of shape {q.shape}",
                         f"must have {N_DOF} joint values per posture (shape (n, {N_DOF}))")
    if not np.all(np.isfinite(q)):
        bad = np.argwhere(~np.isfinite(q))[0]
        raise InputError(f"posture[{bad[0]}][{bad[1]}]", q[tuple(bad)],
                         "joint values must be finite numbers")
    return q


@dataclass(frozen=True)
class Pose:
    """Postures and their world geometry.

    ``row_frames (n, R, 4, 4)`` are the DH frames, ``frames (n, 44, 4, 4)`` the segment
    frames, ``com (n, 44, 3)`` the segment centres of mass and ``body_com (n, 3)`` the
    whole-body centre of mass, m.
    """

    q: np.ndarray
    row_frames: np.ndarray
    frames: np.ndarray
    com: np.ndarray
    body_com: np.ndarray

    @property
    def n(self) -> int:
        return self.q.shape[0]


def pose(skeleton: Skeleton, q) -> Pose:
    """Forward kinematics of ``skeleton`` for postures ``q (n, N_DOF)``."""
    q = as_postures(q)
    rows = forward(skeleton.tree, q)
    frames = rows[:, skeleton.segment_row] @ skeleton.segment_offset
    com = to_world(frames, skeleton.com_local)
    body_com = np.einsum("s,nsk->nk", skeleton.mass, com) / skeleton.mass.sum()
    return Pose(q, rows, frames, com, body_com)


def to_world(frames: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Points given in segment frames ``(..., 3)`` to world, with frames ``(n, ..., 4, 4)``."""
    return np.einsum("...ij,...j->...i", frames[..., :3, :3], local) + frames[..., :3, 3]


def landmark(skeleton: Skeleton, p: Pose, name: str) -> np.ndarray:
    """World position ``(n, 3)`` of a named landmark (see ``skeleton.landmarks``)."""
    if name not in skeleton.landmarks:
        raise InputError("landmark", name, f"must be one of {sorted(skeleton.landmarks)}")
    seg, local = skeleton.landmarks[name]
    return to_world(p.frames[:, seg], local)


def segment_point(skeleton: Skeleton, p: Pose, segment: str, local) -> np.ndarray:
    """World position ``(n, 3)`` of a point given in a segment's frame, m."""
    return to_world(p.frames[:, segment_index(segment)], np.asarray(local, float))


def segment_index(segment: str) -> int:
    """Index of a segment name, with a clear error for unknown names."""
    try:
        return SEGMENT_INDEX[segment]
    except KeyError:
        raise InputError("segment", segment, f"must be one of {', '.join(SEGMENTS)}") from None


def jacobian(skeleton: Skeleton, p: Pose, segment: str, local) -> np.ndarray:
    """Jacobian ``(n, 6, N_DOF)`` of a point fixed in ``segment`` (local coordinates, m):
    rows 0-2 the point's velocity per unit joint rate, rows 3-5 the segment's angular
    velocity."""
    seg = segment_index(segment)
    world = segment_point(skeleton, p, segment, local)[:, None]
    row = skeleton.segment_row[seg]
    return point_jacobian(skeleton.tree, p.row_frames, np.array([row]), world,
                          path=skeleton.row_path)[:, 0]


def com_jacobian(skeleton: Skeleton, p: Pose) -> np.ndarray:
    """Jacobian ``(n, 3, N_DOF)`` of the whole-body centre of mass."""
    tree = skeleton.tree
    rows = np.flatnonzero(tree.dof >= 0)
    par = tree.parent[rows]
    before = np.where(par[None, :, None, None] < 0, np.eye(4), p.row_frames[:, np.maximum(par, 0)])
    moves = skeleton.row_path[skeleton.segment_row][:, rows].T  # (V, 44)
    jac = np.zeros((p.n, 3, tree.n_dof))
    jac[:, :, tree.dof[rows]] = np.swapaxes(subtree_com_jacobian(
        moves, skeleton.mass, p.com, before[..., :3, 2], before[..., :3, 3],
        ~tree.prismatic[rows]), -1, -2)
    return jac


def subtree_com_jacobian(moves: np.ndarray, mass: np.ndarray, com: np.ndarray,
                         axis: np.ndarray, origin: np.ndarray, revolute: np.ndarray
                         ) -> np.ndarray:
    """Centre-of-mass Jacobian columns ``(..., V, 3)`` from subtree masses.

    For a revolute DOF with axis ``z`` through ``o`` moving the segments ``moves (V, 44)``
    of total mass ``m_sub`` and centre ``c_sub``: ``dc/dq = (m_sub / M) z × (c_sub - o)``;
    a prismatic DOF gives ``(m_sub / M) z``. ``com (..., 44, 3)``, ``axis``/``origin``
    ``(..., V, 3)``.
    """
    w = moves.astype(float)
    m_sub = w @ mass  # (V,)
    mc_sub = np.einsum("vs,s,...sk->...vk", w, mass, com)
    turn = np.cross(axis, mc_sub - m_sub[:, None] * origin)
    return np.where(revolute[:, None], turn, m_sub[:, None] * axis) / mass.sum()


def spine_geometry(p: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Spine FEM geometry: nodes ``(n, 25, 3)`` (the levels L5/S1 ... C0/C1) and element
    axes ``(n, 24, 3, 3)`` whose rows are each vertebra's local x (superior, along the
    element), y (left) and z (posterior)."""
    from ..names import VERTEBRAE

    first = SEGMENT_INDEX[VERTEBRAE[0]]
    vert = p.frames[:, first:first + len(VERTEBRAE)]
    head = p.frames[:, SEGMENT_INDEX["head"]]
    nodes = np.concatenate([vert[:, :, :3, 3], head[:, None, :3, 3]], axis=1)
    rot = vert[:, :, :3, :3]
    axes = np.stack([rot[..., 2], rot[..., 1], -rot[..., 0]], axis=-2)
    return nodes, axes
