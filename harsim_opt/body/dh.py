"""Denavit-Hartenberg kinematic trees, batched over postures.

Convention: the standard (distal) DH convention of Spong & Vidyasagar (Robot Dynamics and
Control, Wiley 1989, ch. 3): row ``i`` maps frame ``i-1`` to frame ``i`` by

    A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)

and the joint variable of row ``i`` is ``theta_i`` (revolute) or ``d_i`` (prismatic), acting
about or along the z axis of frame ``i-1``. A tree is a list of rows each naming its parent
row (``-1`` = the world frame); rows without a joint variable are fixed.

The DH table is not typed by hand: :func:`build_tree` derives it from the joint axes of a
readable zero pose (each joint: parent, a point on its axis, the axis direction), by the
common-normal construction of Spong & Vidyasagar sec. 3.2. Branches whose first axis does
not lie on the parent frame's z line get one fixed row that carries the frame onto it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

_EPS = 1e-12


@dataclass(frozen=True)
class JointAxis:
    """One single-DOF joint of the zero pose, in world coordinates.

    ``parent`` is the index of the parent joint in the list (``-1``: the world frame),
    ``point`` any point on the axis (m), ``direction`` the axis direction (unit after
    normalisation), ``dof`` the index of the joint variable in the posture vector,
    ``prismatic`` True for a sliding joint (variable in m, else rad).
    """

    name: str
    parent: int
    point: np.ndarray
    direction: np.ndarray
    dof: int
    prismatic: bool = False


@dataclass(frozen=True)
class DHTree:
    """A DH table for a tree. Arrays have one entry per row.

    ``joint_row[j]`` is the row carrying joint ``j`` of the axes list (the frame *after*
    that row is where the joint's children attach); ``dof[r]`` is ``-1`` for fixed rows.
    """

    parent: np.ndarray  # (R,) int, -1 = world
    theta: np.ndarray  # (R,) rad, offset at zero posture
    d: np.ndarray  # (R,) m
    a: np.ndarray  # (R,) m
    alpha: np.ndarray  # (R,) rad
    dof: np.ndarray  # (R,) int, -1 fixed
    prismatic: np.ndarray  # (R,) bool
    joint_row: np.ndarray  # (n_joints,) int
    n_dof: int
    #: Pointer-jumping schedule of :func:`forward`: per round, the rows that compose with
    #: an ancestor and those ancestors (see :func:`jump_rounds`).
    rounds: tuple = ()

    @property
    def n_rows(self) -> int:
        return len(self.parent)


def dh_matrix(theta, d, a, alpha) -> np.ndarray:
    """``Rz(theta) Tz(d) Tx(a) Rx(alpha)`` for broadcast arrays; shape ``(..., 4, 4)``."""
    theta, d, a, alpha = np.broadcast_arrays(*(np.asarray(v, float) for v in (theta, d, a,
                                                                                 alpha)))
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -st * ca
    out[..., 0, 2] = st * sa
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ct * ca
    out[..., 1, 2] = -ct * sa
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def _row_to_line(frame: np.ndarray, point: np.ndarray, z: np.ndarray):
    """DH parameters carrying ``frame`` onto a frame whose z axis is the line (point, z).

    Returns ``(theta, d, a, alpha)``: the common normal of the two z lines becomes the new
    x axis (Spong & Vidyasagar sec. 3.2); parallel lines take the normal through the old
    origin, coincident lines keep the old x axis.
    """
    o, x0, z0 = frame[:3, 3], frame[:3, 0], frame[:3, 2]
    z = z / np.linalg.norm(z)
    normal = np.cross(z0, z)
    if np.linalg.norm(normal) < 1e-9:  # parallel axes
        foot = point + np.dot(o - point, z) * z
        w = foot - o
        if np.linalg.norm(w) < _EPS:
            x, a = x0, 0.0
        else:
            a = float(np.linalg.norm(w))
            x = w / a
        d = 0.0
    else:
        x = normal / np.linalg.norm(normal)
        r = point - o
        b = float(np.dot(z0, z))
        denom = 1.0 - b * b
        s = (np.dot(r, z0) - b * np.dot(r, z)) / denom
        t = (b * np.dot(r, z0) - np.dot(r, z)) / denom
        c1, c2 = o + s * z0, point + t * z
        a = float(np.dot(c2 - c1, x))
        d = float(s)
    theta = float(np.arctan2(np.dot(np.cross(x0, x), z0), np.dot(x0, x)))
    alpha = float(np.arctan2(np.dot(np.cross(z0, z), x), np.dot(z0, z)))
    return theta, d, a, alpha


def build_tree(joints: list[JointAxis], n_dof: int) -> DHTree:
    """Derive the DH table of a tree of single-DOF joints given in their zero pose.

    Joints must be listed parents first. Each joint's row is chosen so that the frame after
    it lies on its first child's axis; other children get a fixed row first.
    """
    children: dict[int, list[int]] = {}
    for j, joint in enumerate(joints):
        if joint.parent >= j:
            raise InputError(f"joints[{j}].parent", joint.parent, "parents must come first")
        children.setdefault(joint.parent, []).append(j)

    rows: list[tuple] = []  # (parent_row, theta, d, a, alpha, dof, prismatic)
    frames: list[np.ndarray] = []  # zero-pose frame after each row
    pre_row = np.full(len(joints), -1)  # row whose frame has the joint on its z line
    joint_row = np.full(len(joints), -1)

    def add(parent_row, frame_before, point, direction, dof, prismatic):
        theta, d, a, alpha = _row_to_line(frame_before, point, direction)
        rows.append((parent_row, theta, d, a, alpha, dof, prismatic))
        frames.append(frame_before @ dh_matrix(theta, d, a, alpha))
        return len(rows) - 1

    def place(j: int, parent_row: int):
        """Make sure a row ending on joint j's axis exists, below ``parent_row``."""
        frame = np.eye(4) if parent_row < 0 else frames[parent_row]
        joint = joints[j]
        z = joint.direction / np.linalg.norm(joint.direction)
        on_line = (np.linalg.norm(np.cross(frame[:3, 2], z)) < 1e-12
                   and np.dot(frame[:3, 2], z) > 0
                   and np.linalg.norm(np.cross(joint.point - frame[:3, 3], z)) < 1e-12)
        pre_row[j] = parent_row if on_line else add(parent_row, frame, joint.point, z, -1,
                                                    False)

    def emit(j: int):
        joint = joints[j]
        frame_before = np.eye(4) if pre_row[j] < 0 else frames[pre_row[j]]
        kids = children.get(j, [])
        if kids:
            nxt = joints[kids[0]]
            joint_row[j] = add(pre_row[j], frame_before, nxt.point, nxt.direction, joint.dof,
                               joint.prismatic)
            pre_row[kids[0]] = joint_row[j]
        else:
            rows.append((pre_row[j], 0.0, 0.0, 0.0, 0.0, joint.dof, joint.prismatic))
            frames.append(frame_before.copy())
            joint_row[j] = len(rows) - 1
        for k in kids[1:]:
            place(k, joint_row[j])
        for k in kids:
            emit(k)

    for root in children.get(-1, []):
        place(root, -1)
        emit(root)

    arr = list(zip(*rows, strict=True))
    parent = np.array(arr[0], int)
    return DHTree(
        parent=parent, theta=np.array(arr[1]), d=np.array(arr[2]),
        a=np.array(arr[3]), alpha=np.array(arr[4]), dof=np.array(arr[5], int),
        prismatic=np.array(arr[6], bool), joint_row=joint_row, n_dof=n_dof,
        rounds=jump_rounds(parent),
    )


def jump_rounds(parent: np.ndarray) -> tuple:
    """Schedule of a parallel prefix over a tree ("pointer jumping", Hillis & Steele 1986).

    In round ``k`` every row ``r`` whose current ancestor pointer ``a`` is set takes
    ``T[r] = T[a] @ T[r]`` and ``a = anc[a]``; after ``ceil(log2(depth))`` rounds every
    ``T[r]`` is the product from the root. Returns ``((rows, ancestors), ...)``.
    """
    rounds = []
    anc = np.asarray(parent, int).copy()
    while np.any(anc >= 0):
        idx = np.flatnonzero(anc >= 0)
        rounds.append((idx, anc[idx].copy()))
        new = anc.copy()
        new[idx] = anc[anc[idx]]
        anc = new
    return tuple(rounds)


def forward(tree: DHTree, q: np.ndarray) -> np.ndarray:
    """World frames after every row, ``(n, R, 4, 4)``, for postures ``q (n, n_dof)``.

    Composed by pointer jumping over the tree (``tree.rounds``, 7 rounds for the body),
    each round one batched matrix product over rows and postures.
    """
    q = np.asarray(q, float)
    n = q.shape[0]
    qq = np.concatenate([q, np.zeros((n, 1))], axis=1)  # index -1 -> 0 for fixed rows
    var = qq[:, tree.dof]  # (n, R)
    theta = tree.theta + np.where(tree.prismatic, 0.0, var)
    d = tree.d + np.where(tree.prismatic, var, 0.0)
    frames = dh_matrix(theta, d, tree.a, tree.alpha)  # (n, R, 4, 4), local until composed
    for rows, anc in tree.rounds or jump_rounds(tree.parent):
        frames[:, rows] = frames[:, anc] @ frames[:, rows]
    return frames


def ancestors(tree: DHTree) -> np.ndarray:
    """Boolean ``(R, R)``: ``mask[r, s]`` is True where row ``s`` lies on the path to row r
    (itself included)."""
    mask = np.zeros((tree.n_rows, tree.n_rows), bool)
    for r, p in enumerate(tree.parent):
        if p >= 0:
            mask[r] = mask[p]
        mask[r, r] = True
    return mask


def point_jacobian(tree: DHTree, frames: np.ndarray, row: int | np.ndarray,
                   points: np.ndarray, path: np.ndarray | None = None) -> np.ndarray:
    """Geometric Jacobian of world points moving with rows, ``(n, k, 6, n_dof)``.

    ``row`` (k,) are the rows the points are attached to and ``points (n, k, 3)`` their
    world positions. Rows 0..2 of the 6 are d(point)/dq (m per rad or m per m), rows 3..5
    the segment's angular velocity per unit dq. A revolute row contributes
    ``z × (p - o)`` and ``z`` with ``z, o`` the axis and origin of its parent frame; a
    prismatic row contributes ``z`` and 0.
    """
    row = np.atleast_1d(row)
    points = np.asarray(points, float)
    n, k = points.shape[0], len(row)
    path = ancestors(tree) if path is None else path
    var_rows = np.flatnonzero(tree.dof >= 0)
    par = tree.parent[var_rows]
    before = np.where(par[None, :, None, None] < 0, np.eye(4),
                      frames[:, np.maximum(par, 0)])  # (n, V, 4, 4)
    z = before[:, :, :3, 2]  # (n, V, 3)
    o = before[:, :, :3, 3]
    jac = np.zeros((n, k, 6, tree.n_dof))
    on_path = path[row][:, var_rows]  # (k, V)
    prism = tree.prismatic[var_rows]
    lever = points[:, :, None, :] - o[:, None, :, :]  # (n, k, V, 3)
    lin = np.where(prism[None, None, :, None], z[:, None], np.cross(z[:, None], lever))
    ang = np.where(prism[None, None, :, None], 0.0, np.broadcast_to(z[:, None], lin.shape))
    lin = lin * on_path[None, :, :, None]
    ang = ang * on_path[None, :, :, None]
    dofs = tree.dof[var_rows]  # each DOF drives exactly one row
    jac[:, :, :3, dofs] = np.moveaxis(lin, 2, -1)
    jac[:, :, 3:, dofs] = np.moveaxis(ang, 2, -1)
    return jac
