"""Applied wrenches of a posed subject: segment weights and external loads, batched.

A :class:`Wrenches` set lists, for ``L`` loads, the segment each acts on, its world point
of application and its force and moment (world axes), for ``n`` postures. Support
reactions, once solved, are wrenches of the same form, so statics sums treat all alike.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..body.kinematics import Pose, segment_index, to_world
from ..body.skeleton import Skeleton
from ..constants import GRAVITY
from ..errors import InputError
from .model import PointLoad, Support


@dataclass(frozen=True)
class Wrenches:
    """``segment (L,)`` indices, ``point``, ``force`` (N), ``moment`` (N·m): ``(n, L, 3)``."""

    segment: np.ndarray
    point: np.ndarray
    force: np.ndarray
    moment: np.ndarray

    @staticmethod
    def empty(n: int) -> Wrenches:
        z = np.zeros((n, 0, 3))
        return Wrenches(np.zeros(0, int), z, z, z)

    def __add__(self, other: Wrenches) -> Wrenches:
        return Wrenches(np.concatenate([self.segment, other.segment]),
                        *(np.concatenate([a, b], axis=1) for a, b in
                          ((self.point, other.point), (self.force, other.force),
                           (self.moment, other.moment))))

    def select(self, mask: np.ndarray) -> Wrenches:
        """The wrenches whose segment is in the boolean segment mask ``(44,)``."""
        keep = mask[self.segment]
        return Wrenches(self.segment[keep], self.point[:, keep], self.force[:, keep],
                        self.moment[:, keep])

    def resultant(self, about: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Total force ``(n, 3)`` and moment about world points ``about (n, 3)``."""
        f = self.force.sum(axis=1)
        m = (self.moment + np.cross(self.point - about[:, None], self.force)).sum(axis=1)
        return f, m


def resolve_point(skeleton: Skeleton, segment: str, point) -> np.ndarray:
    """A load or support point in its segment's frame: a local vector or a landmark name
    (which must lie on that segment)."""
    if isinstance(point, str):
        if point not in skeleton.landmarks:
            raise InputError("point", point, f"must be a landmark: {sorted(skeleton.landmarks)}")
        seg, local = skeleton.landmarks[point]
        if seg != segment_index(segment):
            raise InputError("point", point, f"is a landmark of another segment, not {segment}")
        return local
    return np.asarray(point, float)


def gravity(skeleton: Skeleton, p: Pose) -> Wrenches:
    """Every segment's weight (m g along -z) at its centre of mass; trunk slices included
    (the vertebra segments carry their Pearsall slice)."""
    w = np.zeros(p.com.shape)
    w[..., 2] = -GRAVITY * skeleton.mass
    return Wrenches(np.arange(len(skeleton.mass)), p.com, w, np.zeros_like(w))


def external(skeleton: Skeleton, p: Pose, loads: Sequence[PointLoad]) -> Wrenches:
    """The external loads as wrenches at their world points."""
    if not loads:
        return Wrenches.empty(p.n)
    seg = np.array([segment_index(ld.segment) for ld in loads])
    local = np.stack([resolve_point(skeleton, ld.segment, ld.point) for ld in loads])
    point = to_world(p.frames[:, seg], local)
    force = np.stack([np.broadcast_to(ld.force, (p.n, 3)) for ld in loads], axis=1)
    moment = np.stack([np.broadcast_to(ld.moment, (p.n, 3)) for ld in loads], axis=1)
    return Wrenches(seg, point, force, moment)


def support_points(skeleton: Skeleton, p: Pose, supports: Sequence[Support]) -> np.ndarray:
    """World points ``(n, k, 3)`` of the supports."""
    if not supports:
        return np.zeros((p.n, 0, 3))
    seg = np.array([segment_index(s.segment) for s in supports])
    local = np.stack([resolve_point(skeleton, s.segment, s.point) for s in supports])
    return to_world(p.frames[:, seg], local)
