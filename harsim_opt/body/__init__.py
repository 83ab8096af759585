"""Kinematic human model: DH tree, skeleton of a subject, postures, ranges of motion."""

from .kinematics import (
    Pose,
    as_postures,
    com_jacobian,
    jacobian,
    landmark,
    pose,
    segment_point,
    spine_geometry,
)
from .posture import (
    ground,
    scapulohumeral_split,
    set_arm_elevation,
    set_joints,
    set_spine_zones,
    spine_angles,
    spread_zone,
)
from .rom import check_rom, coupled_limits, dof_limits
from .skeleton import DOF_INDEX, DOF_NAMES, N_DOF, Skeleton, build_skeleton

__all__ = [
    "DOF_INDEX", "DOF_NAMES", "N_DOF", "Pose", "Skeleton", "as_postures", "build_skeleton",
    "check_rom", "com_jacobian", "coupled_limits", "dof_limits", "ground", "jacobian",
    "landmark", "pose",
    "scapulohumeral_split", "segment_point", "set_arm_elevation", "set_joints",
    "set_spine_zones", "spine_angles", "spine_geometry", "spread_zone",
]
