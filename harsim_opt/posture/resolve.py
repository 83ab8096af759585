"""Task resolution: a :class:`~.task.Task` in a workplace turned into body points and
world positions (targets, rests, a free hand on its thigh, the feet's places, a held
object, obstacles, the seat and the strategy), the fixed input of a
:class:`~.problem.TaskProblem`."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..body import Skeleton, landmark, pose
from ..environment import Workplace
from ..environment.items import Obstacle
from ..environment.surfaces import Surface
from ..errors import InputError
from ..loads.applied import resolve_point
from ..loads.model import PointLoad
from ..names import SIDES
from .bodyparts import BodyPoint, body_point, expand_part, thigh_hand_rest
from .strategies import Strategy, resolve_strategy
from .task import FootPlacement, Rest, Task

#: Foot points held by equalities (standing): the heel (x, y and height), the ball (the
#: MTP joint: lateral position and height) and the toe tip (height), at their places in the
#: neutral stance moved to the foot placement; with the foot's roll (the z component of its
#: lateral axis) at zero these fix the foot and its toes. Heel and toe tip span the support
#: polygon.
FOOT_POINTS = ("heel", "mtp", "toe")


@dataclass(frozen=True)
class ResolvedTarget:
    label: str
    point: BodyPoint
    position: np.ndarray
    orientation: np.ndarray | None
    weight: float


@dataclass(frozen=True)
class ResolvedRest:
    label: str
    point: BodyPoint
    surface: Surface
    support: bool
    stiffness: float | None
    on_floor: bool  # a foot point on the floor: the evaluator's floor clamp
    required: bool = True
    friction: float = 0.0
    push: bool = False
    max_force: float | None = None


@dataclass(frozen=True)
class ResolvedTask:
    stance: str
    neutral: str
    targets: tuple[ResolvedTarget, ...]
    rests: tuple[ResolvedRest, ...]
    thigh_hands: tuple[tuple[str, BodyPoint, BodyPoint], ...]
    feet: tuple[tuple[BodyPoint, np.ndarray], ...]
    hold: tuple[str, float, tuple[str, ...], np.ndarray] | None
    obstacles: tuple[Obstacle, ...]
    strategy: Strategy | None
    seat: Surface | None
    placement: tuple[float, float, float] | np.ndarray
    notes: tuple[str, ...]
    look_at: np.ndarray | None = None  # (3,) world point the eyes look at, m
    #: the scenario's loads on the body: (point, force N, moment N·m), world axes
    loads: tuple[tuple[BodyPoint, np.ndarray, np.ndarray], ...] = ()


def resolve_task(sk: Skeleton, task: Task, wp: Workplace, strategy,
                 loads: Sequence[PointLoad] = ()) -> ResolvedTask:
    """``task`` in ``wp`` resolved for ``sk``; ``strategy`` (None: the task's own) may drop
    the free hand's targets and place that hand (one-handed strategies); ``loads`` (the
    scenario's, on body segments) join the balance."""
    strat = resolve_strategy(strategy if strategy is not None else task.strategy)
    one = strat is not None and strat.one_handed
    free = "l" if task.preferred_hand == "r" else "r"
    notes: list[str] = []
    targets = _targets(sk, task, wp, free if one else None, notes)
    hold = None
    if task.hold is not None:
        hold, grips = _hold(sk, task, wp, one, {t.point.name for t in targets})
        targets += grips
    rests = [rest for r in task.rests for rest in _resolve_rest(sk, wp, r)]
    thigh_hands: list[tuple[str, BodyPoint, BodyPoint]] = []
    if one and not any(t.point.name.endswith(f"_{free}") for t in targets):
        free_rests, thigh_hands = _free_hand(sk, wp, strat.free_hand, free, notes)
        rests += free_rests

    neutral = task.neutral_key
    if neutral not in sk.neutral:
        raise InputError("task.neutral", neutral, f"must be one of {', '.join(sk.neutral)}")
    seat = _seat(task, wp)
    feet, placement = _feet(sk, task.feet) if task.feet is not None else ([], (0.0, 0.0, 0.0))
    look_at = _look_at(task, wp, targets, notes)
    return ResolvedTask(task.stance, neutral, tuple(targets), tuple(rests), tuple(thigh_hands),
                        tuple(feet), hold, tuple(wp.obstacles()), strat, seat, placement,
                        tuple(notes), look_at,
                        tuple(_load(sk, ld) for ld in loads))


def _load(sk: Skeleton, load: PointLoad) -> tuple[BodyPoint, np.ndarray, np.ndarray]:
    """A load's body point (in its segment's frame), force and moment."""
    if not isinstance(load, PointLoad):
        raise InputError("loads", load, "must be harsim_opt.loads.PointLoad objects")
    local = resolve_point(sk, load.segment, load.point)
    bp = BodyPoint(load.label or f"load on {load.segment}", load.segment, local)
    return bp, load.force, load.moment


def _look_at(task: Task, wp: Workplace, targets: list[ResolvedTarget],
             notes: list[str]) -> np.ndarray | None:
    """The world point (m) the eyes look at: the midpoint of the (remaining) hand
    targets, a workplace point or the task's own; None without ``look_at`` (and, with a
    note, for ``"hands"`` when no target is left)."""
    if task.look_at is None:
        return None
    if task.look_at == "hands":
        if not targets:
            notes.append('look_at = "hands" without hand targets: no gaze term')
            return None
        return np.mean([t.position for t in targets], axis=0)
    if isinstance(task.look_at, str):
        return np.asarray(wp.point(task.look_at), float)
    return np.asarray(task.look_at, float)


def _targets(sk: Skeleton, task: Task, wp: Workplace, free: str | None,
             notes: list[str]) -> list[ResolvedTarget]:
    """The task's targets at their world positions, m; those of the ``free`` hand (of a
    one-handed strategy, else None) are dropped, with a note."""
    targets = []
    for t in task.targets:
        if free is not None and t.side == free:
            notes.append(f"target {t.label} dropped: one-handed with the "
                         f"{task.preferred_hand} hand")
            continue
        pos = wp.point(t.position) if isinstance(t.position, str) else t.position
        targets.append(ResolvedTarget(t.label, body_point(sk, t.landmark), np.asarray(pos, float),
                                      t.orientation, t.weight))
    return targets


def _hold(sk: Skeleton, task: Task, wp: Workplace, one: bool, have: set[str]):
    """The held object as (item, mass kg, holding hands, centre of mass from the grips'
    midpoint m), one-handed held by the preferred hand if it is among the holding hands;
    with ``hold.targets`` also a target at its handle for each holding hand's grip point
    not in ``have`` (already targeted)."""
    name = task.hold.item
    item = wp[name]
    hands = task.hold.hands
    if one:
        work = task.preferred_hand
        hands = (work,) if work in hands else hands[:1]
    handles = item.points()
    if any(f"handle_{h}" not in handles for h in hands):
        raise InputError("hold.item", name, "needs points handle_l/handle_r")
    grip_mid = np.mean([handles[f"handle_{h}"] for h in hands], axis=0)
    com = getattr(item, "centre_of_mass", grip_mid)
    grips = [ResolvedTarget(f"grip_{h} at {name}.handle_{h}", body_point(sk, f"grip_{h}"),
                            handles[f"handle_{h}"], None, 1.0)
             for h in hands if task.hold.targets and f"grip_{h}" not in have]
    return (name, float(item.mass), hands, np.asarray(com) - grip_mid), grips


def _resolve_rest(sk: Skeleton, wp: Workplace, r: Rest) -> list[ResolvedRest]:
    """The rest ``r``, one per point of its body part (those of a multi-point part labelled
    ``"<point> on <surface>"``)."""
    surf = wp.surface(r.surface)
    item = wp[r.surface.split(".")[0]]
    parts = expand_part(r.part)
    out = []
    for p in parts:
        bp = body_point(sk, p)
        on_floor = r.support and item.kind == "floor" and p.split("_")[0] in ("heel", "toe")
        label = r.label if len(parts) == 1 else f"{p} on {r.surface}"
        out.append(ResolvedRest(label, bp, surf, r.support, r.stiffness, on_floor, r.required,
                                r.friction, r.push, r.max_force))
    return out


def _free_hand(sk: Skeleton, wp: Workplace, mode: str, free: str, notes: list[str]):
    """Where the free hand of a one-handed strategy goes (``mode``): on the first table or
    shelf top ("table"; without one, on its thigh), on its thigh ("thigh", a self-contact)
    or nowhere ("free"). Returns its rests and thigh hands (label, hand, thigh point)."""
    if mode == "table":
        tops = [n for n in wp if wp[n].kind in ("table", "shelf")]
        if tops:
            return _resolve_rest(sk, wp, Rest(f"grip_{free}", f"{tops[0]}.top", push=True,
                                       label=f"grip_{free} on {tops[0]}.top")), []
        notes.append("supported: no table or shelf, the free hand rests on its thigh")
        mode = "thigh"
    if mode != "thigh":
        return [], []
    notes.append(f"the {free} hand rests on its thigh: a self-contact, no support "
                 "is passed to the evaluator")
    return [], [(f"grip_{free} on thigh_{free}", body_point(sk, f"grip_{free}"),
                 thigh_hand_rest(sk, free))]


def _seat(task: Task, wp: Workplace) -> Surface | None:
    """The pan sat on (sitting: the task's seat or the workplace's first), else None."""
    if task.stance != "sitting":
        return None
    seat_name = task.seat or next(iter(wp.of_kind("seat")), None)
    if seat_name is None:
        raise InputError("task.seat", task.seat, "sitting needs a seat in the workplace")
    return wp.surface(f"{seat_name}.pan")


def _feet(sk: Skeleton, f: FootPlacement):
    """The foot points (:data:`FOOT_POINTS`) at their world places: those of the neutral
    stance (the feet ``f.width`` apart, m, if given) turned by ``f.yaw`` and moved to
    ``f.midpoint``; and the placement (x, y m, yaw rad)."""
    p0 = pose(sk, sk.neutral["standing"])
    c, s = np.cos(f.yaw), np.sin(f.yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    feet: list[tuple[BodyPoint, np.ndarray]] = []
    for side in SIDES:
        for kind in FOOT_POINTS:
            pt = landmark(sk, p0, f"{kind}_{side}")[0].copy()
            if f.width is not None:
                pt[1] = (0.5 if side == "l" else -0.5) * f.width
            world = rot @ pt + np.array([f.midpoint[0], f.midpoint[1], 0.0])
            feet.append((body_point(sk, f"{kind}_{side}"), world))
    return feet, (float(f.midpoint[0]), float(f.midpoint[1]), float(f.yaw))
