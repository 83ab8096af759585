"""Batched direct-stiffness solver for chains of 3D frame elements.

A chain has nodes ``0 ... N-1`` and elements ``k = 0 ... N-2``, element ``k`` joining
node ``k`` to node ``k + 1`` (the spine: node 0 is L5/S1, clamped at the sacrum). Each
node has six DOFs in the global frame, ``ux uy uz rx ry rz`` (m and rad). Everything is
batched over ``n`` postures that share the topology and the supports' shapes.

Method
------
*Assembly.* A chain's global stiffness matrix ``K`` is banded with half-bandwidth 11
(an element couples DOFs ``6k ... 6k + 11``); supports whose rows span several nodes
widen it to ``6 (span) + 5``. The ``n`` postures are stacked block-diagonally, which is
still banded, so one LAPACK banded Cholesky (``scipy.linalg.cholesky_banded``, the
factor of ``solveh_banded``) and one multi-right-hand-side banded solve handle every
posture. Storage is the upper form of ``solveh_banded``: ``ab[u + i - j, j] = K[i, j]``.
Clamped DOFs are replaced by identity rows and columns (zero right-hand side), which
removes them while keeping the band. ``K`` is scaled symmetrically to a unit diagonal
before factoring, so that the Cholesky pivots measure how close each posture is to a
mechanism.

*Constraints.* Rigid rows ``B_E u = 0`` and contacts ``C u >= -gap`` enter through
Lagrange multipliers ``ν`` (the support forces, acting on the structure as ``Bᵀν``):
``K u = f + Bᵀν``. With ``G = K⁻¹Bᵀ`` (the same banded solve, one column per row),
``u = K⁻¹f + Gν`` and the row values are ``B u = B K⁻¹ f + W ν`` with the Delassus
operator ``W = B K⁻¹ Bᵀ`` (a few rows, so tiny). Equality rows and active contacts are
then solved exactly by this Schur complement, never by penalties.

*Unilateral contacts* make the convex QP ``min ½uᵀKu - fᵀu`` s.t. ``B_E u = 0``,
``C u >= -gap``. We solve its condensed (dual) form in the support forces only::

    min_ν ½ νᵀ W̃ ν + q̃ᵀν   s.t.  λ = ν_contacts >= 0,
    W̃ = W + diag(1/k_cushion),   q̃ = B K⁻¹ f + gap,

rather than the primal, because it has as many variables as rows (a handful, against
``6N = 150``), a dense tiny Hessian whose sparsity pattern never changes (one OSQP object
serves every posture through ``update``), its slack ``s = W̃ν + q̃`` is exactly the contact
gap, and a compliant cushion is just ``1/k`` on the diagonal. Every posture first gets two
batched, exact candidates, all contacts open and all contacts closed; only the postures
that neither solves go through the QP one by one. OSQP (ADMM) is not exact, so its answer
only identifies the active set; that equality system is re-solved exactly and checked
(``λ >= 0``, gaps ``>= 0``, both within ``ACTIVE_SET_RTOL`` relative); a capped
primal-dual active-set loop repairs a wrong guess, and failure to converge raises
:class:`NumericalError` naming the posture. OSQP's own polishing is switched off: the
exact re-solve is a polish, and OSQP 1.x prints an unguarded "Polishing not needed" line
on every solve without active bounds (osqp/osqp issue #785).

*Sticking contacts.* A contact's tangential rows (friction without slip) have free-sign
multipliers like rigid rows but belong to the active set only while their contact's
normal row does (``_SupportTable.tie``); the QP guesses the frictionless normal contacts,
and the exact active-set loop carries the tangential rows along with their contacts.
Sticking is not a convex law, and a posture may have no consistent set (holding a
contact's tangential rows pulls its normal row open; releasing it lets it penetrate):
its contacts then slide (their tangential rows stay inactive), which the reactions'
``active`` flags show.

*Rigid rows and floating chains.* When no clamp holds the chain (the lower body),
``K`` alone is singular. Each rigid row is then also added as ``ρ c cᵀ`` (``ρ`` of the
order of the structure's stiffness along ``c``): since ``c·u = 0`` holds at the solution
this changes nothing in the equations (an exact augmented-Lagrangian form, not a
penalty) but makes ``K`` definite whenever the rigid rows fix the rigid-body modes. A
posture that still needs its contacts to be stable is solved on its own: OSQP on the
primal QP gives the active set, and each active-set step factors ``K`` augmented with the
active rows in the same way.

*Failures.* A posture whose scaled Cholesky pivot falls below ``PIVOT_RTOL`` (or fails)
is a mechanism: :class:`StructureError` names it. The equilibrium residual at every
free node is checked against ``RESIDUAL_RTOL`` because a nearly singular system can
return garbage silently; results are checked to be finite (:class:`NumericalError`).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from harsim_opt.constants import POISSON_SPINE
from harsim_opt.errors import InputError, NumericalError, StructureError
from harsim_opt.fem.element import (
    local_end_forces,
    local_stiffness,
    shear_modulus,
    transformation,
)
from harsim_opt.fem.supports import Clamp, Contact, Rigid, Spring

__all__ = [
    "ACTIVE_SET_MAX_ITER",
    "ACTIVE_SET_RTOL",
    "PIVOT_RTOL",
    "RESIDUAL_RTOL",
    "BandedStiffness",
    "ChainModel",
    "ChainSolution",
    "SupportReaction",
    "assemble_stiffness",
    "element_axes",
    "solve_chain",
]

log = logging.getLogger(__name__)

#: Tolerance of the frame check: local x along the element, orthonormal right-handed rows.
AXES_TOL = 1e-9
#: A posture is a mechanism when a Cholesky pivot of the unit-diagonal-scaled stiffness
#: falls below this (a stiffness below 1e-10 of the DOF's own would lose 10 digits).
PIVOT_RTOL = 1e-10
#: Largest allowed equilibrium residual at the free nodes, relative to the largest
#: nodal force or moment of the posture.
RESIDUAL_RTOL = 1e-8
#: Relative tolerance of the exact active-set checks: contact forces >= -tol, gaps >= -tol.
ACTIVE_SET_RTOL = 1e-11
#: Cap of the primal-dual active-set iterations per posture.
ACTIVE_SET_MAX_ITER = 50
#: OSQP settings for the active-set guess (tight: the default 1e-3 is far too loose).
OSQP_SETTINGS = dict(eps_abs=1e-10, eps_rel=1e-9, max_iter=20000, polishing=False,
                     warm_starting=True, verbose=False)
#: Postures per chunk when element matrices are built (bounds the memory).
_CHUNK = 512
_TINY = 1e-300
_HALF_BAND_ELEMENT = 11
_DOF = 6


# --------------------------------------------------------------------------- model

def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def element_axes(nodes, y_hint) -> np.ndarray:
    """Element frames of a chain from its nodes and a hint for the local ``y`` axis.

    Parameters
    ----------
    nodes : array_like
        ``(..., N, 3)`` node positions, m.
    y_hint : array_like
        ``(3,)``, ``(..., 3)`` or ``(..., N-1, 3)`` vectors roughly along each element's
        local ``y`` axis; only their part perpendicular to the element is used.

    Returns
    -------
    numpy.ndarray
        ``(..., N-1, 3, 3)`` rotation matrices whose rows are local ``x`` (node *i* to
        node *j*), ``y`` and ``z = x × y``.
    """
    x = np.asarray(nodes, dtype=float)
    d = np.diff(x, axis=-2)
    length = np.linalg.norm(d, axis=-1, keepdims=True)
    if np.any(length <= 0.0):
        raise InputError("nodes", "coincident nodes", "consecutive nodes must differ")
    ex = d / length
    hint = np.broadcast_to(np.asarray(y_hint, dtype=float), ex.shape)
    ey = hint - np.sum(hint * ex, axis=-1, keepdims=True) * ex
    ny = np.linalg.norm(ey, axis=-1, keepdims=True)
    if np.any(ny <= 1e-9 * np.linalg.norm(hint, axis=-1, keepdims=True)):
        raise InputError("y_hint", "parallel to an element", "must not be along any element")
    ey = ey / ny
    ez = np.cross(ex, ey)
    return np.stack([ex, ey, ez], axis=-2)


@dataclass(frozen=True, eq=False)
class ChainModel:
    """Geometry and sections of a chain of frame elements, batched over postures.

    Parameters
    ----------
    nodes : array_like
        ``(n, N, 3)`` node positions in the global frame, m (``(N, 3)`` is one posture).
    axes : array_like
        ``(n, N-1, 3, 3)`` element frames: rows are the local ``x`` (the unit vector from
        node *k* to node *k + 1*), ``y`` and ``z`` (principal axes) in global
        coordinates, orthonormal and right-handed (checked to ``AXES_TOL``).
    A : array_like
        ``(N-1,)`` or ``(n, N-1)`` cross-sectional areas, m².
    Iy, Iz : array_like
        Second moments of area about local ``y`` and ``z``, same shapes, m⁴.
    J : array_like
        Torsion constants, same shapes, m⁴ (e.g. :func:`ellipse_torsion_constant`).
    nu : float
        Poisson's ratio, default :data:`POISSON_SPINE` (0.46, seed paper section 4).
    """

    nodes: np.ndarray
    axes: np.ndarray
    A: np.ndarray
    Iy: np.ndarray
    Iz: np.ndarray
    J: np.ndarray
    nu: float = POISSON_SPINE

    def __post_init__(self):
        nodes = np.asarray(self.nodes, dtype=float)
        if nodes.ndim == 2:
            nodes = nodes[None]
        if nodes.ndim != 3 or nodes.shape[-1] != 3 or nodes.shape[1] < 2 or nodes.shape[0] < 1:
            raise InputError("nodes.shape", nodes.shape, "must be (n, N, 3) with N >= 2")
        if not np.all(np.isfinite(nodes)):
            raise InputError("nodes", "non-finite values", "must be finite")
        n, N = nodes.shape[:2]
        m = N - 1
        axes = np.asarray(self.axes, dtype=float)
        if axes.ndim == 3:
            axes = axes[None]
        if axes.shape != (n, m, 3, 3):
            raise InputError("axes.shape", axes.shape, f"must be ({n}, {m}, 3, 3)")
        if not np.all(np.isfinite(axes)):
            raise InputError("axes", "non-finite values", "must be finite")
        d = np.diff(nodes, axis=1)
        length = np.linalg.norm(d, axis=-1)
        if np.any(length <= 0.0):
            p, k = np.argwhere(length <= 0.0)[0]
            raise InputError("nodes", f"posture {p}, element {k} has zero length",
                             "consecutive nodes must differ")
        ex = d / length[..., None]
        err_x = np.abs(axes[..., 0, :] - ex).max(axis=-1)
        if np.any(err_x > AXES_TOL):
            p, k = np.argwhere(err_x > AXES_TOL)[0]
            raise InputError(f"axes[{p}, {k}, 0]", axes[p, k, 0].tolist(),
                             f"must be the unit vector from node {k} to node {k + 1}, "
                             f"{ex[p, k].tolist()} (within {AXES_TOL})")
        ortho = np.abs(axes @ axes.swapaxes(-1, -2) - np.eye(3)).max(axis=(-2, -1))
        det = np.linalg.det(axes)
        bad = (ortho > AXES_TOL) | (det < 0.0)
        if np.any(bad):
            p, k = np.argwhere(bad)[0]
            raise InputError(f"axes[{p}, {k}]", axes[p, k].tolist(),
                             "rows must be orthonormal and right-handed (z = x × y)")
        object.__setattr__(self, "nodes", _frozen(nodes))
        object.__setattr__(self, "axes", _frozen(axes))
        for name in ("A", "Iy", "Iz", "J"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.shape not in ((m,), (n, m)) and not (v.ndim == 2 and v.shape == (1, m)):
                raise InputError(f"{name}.shape", v.shape, f"must be ({m},) or ({n}, {m})")
            if not np.all(np.isfinite(v)) or np.any(v <= 0.0):
                raise InputError(name, v.tolist(), "must be finite and > 0")
            object.__setattr__(self, name, _frozen(v))
        nu = float(self.nu)
        if not (np.isfinite(nu) and -1.0 < nu <= 0.5):
            raise InputError("nu", self.nu, "Poisson's ratio must lie in (-1, 0.5]")
        object.__setattr__(self, "nu", nu)
        object.__setattr__(self, "_lengths", _frozen(length))

    @property
    def n_postures(self) -> int:
        """Number of postures ``n``."""
        return self.nodes.shape[0]

    @property
    def n_nodes(self) -> int:
        """Number of nodes ``N``."""
        return self.nodes.shape[1]

    @property
    def n_elements(self) -> int:
        """Number of elements ``N - 1``."""
        return self.nodes.shape[1] - 1

    @property
    def n_dof(self) -> int:
        """DOFs of one posture, ``6 N``."""
        return _DOF * self.nodes.shape[1]

    @property
    def lengths(self) -> np.ndarray:
        """``(n, N-1)`` element lengths, m."""
        return self._lengths

    def section(self, name: str) -> np.ndarray:
        """``(n, N-1)`` section property ``A``, ``Iy``, ``Iz`` or ``J`` for every posture."""
        return np.broadcast_to(getattr(self, name), (self.n_postures, self.n_elements))

    def take(self, postures) -> ChainModel:
        """The model restricted to some postures (an index array or slice)."""
        sel = np.arange(self.n_postures)[postures]
        sel = np.atleast_1d(sel)

        def pick(v):
            return v if v.ndim == 1 else np.broadcast_to(v, (self.n_postures, v.shape[-1]))[sel]

        return ChainModel(self.nodes[sel], self.axes[sel], pick(self.A), pick(self.Iy),
                          pick(self.Iz), pick(self.J), self.nu)


def _element_matrices(model: ChainModel, E: np.ndarray, sel: slice):
    """Local ``ke`` and ``T`` of the elements of postures ``sel``: ``(c, m, 12, 12)`` each."""
    L = model.lengths[sel]
    Ec = E[sel][:, None]
    ke = local_stiffness(Ec, shear_modulus(Ec, model.nu), model.section("A")[sel],
                         model.section("Iy")[sel], model.section("Iz")[sel],
                         model.section("J")[sel], L)
    T = transformation(model.axes[sel])
    return ke, T


# --------------------------------------------------------------------------- supports

@dataclass(frozen=True, eq=False)
class _Rows:
    """One row support as dense blocks over its DOFs."""

    index: int                  # position in the user's support list
    support: object
    dofs: np.ndarray            # (kd,) global DOF indices within a posture
    c: np.ndarray               # (n, r, kd) coefficients, clamped DOFs zeroed
    c_full: np.ndarray          # (n, r, kd) as given


def _is_contact(kind: np.ndarray) -> np.ndarray:
    """True for the unilateral (normal) rows of contacts, rigid or cushioned."""
    return (kind == 1) | (kind == 2)


@dataclass
class _SupportTable:
    clamps: list                # (index, Clamp)
    clamped: np.ndarray         # (D,) bool
    springs: list               # _Rows with support Spring
    constraints: list           # _Rows with Rigid or Contact (the multiplier rows)
    kind: np.ndarray            # (r,) 0 rigid, 1 rigid contact, 2 compliant contact,
                                # 3 sticking (tangential row of a contact)
    tie: np.ndarray             # (r,) for a sticking row its contact's normal row, else -1
    gap: np.ndarray             # (n, r), 0 for rigid rows
    compliance: np.ndarray      # (n, r) 1/k of cushions, 0 elsewhere
    offsets: list               # start row of each constraint support
    bandwidth: int

    @property
    def n_rows(self) -> int:
        return self.kind.shape[0]

    @property
    def has_contacts(self) -> bool:
        return bool(np.any(self.kind > 0))

    @property
    def contact(self) -> np.ndarray:
        """``(r,)`` True for the unilateral (normal) contact rows."""
        return _is_contact(self.kind)


def _prepare_supports(supports, model: ChainModel) -> _SupportTable:
    n, N = model.n_postures, model.n_nodes
    D = model.n_dof
    if isinstance(supports, (Clamp, Spring, Rigid, Contact)):
        supports = (supports,)
    if not isinstance(supports, Sequence):
        supports = tuple(supports)
    clamps, springs, constraints = [], [], []
    clamped = np.zeros(D, dtype=bool)
    kinds, gaps, comps, offsets, ties = [], [], [], [], []
    bandwidth = _HALF_BAND_ELEMENT
    for i, s in enumerate(supports):
        if isinstance(s, Clamp):
            if s.node >= N:
                raise InputError(f"supports[{i}].node", s.node, f"must be < {N}")
            if clamped[_DOF * s.node]:
                raise InputError(f"supports[{i}].node", s.node, "that node is already clamped")
            clamps.append((i, s))
            clamped[_DOF * s.node:_DOF * s.node + _DOF] = True
            continue
        if not isinstance(s, (Spring, Rigid, Contact)):
            raise InputError(f"supports[{i}]", type(s).__name__,
                             "must be a Clamp, Spring, Rigid or Contact")
        if max(s.nodes) >= N:
            raise InputError(f"supports[{i}].node", s.node, f"node indices must be < {N}")
        b = s.coeffs.shape[0]
        if b not in (1, n):
            raise InputError(f"supports[{i}].rows.shape", s.coeffs.shape,
                             f"leading posture axis must be 1 or {n}")
        r = s.n_rows
        dofs = (_DOF * np.asarray(s.nodes)[:, None] + np.arange(_DOF)).ravel()
        c_full = np.broadcast_to(s.coeffs.reshape(b, r, -1), (n, r, dofs.size))
        span = int(dofs.max() - dofs.min())
        bandwidth = max(bandwidth, span)
        rows = _Rows(i, s, dofs, c_full, c_full)
        if isinstance(s, Spring):
            if s.k.shape[0] not in (1, n):
                raise InputError(f"supports[{i}].stiffness.shape", s.k.shape,
                                 f"leading posture axis must be 1 or {n}")
            springs.append(rows)
            continue
        per_row = [s.g, s.k] if isinstance(s, Contact) else []
        for v in per_row:
            if v is not None and v.shape[0] not in (1, n):
                raise InputError(f"supports[{i}] gap/stiffness shape", v.shape,
                                 f"leading posture axis must be 1 or {n}")
        offset = sum(len(k) for k in kinds)
        offsets.append(offset)
        constraints.append(rows)
        if isinstance(s, Rigid):
            kinds.append(np.zeros(r, dtype=int))
            gaps.append(np.zeros((n, r)))
            comps.append(np.zeros((n, r)))
            ties.append(np.full(r, -1))
        else:
            m, t = s.n_normal, r - s.n_normal
            kinds.append(np.r_[np.full(m, 2 if s.compliant else 1), np.full(t, 3)].astype(int))
            gaps.append(np.c_[np.broadcast_to(s.g, (n, m)), np.zeros((n, t))])
            kt = s.tangential_stiffness
            comps.append(np.c_[np.zeros((n, m)) if not s.compliant
                               else 1.0 / np.broadcast_to(s.k, (n, m)),
                               np.full((n, t), 0.0 if kt is None else 1.0 / kt)])
            ties.append(np.r_[np.full(m, -1), np.full(t, offset)])
    # Zero the clamped DOFs of every row: they carry no displacement and their share of
    # a row force goes straight into the clamp.
    keep = ~clamped
    springs = [_Rows(x.index, x.support, x.dofs, x.c_full * keep[x.dofs], x.c_full)
               for x in springs]
    constraints = [_Rows(x.index, x.support, x.dofs, x.c_full * keep[x.dofs], x.c_full)
                   for x in constraints]
    for x in constraints:
        if np.any(np.all(x.c == 0.0, axis=-1)):
            raise InputError(f"supports[{x.index}]", type(x.support).__name__,
                             "a row acts only on clamped DOFs (it is redundant); remove it")
    kind = np.concatenate(kinds) if kinds else np.zeros(0, dtype=int)
    tie = np.concatenate(ties).astype(int) if ties else np.zeros(0, dtype=int)
    gap = np.concatenate(gaps, axis=1) if gaps else np.zeros((n, 0))
    comp = np.concatenate(comps, axis=1) if comps else np.zeros((n, 0))
    return _SupportTable(clamps, clamped, springs, constraints, kind, tie,
                         np.ascontiguousarray(gap), np.ascontiguousarray(comp), offsets,
                         bandwidth)


def _dense_rows(table: _SupportTable, n: int, D: int) -> np.ndarray:
    """``(n, r, D)`` multiplier rows over a posture's DOFs (clamped DOFs zeroed)."""
    B = np.zeros((n, table.n_rows, D))
    for x, off in zip(table.constraints, table.offsets, strict=True):
        r = x.c.shape[1]
        B[:, off:off + r, x.dofs] = x.c
    return B


# --------------------------------------------------------------------------- assembly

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


def _as_modulus(E, n: int) -> np.ndarray:
    Ea = np.asarray(E, dtype=float)
    if Ea.ndim == 0:
        Ea = np.full(n, float(Ea))
    if Ea.shape != (n,):
        raise InputError("E.shape", Ea.shape, f"must be scalar or ({n},)")
    if not np.all(np.isfinite(Ea)) or np.any(Ea <= 0.0):
        raise InputError("E", Ea.tolist() if n < 10 else "array", "must be finite and > 0 Pa")
    return Ea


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


def _apply_clamp(band: np.ndarray, u: int, clamped: np.ndarray):
    D = band.shape[-1]
    for j in np.flatnonzero(clamped):
        band[:, :, j] = 0.0                      # column j (rows i <= j)
        for t in range(u):                       # row j: entries (j, j + u - t)
            col = j + u - t
            if col < D:
                band[t, :, col] = 0.0
        band[u, :, j] = 1.0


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


# --------------------------------------------------------------------------- factor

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


def _posture_list(idx) -> str:
    idx = list(np.atleast_1d(idx))
    shown = ", ".join(str(int(i)) for i in idx[:10])
    return shown + (f" ... ({len(idx)} in all)" if len(idx) > 10 else "")


# --------------------------------------------------------------------------- contacts

class _CondensedQP:
    """The contact QP in the support forces, one OSQP object for every posture."""

    def __init__(self, r: int, lower: np.ndarray):
        self.r = r
        self.lower = lower
        self.iu = np.triu_indices(r)
        self.solver = None

    def solve(self, Wt: np.ndarray, qt: np.ndarray) -> np.ndarray | None:
        import osqp

        d = np.sqrt(np.maximum(np.diag(Wt), _TINY))
        P = Wt / np.outer(d, d)
        q = qt / d
        if self.solver is None:
            rows, cols = self.iu
            order = np.lexsort((rows, cols))
            self._order = order
            pattern = sp.csc_matrix((np.ones(len(rows)), (rows[order], cols[order])),
                                    shape=(self.r, self.r))
            self.solver = osqp.OSQP()
            self.solver.setup(pattern, q, sp.identity(self.r, format="csc"), self.lower,
                              np.full(self.r, np.inf), **OSQP_SETTINGS)
        Px = P[self.iu][self._order]
        self.solver.update(Px=Px, q=q)
        res = self.solver.solve(raise_error=False)
        if res.info.status_val not in (osqp.SolverStatus.OSQP_SOLVED,
                                       osqp.SolverStatus.OSQP_SOLVED_INACCURATE):
            log.debug("OSQP status %s on the contact QP", res.info.status)
            return None
        return res.x / d


class _Mechanism(Exception):
    """Raised by an equality solve whose active set leaves the structure a mechanism."""


def _tied(active: np.ndarray, tie: np.ndarray) -> np.ndarray:
    """``active`` with every sticking row following its contact's normal row (``tie``
    < 0: a row not tied, left as it is)."""
    out = active.copy()
    t = tie >= 0
    out[t] = active[tie[t]]
    return out


def _active_set(solve_active, kind: np.ndarray, tie: np.ndarray, active0: np.ndarray,
                posture: int):
    """Primal-dual active-set loop on exact equality solves.

    ``solve_active(active) -> (nu (r,), s (r,), extra)`` for ``active (r,)`` bool over all
    rows (rigid rows always True, sticking rows as their contact, see ``tie``), ``s`` the
    row slacks (gaps); it raises ``_Mechanism`` when that active set cannot hold the
    structure. The full primal-dual update (every violated row at once,
    Hintermüller-Ito-Kunisch) falls back to flipping the single most violated row on
    cycling or when the update leaves a mechanism. Returns ``(nu, s, extra, active)`` of
    the converged set.
    """
    contact = _is_contact(kind)
    active = _tied(active0 | (kind == 0), tie)
    seen: set[bytes] = set()
    f_scale = s_scale = _TINY
    prev = None                  # (active, score) of the last solvable set
    single = False               # current set came from a single flip of ``prev``
    tried_closed = False
    for _ in range(ACTIVE_SET_MAX_ITER):
        try:
            nu, s, extra = solve_active(active)
        except _Mechanism:
            if prev is None:
                if not tried_closed and not active.all():
                    tried_closed = True          # start again with every contact closed
                    active = _tied(kind != 3, tie)  # (its sticking rows as the contacts)
                    continue
                raise StructureError(f"posture {posture}: the structure is a mechanism even "
                                     "with its contacts closed") from None
            if single:
                raise StructureError(
                    f"posture {posture}: no equilibrium: the loads lift the structure off its "
                    "contacts and leave a mechanism") from None
            active = _tied(_flip_worst(*prev), tie)
            single = True
            continue
        f_scale = max(f_scale, np.abs(nu).max(initial=0.0))
        s_scale = max(s_scale, np.abs(s).max(initial=0.0))
        lam_viol = contact & active & (nu < -ACTIVE_SET_RTOL * f_scale)
        gap_viol = contact & ~active & (s < -ACTIVE_SET_RTOL * s_scale)
        if not (lam_viol.any() or gap_viol.any()):
            return nu, s, extra, active
        score = np.where(lam_viol, -nu / f_scale, 0.0) + np.where(gap_viol, -s / s_scale, 0.0)
        prev = (active, score)
        single = False
        seen.add(active.tobytes())
        proposal = active.copy()
        proposal[lam_viol] = False
        proposal[gap_viol] = True
        proposal = _tied(proposal, tie)
        if proposal.tobytes() in seen:
            # Cycling: flip only the most violated row (Murty's rule, finite for W ≻ 0).
            proposal = _tied(_flip_worst(active, score), tie)
            if proposal.tobytes() in seen and np.any(tie >= 0):
                # sticking (not convex): no consistent set is reached from this start
                raise NumericalError(f"posture {posture}: the sticking active set cycles")
        active = proposal
    raise NumericalError(f"posture {posture}: the contact active set did not converge in "
                         f"{ACTIVE_SET_MAX_ITER} iterations")


def _active_set_or_slip(solve_active, kind: np.ndarray, tie: np.ndarray, active0: np.ndarray,
                        posture: int):
    """:func:`_active_set` with sticking rows tied to their contacts.

    Sticking is not a convex law: holding a contact's tangential rows can pull its
    normal row open, and opening it let it penetrate, so a posture may have several
    consistent sets or none, and which one the loop finds depends on where it starts.
    To make the answer one, whatever ``active0`` (the route's guess) was, it starts from
    the contacts of the frictionless solution (unique: a convex QP), then, failing that,
    with every contact closed. When neither gives a consistent set the contacts slide:
    the frictionless solution (tangential rows inactive) is returned. A structure that
    only friction holds (frictionless, a mechanism) starts with every contact closed."""
    if not np.any(tie >= 0):
        return _active_set(solve_active, kind, tie, active0, posture)
    contact = _is_contact(kind)
    try:
        sliding = _active_set(solve_active, kind, np.where(tie >= 0, -2, tie), active0,
                              posture)
        starts = (sliding[3] & contact, contact.copy())
    except StructureError:
        sliding, starts = None, (contact.copy(),)
    for start in starts:
        try:
            return _active_set(solve_active, kind, tie, start, posture)
        except NumericalError:
            continue
    if sliding is None:
        raise NumericalError(f"posture {posture}: no consistent set of sticking contacts, "
                             "and without friction the structure is a mechanism")
    return sliding


def _flip_worst(active: np.ndarray, score: np.ndarray) -> np.ndarray:
    out = active.copy()
    i = int(np.argmax(score))
    out[i] = not out[i]
    return out


def _condensed_active(Wt: np.ndarray, qt: np.ndarray, posture: int):
    """``solve_active`` on the condensed system ``s = W̃ν + q̃``."""

    def solve_active(active):
        nu = np.zeros(qt.shape)
        a = np.flatnonzero(active)
        if a.size:
            try:
                cf = sla.cho_factor(Wt[np.ix_(a, a)], check_finite=False)
            except np.linalg.LinAlgError:
                raise StructureError(
                    f"posture {posture}: the active support rows are linearly dependent "
                    "(redundant constraints); their forces are not unique") from None
            nu[a] = -sla.cho_solve(cf, qt[a], check_finite=False)
        return nu, Wt @ nu + qt, None

    return solve_active


# --------------------------------------------------------------------------- solutions

@dataclass(frozen=True, eq=False)
class SupportReaction:
    """What one support does to the chain.

    Attributes
    ----------
    support : Clamp, Spring, Rigid or Contact
        The support as given.
    values : numpy.ndarray
        ``(n, r)`` row forces, positive along ``+c`` on the structure (N for rows
        measuring a displacement, N·m for rotation rows): Spring ``-k c·u``, Rigid the
        multiplier, Contact ``λ >= 0``. For a Clamp, ``(n, 6)`` the wrench the clamp
        exerts on its node, global ``Fx Fy Fz Mx My Mz`` (N, N·m).
    nodal : numpy.ndarray
        ``(n, N, 6)`` the equivalent nodal wrenches on the structure (global, N and N·m).
    row_displacements : numpy.ndarray
        ``(n, r)`` ``c·u`` (m or rad); zero for a clamp.
    active : numpy.ndarray or None
        ``(n, r)`` True where a contact's row is in the final active set: its normal row
        where the contact is closed, its tangential rows where it also sticks (a closed
        contact whose tangential rows are not active slides); None for other supports.
    """

    support: object
    values: np.ndarray
    nodal: np.ndarray
    row_displacements: np.ndarray
    active: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class ChainSolution:
    """Solution of a chain for every posture.

    Attributes
    ----------
    displacements : numpy.ndarray
        ``(n, N, 6)`` nodal displacements and rotations, global ``ux uy uz rx ry rz``
        (m, rad).
    end_forces : numpy.ndarray
        ``(n, N-1, 2, 6)`` element end forces in each element's local frame, *i* end then
        *j* end, ``Fx Fy Fz Mx My Mz`` (N, N·m): the forces the nodes exert on the
        element, ``f = ke T d`` (McGuire). ``end_forces[..., 0, 0] < 0`` is compression.
    support_reactions : tuple of SupportReaction
        One per support, in the order given.
    nodal_loads : numpy.ndarray
        ``(n, N, 6)`` applied global nodal forces and moments (N, N·m).
    E : numpy.ndarray
        ``(n,)`` Young's modulus used, Pa.
    """

    displacements: np.ndarray
    end_forces: np.ndarray
    support_reactions: tuple
    nodal_loads: np.ndarray
    E: np.ndarray

    def internal_forces(self) -> np.ndarray:
        """``(n, N-1, 6)`` the force and moment the part below each element exerts on it.

        The *i*-end forces, local frame (N, N·m): for a chain clamped at node 0 with no
        other support, minus the resultant of all loads above the element, moments about
        its lower node.
        """
        return self.end_forces[:, :, 0, :]


def _validate_loads(loads, model: ChainModel) -> np.ndarray:
    f = np.asarray(loads, dtype=float)
    shape = (model.n_postures, model.n_nodes, _DOF)
    try:
        f = np.broadcast_to(f, shape)
    except ValueError:
        raise InputError("loads.shape", f.shape, f"must broadcast to {shape}") from None
    if not np.all(np.isfinite(f)):
        bad = np.argwhere(~np.isfinite(f))[0]
        raise InputError("loads", f"non-finite value at posture {bad[0]}, node {bad[1]}",
                         "must be finite (N, N·m)")
    return np.array(f)


def solve_chain(model: ChainModel, E, loads, supports=(), *, qp_solver: str = "osqp"
                ) -> ChainSolution:
    """Displacements, element end forces and support reactions of a chain.

    Parameters
    ----------
    model : ChainModel
        Geometry and sections, ``n`` postures.
    E : float or array_like
        Young's modulus, scalar or ``(n,)``, Pa. Every element stiffness scales with it;
        spring and cushion stiffnesses do not.
    loads : array_like
        ``(n, N, 6)`` (or broadcastable) applied global nodal forces and moments,
        ``Fx Fy Fz Mx My Mz`` (N, N·m).
    supports : sequence of Clamp, Spring, Rigid, Contact
        Boundary conditions; see :mod:`harsim_opt.fem.supports` for the row convention.
    qp_solver : {"osqp", "active-set"}
        How the contact active set is first guessed for postures whose contacts close:
        OSQP on the condensed QP (default), or the primal-dual active-set loop started
        from the contact-free solution. Either way the answer is the exact solution of
        the final active set.

    Returns
    -------
    ChainSolution

    Raises
    ------
    InputError
        Bad shapes, non-finite loads, non-positive E.
    StructureError
        A posture is a mechanism (unsupported rigid-body or internal modes), or the active
        support rows are linearly dependent.
    NumericalError
        The contact active set did not converge, or a result is not finite.
    """
    if qp_solver not in ("osqp", "active-set"):
        raise InputError("qp_solver", qp_solver, "must be 'osqp' or 'active-set'")
    n, N, D = model.n_postures, model.n_nodes, model.n_dof
    E = _as_modulus(E, n)
    f = _validate_loads(loads, model)
    table = _prepare_supports(supports, model)
    u = table.bandwidth
    r = table.n_rows

    def build():
        band = _assemble(model, E, table)
        return band, _scale_band(band, u)

    band, s = build()
    factor, bad = _factor_postures(band, u, rebuild=lambda: build()[0])
    del band
    if bad.any() and not table.has_contacts:
        raise StructureError(
            f"posture(s) {_posture_list(np.flatnonzero(bad))}: the structure is a mechanism "
            "(its supports do not fix every rigid-body mode); add a clamp or supports")

    fv = f.reshape(n, D).copy()
    fv[:, table.clamped] = 0.0
    B = _dense_rows(table, n, D)
    X = _solve_factored(factor, s, np.concatenate([fv[..., None], B.swapaxes(1, 2)], axis=2))
    del factor
    u0, G = X[..., 0], X[..., 1:]
    nu = np.zeros((n, r))
    active = np.zeros((n, r), dtype=bool)
    active[:, table.kind == 0] = True
    uv = u0.copy()
    if r:
        W = B @ G
        Wt = W + np.einsum("pr,rs->prs", table.compliance, np.eye(r))
        qt = np.einsum("prD,pD->pr", B, u0) + table.gap
        good = ~bad
        nu[good] = _rigid_only(Wt[good], qt[good], table.kind, np.flatnonzero(good))
        todo = good & ~_complementary(Wt, qt, nu, table.kind, active)
        contact = table.contact
        if todo.any() and not np.any(table.kind == 3):
            # Second batched candidate: every contact closed (e.g. a pressed backrest).
            # Not with sticking rows: their answer must come from the frictionless
            # solution's contacts (see _active_set_or_slip), whatever the batch.
            idx = np.flatnonzero(todo)
            closed = _closed_candidate(Wt[idx], qt[idx])
            if closed is not None:
                all_active = np.ones((idx.size, r), dtype=bool)
                ok = _complementary(Wt[idx], qt[idx], closed, table.kind, all_active)
                nu[idx[ok]] = closed[ok]
                active[np.ix_(idx[ok], table.kind > 0)] = True
                todo[idx[ok]] = False
        if todo.any():
            # The QP guesses the normal contacts of the frictionless problem (sticking
            # rows left out); the exact active-set loop then adds them to closed contacts.
            keep = np.flatnonzero(table.kind != 3)
            qp = _CondensedQP(keep.size, np.where(contact[keep], 0.0, -np.inf)) \
                if qp_solver == "osqp" else None
            for p in np.flatnonzero(todo):
                guess = np.zeros(r, dtype=bool)
                if qp is not None:
                    x = qp.solve(Wt[p][np.ix_(keep, keep)], qt[p][keep])
                    if x is not None:
                        guess[keep] = x > 1e-6 * max(np.abs(x).max(), _TINY)
                else:
                    guess = (np.einsum("rs,s->r", Wt[p], nu[p]) + qt[p]) < 0.0
                guess &= contact
                nu[p], _, _, active[p] = _active_set_or_slip(
                    _condensed_active(Wt[p], qt[p], p), table.kind, table.tie, guess, p)
        uv = u0 + np.einsum("pDr,pr->pD", G, nu)
        base = _assemble(model, E, table) if bad.any() else None   # unscaled, rare path
        for p in np.flatnonzero(bad):
            uv[p], nu[p], active[p] = _floating_posture(base[:, p, :], u, fv[p], B[p], table,
                                                        p, qp_solver)
    return _finish(model, E, f, table, uv.reshape(n, N, _DOF), nu, active)


def _complementary(Wt, qt, nu, kind, active) -> np.ndarray:
    """``(n,)`` True where ``nu`` solves the contact conditions: open gaps >= 0, forces >= 0."""
    slack = np.einsum("prs,ps->pr", Wt, nu) + qt
    s_scale = np.maximum(np.abs(slack).max(axis=1, initial=0.0),
                         np.abs(qt).max(axis=1, initial=0.0))
    f_scale = np.maximum(np.abs(nu).max(axis=1, initial=0.0), _TINY)
    contact = _is_contact(kind)
    gap_ok = slack >= -ACTIVE_SET_RTOL * s_scale[:, None]
    force_ok = nu >= -ACTIVE_SET_RTOL * f_scale[:, None]
    ok = np.where(active, force_ok, gap_ok) | ~contact
    return ok.all(axis=1)


def _closed_candidate(Wt: np.ndarray, qt: np.ndarray) -> np.ndarray | None:
    """Multipliers with every row active, batched; None if some ``W̃`` is singular."""
    try:
        L = np.linalg.cholesky(Wt)
    except np.linalg.LinAlgError:
        return None
    y = np.linalg.solve(L, -qt[..., None])
    return np.linalg.solve(L.swapaxes(-1, -2), y)[..., 0]


def _rigid_only(Wt: np.ndarray, qt: np.ndarray, kind: np.ndarray, postures: np.ndarray
                ) -> np.ndarray:
    """Multipliers with every contact open: batched solve on the rigid rows."""
    nu = np.zeros(qt.shape)
    e = np.flatnonzero(kind == 0)
    if e.size == 0 or qt.shape[0] == 0:
        return nu
    Wee = Wt[:, e[:, None], e[None, :]]
    try:
        L = np.linalg.cholesky(Wee)
    except np.linalg.LinAlgError:
        for i, p in enumerate(postures):
            try:
                np.linalg.cholesky(Wee[i])
            except np.linalg.LinAlgError:
                raise StructureError(
                    f"posture {p}: the rigid support rows are linearly dependent (redundant "
                    "constraints); their forces are not unique") from None
        raise
    y = np.linalg.solve(L, -qt[:, e, None])
    nu[:, e] = np.linalg.solve(L.swapaxes(-1, -2), y)[..., 0]
    return nu


def _floating_posture(base_p, u, f_p, B_p, table, p, qp_solver):
    """A posture that needs its contacts to be stable: primal QP guess, exact active set."""
    D = base_p.shape[-1]
    kind, gap, comp = table.kind, table.gap[p], table.compliance[p]
    r = kind.size
    # rows held exactly (rigid contacts and rigid sticking rows) and springs while active
    # (cushions and compliant sticking rows)
    hard = (kind == 1) | ((kind == 3) & (comp == 0.0))
    soft = (kind == 2) | ((kind == 3) & (comp > 0.0))
    diag = base_p[u]
    rho = _rho(diag[None], np.arange(D), B_p[None])[0]
    # First check that the structure is not a mechanism even with every contact closed.
    full = base_p.copy()[:, None, :]
    _add_rows(full, u, np.arange(D), B_p[None, hard], rho[None, hard])
    if soft.any():
        _add_rows(full, u, np.arange(D), B_p[None, soft], 1.0 / comp[None, soft])
    _scale_band(full, u)
    _, bad = _factor_postures(full, u)
    if bad[0]:
        raise StructureError(f"posture {p}: the structure is a mechanism even with every "
                             "contact closed (its supports do not fix every rigid-body mode)")

    def solve_active(active):
        a_hard = active & hard
        a_soft = active & soft
        Kp = base_p.copy()[:, None, :]
        rhs = f_p.copy()
        if a_hard.any():
            _add_rows(Kp, u, np.arange(D), B_p[None, a_hard], rho[None, a_hard])
            rhs -= (rho[a_hard] * gap[a_hard]) @ B_p[a_hard]
        if a_soft.any():
            ks = 1.0 / comp[a_soft]
            _add_rows(Kp, u, np.arange(D), B_p[None, a_soft], ks[None])
            rhs -= (ks * gap[a_soft]) @ B_p[a_soft]
        sc = _scale_band(Kp, u)
        fac, badp = _factor_postures(Kp, u)
        if badp[0]:
            raise _Mechanism
        h = np.flatnonzero(active & ~soft)
        Xp = _solve_factored(fac, sc, np.concatenate([rhs[:, None], B_p[h].T], axis=1)[None])
        Xp = Xp[0]
        x0, Gh = Xp[:, 0], Xp[:, 1:]
        nu = np.zeros(r)
        if h.size:
            Wh = B_p[h] @ Gh
            try:
                nu[h] = sla.solve(Wh, -(gap[h] + B_p[h] @ x0), assume_a="pos")
            except np.linalg.LinAlgError:
                raise StructureError(f"posture {p}: the active support rows are linearly "
                                     "dependent (redundant constraints)") from None
        uu = x0 + Gh @ nu[h]
        if a_soft.any():
            nu[a_soft] = -(B_p[a_soft] @ uu + gap[a_soft]) / comp[a_soft]
        slack = B_p @ uu + gap + comp * nu
        return nu, slack, uu

    guess = np.zeros(r, dtype=bool)
    if qp_solver == "osqp":
        guess = _primal_guess(base_p, u, f_p, B_p, kind, gap, comp)
    nu, _, uu, active = _active_set_or_slip(solve_active, kind, table.tie, guess, p)
    return uu, nu, active


def _primal_guess(base_p, u, f_p, B_p, kind, gap, comp) -> np.ndarray:
    """Active contacts from OSQP on the primal QP (floating postures only)."""
    import osqp

    D = base_p.shape[-1]
    d = np.sqrt(base_p[u])
    t, j = np.nonzero(np.ones_like(base_p, dtype=bool))
    i = j - (u - t)
    ok = i >= 0
    vals = base_p[t[ok], j[ok]] / (d[i[ok]] * d[j[ok]])
    soft = np.flatnonzero(kind == 2)
    ns = soft.size
    nv = D + ns
    P = sp.coo_matrix((vals, (i[ok], j[ok])), shape=(nv, nv)).tolil()
    for a, row in enumerate(soft):
        P[D + a, D + a] = 1.0 / comp[row]
    P = sp.triu(P.tocsc(), format="csc")
    q = np.concatenate([-f_p / d, np.zeros(ns)])
    A = np.zeros((kind.size, nv))
    A[:, :D] = B_p / d
    for a, row in enumerate(soft):
        A[row, D + a] = 1.0
    lower = np.where(kind == 0, 0.0, np.where(kind == 3, -np.inf, -gap))
    upper = np.where(kind == 0, 0.0, np.inf)
    solver = osqp.OSQP()
    solver.setup(P, q, sp.csc_matrix(A), lower, upper, **OSQP_SETTINGS)
    res = solver.solve(raise_error=False)
    if res.info.status_val not in (osqp.SolverStatus.OSQP_SOLVED,
                                   osqp.SolverStatus.OSQP_SOLVED_INACCURATE):
        return np.zeros(kind.size, dtype=bool)
    lam = -res.y
    return _is_contact(kind) & (lam > 1e-6 * max(np.abs(lam).max(), _TINY))


def _finish(model, E, f, table, disp, nu, active) -> ChainSolution:
    """End forces, reactions, equilibrium residual and finiteness checks."""
    n, N, m = model.n_postures, model.n_nodes, model.n_elements
    d = np.concatenate([disp[:, :-1], disp[:, 1:]], axis=-1)        # (n, m, 12) global
    R = model.axes
    # d_local = T d and global forces Tᵀ f, applied by 3-blocks (T = diag(R, R, R, R)).
    d_local = (R[:, :, None] @ d.reshape(n, m, 4, 3, 1)).reshape(n, m, 12)
    end = local_end_forces(E[:, None], shear_modulus(E, model.nu)[:, None],
                           model.section("A"), model.section("Iy"), model.section("Iz"),
                           model.section("J"), model.lengths, d_local)
    fg = (R.swapaxes(-1, -2)[:, :, None] @ end.reshape(n, m, 4, 3, 1)).reshape(n, m, 12)
    internal = np.zeros((n, N, _DOF))
    internal[:, :-1] += fg[..., :6]
    internal[:, 1:] += fg[..., 6:]
    uflat = disp.reshape(n, -1)

    reactions: list = [None] * (len(table.clamps) + len(table.springs) + len(table.constraints))
    supported = np.zeros((n, N, _DOF))
    for x in table.springs:
        cu = np.einsum("prI,pI->pr", x.c_full, uflat[:, x.dofs])
        val = -np.broadcast_to(x.support.k, cu.shape) * cu
        reactions[x.index] = _row_reaction(x, val, cu, None, n, N)
        supported += reactions[x.index].nodal
    for x, off in zip(table.constraints, table.offsets, strict=True):
        rr = x.c.shape[1]
        cu = np.einsum("prI,pI->pr", x.c_full, uflat[:, x.dofs])
        act = active[:, off:off + rr].copy() if isinstance(x.support, Contact) else None
        reactions[x.index] = _row_reaction(x, nu[:, off:off + rr].copy(), cu, act, n, N)
        supported += reactions[x.index].nodal
    residual = internal - f - supported
    clamp_nodes = [c.node for _, c in table.clamps]
    for i, c in table.clamps:
        wrench = residual[:, c.node].copy()
        nodal = np.zeros((n, N, _DOF))
        nodal[:, c.node] = wrench
        reactions[i] = SupportReaction(c, wrench, nodal, np.zeros((n, _DOF)))
    free = np.ones(N, dtype=bool)
    free[clamp_nodes] = False
    scale = np.maximum.reduce([np.abs(f).max(axis=(1, 2)), np.abs(internal).max(axis=(1, 2)),
                               np.abs(supported).max(axis=(1, 2)), np.full(n, _TINY)])
    rel = np.abs(residual[:, free]).max(axis=(1, 2), initial=0.0) / scale
    if not np.all(np.isfinite(rel)):
        raise NumericalError(f"posture(s) {_posture_list(np.flatnonzero(~np.isfinite(rel)))}:"
                             " the solution is not finite")
    if np.any(rel > RESIDUAL_RTOL):
        badp = np.flatnonzero(rel > RESIDUAL_RTOL)
        raise StructureError(
            f"posture(s) {_posture_list(badp)}: equilibrium residual {rel[badp].max():.2e} "
            f"> {RESIDUAL_RTOL:g} relative; the structure is a mechanism or too ill-conditioned")
    for name, arr in (("displacements", disp), ("end forces", end)):
        if not np.all(np.isfinite(arr)):
            raise NumericalError(f"{name} are not finite")
    return ChainSolution(_frozen(disp), _frozen(end.reshape(n, m, 2, _DOF)), tuple(reactions),
                         _frozen(f), _frozen(E))


def _row_reaction(x: _Rows, values, cu, act, n, N) -> SupportReaction:
    nodal = np.zeros((n, N * _DOF))
    nodal[:, x.dofs] = np.einsum("pr,prI->pI", values, x.c_full)
    return SupportReaction(x.support, _frozen(values), _frozen(nodal.reshape(n, N, _DOF)),
                           _frozen(cu), None if act is None else act)
