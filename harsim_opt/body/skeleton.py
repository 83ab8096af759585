"""The whole-body kinematic model of one subject: 44 segments, 115 DOF, a DH tree.

Frames. World: origin on the floor midway between the heels, x anterior, y left, z up.
Every segment frame has its origin at the segment's proximal joint and, in the zero pose,
the world's orientation (x anterior, y left, z up); the zero pose is the anatomical
position with a straight spine, a vertical S1 endplate normal and the pelvis origin (the
midpoint of the hip joint centres) at the world origin.

Degrees of freedom (``DOF_NAMES``), angles in rad, positive as named:

* 0-5: floating base ``base_x, base_y, base_z`` (m, pelvis origin) and ``base_yaw``
  (about z, to the left), ``base_pitch`` (about y: anterior pelvic tilt),
  ``base_roll`` (about x: the left side up), applied in that order.
* 6-77: three per intervertebral joint L5/S1 ... C1/C2 (``names.VERTEBRAE`` order, the
  joint below each vertebra): ``flexion`` (about the vertebra's y axis: forward bending),
  ``lateral_bending`` (about x: to the right), ``axial_rotation`` (about z: to the left).
* 78-80: the head joint C0/C1, the same three axes.
* per arm, left then right (10 each): ``sternoclavicular_elevation``,
  ``sternoclavicular_protraction``, ``scapular_upward_rotation``, ``shoulder_flexion``,
  ``shoulder_abduction``, ``shoulder_rotation`` (internal), ``elbow_flexion``,
  ``forearm_pronation``, ``wrist_flexion`` (palmar), ``wrist_deviation`` (ulnar).
* per leg, left then right (7 each): ``hip_flexion``, ``hip_abduction``, ``hip_rotation``
  (internal), ``knee_flexion``, ``ankle_dorsiflexion``, ``ankle_inversion``, ``mtp_flexion``.

Right-side axes are mirrored so that a positive angle is the same anatomical motion on
both sides.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..anthropometry import Subject, dimensions, segment_inertial, segment_masses, trunk_slices
from ..errors import InputError
from ..names import LEVELS, SEGMENTS, SIDES, SPINE_AXES, VERTEBRAE
from . import proportions as P
from .dh import DHTree, JointAxis, ancestors, build_tree, forward

_X, _Y, _Z = np.eye(3)

BASE_DOFS = ("base_x", "base_y", "base_z", "base_yaw", "base_pitch", "base_roll")
ARM_DOFS = ("sternoclavicular_elevation", "sternoclavicular_protraction",
            "scapular_upward_rotation", "shoulder_flexion", "shoulder_abduction",
            "shoulder_rotation", "elbow_flexion", "forearm_pronation", "wrist_flexion",
            "wrist_deviation")
LEG_DOFS = ("hip_flexion", "hip_abduction", "hip_rotation", "knee_flexion",
            "ankle_dorsiflexion", "ankle_inversion", "mtp_flexion")

DOF_NAMES: tuple[str, ...] = (
    BASE_DOFS
    + tuple(f"{lvl}_{ax}" for lvl in LEVELS for ax in SPINE_AXES)
    + tuple(f"{d}_{s}" for s in SIDES for d in ARM_DOFS)
    + tuple(f"{d}_{s}" for s in SIDES for d in LEG_DOFS)
)
N_DOF = len(DOF_NAMES)
DOF_INDEX = {name: i for i, name in enumerate(DOF_NAMES)}
SEGMENT_INDEX = {name: i for i, name in enumerate(SEGMENTS)}
#: Index of the first DOF of spinal level k (flexion); lateral +1, axial +2.
SPINE_DOF0 = DOF_INDEX[f"{LEVELS[0]}_flexion"]


class Neutral(Mapping):
    """The neutral postures by name (read-only); an unknown name is an
    :class:`InputError`."""

    def __init__(self, postures: Mapping):
        self._postures = dict(postures)

    def __getitem__(self, name):
        if name not in self._postures:
            raise InputError("neutral posture", name,
                             f"must be one of {', '.join(self._postures)}")
        return self._postures[name]

    def __iter__(self):
        return iter(self._postures)

    def __len__(self) -> int:
        return len(self._postures)


def _freeze(values) -> None:
    """Make the numpy arrays among ``values`` read-only."""
    for value in values:
        if isinstance(value, np.ndarray):
            value.flags.writeable = False


@dataclass(frozen=True)
class Skeleton:
    """Kinematic and inertial model of one subject (plain arrays; see module docstring).

    ``segment_row[s]`` is the DH row a segment moves with and ``segment_offset[s]`` the
    constant transform from that row's frame to the segment frame. ``com_local (44, 3)``
    and ``landmarks`` (name -> (segment index, local point)) are in segment frames, m.
    """

    subject: Subject
    tree: DHTree
    segment_row: np.ndarray
    segment_offset: np.ndarray
    row_path: np.ndarray  # (R, R) bool: rows on the path to each row (dh.ancestors)
    mass: np.ndarray
    com_local: np.ndarray
    inertia_local: np.ndarray
    segment_tip_local: np.ndarray
    landmarks: dict
    neutral: dict  # "standing" / "sitting" / "sitting_erect" -> (N_DOF,) posture

    def __post_init__(self):
        """The skeleton is read-only, its arrays (the DH table's, the landmarks' points,
        the neutral postures) too: a posture taken from ``neutral`` and then changed in
        place must not change the person (copy it first)."""
        _freeze(vars(self).values())
        _freeze(vars(self.tree).values())
        _freeze(point for _, point in self.landmarks.values())
        _freeze(self.neutral.values())
        object.__setattr__(self, "neutral", Neutral(self.neutral))

    def __setstate__(self, state: dict) -> None:  # unpickled (a pool's worker): frozen too
        object.__setattr__(self, "__dict__", state)
        self.__post_init__()

    @property
    def body_mass(self) -> float:
        return float(self.mass.sum())

    def segment_length(self) -> np.ndarray:
        """Distance from each segment's proximal joint to its distal end, m (44,)."""
        return np.linalg.norm(self.segment_tip_local, axis=1)


def _ry(angle: float) -> np.ndarray:
    """Rotation about the y axis (positive tilts z towards x), 3x3."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _joint_axes(points: dict, arm_rot: np.ndarray, leg_rot: np.ndarray) -> list[JointAxis]:
    """The 115 single-DOF joints of the zero pose, parents first.

    Limb axes are given in anatomical (neutral standing) directions and turned into the
    zero pose by ``arm_rot`` and ``leg_rot``.
    """
    joints: list[JointAxis] = []

    def add(name, parent, point, direction, prismatic=False):
        joints.append(JointAxis(name, parent, np.asarray(point, float),
                                np.asarray(direction, float), DOF_INDEX[name], prismatic))
        return len(joints) - 1

    origin = np.zeros(3)
    j = -1
    for name, axis in zip(BASE_DOFS[:3], (_X, _Y, _Z), strict=True):
        j = add(name, j, origin, axis, prismatic=True)
    for name, axis in zip(BASE_DOFS[3:], (_Z, _Y, _X), strict=True):
        j = add(name, j, origin, axis)
    pelvis = j

    last = pelvis
    spine_last = {}
    for k, level in enumerate(LEVELS):
        for ax, axis in zip(SPINE_AXES, (_Y, _X, _Z), strict=True):
            last = add(f"{level}_{ax}", last, points["spine"][k], axis)
        spine_last[k] = last

    t2 = spine_last[VERTEBRAE.index("T2")]
    for side, s in zip(SIDES, (1.0, -1.0), strict=True):
        arm = [
            ("sternoclavicular_elevation", "sc", s * _X),
            ("sternoclavicular_protraction", "sc", -s * _Z),
            ("scapular_upward_rotation", "ac", s * _X),
            ("shoulder_flexion", "gh", -_Y), ("shoulder_abduction", "gh", s * _X),
            ("shoulder_rotation", "gh", -s * _Z),
            ("elbow_flexion", "elbow", -_Y), ("forearm_pronation", "elbow", -s * _Z),
            ("wrist_flexion", "wrist", -_Y), ("wrist_deviation", "wrist", -s * _X),
        ]
        last = t2
        for dof, where, axis in arm:
            last = add(f"{dof}_{side}", last, points[f"{where}_{side}"], arm_rot @ axis)
    for side, s in zip(SIDES, (1.0, -1.0), strict=True):
        leg = [
            ("hip_flexion", "hip", -_Y), ("hip_abduction", "hip", s * _X),
            ("hip_rotation", "hip", -s * _Z), ("knee_flexion", "knee", _Y),
            ("ankle_dorsiflexion", "ankle", -_Y), ("ankle_inversion", "ankle", -s * _X),
            ("mtp_flexion", "mtp", _Y),
        ]
        last = pelvis
        for dof, where, axis in leg:
            last = add(f"{dof}_{side}", last, points[f"{where}_{side}"], leg_rot @ axis)
    return joints


def _segment_driver() -> dict[str, str]:
    """Name of the joint whose row each segment moves with."""
    drv = {"pelvis": "base_roll", "head": f"{LEVELS[-1]}_axial_rotation"}
    for k, v in enumerate(VERTEBRAE):
        drv[v] = f"{LEVELS[k]}_axial_rotation"
    for s in SIDES:
        drv.update({f"clavicle_{s}": f"sternoclavicular_protraction_{s}",
                    f"scapula_{s}": f"scapular_upward_rotation_{s}",
                    f"upper_arm_{s}": f"shoulder_rotation_{s}",
                    f"forearm_{s}": f"forearm_pronation_{s}",
                    f"hand_{s}": f"wrist_deviation_{s}",
                    f"thigh_{s}": f"hip_rotation_{s}", f"shank_{s}": f"knee_flexion_{s}",
                    f"foot_{s}": f"ankle_inversion_{s}", f"toes_{s}": f"mtp_flexion_{s}"})
    return drv


def _spine_shape(heights: np.ndarray, flexion: np.ndarray) -> np.ndarray:
    """Sagittal node positions ``(25, 3)`` of a planar spine relative to S1, in the pelvis
    frame, for per-joint flexion angles (rad) and element heights (m)."""
    tilt = np.cumsum(flexion)
    steps = heights[:, None] * np.stack([np.sin(tilt), np.zeros_like(tilt), np.cos(tilt)], 1)
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def _plumb_pitch(heights: np.ndarray, flexion: np.ndarray) -> float:
    """Pelvic tilt (rad) that puts C7/T1 plumb above S1 for a given spinal curvature."""
    v = _spine_shape(heights, flexion)[LEVELS.index("C7/T1")]
    return float(np.arctan2(-v[0], v[2]))


_T2 = VERTEBRAE.index("T2")


def _thorax_tilt(pitch: float, flexion: np.ndarray) -> float:
    """Sagittal tilt (rad) of the T2 vertebra, the arms' parent, in a neutral posture."""
    return pitch + float(flexion[:_T2 + 1].sum())


#: Anatomical points that belong to the arms (the rest of the limbs' belong to the legs).
_ARM_POINTS = ("sc", "ac", "gh", "elbow", "wrist", "fingertip", "grip")
#: Limb segments per side: (segment, proximal point, distal point).
_LIMB_SEGMENTS = (("clavicle", "sc", "ac"), ("scapula", "ac", "gh"),
                  ("upper_arm", "gh", "elbow"), ("forearm", "elbow", "wrist"),
                  ("hand", "wrist", "fingertip"), ("thigh", "hip", "knee"),
                  ("shank", "knee", "ankle"), ("foot", "ankle", "mtp"), ("toes", "mtp", "toe"))


def _is_arm(point: str) -> bool:
    """Whether an anatomical point (``"elbow_l"``) lies on an arm."""
    return point.split("_")[0] in _ARM_POINTS


def build_skeleton(subject: Subject) -> Skeleton:
    """Scale and assemble the whole-body model of ``subject``.

    Legs and arms use the anthropometric lengths. The spine's element heights (vertebral
    body plus the disc below, reference table) are scaled by one factor so that C7/T1
    stands at the ANSUR cervicale height in neutral standing; the head height above C0/C1
    then closes the stature. Each neutral posture tilts the pelvis so that C7/T1 is plumb
    above S1 (a sagittal vertical axis of zero). Limb geometry is laid out in the
    anatomical position of neutral standing, so every limb angle is zero there.
    """
    dims = dimensions(subject)
    s1, spine, heights, pitch_st = _spine_points(dims)

    # anatomical (neutral standing, world-aligned) limb geometry -> zero pose
    arm_rot = _ry(-_thorax_tilt(pitch_st, P.NEUTRAL_SPINE_FLEXION["standing"]))
    leg_rot = _ry(-pitch_st)
    anchor = spine[_T2 + 1]  # the T1/T2 level, top of T2
    anat = {k: v for side in SIDES for k, v in _anatomical_points(dims, side).items()}
    points = {"spine": spine}
    for k, v in anat.items():
        points[k] = anchor + arm_rot @ v if _is_arm(k) else leg_rot @ v

    joints = _joint_axes(points, arm_rot, leg_rot)
    tree = build_tree(joints, N_DOF)
    origin, tip = _segment_ends(spine, s1, anat)
    seg_row, offset = _segment_offsets(tree, joints, origin, points, arm_rot, leg_rot)
    neutral = {kind: _neutral_posture(spine, dims, kind, pitch_st)
               for kind in P.NEUTRAL_SPINE_FLEXION}
    tip["head"] = _head_tip(tree, seg_row[SEGMENT_INDEX["head"]], neutral["standing"], spine,
                            dims.stature)
    tip_local = np.array([tip[s] - origin[s] for s in SEGMENTS])

    mass = segment_masses(subject)
    com_local, inertia = _inertial(subject, tip_local, heights, mass, anat, origin)
    landmarks = _landmarks(anat, origin, tip_local, points)
    return Skeleton(subject, tree, seg_row, offset, ancestors(tree), mass, com_local,
                    inertia, tip_local, landmarks, neutral)


def _spine_points(dims) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The straight spine of the zero pose: S1 (3,) and the nodes S1 ... C0/C1 (25, 3) in
    the pelvis frame and the element heights (24,), m; and the pelvic tilt of neutral
    standing, rad. The reference element heights are scaled so that C7/T1 stands at the
    cervicale height in neutral standing."""
    H = dims.stature
    rho = P.PELVIC_RADIUS * H
    s1 = rho * np.array([-np.sin(P.PELVIC_INCIDENCE), 0.0, np.cos(P.PELVIC_INCIDENCE)])
    flex_st = P.NEUTRAL_SPINE_FLEXION["standing"]

    raw = np.asarray(dims.vertebra_heights_raw_m, float)
    pitch_st = _plumb_pitch(raw, flex_st)  # scale-free
    hip_height = dims.ankle_height + dims.shank + dims.thigh
    tilt = _ry(pitch_st)
    c7 = (tilt @ _spine_shape(raw, flex_st)[LEVELS.index("C7/T1")])[2]
    kappa = (dims.cervicale_height - hip_height - (tilt @ s1)[2]) / c7
    heights = kappa * raw
    spine = s1 + np.cumsum(np.vstack([np.zeros(3), heights[:, None] * _Z]), axis=0)
    return s1, spine, heights, pitch_st


def _anatomical_points(dims, side: str) -> dict[str, np.ndarray]:
    """One side's arm and leg joint centres and landmarks in the anatomical position
    (neutral standing, world-aligned), m: arm points relative to the T1/T2 level, leg,
    ischium and seat points relative to the pelvis origin. Keys end in ``_{side}``."""
    H = dims.stature
    s = 1.0 if side == "l" else -1.0
    sc = H * np.array([P.STERNOCLAVICULAR_ANTERIOR, s * P.STERNOCLAVICULAR_LATERAL,
                       -P.STERNOCLAVICULAR_BELOW_T1T2])
    ac = np.array([sc[0] - P.ACROMION_POSTERIOR * H, s * dims.biacromial_breadth / 2,
                   sc[2] + P.ACROMION_SUPERIOR * H])
    gh = ac - P.GLENOHUMERAL_BELOW_ACROMION * H * _Z
    elbow = gh - dims.upper_arm * _Z
    wrist = elbow - dims.forearm * _Z
    hip = s * (0.5 * P.HIP_CENTRES_OVER_HIP_BREADTH * dims.hip_breadth) * _Y
    knee = hip - dims.thigh * _Z
    ankle = knee - dims.shank * _Z
    mtp = ankle + np.array([P.MTP_BEFORE_ANKLE * dims.foot_length, 0.0,
                            P.MTP_HEIGHT * H - dims.ankle_height])
    heel = ankle + np.array([-P.HEEL_BEHIND_ANKLE * dims.foot_length, 0.0,
                             -dims.ankle_height])
    ischium = H * np.array([-P.ISCHIUM_BEHIND_HIP, s * P.ISCHIUM_LATERAL, -P.ISCHIUM_BELOW_HIP])
    seat = H * np.array([-P.ISCHIUM_BEHIND_HIP, s * P.ISCHIUM_LATERAL,
                         -P.ISCHIUM_BELOW_HIP - P.SEAT_SOFT_TISSUE])
    pts = {"sc": sc, "ac": ac, "gh": gh, "elbow": elbow, "wrist": wrist,
           "fingertip": wrist - dims.hand * _Z,
           "grip": wrist - P.GRIP_FROM_WRIST * dims.hand * _Z,
           "hip": hip, "knee": knee, "ankle": ankle, "mtp": mtp, "heel": heel,
           "toe": heel + dims.foot_length * _X, "ischium": ischium, "seat": seat}
    return {f"{k}_{side}": v for k, v in pts.items()}


def _segment_ends(spine, s1, anat) -> tuple[dict, dict]:
    """Each segment's origin (proximal joint) and distal end, m: trunk segments in the zero
    pose, limb segments in anatomical coordinates (the head's end is added by
    :func:`_head_tip`)."""
    origin: dict[str, np.ndarray] = {"pelvis": np.zeros(3), "head": spine[-1]}
    tip: dict[str, np.ndarray] = {"pelvis": s1}
    for k, v in enumerate(VERTEBRAE):
        origin[v], tip[v] = spine[k], spine[k + 1]
    for side in SIDES:
        for seg, a, b in _LIMB_SEGMENTS:
            name = f"{seg}_{side}"
            origin[name], tip[name] = anat[f"{a}_{side}"], anat[f"{b}_{side}"]
    return origin, tip


def _segment_offsets(tree: DHTree, joints: list[JointAxis], origin: dict, points: dict,
                     arm_rot: np.ndarray, leg_rot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each segment's DH row (44,) and the constant transform from that row's frame to the
    segment frame (44, 4, 4), read off the zero pose: there trunk segment frames are
    world-aligned at their ``origin``, limb segment frames turned with their limb
    (``arm_rot``, ``leg_rot``) at their proximal joint's zero-pose ``points``."""
    names = [j.name for j in joints]
    driver = _segment_driver()
    proximal = {f"{seg}_{side}": f"{a}_{side}" for side in SIDES for seg, a, _ in _LIMB_SEGMENTS}
    zero_frames = forward(tree, np.zeros((1, N_DOF)))[0]
    seg_row = np.array([tree.joint_row[names.index(driver[s])] for s in SEGMENTS])
    offset = np.empty((len(SEGMENTS), 4, 4))
    for i, s in enumerate(SEGMENTS):
        world = np.eye(4)
        if s in proximal:
            world[:3, :3] = arm_rot if _is_arm(proximal[s]) else leg_rot
            world[:3, 3] = points[proximal[s]]
        else:
            world[:3, 3] = origin[s]
        offset[i] = np.linalg.inv(zero_frames[seg_row[i]]) @ world
    return seg_row, offset


def _head_tip(tree: DHTree, head_row: int, standing: np.ndarray, spine: np.ndarray,
              stature: float) -> np.ndarray:
    """The vertex in the zero pose, m: above C0/C1 by what closes the stature in neutral
    ``standing`` (the head moves with DH row ``head_row``)."""
    c0 = forward(tree, standing[None])[0][head_row][:3, 3]
    return spine[-1] + (stature - c0[2]) * _Z


def _inertial(subject, tip_local, heights, mass, anat, origin):
    """Segment centres of mass (44, 3) and principal moments of inertia (44, 3), local."""
    inert = segment_inertial(subject)
    slices = trunk_slices(subject, heights)
    com = np.zeros((len(SEGMENTS), 3))
    moments = np.zeros((len(SEGMENTS), 3))
    for i, s in enumerate(SEGMENTS):
        length = np.linalg.norm(tip_local[i])
        along = tip_local[i] / max(length, 1e-12)
        if s in VERTEBRAE:
            com[i] = 0.5 * tip_local[i] + slices.anterior_offset_m[VERTEBRAE.index(s)] * _X
        elif s == "pelvis":
            com[i] = 0.5 * tip_local[i]
        elif s.startswith("foot"):
            side = s[-1]
            heel = anat[f"heel_{side}"] - origin[s]
            foot_length = np.linalg.norm(anat[f"toe_{side}"] - anat[f"heel_{side}"])
            com[i] = heel + inert.com_fraction[i] * foot_length * _X
            com[i, 2] = 0.5 * heel[2]
        elif s == "head":  # de Leva CERV-VERT fraction, measured down from the vertex
            com[i] = tip_local[i] - (1.0 - inert.com_fraction[i]) * inert.ref_length_m[i] * along
        elif s.startswith("hand"):  # de Leva WJC-MET3 length, not wrist-fingertip
            com[i] = inert.com_fraction[i] * inert.ref_length_m[i] * along
        else:
            com[i] = inert.com_fraction[i] * length * along
        if inert.has_inertia[i]:
            moments[i] = mass[i] * (inert.radii_fraction[i] * inert.ref_length_m[i]) ** 2
    return com, moments


def _landmarks(anat, origin, tip_local, points) -> dict:
    """Named points on segments: (segment index, local position), m. Limb segment frames
    are anatomically aligned, so limb points are anatomical offsets; pelvis points are
    taken from the zero pose, where the pelvis frame is the world frame."""
    lm = {"vertex": (SEGMENT_INDEX["head"], tip_local[SEGMENT_INDEX["head"]])}
    places = {"acromion": ("scapula", "ac"), "shoulder": ("upper_arm", "gh"),
              "elbow": ("forearm", "elbow"), "wrist": ("hand", "wrist"),
              "grip": ("hand", "grip"), "fingertip": ("hand", "fingertip"),
              "hip": ("thigh", "hip"), "knee": ("shank", "knee"), "ankle": ("foot", "ankle"),
              "heel": ("foot", "heel"), "mtp": ("toes", "mtp"), "toe": ("toes", "toe")}
    for side in SIDES:
        for name, (seg, point) in places.items():
            seg_name = f"{seg}_{side}"
            lm[f"{name}_{side}"] = (SEGMENT_INDEX[seg_name],
                                    anat[f"{point}_{side}"] - origin[seg_name])
        for name in ("ischium", "seat"):
            lm[f"{name}_{side}"] = (SEGMENT_INDEX["pelvis"], points[f"{name}_{side}"])
    return lm


def _neutral_posture(spine, dims, kind: str, pitch_standing: float) -> np.ndarray:
    """Neutral standing or sitting posture (N_DOF,).

    Spine: the cited neutral curvature of :mod:`proportions`; pelvis tilted so that C7/T1
    is plumb above S1; head upright; arms hanging. Standing: every limb angle zero (the
    anatomical position). Sitting: thighs horizontal, knees at 90 deg, feet flat. The
    heels' midpoint stands at the origin.
    """
    q = np.zeros(N_DOF)
    flex = P.NEUTRAL_SPINE_FLEXION[kind]
    q[SPINE_DOF0:SPINE_DOF0 + 3 * len(VERTEBRAE):3] = flex
    pitch = _plumb_pitch(np.diff(spine[:, 2]), flex)
    q[DOF_INDEX["base_pitch"]] = pitch
    q[DOF_INDEX["C0/C1_flexion"]] = -(pitch + flex.sum())  # head upright
    heel_x = -P.HEEL_BEHIND_ANKLE * dims.foot_length
    hip_height = dims.ankle_height + dims.shank + dims.thigh
    if kind.startswith("sitting"):
        arm = _thorax_tilt(pitch, flex) - _thorax_tilt(pitch_standing,
                                                       P.NEUTRAL_SPINE_FLEXION["standing"])
        for s in SIDES:
            q[DOF_INDEX[f"hip_flexion_{s}"]] = np.pi / 2 + pitch - pitch_standing
            q[DOF_INDEX[f"knee_flexion_{s}"]] = np.pi / 2
            q[DOF_INDEX[f"shoulder_flexion_{s}"]] = arm
        heel_x += dims.thigh
        hip_height -= dims.thigh
    q[DOF_INDEX["base_x"]] = -heel_x
    q[DOF_INDEX["base_z"]] = hip_height
    return q
