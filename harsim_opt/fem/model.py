"""The chain model: geometry and sections of chains of 3D frame elements, per posture.

A chain has nodes ``0 ... N-1`` and elements ``k = 0 ... N-2``, element ``k`` joining
node ``k`` to node ``k + 1`` (the spine: node 0 is L5/S1, clamped at the sacrum). Each
node has six DOFs in the global frame, ``ux uy uz rx ry rz`` (m and rad). Everything is
batched over ``n`` postures that share the topology and the supports' shapes. Also here:
the element matrices of a model (:mod:`harsim_opt.fem.element`) for a modulus ``E``, Pa.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harsim_opt.constants import POISSON_SPINE
from harsim_opt.errors import InputError
from harsim_opt.fem.element import local_stiffness, shear_modulus, transformation

__all__ = ["ChainModel", "element_axes"]

#: Tolerance of the frame check: local x along the element, orthonormal right-handed rows.
AXES_TOL = 1e-9
#: DOFs per node.
_DOF = 6
#: Floor of the scales the solver divides by.
_TINY = 1e-300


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


def _as_modulus(E, n: int) -> np.ndarray:
    Ea = np.asarray(E, dtype=float)
    if Ea.ndim == 0:
        Ea = np.full(n, float(Ea))
    if Ea.shape != (n,):
        raise InputError("E.shape", Ea.shape, f"must be scalar or ({n},)")
    if not np.all(np.isfinite(Ea)) or np.any(Ea <= 0.0):
        raise InputError("E", Ea.tolist() if n < 10 else "array", "must be finite and > 0 Pa")
    return Ea


def _element_matrices(model: ChainModel, E: np.ndarray, sel: slice):
    """Local ``ke`` and ``T`` of the elements of postures ``sel``: ``(c, m, 12, 12)`` each."""
    L = model.lengths[sel]
    Ec = E[sel][:, None]
    ke = local_stiffness(Ec, shear_modulus(Ec, model.nu), model.section("A")[sel],
                         model.section("Iy")[sel], model.section("Iz")[sel],
                         model.section("J")[sel], L)
    T = transformation(model.axes[sel])
    return ke, T
