"""Carrying loads and supports from segments to the structural nodes.

Rule (seed paper, sec. 5): a vertebra's loads (its trunk slice, anything on it) go to its
own upper level, the head's to C1 (the C0/C1 node), and an arm's to the first three
thoracic vertebrae when the arm's net force on the trunk points toward the head, or to
the last five cervical vertebrae when it points away from it, in equal fractions, each as
the force plus the torque that reproduces its moment. The direction "toward the head" is
the superior axis of T1. Pelvis and legs do not load the spine (it is clamped at S1):
they are carried by the lower-body chain. A support on a segment acts through the same
equal-weight coupling (:func:`harsim_opt.fem.point_rows`: its rows interpolate the nodes'
rigid motions, RBE3-like), so the transfer of loads and of support reactions is the same
linear map.
"""

from __future__ import annotations

import numpy as np

from ..names import ARM_SEGMENTS, LEG_SEGMENTS, SEGMENTS, SIDES, VERTEBRAE
from .applied import Wrenches

N_LEVELS = len(VERTEBRAE) + 1

#: Spine nodes receiving arm loads: the upper levels of T1-T3 and of C3-C7.
THORACIC_GROUP = np.array([VERTEBRAE.index(v) + 1 for v in ("T1", "T2", "T3")])
CERVICAL_GROUP = np.array([VERTEBRAE.index(v) + 1 for v in ("C3", "C4", "C5", "C6", "C7")])
ARM_NODES = np.concatenate([THORACIC_GROUP, CERVICAL_GROUP])

#: Boolean segment masks ``(44,)`` of each arm's segments.
ARM_MASK = {s: np.isin(SEGMENTS, [f"{a}_{s}" for a in ARM_SEGMENTS]) for s in SIDES}
LOWER_BODY = np.array([name == "pelvis" or name.rsplit("_", 1)[0] in LEG_SEGMENTS
                       for name in SEGMENTS])


def arm_net_force(applied: Wrenches, side: str, axis: np.ndarray) -> np.ndarray:
    """``(n,)`` net force (N) of the wrenches on arm ``side`` along ``axis (n, 3)``: with
    T1's superior axis, positive where the arm's net force on the trunk points toward
    the head."""
    return np.einsum("nk,nk->n", applied.force[:, ARM_MASK[side][applied.segment]].sum(axis=1),
                     axis)


def spine_weights(segments: np.ndarray, toward_head: dict[str, np.ndarray]) -> np.ndarray:
    """Share of each load on each spine node, ``(n, L, 25)``; rows sum to one for loads
    on spine-borne segments and to zero for pelvis and legs.

    ``segments (L,)`` are segment indices; ``toward_head[side] (n,)`` selects each arm's
    node group per posture.
    """
    n = next(iter(toward_head.values())).shape[0]
    w = np.zeros((n, len(segments), N_LEVELS))
    for i, seg in enumerate(segments):
        name = SEGMENTS[seg]
        if name in VERTEBRAE:
            w[:, i, VERTEBRAE.index(name) + 1] = 1.0
        elif name == "head":
            w[:, i, -1] = 1.0
        elif not LOWER_BODY[seg]:
            up = toward_head[name[-1]][:, None]
            w[:, i, THORACIC_GROUP] = np.where(up, 1.0 / len(THORACIC_GROUP), 0.0)
            w[:, i, CERVICAL_GROUP] = np.where(up, 0.0, 1.0 / len(CERVICAL_GROUP))
    return w


def nodal_wrenches(weights: np.ndarray, point: np.ndarray, force: np.ndarray,
                   moment: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Nodal forces and moments ``(n, J, 6)`` (global, N and N·m) equivalent to ``L``
    weighted wrenches (``weights (n, L, J)``; ``point``, ``force``, ``moment (n, L, 3)``)
    at ``nodes (n, J, 3)`` (the spine's 25, the lower body's 9): node ``j`` gets ``f_j =
    Σ w F`` and ``Σ w (M + (p - x_j) × F) = Σ w (M + p × F) - x_j × f_j``."""
    f = np.einsum("nlj,nlk->njk", weights, force)
    m = np.einsum("nlj,nlk->njk", weights, moment + np.cross(point, force))
    return np.concatenate([f, m - np.cross(nodes, f)], axis=-1)
