"""Batched direct-stiffness solver for chains of 3D frame elements: :func:`solve_chain`.

For ``n`` postures at once (the chain, its DOFs and units: :mod:`.model`), the solver
assembles the banded stiffness (:mod:`.assembly`), factors every posture in one LAPACK
call (:mod:`.banded`), solves ``K [u₀ G] = [f Bᵀ]`` for the loads and the multiplier
rows of the supports, finds the support forces from the condensed system
(:mod:`.contacts`), solves the postures that only their contacts hold on their own
(:mod:`.floating`), and recovers the element end forces and support reactions
(:class:`ChainSolution`).

*Failures.* A posture whose scaled Cholesky pivot falls below ``banded.PIVOT_RTOL`` (or
fails) is a mechanism: :class:`StructureError` names it. The equilibrium residual at every
free node is checked against ``RESIDUAL_RTOL`` because a nearly singular system can
return garbage silently; results are checked to be finite (:class:`NumericalError`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harsim_opt.errors import InputError, NumericalError, StructureError
from harsim_opt.fem.assembly import _assemble
from harsim_opt.fem.banded import _factor_postures, _scale_band, _solve_factored
from harsim_opt.fem.contacts import _condensed_forces
from harsim_opt.fem.element import local_end_forces, shear_modulus
from harsim_opt.fem.floating import _floating_posture
from harsim_opt.fem.model import _DOF, _TINY, ChainModel, _as_modulus, _frozen
from harsim_opt.fem.support_table import _dense_rows, _prepare_supports, _Rows
from harsim_opt.fem.supports import Contact

__all__ = ["RESIDUAL_RTOL", "ChainSolution", "SupportReaction", "solve_chain"]

#: Largest allowed equilibrium residual at the free nodes, relative to the largest
#: nodal force or moment of the posture.
RESIDUAL_RTOL = 1e-8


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
    if r:
        nu, active = _condensed_forces(B, G, u0, table, ~bad, qp_solver)
        uv = u0 + np.einsum("pDr,pr->pD", G, nu)
        base = _assemble(model, E, table) if bad.any() else None   # unscaled, rare path
        for p in np.flatnonzero(bad):
            uv[p], nu[p], active[p] = _floating_posture(base[:, p, :], u, fv[p], B[p], table,
                                                        p, qp_solver)
    else:
        nu, active, uv = np.zeros((n, 0)), np.zeros((n, 0), dtype=bool), u0.copy()
    return _finish(model, E, f, table, uv.reshape(n, N, _DOF), nu, active)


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


def _posture_list(idx) -> str:
    idx = list(np.atleast_1d(idx))
    shown = ", ".join(str(int(i)) for i in idx[:10])
    return shown + (f" ... ({len(idx)} in all)" if len(idx) > 10 else "")
