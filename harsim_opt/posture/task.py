"""Tasks for posture prediction, as plain data.

A :class:`Task` says how a subject stands or sits, where the feet are, where hands (or
other body points) must go, which body parts rest on which workplace surfaces, which
object is held and by which hands, and which handling strategy is used
(:mod:`harsim_opt.posture.strategies`). Workplace parts are referred to by strings
``"item.part"`` (``"table.top"``, ``"crate.handle_l"``) resolved against a
:class:`~harsim_opt.environment.Workplace` at prediction time, so that one task can be
reused across a sweep of workplace dimensions.

World frame of :mod:`harsim_opt.body.skeleton`; m, rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..lengths import check_plausible
from ..loads.model import check_contact_options
from ..names import SIDES

STANCES = ("standing", "sitting")


@dataclass(frozen=True)
class HandTarget:
    """Put a body point at a position, optionally with a hand orientation.

    Parameters
    ----------
    landmark : str
        Body point to place: a landmark (``grip_l``, ``fingertip_r``, ...) or a body part
        of :mod:`harsim_opt.posture.bodyparts`.
    position : array_like (3,) or str
        World position, m, or a workplace point reference ``"item.point"``.
    orientation : array_like (3, 3), optional
        World orientation of the landmark's segment frame (columns: its x, y, z axes).
        The hand frame is aligned with the world in the anatomical position (arm hanging,
        palm facing the thigh).
    weight : float
        Relative weight of this target (multiplies the settings' target weight).
    label : str
        Name used in results (default ``landmark``).
    """

    landmark: str
    position: np.ndarray | str
    orientation: np.ndarray | None = None
    weight: float = 1.0
    label: str = ""

    def __post_init__(self):
        if not isinstance(self.landmark, str):
            raise InputError("target.landmark", self.landmark, "must be a landmark name")
        if not isinstance(self.position, str):
            p = np.asarray(self.position, float)
            if p.shape != (3,) or not np.all(np.isfinite(p)):
                raise InputError(f"target {self.landmark}.position", self.position,
                                 "must be [x, y, z] in m or a reference 'item.point'")
            check_plausible(p, f"target {self.landmark}.position", "position", self.position)
            object.__setattr__(self, "position", p)
        if self.orientation is not None:
            r = np.asarray(self.orientation, float)
            if r.shape != (3, 3) or not np.allclose(r.T @ r, np.eye(3), atol=1e-6) \
                    or np.linalg.det(r) < 0:
                raise InputError(f"target {self.landmark}.orientation", self.orientation,
                                 "must be a 3x3 rotation matrix")
            object.__setattr__(self, "orientation", r)
        if not (np.isfinite(self.weight) and self.weight > 0):
            raise InputError(f"target {self.landmark}.weight", self.weight, "must be > 0")
        if not self.label:
            object.__setattr__(self, "label", self.landmark)

    @property
    def side(self) -> str | None:
        """``l`` or ``r`` for a point on one side of the body, else None."""
        s = self.landmark.rsplit("_", 1)
        return s[1] if len(s) == 2 and s[1] in SIDES else None


@dataclass(frozen=True)
class Rest:
    """A body part resting on a workplace surface; by default it becomes a
    :class:`~harsim_opt.loads.model.Support` (a unilateral contact along the surface
    normal) for the evaluator.

    Parameters
    ----------
    part : str
        Body part (:data:`harsim_opt.posture.bodyparts.BODY_PARTS`, a landmark, or a group
        ``feet``, ``ischia``, ``thighs``, ``forearms``, ``elbows``).
    surface : str
        Surface reference ``"item.surface"`` (``"table.top"``, ``"seat.pan"``,
        ``"seat.backrest"``, ``"floor.top"``).
    support : bool
        Whether the evaluator receives a support there.
    stiffness : float, optional
        Compliance of the contact (a cushion), N/m; None: rigid contact.
    friction : float
        Friction coefficient μ of the contact. 0 (the default): frictionless, it pushes
        along the surface normal only. With μ > 0 the contact sticks while pressed
        (held in the surface plane too) and the evaluator warns where it would need more
        than μ.
    push : bool
        True: the person presses on the surface to relieve the back (hands on armrests to
        lift the body, a hand on a table while bending over): the evaluator takes the
        force that relieves the spine most instead of the share its stiffness gives
        (:mod:`harsim_opt.loads.push`); no stiffness then.
    max_force : float, optional
        A push's largest normal force, N (what the person can or will press with); None:
        no cap.
    required : bool
        True: the part is placed on the surface patch (a task, met within the rest
        tolerance). False: the part only may not sink below the surface's plane (a
        unilateral contact, e.g. thighs on a seat pan that the feet on the floor may lift
        off); it becomes a support only where it touches.
    label : str
        Name used in results.
    """

    part: str
    surface: str
    support: bool = True
    stiffness: float | None = None
    required: bool = True
    label: str = ""
    friction: float = 0.0
    push: bool = False
    max_force: float | None = None

    def __post_init__(self):
        if not isinstance(self.part, str):
            raise InputError("rest.part", self.part, "must be a body part name")
        if not isinstance(self.surface, str) or self.surface.count(".") != 1:
            raise InputError("rest.surface", self.surface,
                             "must be a surface reference 'item.surface', e.g. 'table.top'")
        check_contact_options("rest", self.stiffness, self.friction, self.push,
                              self.max_force)
        if self.push and not self.support:
            raise InputError("rest.push", self.push, "a push is a support: it needs "
                                                     "support = true")
        if not self.label:
            object.__setattr__(self, "label", f"{self.part} on {self.surface}")


@dataclass(frozen=True)
class FootPlacement:
    """Where the feet stand: the heels' midpoint ``midpoint`` (x, y on the floor, m), the
    direction the subject faces ``yaw`` (rad from +x towards +y), and the distance
    between the heel points ``width`` (m; None: the model's neutral stance)."""

    midpoint: np.ndarray = field(default_factory=lambda: np.zeros(2))
    yaw: float = 0.0
    width: float | None = None

    def __post_init__(self):
        m = np.asarray(self.midpoint, float)
        if m.shape != (2,) or not np.all(np.isfinite(m)):
            raise InputError("feet.midpoint", self.midpoint, "must be [x, y] in m")
        check_plausible(m, "feet.midpoint", "position", self.midpoint)
        object.__setattr__(self, "midpoint", m)
        if not np.isfinite(self.yaw):
            raise InputError("feet.yaw", self.yaw, "must be a finite angle in rad")
        if self.width is not None and not (np.isfinite(self.width) and self.width > 0):
            raise InputError("feet.width", self.width, "must be a positive distance in m")
        if self.width is not None:
            check_plausible(self.width, "feet.width", "size", self.width)


@dataclass(frozen=True)
class Hold:
    """An object of the workplace held in the hands.

    Its weight (mass × g, downwards) becomes one :class:`~harsim_opt.loads.model.PointLoad`
    per holding hand, split equally, at the grip points; its centre of mass joins the
    body's for balance. With ``targets`` the grips are sent to the item's handles
    ``handle_l``/``handle_r`` (unless the task targets those grips itself).
    """

    item: str
    hands: tuple[str, ...] = SIDES
    targets: bool = True

    def __post_init__(self):
        if not isinstance(self.item, str):
            raise InputError("hold.item", self.item, "must be the name of a workplace item")
        hands = () if isinstance(self.hands, str) else tuple(self.hands)
        if not hands or any(h not in SIDES for h in hands) or len(set(hands)) != len(hands):
            raise InputError("hold.hands", self.hands,
                             "must be a list of hands from ['l', 'r'], e.g. ['l', 'r']")
        object.__setattr__(self, "hands", hands)


@dataclass(frozen=True)
class Task:
    """What the subject does (see module docstring).

    Parameters
    ----------
    stance : {"standing", "sitting"}
        Standing keeps the feet on the floor at ``feet`` (heel and toe heights as equality
        constraints); sitting places the pelvis on ``seat`` and keeps the feet only where a
        rest or ``feet`` says so.
    feet : FootPlacement or None
        Foot placement (standing default: heels' midpoint at the origin, facing +x).
    targets : tuple of HandTarget
    rests : tuple of Rest
    hold : Hold, optional
    strategy : str or tuple of str, optional
        Handling strategy preset name(s) (:data:`harsim_opt.posture.STRATEGIES`).
    seat : str, optional
        Workplace item sat on (default: the first seat).
    neutral : str, optional
        Neutral posture of the skeleton the discomfort is measured from (default
        ``standing`` or ``sitting``; ``sitting_erect`` is available).
    preferred_hand : {"l", "r"}
        The hand that works in one-handed strategies.
    look_at : "hands", str or (3,) float, optional
        What the eyes look at (:mod:`harsim_opt.posture.gaze`): ``"hands"`` (the midpoint
        of the hand targets), a workplace point (``"table.top"``) or a world point, m.
        Default: nothing in particular (no gaze term).
    label : str
    """

    stance: str = "standing"
    feet: FootPlacement | None = None
    targets: tuple[HandTarget, ...] = ()
    rests: tuple[Rest, ...] = ()
    hold: Hold | None = None
    strategy: str | tuple[str, ...] | None = None
    seat: str | None = None
    neutral: str | None = None
    preferred_hand: str = "r"
    look_at: str | tuple[float, float, float] | None = None
    label: str = ""

    def __post_init__(self):
        if self.stance not in STANCES:
            raise InputError("task.stance", self.stance, f"must be one of {', '.join(STANCES)}")
        if self.feet is None and self.stance == "standing":
            object.__setattr__(self, "feet", FootPlacement())
        object.__setattr__(self, "targets", tuple(self.targets))
        object.__setattr__(self, "rests", tuple(self.rests))
        for t in self.targets:
            if not isinstance(t, HandTarget):
                raise InputError("task.targets", t, "must be HandTarget objects")
        for r in self.rests:
            if not isinstance(r, Rest):
                raise InputError("task.rests", r, "must be Rest objects")
        if self.preferred_hand not in SIDES:
            raise InputError("task.preferred_hand", self.preferred_hand, "must be 'l' or 'r'")
        if self.look_at is not None and not isinstance(self.look_at, str):
            point = np.asarray(self.look_at, float)
            if point.shape != (3,) or not np.all(np.isfinite(point)):
                raise InputError("task.look_at", self.look_at,
                                 '"hands", a workplace point or [x, y, z] in m')
            check_plausible(point, "task.look_at", "position", self.look_at)
            object.__setattr__(self, "look_at", tuple(float(v) for v in point))
        if self.look_at == "hands" and not self.targets and self.hold is None:
            raise InputError("task.look_at", self.look_at, "needs hand targets (or a hold)")

    @property
    def neutral_key(self) -> str:
        return self.neutral or ("standing" if self.stance == "standing" else "sitting")

    @classmethod
    def sitting(cls, seat: str = "seat", *, feet_on_floor: bool = True,
                back_on_backrest: bool = False, thighs_on_seat: bool = True,
                **fields) -> Task:
        """A sitting task with the usual rests: ischia on the pan, thighs on or above it
        (unilateral), feet on the floor, optionally the lower back on the backrest;
        ``fields`` as :class:`Task`."""
        rests = [Rest("ischia", f"{seat}.pan")]
        if thighs_on_seat:
            rests.append(Rest("thighs", f"{seat}.pan", required=False))
        if feet_on_floor:
            rests.append(Rest("feet", "floor.top"))
        if back_on_backrest:
            rests.append(Rest("lower_back", f"{seat}.backrest"))
        rests += list(fields.pop("rests", ()))
        return cls(stance="sitting", seat=seat, rests=tuple(rests), **fields)

    @classmethod
    def lift(cls, item: str = "crate", *, hands: tuple[str, ...] = SIDES,
             strategy: str | tuple[str, ...] | None = None, **fields) -> Task:
        """Standing, holding ``item`` by its handles with ``hands``."""
        return cls(hold=Hold(item, hands), strategy=strategy, **fields)
