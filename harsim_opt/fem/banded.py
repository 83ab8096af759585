"""Banded storage of stacked symmetric matrices and their scaled Cholesky factorisation.

The ``n`` postures' stiffness matrices are stacked block-diagonally, which is still
banded, so one LAPACK banded Cholesky (``scipy.linalg.cholesky_banded``, the factor of
``solveh_banded``) and one multi-right-hand-side banded solve handle every posture.
Storage is the upper form of ``solveh_banded``: ``ab[u + i - j, j] = K[i, j]``, ``u`` the
half-bandwidth; while it is built, a band is viewed as ``(u+1, n, D)`` with ``D`` the DOFs
of one posture (:func:`_new_band`). The matrix is scaled symmetrically to a unit diagonal
before factoring, so that the Cholesky pivots measure how close each posture is to a
mechanism (:data:`PIVOT_RTOL`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from harsim_opt.errors import NumericalError

__all__ = ["PIVOT_RTOL", "BandedStiffness"]

#: A posture is a mechanism when a Cholesky pivot of the unit-diagonal-scaled stiffness
#: falls below this (a stiffness below 1e-10 of the DOF's own would lose 10 digits).
PIVOT_RTOL = 1e-10


@dataclass(frozen=True, eq=False)
class BandedStiffness:
    """Global stiffness of all postures, stacked block-diagonally, in banded form.

    Attributes
    ----------
    ab : numpy.ndarray
        ``(bandwidth + 1, n * n_dof)`` upper banded storage as ``scipy.linalg.solveh_banded``
        expects: ``ab[bandwidth + i - j, j] = K[i, j]`` for ``i <= j``. Posture ``p``
        occupies DOFs ``p * n_dof ... (p + 1) * n_dof - 1``. N/m, N/rad, N·m/rad by DOF.
    bandwidth : int
        Half-bandwidth ``u`` (11 for a bare chain).
    n_postures, n_dof : int
        ``n`` and the DOFs of one posture, ``6 N``.
    clamped : numpy.ndarray
        ``(n_dof,)`` True where a DOF is clamped (identity row and column when applied).
    """

    ab: np.ndarray
    bandwidth: int
    n_postures: int
    n_dof: int
    clamped: np.ndarray


def _new_band(u: int, n: int, D: int) -> np.ndarray:
    """A zero band viewed as ``(u+1, n, D)`` over LAPACK's column-major ``(u+1, n*D)``.

    ``band[t, p, j]`` is entry ``t`` of column ``j`` of posture ``p``; the storage is laid
    out so that :func:`_lapack_view` is a view (no copy) that LAPACK can overwrite.
    """
    return np.zeros((n, D, u + 1)).transpose(2, 0, 1)


def _lapack_view(band: np.ndarray) -> np.ndarray:
    """``(u+1, n*D)`` upper banded form of a ``(u+1, n, D)`` band (a view when possible)."""
    return band.transpose(1, 2, 0).reshape(-1, band.shape[0]).T


def _band3d(ab: np.ndarray, n: int, D: int) -> np.ndarray:
    """Inverse of :func:`_lapack_view` for a column-major ``(u+1, n*D)`` array."""
    return ab.T.reshape(n, D, ab.shape[0]).transpose(2, 0, 1)


def _add_rows(band: np.ndarray, u: int, dofs: np.ndarray, c: np.ndarray, w: np.ndarray):
    """Add ``Σ_r w_r c_r c_rᵀ`` to a band ``(u+1, n, D)``; ``c (n, r, kd)``, ``w (n, r)``."""
    S = np.einsum("prI,prJ,pr->pIJ", c, c, w)
    gi, gj = np.meshgrid(dofs, dofs, indexing="ij")
    upper = (gi <= gj) & (gj - gi <= u)
    I_idx, J_idx = np.nonzero(upper)
    band[u + gi[upper] - gj[upper], :, gj[upper]] += S[:, I_idx, J_idx].T


def _apply_clamp(band: np.ndarray, u: int, clamped: np.ndarray):
    D = band.shape[-1]
    for j in np.flatnonzero(clamped):
        band[:, :, j] = 0.0                      # column j (rows i <= j)
        for t in range(u):                       # row j: entries (j, j + u - t)
            col = j + u - t
            if col < D:
                band[t, :, col] = 0.0
        band[u, :, j] = 1.0


def _scale_band(band: np.ndarray, u: int) -> np.ndarray:
    """Scale ``(u+1, n, D)`` in place to a unit diagonal; return ``s = diag^-1/2 (n, D)``."""
    diag = band[u].copy()
    if np.any(diag <= 0.0) or not np.all(np.isfinite(diag)):
        raise NumericalError("stiffness matrix has a non-positive or non-finite diagonal")
    s = 1.0 / np.sqrt(diag)
    n, D = s.shape
    # Entry (t, j) holds K[i, j] with i = j - u + t: scale by s[j] s[i] (zero-padded i < 0).
    padded = np.concatenate([np.zeros((n, u)), s], axis=1)
    s_i = np.lib.stride_tricks.sliding_window_view(padded, u + 1, axis=1)   # (n, D, u+1)
    storage = band.transpose(1, 2, 0)
    storage *= s[:, :, None]
    storage *= s_i
    return s


def _factor_postures(band: np.ndarray, u: int, rebuild=None):
    """Cholesky factor of a scaled band ``(u+1, n, D)``, all postures in one LAPACK call.

    With ``rebuild`` (a callable returning the same band again) the band is factored in
    place and rebuilt only if a posture fails. Returns ``(factor, bad)``: the column-major
    ``(u+1, n*D)`` factor and ``(n,)`` bool; ``bad`` postures (a pivot below
    ``PIVOT_RTOL`` or a failed factorisation) get an identity factor. The factor of the
    block-diagonal stack is block-diagonal, so each posture's columns stand alone.
    """
    n, D = band.shape[1:]
    try:
        factor = sla.cholesky_banded(_lapack_view(band), lower=False,
                                     overwrite_ab=rebuild is not None, check_finite=False)
    except np.linalg.LinAlgError:
        factor = None
    if factor is not None:
        factor = np.asfortranarray(factor)
        bad = (factor[u].reshape(n, D) ** 2).min(axis=1) < PIVOT_RTOL
        if bad.any():
            f3 = _band3d(factor, n, D)
            f3[:, bad, :] = 0.0
            f3[u, bad, :] = 1.0
        return factor, bad
    # Some posture is not positive definite: find it posture by posture.
    if rebuild is not None:
        band = rebuild()
    f3 = _new_band(u, n, D)
    bad = np.zeros(n, dtype=bool)
    for p in range(n):
        try:
            fp = sla.cholesky_banded(band[:, p, :], lower=False, check_finite=False)
            ok = (fp[u] ** 2).min() >= PIVOT_RTOL
        except np.linalg.LinAlgError:
            ok = False
        if ok:
            f3[:, p, :] = fp
        else:
            bad[p] = True
            f3[u, p, :] = 1.0
    return _lapack_view(f3), bad


def _solve_factored(factor: np.ndarray, s: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve ``K x = rhs`` for ``rhs (n, D, c)`` with a scaled factor; returns ``(n, D, c)``."""
    n, D = s.shape
    y = sla.cho_solve_banded((factor, False), (s[..., None] * rhs).reshape(n * D, -1),
                             check_finite=False)
    return s[..., None] * y.reshape(n, D, -1)
