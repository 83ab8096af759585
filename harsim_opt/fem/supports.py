"""Supports of a frame chain: clamps, elastic springs, rigid rows and unilateral contacts.

A support acts through *rows*. A row is a sparse vector ``c`` over the chain's DOFs:
the nodes it touches, ``nodes (k,)``, and a 6-vector of coefficients per node,
``(k, 6)``, in the global DOF order ``ux uy uz rx ry rz``. The row measures the
generalised displacement ``c·u = Σ_a c_a · u_a`` (``u_a`` the 6 DOFs of node ``a``), and
a row force ``s`` acts on the structure as the nodal wrenches ``s c_a`` (forces in N,
moments in N·m), i.e. the transposed map. Rows built by :func:`point_rows` measure the
displacement of a point along a unit direction, and their force is a force along that
direction applied at the point.

Coefficient arrays may carry a leading posture axis: ``rows`` is ``(r, 6)`` (or one row
``(6,)``) for a support on one node, ``(r, k, 6)`` for a support spread over ``k``
nodes, each optionally preceded by ``n_postures``. Stiffness and gap arrays are
scalars, ``(r,)`` or ``(n_postures, r)``.

Sign convention of every reaction: positive along ``+c`` on the structure.

* :class:`Clamp` fixes all six DOFs of a node (its reaction is the full wrench).
* :class:`Spring` is an elastic support of its own fixed stiffness ``k`` (it does not
  scale with the Young's modulus): energy ``½ k (c·u)²``, force ``s = -k c·u``.
* :class:`Rigid` imposes ``c·u = 0`` (a bilateral equality constraint); its force is
  the Lagrange multiplier, of either sign.
* :class:`Contact` imposes ``c·u >= -gap`` (unilateral): its force ``λ >= 0`` pushes
  along ``+c`` and vanishes when the contact opens. With ``stiffness`` set, the contact
  is a compliant cushion: ``λ = k max(0, -(c·u + gap))``. With ``tangential`` rows it
  also sticks: those rows are held while the contact is closed (friction without slip).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from harsim_opt.errors import InputError

__all__ = [
    "DOF_NAMES",
    "Clamp",
    "Contact",
    "Rigid",
    "Spring",
    "dof_rows",
    "point_rows",
    "take_postures",
]

#: Names of the six DOFs of a node, in the order of every 6-vector of this package.
DOF_NAMES: tuple[str, ...] = ("ux", "uy", "uz", "rx", "ry", "rz")


def dof_rows(*names: str) -> np.ndarray:
    """Unit rows that pick single DOFs of one node.

    Parameters
    ----------
    *names : str
        DOF names among ``ux uy uz rx ry rz``.

    Returns
    -------
    numpy.ndarray
        ``(len(names), 6)`` rows for a support on one node (dimensionless).
    """
    rows = np.zeros((len(names), 6))
    for i, name in enumerate(names):
        if name not in DOF_NAMES:
            raise InputError("dof", name, f"must be one of {', '.join(DOF_NAMES)}")
        rows[i, DOF_NAMES.index(name)] = 1.0
    return rows


def point_rows(point, node_positions, directions, weights=None, moments=None) -> np.ndarray:
    """Rows measuring the displacement of a point along given directions (and, with
    ``moments``, the rotation about given axes).

    With one node, the point is rigidly attached to it: its displacement along the unit
    direction ``d`` is ``d·u + ((p - x) × d)·θ`` (``u``, ``θ`` the node's translation and
    rotation), so the row is ``[d, (p - x) × d]``; a rotation row about the unit axis
    ``e`` is ``[0, e]``. With several nodes and weights ``w_a`` (summing to one), the
    point's motion is the weighted average of the rigid motions it would have on each
    node (an RBE3-like interpolation element): the row of node ``a`` is
    ``w_a [d, (p - x_a) × d]`` (``w_a [0, e]``). A row force ``s`` is then a force ``s d``
    at ``p`` shared among the nodes as ``w_a s d`` plus the torque ``w_a (p - x_a) × s d``
    each, which is statically equivalent to it.

    Parameters
    ----------
    point : array_like
        ``(..., 3)`` position of the point, m (global).
    node_positions : array_like
        ``(..., 3)`` position of the node when ``weights`` is None, else ``(..., k, 3)``
        positions of the ``k`` nodes, m.
    directions : array_like
        ``(r, 3)`` or ``(..., r, 3)`` directions (normalised here), dimensionless.
    weights : array_like, optional
        ``(k,)`` or ``(..., k)`` non-negative weights of the nodes, normalised to sum to
        one; e.g. equal weights share a load on an arm equally among T1, T2 and T3.
    moments : array_like, optional
        ``(q, 3)`` or ``(..., q, 3)`` axes (normalised here) whose rotation rows follow the
        translation rows.

    Returns
    -------
    numpy.ndarray
        ``(..., r + q, 6)`` rows for one node, or ``(..., r + q, k, 6)`` for ``k`` nodes;
        translation coefficients dimensionless, rotation coefficients in m (translation
        rows) or dimensionless (rotation rows).
    """
    p = np.asarray(point, dtype=float)
    x = np.asarray(node_positions, dtype=float)
    d = _unit(directions, "directions")
    e = _unit(np.zeros((0, 3)) if moments is None else moments, "moments")
    if p.shape[-1:] != (3,) or x.shape[-1:] != (3,):
        raise InputError("point_rows shapes", (p.shape, x.shape, d.shape),
                         "point (..., 3), node_positions (..., [k,] 3), directions (..., r, 3)")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(x))):
        raise InputError("point_rows positions", (p, x), "must be finite")

    if weights is None:
        moment = np.cross((p - x)[..., None, :], d)                     # (..., r, 3)
        trans = np.concatenate([np.broadcast_to(d, moment.shape), moment], axis=-1)
        rot = np.concatenate([np.zeros(e.shape), e], axis=-1)
        shape = np.broadcast_shapes(trans.shape[:-2], rot.shape[:-2])
        return np.concatenate([np.broadcast_to(trans, shape + trans.shape[-2:]),
                               np.broadcast_to(rot, shape + rot.shape[-2:])], axis=-2)

    w = np.asarray(weights, dtype=float)
    if w.ndim < 1 or x.ndim < 2 or x.shape[-2] != w.shape[-1]:
        raise InputError("weights", w, "must be (k,) or (..., k) with node_positions (..., k, 3)")
    total = w.sum(axis=-1, keepdims=True)
    if not np.all(np.isfinite(w)) or np.any(w < 0.0) or np.any(total <= 0.0):
        raise InputError("weights", w, "must be finite, non-negative and not all zero")
    w = (w / total)[..., None, :, None]
    arm = p[..., None, :] - x                                            # (..., k, 3)
    moment = np.cross(arm[..., None, :, :], d[..., :, None, :])          # (..., r, k, 3)
    trans = np.concatenate([np.broadcast_to(d[..., :, None, :], moment.shape), moment], -1)
    axes = np.broadcast_to(e[..., :, None, :], e.shape[:-1] + (x.shape[-2], 3))
    rot = np.concatenate([np.zeros(axes.shape), axes], axis=-1)
    shape = np.broadcast_shapes(trans.shape[:-3], rot.shape[:-3])
    rows = np.concatenate([np.broadcast_to(trans, shape + trans.shape[-3:]),
                           np.broadcast_to(rot, shape + rot.shape[-3:])], axis=-3)
    return w * rows


def _unit(v, name: str) -> np.ndarray:
    """``(..., r, 3)`` rows scaled to unit length; zero or non-finite rows are refused."""
    v = np.asarray(v, dtype=float)
    if v.shape[-1:] != (3,) or v.ndim < 2:
        raise InputError(f"point_rows {name} shape", v.shape, "must be (..., r, 3)")
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise InputError(name, v, "must be finite and non-zero")
    return v / norm


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _normalise_rows(name: str, node, rows) -> tuple[tuple[int, ...], np.ndarray]:
    """Nodes ``(k,)`` and coefficients ``(b, r, k, 6)`` (``b`` = 1 or n_postures)."""
    if isinstance(node, (int, np.integer)):
        nodes: tuple[int, ...] = (int(node),)
        single = True
    elif isinstance(node, Sequence) or isinstance(node, np.ndarray):
        nodes = tuple(int(a) for a in np.asarray(node).ravel())
        single = False
        if len(nodes) == 0:
            raise InputError(f"{name}.node", node, "must name at least one node")
        if len(set(nodes)) != len(nodes):
            raise InputError(f"{name}.node", node, "must not repeat a node")
    else:
        raise InputError(f"{name}.node", node, "must be a node index or a sequence of them")
    if any(a < 0 for a in nodes):
        raise InputError(f"{name}.node", node, "node indices must be >= 0")

    c = np.asarray(rows, dtype=float)
    if single:
        if c.ndim == 1:
            c = c[None, :]
        if c.ndim not in (2, 3) or c.shape[-1] != 6:
            raise InputError(f"{name}.rows.shape", c.shape,
                             "must be (6,), (r, 6) or (n_postures, r, 6) for one node")
        c = c[..., None, :]
    elif c.ndim not in (3, 4) or c.shape[-2:] != (len(nodes), 6):
        raise InputError(f"{name}.rows.shape", c.shape,
                         f"must be (r, {len(nodes)}, 6) or (n_postures, r, {len(nodes)}, 6)")
    if c.ndim == 3:
        c = c[None]
    if c.shape[1] == 0:
        raise InputError(f"{name}.rows.shape", c.shape, "must hold at least one row")
    if not np.all(np.isfinite(c)):
        raise InputError(f"{name}.rows", "non-finite values", "must be finite")
    if np.any(np.all(c == 0.0, axis=(-2, -1))):
        raise InputError(f"{name}.rows", "an all-zero row", "every row must be non-zero")
    return nodes, _readonly(c)


def _normalise_per_row(name: str, value, n_rows: int, *, positive: bool) -> np.ndarray:
    """A per-row value as ``(b, r)``."""
    v = np.asarray(value, dtype=float)
    allowed = f"must be scalar, ({n_rows},) or (n_postures, {n_rows})"
    if v.ndim == 0:
        v = np.full((1, n_rows), float(v))
    elif v.ndim == 1:
        if v.shape[0] != n_rows:
            raise InputError(f"{name}.shape", v.shape, allowed)
        v = v[None]
    elif v.ndim != 2 or v.shape[1] != n_rows:
        raise InputError(f"{name}.shape", v.shape, allowed)
    if not np.all(np.isfinite(v)):
        raise InputError(name, value, "must be finite")
    if positive and np.any(v <= 0.0):
        raise InputError(name, value, "must be > 0")
    return _readonly(v)


@dataclass(frozen=True, eq=False)
class Clamp:
    """All six DOFs of ``node`` fixed (the spine's sacrum, node 0).

    The clamped DOFs are removed from the system (replaced by identity rows, which keeps
    the band); the reaction is the full wrench the clamp exerts on the node.
    """

    node: int

    def __post_init__(self):
        if not isinstance(self.node, (int, np.integer)) or self.node < 0:
            raise InputError("Clamp.node", self.node, "must be a node index >= 0")


@dataclass(frozen=True, eq=False)
class _RowSupport:
    """A support acting through rows.

    Attributes
    ----------
    nodes : tuple of int
        The ``k`` nodes the rows act on.
    coeffs : numpy.ndarray
        ``(b, r, k, 6)`` row coefficients, ``b`` = 1 or n_postures (read-only).
    """

    node: int | Sequence[int]
    rows: np.ndarray
    nodes: tuple[int, ...] = field(init=False, repr=False)
    coeffs: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        nodes, coeffs = _normalise_rows(type(self).__name__, self.node, self.rows)
        object.__setattr__(self, "nodes", nodes)
        object.__setattr__(self, "coeffs", coeffs)

    @property
    def n_rows(self) -> int:
        """Number of rows ``r``."""
        return self.coeffs.shape[1]


@dataclass(frozen=True, eq=False)
class Spring(_RowSupport):
    """Elastic support: energy ``½ k (c·u)²`` for each row ``c``.

    Parameters
    ----------
    node : int or sequence of int
        The node (or nodes) the rows act on.
    rows : array_like
        Row coefficients, see the module docstring.
    stiffness : array_like
        ``k`` per row, scalar, ``(r,)`` or ``(n_postures, r)``: N/m for rows measuring a
        displacement, N·m/rad for rows measuring a rotation. Its own value: it does not
        scale with the Young's modulus of the chain.
    """

    stiffness: object
    k: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        super().__post_init__()
        object.__setattr__(self, "k", _normalise_per_row("Spring.stiffness", self.stiffness,
                                                         self.n_rows, positive=True))


@dataclass(frozen=True, eq=False)
class Rigid(_RowSupport):
    """Bilateral constraint ``c·u = 0`` for each row (e.g. a point held along a direction).

    Its reaction is the Lagrange multiplier of each row, of either sign.
    """


@dataclass(frozen=True, eq=False)
class Contact(_RowSupport):
    """Unilateral contact ``c·u >= -gap`` for each row; reaction ``λ >= 0`` along ``+c``.

    Parameters
    ----------
    node, rows
        As :class:`Spring`.
    gap : array_like
        Initial clearance per row (m for displacement rows, rad for rotation rows),
        scalar, ``(r,)`` or ``(n_postures, r)``; ``0`` means touching. Negative values
        are an initial interference (the surface pushes from the start).
    stiffness : array_like or None
        ``None`` for a rigid contact; otherwise the stiffness of a compliant cushion, N/m
        (per row as for :class:`Spring`): ``λ = k max(0, -(c·u + gap))``.
    tangential : array_like or None
        Sticking friction: rows (same shapes as ``rows``, typically the two directions of
        the contact plane at the contact point) held rigidly, ``c_t·u = 0``, while the
        contact is closed and free while it is open. Their forces have either sign; a
        contact with tangential rows has exactly one normal row. Whether the friction
        needed stays within a friction coefficient is the caller's check.
    tangential_stiffness : float or None
        Shear stiffness of a sticking contact, N/m (the tissue and cushion under the
        point): its tangential rows are then springs while it is closed. None: rigid.
        Several sticking points on one node need it, as rigid tangential rows there
        would be redundant (their split undetermined).

    The support's rows (``coeffs``, reactions) are the normal row(s) first, then the
    tangential rows.
    """

    gap: object = 0.0
    stiffness: object = None
    tangential: object = None
    tangential_stiffness: float | None = None
    n_normal: int = field(init=False, repr=False)
    g: np.ndarray = field(init=False, repr=False)
    k: np.ndarray | None = field(init=False, repr=False)

    def __post_init__(self):
        super().__post_init__()
        r = self.coeffs.shape[1]
        object.__setattr__(self, "n_normal", r)
        object.__setattr__(self, "g", _normalise_per_row("Contact.gap", self.gap, r,
                                                         positive=False))
        k = None
        if self.stiffness is not None:
            k = _normalise_per_row("Contact.stiffness", self.stiffness, r, positive=True)
        object.__setattr__(self, "k", k)
        if self.tangential is not None:
            if r != 1:
                raise InputError("Contact.rows", self.coeffs.shape,
                                 "a contact with tangential rows has exactly one normal row")
            _, t = _normalise_rows("Contact.tangential", self.node, self.tangential)
            if 1 not in (self.coeffs.shape[0], t.shape[0]) and \
                    self.coeffs.shape[0] != t.shape[0]:
                raise InputError("Contact.tangential.shape", t.shape,
                                 f"its posture axis must be 1 or {self.coeffs.shape[0]}, as "
                                 "the normal row's")
            b = max(self.coeffs.shape[0], t.shape[0])
            both = np.concatenate([np.broadcast_to(self.coeffs, (b,) + self.coeffs.shape[1:]),
                                   np.broadcast_to(t, (b,) + t.shape[1:])], axis=1)
            object.__setattr__(self, "coeffs", _readonly(both))
        kt = self.tangential_stiffness
        if kt is not None and not (self.tangential is not None and np.isfinite(kt) and kt > 0):
            raise InputError("Contact.tangential_stiffness", kt,
                             "must be > 0 N/m, and only with tangential rows")

    @property
    def compliant(self) -> bool:
        """True for a cushion of finite stiffness."""
        return self.k is not None

    @property
    def sticking(self) -> bool:
        """True when the contact holds tangential rows while closed (sticking friction)."""
        return self.n_rows > self.n_normal


def _pick(a: np.ndarray | None, idx: np.ndarray):
    if a is None or a.shape[0] == 1:
        return a
    return a[idx]


def take_postures(support, idx):
    """The support restricted to some postures (arrays with a posture axis are sliced).

    Parameters
    ----------
    support : Clamp, Spring, Rigid or Contact
    idx : array_like of int
        Posture indices.

    Returns
    -------
    The same kind of support; ``support`` itself when nothing depends on the posture.
    """
    if isinstance(support, Clamp):
        return support
    idx = np.atleast_1d(np.asarray(idx, dtype=int))
    rows = _pick(support.coeffs, idx)
    if isinstance(support, Spring):
        return Spring(support.nodes, rows, _pick(support.k, idx))
    if isinstance(support, Rigid):
        return Rigid(support.nodes, rows)
    if isinstance(support, Contact):
        m = support.n_normal
        return Contact(support.nodes, rows[:, :m], gap=_pick(support.g, idx),
                       stiffness=_pick(support.k, idx),
                       tangential=rows[:, m:] if support.sticking else None,
                       tangential_stiffness=support.tangential_stiffness)
    raise InputError("support", type(support).__name__, "must be a Clamp, Spring, Rigid or Contact")
