"""Single-posture kinematics for the prediction loop: the state of one posture (frames
from :func:`harsim_opt.body.dh.forward`), point and centre-of-mass Jacobians, and the
second derivatives of points, without the batching overhead of :mod:`harsim_opt.body`.

The centre-of-mass Jacobian uses the subtree masses: for a revolute DOF with axis ``z``
through ``o``, ``dc/dq = (m_sub / M) z × (c_sub - o)`` with ``m_sub``, ``c_sub`` the mass
and centre of mass of everything the DOF moves: one cross product per DOF instead of one
per DOF and segment.

Second derivatives (for the Gauss-Newton Hessian's second-order part): for a point ``p``
and revolute DOFs ``a`` proximal to (or equal to) ``b`` on its path,
``∂²p/∂q_a∂q_b = z_a × (z_b × (p - o_b)) = z_a × J_b``; prismatic DOFs (the base
translations, proximal to all) contribute nothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body import Skeleton
from ..body.dh import forward


@dataclass
class KinState:
    """Kinematics of one posture: ``row_frames (R, 4, 4)``, segment ``frames (44, 4, 4)``,
    segment centres of mass ``com (44, 3)``, ``body_com (3,)`` (m), the DOF axes ``axis
    (N_DOF, 3)`` (zero for prismatic DOFs) and axis points ``origin (N_DOF, 3)``."""

    q: np.ndarray
    row_frames: np.ndarray
    frames: np.ndarray
    com: np.ndarray
    body_com: np.ndarray
    axis: np.ndarray
    origin: np.ndarray
    lin_axis: np.ndarray  # (N_DOF, 3): the axis of every DOF, prismatic included


class Kinematics:
    """Precomputed structure of a skeleton for :meth:`state` and the Jacobians."""

    def __init__(self, skeleton: Skeleton):
        tree = skeleton.tree
        self.sk = skeleton
        self.tree = tree
        self.n_dof = tree.n_dof
        self.var_rows = np.flatnonzero(tree.dof >= 0)
        self.var_dof = tree.dof[self.var_rows]
        self.row_of_dof = np.full(tree.n_dof, -1)
        self.row_of_dof[self.var_dof] = self.var_rows
        self.revolute_dof = np.zeros(tree.n_dof, bool)
        self.revolute_dof[self.var_dof] = ~tree.prismatic[self.var_rows]
        self.parent_of_dof = tree.parent[self.row_of_dof]
        self.path = skeleton.row_path  # (R, R)
        self.mass = skeleton.mass
        self.M = float(skeleton.mass.sum())
        self.segment_row = skeleton.segment_row
        # (N_DOF, 44): which segments each DOF moves
        self.moves_segment = self.path[skeleton.segment_row][:, self.row_of_dof].T
        # a proximal to (or equal to) b, by row order (parents come first)
        rows = self.row_of_dof
        self.proximal = rows[:, None] <= rows[None, :]
        # a moves everything b moves (a on b's path, or a = b)
        self.ancestor = self.path[rows][:, rows].T
        self.prismatic_dof = np.flatnonzero(~self.revolute_dof)
        # subtree masses and mass-weighted membership for the centre-of-mass Jacobian
        self.mc_weights = self.moves_segment * self.mass  # (N_DOF, 44), kg
        self.m_sub = self.mc_weights.sum(axis=1)

    def row_frames(self, q: np.ndarray) -> np.ndarray:
        """World frames after every DH row, ``(R, 4, 4)``, for one posture ``q``."""
        return forward(self.tree, np.asarray(q, float)[None])[0]

    def state(self, q: np.ndarray) -> KinState:
        rows = self.row_frames(q)
        frames = rows[self.segment_row] @ self.sk.segment_offset
        com = np.einsum("sij,sj->si", frames[:, :3, :3], self.sk.com_local) + frames[:, :3, 3]
        body_com = self.mass @ com / self.M
        par = self.parent_of_dof
        before = np.where((par < 0)[:, None, None], np.eye(4), rows[np.maximum(par, 0)])
        lin_axis = before[:, :3, 2]
        origin = before[:, :3, 3]
        axis = np.where(self.revolute_dof[:, None], lin_axis, 0.0)
        return KinState(np.asarray(q, float), rows, frames, com, body_com, axis, origin,
                        lin_axis)

    def point_jacobian(self, ks: KinState, segments: np.ndarray, points: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Linear and angular Jacobians ``(k, 3, N_DOF)`` of world points ``(k, 3)`` fixed
        in ``segments (k,)`` (indices)."""
        J = self.point_jacobians(ks, self.on(segments), points)
        return J[:, :3], J[:, 3:]

    def on(self, segments: np.ndarray) -> np.ndarray:
        """Which DOFs move each of ``segments (k,)``: ``(k, N_DOF)`` bool."""
        return self.path[self.segment_row[segments]][:, self.row_of_dof]

    def point_jacobians(self, ks: KinState, on: np.ndarray, points: np.ndarray
                        ) -> np.ndarray:
        """Stacked linear and angular Jacobians ``(k, 6, N_DOF)`` of world points
        ``(k, 3)`` moved by the DOFs ``on`` (:meth:`on`); the cross products ``z × (p - o)``
        written out per component (``np.cross`` costs several times more at this size)."""
        ax, o = ks.axis.T, ks.origin.T  # (3, N_DOF)
        lx, ly, lz = (points[:, i, None] - o[i] for i in range(3))  # (k, N_DOF) each
        J = np.empty((len(points), 6, self.n_dof))
        J[:, 0] = ax[1] * lz - ax[2] * ly
        J[:, 1] = ax[2] * lx - ax[0] * lz
        J[:, 2] = ax[0] * ly - ax[1] * lx
        J[:, :3, self.prismatic_dof] = ks.lin_axis[self.prismatic_dof].T
        J[:, 3:] = ax
        J *= on[:, None, :]
        return J

    def com_jacobian(self, ks: KinState) -> np.ndarray:
        """Jacobian ``(3, N_DOF)`` of the whole-body centre of mass
        (:func:`harsim_opt.body.kinematics.subtree_com_jacobian`, its constant sums kept)."""
        v = self.mc_weights @ ks.com - self.m_sub[:, None] * ks.origin  # (N_DOF, 3)
        a = ks.axis
        turn = np.stack([a[:, 1] * v[:, 2] - a[:, 2] * v[:, 1],
                         a[:, 2] * v[:, 0] - a[:, 0] * v[:, 2],
                         a[:, 0] * v[:, 1] - a[:, 1] * v[:, 0]])
        slide = self.m_sub * ks.lin_axis.T
        return np.where(self.revolute_dof, turn, slide) / self.M

    def force_hessian(self, ks: KinState, segments: np.ndarray, J_lin: np.ndarray,
                      forces: np.ndarray) -> np.ndarray:
        """``Σ_k f_k · ∂²p_k/∂q∂q`` ``(N_DOF, N_DOF)`` for points with linear Jacobians
        ``J_lin (k, 3, N_DOF)`` and weights (forces) ``f (k, 3)``."""
        on = self.path[self.segment_row[segments]][:, self.row_of_dof]  # (k, N_DOF)
        m = np.cross(forces[:, None, :], ks.axis[None])  # (k, N_DOF, 3): f × z_a
        G = m @ J_lin  # (k, N_DOF, N_DOF): G[a, b] = (f × z_a) · J_b
        mask = self.proximal[None] & on[:, :, None] & on[:, None, :]
        U = np.where(mask, G, 0.0).sum(axis=0)
        return U + U.T - np.diag(np.diag(U))

    def com_hessian(self, ks: KinState, force: np.ndarray, J_com: np.ndarray) -> np.ndarray:
        """``f · ∂²c/∂q∂q`` ``(N_DOF, N_DOF)`` of the whole-body centre of mass ``c`` for a
        force ``f (3,)``, with ``J_com (3, N_DOF)`` its Jacobian (:meth:`com_jacobian`):
        for ``a`` on the path of ``b`` every segment ``b`` moves is moved by ``a`` too, so
        the mass-weighted sum of ``z_a × J_b`` over them is ``z_a × J_com_b``."""
        m = np.cross(force[None, :], ks.axis)  # (N_DOF, 3): f × z_a
        U = np.where(self.ancestor, m @ J_com, 0.0)
        return U + U.T - np.diag(np.diag(U))
