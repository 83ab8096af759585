"""Reduced posture variables: the spine posed by zone, as in the human model.

Posture prediction does not move the 72 spinal angles freely: like
:func:`harsim_opt.body.set_spine_zones`, it moves one sagittal, one frontal and one axial
angle per zone (lumbar, thoracic, cervical) and spreads each over the zone's joints with
:func:`harsim_opt.body.spread_zone`. The 52 reduced variables ``z`` are

* 6 floating-base displacements (``base_x, base_y, base_z`` m; ``base_yaw, base_pitch,
  base_roll`` rad),
* 9 zone angles ``lumbar_flexion, lumbar_lateral_bending, lumbar_axial_rotation,
  thoracic_..., cervical_...`` (rad, zone totals),
* 3 head angles ``C0/C1_flexion, C0/C1_lateral_bending, C0/C1_axial_rotation`` (rad),
* 34 limb angles with their DOF names (rad),

all displacements from the stance's neutral posture ``q_neutral``, so that the posture is
the linear map ``q = q_neutral + S z`` with ``S (N_DOF, 52)`` built once per skeleton.

Bounds on ``z``. A spine-zone column spreads ``z`` with shares ``s_k`` (``1/k`` in the
``equal`` mode); the per-level range ``lo_k <= q_k <= hi_k`` (:func:`harsim_opt.body.dof_limits`)
bounds ``z`` by ``(lo_k - q0_k) / s_k`` and ``(hi_k - q0_k) / s_k``: the tightest is
kept. The zone totals (:func:`harsim_opt.anthropometry.spine_zone_limits`, deviations
from neutral standing summed over the zone) bound ``z`` directly, because the shares sum to
one: ``lo - dev0 <= z <= hi - dev0`` with ``dev0`` the neutral's own deviation. Limb and
head bounds are the DOF ranges less the neutral value. The base is unbounded.

In the ``rom`` spread mode the shares of flexion and extension differ
(:func:`~harsim_opt.body.spread_zone`); the linear map uses the flexion shares for the
sagittal columns, which is exact for flexion and approximate for extension of a zone.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..anthropometry import spine_zone_limits
from ..body import DOF_INDEX, DOF_NAMES, N_DOF, Skeleton, dof_limits, spread_zone
from ..body.posture import SPREAD_MODES, zone_joints
from ..body.skeleton import BASE_DOFS, SPINE_DOF0
from ..errors import InputError
from ..names import LEVELS, SIDES, SPINE_AXES, ZONES

_HEAD = LEVELS[-1]


@dataclass(frozen=True)
class ReducedMap:
    """The linear map ``q = q_neutral + S z`` and the bounds of ``z`` (module docstring).

    Attributes
    ----------
    names : tuple of str
        Reduced variable names (52).
    S : ndarray (N_DOF, 52)
        Spread matrix (dimensionless shares; identity columns for base, head and limbs).
    q_neutral : ndarray (N_DOF,)
        The neutral posture the variables are measured from (rad, m).
    lower, upper : ndarray (52,)
        Bounds of ``z`` (rad; ``-inf``/``inf`` for the base).
    lower_source, upper_source : tuple of str
        The limit that sets each bound (a DOF name or ``"<zone> zone <axis>"``).
    translation : ndarray (52,) bool
        Variables in m (the base translations); the others are in rad.
    keys : tuple of tuple of str
        Lookup keys of each variable for weights and strategy bounds, most specific first
        (e.g. ``("knee_flexion_l", "knee_flexion", "knee", "leg")``).
    """

    names: tuple[str, ...]
    S: np.ndarray
    q_neutral: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    lower_source: tuple[str, ...]
    upper_source: tuple[str, ...]
    translation: np.ndarray
    keys: tuple[tuple[str, ...], ...]
    neutral: str
    spread: str

    @property
    def n(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InputError("reduced variable", name,
                             f"must be one of {', '.join(self.names)}") from None

    def posture(self, z) -> np.ndarray:
        """Postures ``(..., N_DOF)`` of reduced variables ``z (..., 52)``."""
        return self.q_neutral + np.asarray(z, float) @ self.S.T

    def reduce(self, q) -> np.ndarray:
        """Least-squares reduced variables ``(..., 52)`` of postures ``q (..., N_DOF)``.

        Exact for postures of the form ``q_neutral + S z``; otherwise each spine zone takes
        the share-weighted mean of its joints' displacements.
        """
        d = np.asarray(q, float) - self.q_neutral
        return (d @ self.S) / np.sum(self.S * self.S, axis=0)

    def residual(self, q) -> np.ndarray:
        """Part ``(..., N_DOF)`` of postures that the reduced variables cannot express."""
        return np.asarray(q, float) - self.posture(self.reduce(q))


def _keys(name: str) -> tuple[str, ...]:
    if name in BASE_DOFS:
        kind = "base_translation" if name in BASE_DOFS[:3] else "base_rotation"
        return (name, kind, "base")
    zone, _, axis = name.partition("_")
    if zone in ZONES:
        trunk = (f"trunk_{axis}",) if zone in ("lumbar", "thoracic") else ()
        return (name,) + trunk + (zone, f"spine_{axis}", "spine")
    if name.startswith(_HEAD):
        return (name, f"head_{name[len(_HEAD) + 1:]}", "head")
    key, _, side = name.rpartition("_")
    joint = key.split("_")[0]
    limb = "leg" if joint in ("hip", "knee", "ankle", "mtp") else "arm"
    return (name, key, joint, f"{joint}_{side}", limb)


def reduced_map(skeleton: Skeleton, neutral: str = "standing", spread: str = "equal"
                ) -> ReducedMap:
    """Build the reduced-variable map of ``skeleton`` about its ``neutral`` posture.

    ``spread`` is the zone spreading mode of :func:`harsim_opt.body.spread_zone`.
    """
    if neutral not in skeleton.neutral:
        raise InputError("neutral", neutral, f"must be one of {', '.join(skeleton.neutral)}")
    if spread not in SPREAD_MODES:
        raise InputError("spread", spread, f"must be one of {', '.join(SPREAD_MODES)}")
    q0 = np.array(skeleton.neutral[neutral], float)
    q_stand = skeleton.neutral["standing"]
    lo_q, hi_q = dof_limits(skeleton)
    zone_lim = spine_zone_limits()

    names: list[str] = []
    cols: list[np.ndarray] = []
    lower: list[float] = []
    upper: list[float] = []
    lo_src: list[str] = []
    hi_src: list[str] = []

    def add_identity(dof: str):
        col = np.zeros(N_DOF)
        i = DOF_INDEX[dof]
        col[i] = 1.0
        names.append(dof)
        cols.append(col)
        lower.append(lo_q[i] - q0[i])
        upper.append(hi_q[i] - q0[i])
        lo_src.append(dof)
        hi_src.append(dof)

    for dof in BASE_DOFS:
        add_identity(dof)
    for zone in ZONES:
        idx = zone_joints(zone)
        for a, axis in enumerate(SPINE_AXES):
            dofs = SPINE_DOF0 + 3 * idx + a
            shares = spread_zone(1.0, zone, axis, spread)
            col = np.zeros(N_DOF)
            col[dofs] = shares
            lo_k = (lo_q[dofs] - q0[dofs]) / shares
            hi_k = (hi_q[dofs] - q0[dofs]) / shares
            dev0 = float(np.sum(q0[dofs] - q_stand[dofs]))
            zlo, zhi = zone_lim[zone][a] - dev0
            klo, khi = int(np.argmax(lo_k)), int(np.argmin(hi_k))
            names.append(f"{zone}_{axis}")
            cols.append(col)
            if lo_k[klo] >= zlo:
                lower.append(float(lo_k[klo]))
                lo_src.append(DOF_NAMES[dofs[klo]])
            else:
                lower.append(float(zlo))
                lo_src.append(f"{zone} zone {axis}")
            if hi_k[khi] <= zhi:
                upper.append(float(hi_k[khi]))
                hi_src.append(DOF_NAMES[dofs[khi]])
            else:
                upper.append(float(zhi))
                hi_src.append(f"{zone} zone {axis}")
    for axis in SPINE_AXES:
        add_identity(f"{_HEAD}_{axis}")
    for dof in DOF_NAMES:
        _, _, side = dof.rpartition("_")
        if side in SIDES:
            add_identity(dof)
    lower_a, upper_a = np.array(lower), np.array(upper)
    if np.any(lower_a > 1e-12) or np.any(upper_a < -1e-12):
        bad = names[int(np.argmax(np.maximum(lower_a, -upper_a)))]
        raise InputError("neutral", neutral, f"lies outside the range of motion at {bad}")
    translation = np.array([n in BASE_DOFS[:3] for n in names])
    return ReducedMap(tuple(names), np.stack(cols, axis=1), q0, np.minimum(lower_a, 0.0),
                      np.maximum(upper_a, 0.0), tuple(lo_src), tuple(hi_src), translation,
                      tuple(_keys(n) for n in names), neutral, spread)
