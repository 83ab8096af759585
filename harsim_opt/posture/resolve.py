"""Task resolution: a :class:`~.task.Task` in a workplace turned into body points and
world positions (targets, rests, a free hand on its thigh, the feet's places, a held
object, obstacles, the seat and the strategy), the fixed input of a
:class:`~.problem.TaskProblem`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body import Skeleton, landmark, pose
from ..environment import Workplace
from ..environment.items import Obstacle
from ..environment.surfaces import Surface
from ..errors import InputError
from ..names import SIDES
from .bodyparts import BodyPoint, body_point, expand_part, thigh_hand_rest
from .strategies import Strategy, resolve_strategy
from .task import Rest, Task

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


def resolve_task(sk: Skeleton, task: Task, wp: Workplace, strategy) -> ResolvedTask:
    strat = resolve_strategy(strategy if strategy is not None else task.strategy)
    one = strat is not None and strat.one_handed
    work, free = task.preferred_hand, "l" if task.preferred_hand == "r" else "r"
    notes: list[str] = []

    targets: list[ResolvedTarget] = []
    for t in task.targets:
        if one and t.side == free:
            notes.append(f"target {t.label} dropped: one-handed with the {work} hand")
            continue
        pos = wp.point(t.position) if isinstance(t.position, str) else t.position
        targets.append(ResolvedTarget(t.label, body_point(sk, t.landmark), np.asarray(pos, float),
                               t.orientation, t.weight))

    hold = None
    if task.hold is not None:
        item = wp[task.hold.item]
        hands = task.hold.hands
        if one:
            hands = (work,) if work in hands else hands[:1]
        handles = item.points()
        missing = [h for h in hands if f"handle_{h}" not in handles]
        if missing:
            raise InputError("hold.item", task.hold.item, "needs points handle_l/handle_r")
        grip_mid = np.mean([handles[f"handle_{h}"] for h in hands], axis=0)
        com = getattr(item, "centre_of_mass", grip_mid)
        hold = (task.hold.item, float(item.mass), hands, np.asarray(com) - grip_mid)
        if task.hold.targets:
            have = {t.point.name for t in targets}
            for h in hands:
                if f"grip_{h}" not in have:
                    targets.append(ResolvedTarget(f"grip_{h} at {task.hold.item}.handle_{h}",
                                           body_point(sk, f"grip_{h}"),
                                           handles[f"handle_{h}"], None, 1.0))

    rests: list[ResolvedRest] = []

    def add_rest(r: Rest):
        surf = wp.surface(r.surface)
        item = wp[r.surface.split(".")[0]]
        for p in expand_part(r.part):
            bp = body_point(sk, p)
            on_floor = (r.support and item.kind == "floor"
                        and p.split("_")[0] in ("heel", "toe"))
            lab = r.label if len(expand_part(r.part)) == 1 else f"{p} on {r.surface}"
            rests.append(ResolvedRest(lab, bp, surf, r.support, r.stiffness, on_floor,
                                      r.required, r.friction, r.push,
                                      r.max_force))

    for r in task.rests:
        add_rest(r)

    thigh_hands: list[tuple[str, BodyPoint, BodyPoint]] = []
    if one and not any(t.point.name.endswith(f"_{free}") for t in targets):
        mode = strat.free_hand
        if mode == "table":
            tops = [n for n in wp if wp[n].kind in ("table", "shelf")]
            if tops:
                add_rest(Rest(f"grip_{free}", f"{tops[0]}.top",
                              label=f"grip_{free} on {tops[0]}.top"))
            else:
                notes.append("supported: no table or shelf, the free hand rests on its thigh")
                mode = "thigh"
        if mode == "thigh":
            thigh_hands.append((f"grip_{free} on thigh_{free}", body_point(sk, f"grip_{free}"),
                                thigh_hand_rest(sk, free)))
            notes.append(f"the {free} hand rests on its thigh: a self-contact, no support "
                         "is passed to the evaluator")

    neutral = task.neutral_key
    if neutral not in sk.neutral:
        raise InputError("task.neutral", neutral, f"must be one of {', '.join(sk.neutral)}")
    seat = None
    if task.stance == "sitting":
        seat_name = task.seat or next(iter(wp.of_kind("seat")), None)
        if seat_name is None:
            raise InputError("task.seat", task.seat, "sitting needs a seat in the workplace")
        seat = wp.surface(f"{seat_name}.pan")

    feet: list[tuple[BodyPoint, np.ndarray]] = []
    placement = (0.0, 0.0, 0.0)
    if task.feet is not None:
        f = task.feet
        placement = (float(f.midpoint[0]), float(f.midpoint[1]), float(f.yaw))
        p0 = pose(sk, sk.neutral["standing"])
        c, s = np.cos(f.yaw), np.sin(f.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        for side in SIDES:
            for kind in FOOT_POINTS:
                pt = landmark(sk, p0, f"{kind}_{side}")[0].copy()
                if f.width is not None:
                    pt[1] = (0.5 if side == "l" else -0.5) * f.width
                world = rot @ pt + np.array([f.midpoint[0], f.midpoint[1], 0.0])
                feet.append((body_point(sk, f"{kind}_{side}"), world))
    obstacles = tuple(wp.obstacles())
    return ResolvedTask(task.stance, neutral, tuple(targets), tuple(rests), tuple(thigh_hands),
                     tuple(feet), hold, obstacles, strat, seat, placement, tuple(notes))
