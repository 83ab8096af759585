"""The one list of segment, vertebra, spinal-level and joint names used everywhere.

Spinal levels are named by their two vertebrae, upper first (``L4/L5``); ``C0/C1`` is the
head on the atlas. Vertebrae and levels are ordered from the sacrum upwards, which is also
the node order of the spine FEM: node ``k`` is level ``LEVELS[k]``, element ``k`` is
vertebra ``VERTEBRAE[k]`` and spans from node ``k`` to node ``k + 1``.
"""

from __future__ import annotations

#: The 24 mobile vertebrae, from the sacrum upwards.
VERTEBRAE: tuple[str, ...] = (
    "L5", "L4", "L3", "L2", "L1",
    "T12", "T11", "T10", "T9", "T8", "T7", "T6", "T5", "T4", "T3", "T2", "T1",
    "C7", "C6", "C5", "C4", "C3", "C2", "C1",
)

#: The 25 spinal levels (FEM nodes), from the sacrum upwards: the 24 intervertebral
#: joints L5/S1 ... C1/C2 and the head joint C0/C1.
LEVELS: tuple[str, ...] = tuple(
    f"{upper}/{lower}"
    for upper, lower in zip(VERTEBRAE + ("C0",), ("S1",) + VERTEBRAE, strict=True)
)

#: Spinal zones and the vertebrae whose lower joint belongs to each: the lumbar zone
#: holds the joints L5/S1 ... L1/L2 (five), thoracic T12/L1 ... T1/T2 (twelve),
#: cervical C7/T1 ... C1/C2 (seven). The head joint C0/C1 is posed separately.
ZONES: dict[str, tuple[str, ...]] = {
    "lumbar": VERTEBRAE[0:5],
    "thoracic": VERTEBRAE[5:17],
    "cervical": VERTEBRAE[17:24],
}

#: Rotation axes of every three-DOF joint, in order of application (see body.skeleton).
SPINE_AXES: tuple[str, ...] = ("flexion", "lateral_bending", "axial_rotation")

SIDES: tuple[str, ...] = ("l", "r")

#: Limb segments on each side, proximal to distal.
ARM_SEGMENTS: tuple[str, ...] = ("clavicle", "scapula", "upper_arm", "forearm", "hand")
LEG_SEGMENTS: tuple[str, ...] = ("thigh", "shank", "foot", "toes")

#: All 44 segments: pelvis (with sacrum), 24 vertebrae, head, and per side 5 arm and
#: 4 leg segments.
SEGMENTS: tuple[str, ...] = (
    ("pelvis",) + VERTEBRAE + ("head",)
    + tuple(f"{s}_{side}" for side in SIDES for s in ARM_SEGMENTS)
    + tuple(f"{s}_{side}" for side in SIDES for s in LEG_SEGMENTS)
)

#: Limb joints per side, proximal to distal, and the segment each one carries.
ARM_JOINTS: tuple[str, ...] = ("sternoclavicular", "acromioclavicular", "shoulder", "elbow",
                               "wrist")
LEG_JOINTS: tuple[str, ...] = ("hip", "knee", "ankle", "mtp")

#: The 43 joints that report forces and moments: 25 spinal levels and 18 limb joints.
JOINTS: tuple[str, ...] = (
    LEVELS
    + tuple(f"{j}_{side}" for side in SIDES for j in ARM_JOINTS)
    + tuple(f"{j}_{side}" for side in SIDES for j in LEG_JOINTS)
)
