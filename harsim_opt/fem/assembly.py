"""Assembly of a chain's global stiffness ``K`` in the banded storage of :mod:`.banded`.

Element stiffnesses (rotated to the global frame) and spring rows ``k c cᵀ`` are added
for every posture; clamped DOFs are then replaced by identity rows and columns (zero
right-hand side), which removes them while keeping the band. The half-bandwidth is 11
for a bare chain (an element couples DOFs ``6k ... 6k + 11``); supports whose rows span
several nodes widen it to ``6 (span) + 5``. Units of ``K``: N/m, N/rad, N·m/rad by DOF.

For the solver, each rigid row is also added as ``ρ c cᵀ`` (``ρ`` of the order of the
structure's stiffness along ``c``, :func:`_rho`): since ``c·u = 0`` holds at the
solution this changes nothing in the equations (an exact augmented-Lagrangian form, not
a penalty) but makes ``K`` definite whenever the rigid rows fix the rigid-body modes
(a chain that no clamp holds, the lower body).
"""

from __future__ import annotations

import numpy as np

from harsim_opt.fem.banded import (
    BandedStiffness,
    _add_rows,
    _apply_clamp,
    _lapack_view,
    _new_band,
)
from harsim_opt.fem.model import _TINY, ChainModel, _as_modulus, _element_matrices
from harsim_opt.fem.support_table import _prepare_supports, _SupportTable
from harsim_opt.fem.supports import Rigid

__all__ = ["assemble_stiffness"]

#: Postures per chunk when element matrices are built (bounds the memory).
_CHUNK = 512


def assemble_stiffness(model: ChainModel, E, supports=(), *, clamp: bool = True
                       ) -> BandedStiffness:
    """Global stiffness of the chain for every posture, banded and stacked.

    Parameters
    ----------
    model : ChainModel
        The chain.
    E : float or array_like
        Young's modulus, scalar or ``(n,)``, Pa.
    supports : sequence
        Supports; only :class:`Spring` rows (which add ``k c cᵀ``) and :class:`Clamp`
        (identity rows and columns, when ``clamp``) change ``K``.
    clamp : bool
        Apply the clamps.

    Returns
    -------
    BandedStiffness
    """
    E = _as_modulus(E, model.n_postures)
    table = _prepare_supports(supports, model)
    band = _assemble(model, E, table, clamp=clamp, augment_rigid=False)
    u = table.bandwidth
    return BandedStiffness(np.ascontiguousarray(_lapack_view(band)), u, model.n_postures,
                           model.n_dof, table.clamped.copy())


def _assemble(model: ChainModel, E: np.ndarray, table: _SupportTable, *, clamp: bool = True,
              augment_rigid: bool = True) -> np.ndarray:
    """Band ``(u+1, n, D)`` with elements, springs, rigid-row augmentation and clamps."""
    n, m, D = model.n_postures, model.n_elements, model.n_dof
    u = table.bandwidth
    band = _new_band(u, n, D)
    storage = band.transpose(1, 2, 0)                        # (n, D, u+1): [p, j, t]
    pairs_a, pairs_b = np.triu_indices(12)
    m_even, m_odd = (m + 1) // 2, m // 2
    for start in range(0, n, _CHUNK):
        sel = slice(start, min(n, start + _CHUNK))
        ke, T = _element_matrices(model, E, sel)
        Ke = T.swapaxes(-1, -2) @ ke @ T                     # (c, m, 12, 12) global
        # Element k's upper entries (i = 6k + a <= j = 6k + b) fill the contiguous block
        # storage[p, 6k:6k+12, :] at t = u + a - b; blocks of one parity do not overlap.
        block = np.zeros(Ke.shape[:2] + (12, u + 1))
        block[:, :, pairs_b, u + pairs_a - pairs_b] = Ke[:, :, pairs_a, pairs_b]
        c = block.shape[0]
        storage[sel, :12 * m_even].reshape(c, m_even, 12, u + 1)[...] += block[:, 0::2]
        if m_odd:
            storage[sel, 6:6 + 12 * m_odd].reshape(c, m_odd, 12, u + 1)[...] += block[:, 1::2]
    for x in table.springs:
        _add_rows(band, u, x.dofs, x.c, np.broadcast_to(x.support.k, x.c.shape[:2]))
    if augment_rigid:
        diag = band[u].copy()
        for x in table.constraints:
            if isinstance(x.support, Rigid):
                _add_rows(band, u, x.dofs, x.c, _rho(diag, x.dofs, x.c))
    if clamp:
        _apply_clamp(band, u, table.clamped)
    return band


def _rho(diag: np.ndarray, dofs: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``(n, r)`` augmentation weights: the structure's diagonal stiffness along each row."""
    c2 = c**2
    return np.einsum("prI,pI->pr", c2, diag[:, dofs]) / np.maximum(c2.sum(-1) ** 2, _TINY)
