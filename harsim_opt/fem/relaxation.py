"""Relaxation of the effective Young's modulus (seed paper, section 4 and Figure 1).

HARSIM "gradually reduced the magnitude of E from an initial value of 1 GPa to that for
which a maximum linear deformation of 0.0005 m or a maximum angular deformation of
0.0085 rad is reached at any of the column nodes". The linear (angular) deformation of a
node is taken here as the Euclidean norm of its displacement (rotation) vector, which
does not depend on the frame.

Closed form
-----------
When every stiffness of the model scales with ``E`` (no :class:`Spring`, contacts rigid
and touching, ``gap = 0``, their sticking rows rigid), ``K(E) = E K₁`` and every
displacement scales as ``1/E`` while the forces do not change (the contact active set
included). One solve at ``E0`` then gives the relaxed modulus exactly::

    E* = E0 · max(max|u| / max_disp, max|θ| / max_rot).

Root finding
------------
Springs, cushions and contact shear springs of their own stiffness (or contact gaps)
break the scaling. The
deformation ratio ``φ(E) = max(max|u|/max_disp, max|θ|/max_rot)`` is then followed
like the paper's procedure: ``E`` is reduced from ``E0`` in steps of ``SCAN_FACTOR``
until ``φ >= 1`` (so the first crossing below ``E0`` is found, not just any root), and
the crossing is refined by a root finder on ``log φ(log E)``. The default refinement is
a bracketing Illinois (regula falsi) iteration run on all postures at once, one batched
solve per iteration; ``method="brentq"`` runs :func:`scipy.optimize.brentq` posture by
posture instead (slower, kept as a reference).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from harsim_opt.constants import E_START, RELAX_MAX_DISPLACEMENT, RELAX_MAX_ROTATION
from harsim_opt.errors import InputError, NumericalError
from harsim_opt.fem.chain import ChainSolution, solve_chain
from harsim_opt.fem.model import ChainModel
from harsim_opt.fem.supports import Contact, Spring, take_postures

__all__ = ["BINDINGS", "Relaxation", "deformation", "relax_modulus"]

#: Values of :attr:`Relaxation.binding`.
BINDINGS: tuple[str, ...] = ("displacement", "rotation", "start", "floor")
#: Reduction factor of E per step of the downward scan (root-finding route).
SCAN_FACTOR = 4.0
#: Default floor of E relative to E0: below it the limits count as never reached.
E_FLOOR_RATIO = 1e-9
#: Relative tolerance on the deformation ratio at the relaxed E (root-finding route).
RATIO_RTOL = 1e-10
#: Iteration cap of the batched Illinois refinement.
MAX_REFINE = 100


@dataclass(frozen=True, eq=False)
class Relaxation:
    """Result of :func:`relax_modulus`.

    Attributes
    ----------
    E : numpy.ndarray
        ``(n,)`` relaxed effective Young's modulus, Pa.
    binding : numpy.ndarray
        ``(n,)`` strings: ``'displacement'`` or ``'rotation'`` (that limit is met at
        ``E``, the other is not exceeded), ``'start'`` (``E0`` already reaches or exceeds
        a limit: ``E = E0``, no reduction), ``'floor'`` (no limit is reached for any
        ``E >= E_min``, e.g. an unloaded posture: ``E = E_min``).
    max_displacement : numpy.ndarray
        ``(n,)`` largest nodal displacement norm at ``E``, m.
    max_rotation : numpy.ndarray
        ``(n,)`` largest nodal rotation norm at ``E``, rad.
    solution : ChainSolution
        The chain solved at ``E``.
    closed_form : bool
        True when ``E`` came from the 1/E scaling, False from root finding.
    """

    E: np.ndarray
    binding: np.ndarray
    max_displacement: np.ndarray
    max_rotation: np.ndarray
    solution: ChainSolution
    closed_form: bool


def deformation(solution: ChainSolution) -> tuple[np.ndarray, np.ndarray]:
    """Largest nodal displacement (m) and rotation (rad) norms, each ``(n,)``."""
    d = solution.displacements
    return (np.linalg.norm(d[..., :3], axis=-1).max(axis=-1),
            np.linalg.norm(d[..., 3:], axis=-1).max(axis=-1))


def _scales_with_E(supports) -> bool:
    for s in supports:
        if isinstance(s, Spring):
            return False
        if isinstance(s, Contact) and (s.compliant or np.any(s.g != 0.0)
                                       or s.tangential_stiffness is not None):
            return False
    return True


def relax_modulus(model: ChainModel, loads, supports=(), *, E0: float = E_START,
                  max_disp: float = RELAX_MAX_DISPLACEMENT,
                  max_rot: float = RELAX_MAX_ROTATION, E_min: float | None = None,
                  method: str = "auto", qp_solver: str = "osqp") -> Relaxation:
    """Effective Young's modulus by the HARSIM relaxation rule, for every posture.

    Parameters
    ----------
    model : ChainModel
        The chain, ``n`` postures.
    loads : array_like
        ``(n, N, 6)`` global nodal forces and moments, N and N·m.
    supports : sequence
        Supports, as for :func:`solve_chain`.
    E0 : float
        Start value, Pa (1 GPa, seed paper).
    max_disp : float
        Largest allowed nodal displacement norm, m (0.0005 m).
    max_rot : float
        Largest allowed nodal rotation norm, rad (0.0085 rad).
    E_min : float, optional
        Floor of ``E``, Pa; default ``E0 · E_FLOOR_RATIO`` (1 Pa for 1 GPa).
    method : {"auto", "closed-form", "batched", "brentq"}
        ``auto`` uses the closed form when every stiffness scales with ``E`` and the
        batched root finder otherwise; ``closed-form`` insists on it (InputError if the
        model has springs, cushions, shear springs or gaps); ``brentq`` is the per-posture
        reference.
    qp_solver : str
        Passed to :func:`solve_chain`.

    Returns
    -------
    Relaxation
    """
    for name, v in (("E0", E0), ("max_disp", max_disp), ("max_rot", max_rot)):
        if not (np.isfinite(v) and v > 0.0):
            raise InputError(name, v, "must be finite and > 0")
    E_min = E0 * E_FLOOR_RATIO if E_min is None else float(E_min)
    if not (np.isfinite(E_min) and 0.0 < E_min < E0):
        raise InputError("E_min", E_min, f"must lie in (0, E0 = {E0:g}) Pa")
    if method not in ("auto", "closed-form", "batched", "brentq"):
        raise InputError("method", method, "must be 'auto', 'closed-form', 'batched' or 'brentq'")
    supports = tuple(supports)
    n = model.n_postures
    loads = np.broadcast_to(np.asarray(loads, dtype=float), (n, model.n_nodes, 6))
    closed = _scales_with_E(supports)
    if method == "closed-form" and not closed:
        raise InputError("method", method, "the closed form needs every stiffness to scale "
                         "with E: no Spring, no cushion, no contact shear spring, no "
                         "contact gap")

    def ratio_of(sol):
        md, mr = deformation(sol)
        return np.maximum(md / max_disp, mr / max_rot)

    sol0 = solve_chain(model, E0, loads, supports, qp_solver=qp_solver)
    phi0 = ratio_of(sol0)
    start = phi0 >= 1.0
    if closed and method in ("auto", "closed-form"):
        E = np.where(start, E0, E0 * phi0)
        floor = ~start & (E < E_min)
        E = np.where(floor, E_min, E)
    elif method == "brentq":
        E, floor = _relax_brentq(model, loads, supports, E0, E_min, ratio_of, start, qp_solver)
    else:
        E, floor = _relax_batched(model, loads, supports, E0, E_min, ratio_of, phi0, qp_solver)
    sol = solve_chain(model, E, loads, supports, qp_solver=qp_solver)
    md, mr = deformation(sol)
    binding = np.where(md / max_disp >= mr / max_rot, "displacement", "rotation").astype(object)
    binding[start] = "start"
    binding[floor] = "floor"
    closed_form = bool(closed and method in ("auto", "closed-form"))
    return Relaxation(E, binding.astype(str), md, mr, sol, closed_form)


def _relax_batched(model, loads, supports, E0, E_min, ratio_of, phi0, qp_solver):
    """Downward scan, then a batched Illinois refinement on ``log φ`` against ``log E``.

    Each step solves only the postures still iterating, all in one batched call.
    """
    n = model.n_postures

    def g_of(idx, x):
        sub = model.take(idx)
        sol = solve_chain(sub, np.exp(x), loads[idx],
                          tuple(take_postures(s, idx) for s in supports), qp_solver=qp_solver)
        return np.log(np.maximum(ratio_of(sol), 1e-300))

    log_min = np.log(E_min)
    hi = np.full(n, np.log(E0))
    f_hi = np.log(np.maximum(phi0, 1e-300))
    lo, f_lo = hi.copy(), f_hi.copy()
    E = np.full(n, E0)
    floor = np.zeros(n, dtype=bool)
    scan = np.flatnonzero(phi0 < 1.0)                  # postures still looking for a crossing
    while scan.size:
        trial = np.maximum(lo[scan] - np.log(SCAN_FACTOR), log_min)
        g = g_of(scan, trial)
        crossed = g >= 0.0
        hi[scan[~crossed]] = trial[~crossed]
        f_hi[scan[~crossed]] = g[~crossed]
        lo[scan], f_lo[scan] = trial, g
        at_floor = ~crossed & (trial <= log_min)
        floor[scan[at_floor]] = True
        scan = scan[~crossed & ~at_floor]
    E[floor] = E_min
    tol = np.log1p(RATIO_RTOL)
    todo = np.flatnonzero((phi0 < 1.0) & ~floor)
    exact = np.abs(f_lo[todo]) <= tol
    E[todo[exact]] = np.exp(lo[todo[exact]])
    todo = todo[~exact]
    # Illinois on g(x) = log φ(exp x), decreasing: g(lo) >= 0 > g(hi).
    side = np.zeros(n, dtype=int)                      # which end moved last: -1 lo, +1 hi
    for _ in range(MAX_REFINE):
        if not todo.size:
            break
        a, b, fa, fb = lo[todo], hi[todo], f_lo[todo], f_hi[todo]
        denom = fb - fa                                # < 0 unless the bracket is flat
        x = b - fb * (b - a) / np.where(denom != 0.0, denom, -1.0)
        inside = (denom != 0.0) & (x > a) & (x < b)
        x = np.where(inside, x, 0.5 * (a + b))
        g = g_of(todo, x)
        done = (np.abs(g) <= tol) | (b - a <= 1e-14 * np.abs(b))
        E[todo[done]] = np.exp(x[done])
        pos = ~done & (g >= 0.0)
        neg = ~done & (g < 0.0)
        ip, ineg = todo[pos], todo[neg]
        f_hi[ip] = np.where(side[ip] == -1, 0.5 * f_hi[ip], f_hi[ip])
        f_lo[ineg] = np.where(side[ineg] == 1, 0.5 * f_lo[ineg], f_lo[ineg])
        lo[ip], f_lo[ip], side[ip] = x[pos], g[pos], -1
        hi[ineg], f_hi[ineg], side[ineg] = x[neg], g[neg], 1
        todo = todo[~done]
    if todo.size:
        raise NumericalError(f"relaxation did not converge for posture(s) {todo[:10].tolist()}")
    return E, floor


def _relax_brentq(model, loads, supports, E0, E_min, ratio_of, start, qp_solver):
    """Reference: the same downward scan and :func:`scipy.optimize.brentq`, per posture."""
    n = model.n_postures
    E = np.full(n, E0)
    floor = np.zeros(n, dtype=bool)
    for p in np.flatnonzero(~start):
        mp = model.take([p])
        fp = loads[p:p + 1]
        sp_ = tuple(take_postures(s, [p]) for s in supports)

        def g(x, mp=mp, fp=fp, sp_=sp_):
            sol = solve_chain(mp, np.exp(x), fp, sp_, qp_solver=qp_solver)
            return float(np.log(max(ratio_of(sol)[0], 1e-300)))

        hi = np.log(E0)
        lo = hi
        g_lo = g(hi)
        while g_lo < 0.0 and lo > np.log(E_min):
            hi = lo
            lo = max(lo - np.log(SCAN_FACTOR), np.log(E_min))
            g_lo = g(lo)
        if g_lo < 0.0:
            floor[p] = True
            E[p] = E_min
            continue
        x = lo if g_lo == 0.0 else brentq(g, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps)
        E[p] = np.exp(x)
    return E, floor
