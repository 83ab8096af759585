"""Carrying loads and supports from segments to the structural nodes.

Rule: a vertebra's loads (its trunk slice, anything on it) go to its own upper level, the
head's to C1 (the C0/C1 node) and an arm's, whichever way they point, to the upper levels
of the first three thoracic vertebrae in equal fractions, each as the force plus the
torque that reproduces its moment. The seed paper (sec. 5) sends arm loads pointing away
from the head to C3-C7 instead; its own Table 3 puts a held crate on T1-T3, and the
shoulder girdle meets the trunk at the sternum (docs/design.md). Pelvis and legs do not
load the spine (it is clamped at S1): they are carried by the lower-body chain. A support
on a segment acts through the same equal-weight coupling (:func:`harsim_opt.fem.point_rows`:
its rows interpolate the nodes' rigid motions, RBE3-like), so the transfer of loads and of
support reactions is the same linear map.
"""

from __future__ import annotations

import numpy as np

from ..names import LEG_SEGMENTS, SEGMENTS, VERTEBRAE

N_LEVELS = len(VERTEBRAE) + 1

#: Spine nodes receiving arm loads: the upper levels of T1-T3.
ARM_NODES = np.array([VERTEBRAE.index(v) + 1 for v in ("T1", "T2", "T3")])

LOWER_BODY = np.array([name == "pelvis" or name.rsplit("_", 1)[0] in LEG_SEGMENTS
                       for name in SEGMENTS])


def spine_weights(segments: np.ndarray) -> np.ndarray:
    """Share of each load on segments ``segments (L,)`` (indices) on each spine node,
    ``(L, 25)``; rows sum to one for loads on spine-borne segments and to zero for pelvis
    and legs."""
    w = np.zeros((len(segments), N_LEVELS))
    for i, seg in enumerate(segments):
        name = SEGMENTS[seg]
        if name in VERTEBRAE:
            w[i, VERTEBRAE.index(name) + 1] = 1.0
        elif name == "head":
            w[i, -1] = 1.0
        elif not LOWER_BODY[seg]:
            w[i, ARM_NODES] = 1.0 / len(ARM_NODES)
    return w


def nodal_wrenches(weights: np.ndarray, point: np.ndarray, force: np.ndarray,
                   moment: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Nodal forces and moments ``(n, J, 6)`` (global, N and N·m) equivalent to ``L``
    weighted wrenches (``weights (L, J)`` or ``(n, L, J)``; ``point``, ``force``, ``moment
    (n, L, 3)``) at ``nodes (n, J, 3)`` (the spine's 25, the lower body's 9): node ``j``
    gets ``f_j = Σ w F`` and ``Σ w (M + (p - x_j) × F) = Σ w (M + p × F) - x_j × f_j``."""
    f = np.einsum("...lj,...lk->...jk", weights, force)
    m = np.einsum("...lj,...lk->...jk", weights, moment + np.cross(point, force))
    return np.concatenate([f, m - np.cross(nodes, f)], axis=-1)
