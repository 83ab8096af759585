"""Single-posture kinematics for the prediction loop: forward kinematics by pointer
jumping, point and centre-of-mass Jacobians, and the second derivatives of points.

:func:`harsim_opt.body.pose` walks the DH tree row by row (120 rows, each a numpy call
batched over postures): right for many postures at once, slow for one posture in a loop
of QPs (~0.4 ms). Here the same frames come from a parallel prefix over the tree
("pointer jumping", Hillis & Steele 1986): in round ``k`` every row whose current
ancestor pointer is set takes ``T[row] = T[anc[row]] @ T[row]`` and
``anc[row] = anc[anc[row]]``; after ``ceil(log2(depth))`` rounds (7 for this tree) every
``T[row]`` is the world frame. The products are associated differently from the
row-by-row walk, so frames agree with :func:`~harsim_opt.body.pose` to rounding (~1e-15).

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
from ..body.dh import dh_matrix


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
        R = tree.n_rows
        parent = tree.parent.copy()
        rounds = []
        anc = parent.copy()
        while np.any(anc >= 0):
            idx = np.flatnonzero(anc >= 0)
            rounds.append((idx, anc[idx].copy()))
            new = anc.copy()
            new[idx] = anc[anc[idx]]
            anc = new
        self.rounds = rounds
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
        self._prism = tree.prismatic
        self._theta, self._d = tree.theta, tree.d
        self._a, self._alpha = tree.a, tree.alpha
        self._dof_or_zero = np.where(tree.dof >= 0, tree.dof, tree.n_dof)
        self._R = R

    def row_frames(self, q: np.ndarray) -> np.ndarray:
        """World frames after every DH row, ``(R, 4, 4)``, for one posture ``q``."""
        qq = np.append(np.asarray(q, float), 0.0)
        var = qq[self._dof_or_zero]
        theta = self._theta + np.where(self._prism, 0.0, var)
        d = self._d + np.where(self._prism, var, 0.0)
        T = dh_matrix(theta, d, self._a, self._alpha)
        for idx, anc in self.rounds:
            T[idx] = T[anc] @ T[idx]
        return T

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
        on = self.path[self.segment_row[segments]][:, self.row_of_dof]  # (k, N_DOF)
        lever = points[:, None, :] - ks.origin[None]  # (k, N_DOF, 3)
        lin = np.where(self.revolute_dof[None, :, None], np.cross(ks.axis[None], lever),
                       ks.lin_axis[None])
        lin = lin * on[..., None]
        ang = ks.axis[None] * on[..., None]
        return np.swapaxes(lin, 1, 2), np.swapaxes(ang, 1, 2)

    def com_jacobian(self, ks: KinState) -> np.ndarray:
        """Jacobian ``(3, N_DOF)`` of the whole-body centre of mass."""
        mw = self.moves_segment.astype(float)
        m_sub = mw @ self.mass  # (N_DOF,)
        mc_sub = mw @ (self.mass[:, None] * ks.com)  # (N_DOF, 3)
        rev = np.cross(ks.axis, mc_sub - m_sub[:, None] * ks.origin)
        lin = np.where(self.revolute_dof[:, None], rev, m_sub[:, None] * ks.lin_axis)
        return lin.T / self.M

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
