"""Task-driven posture prediction: a sequence of QPs on the reduced posture variables.

Each iteration linearises the task at the current reduced posture ``z`` (52 variables,
the spine posed by zone: :mod:`.reduced`) with the body Jacobians (:mod:`.fastkin`,
mapped by ``S``) and solves one QP (:mod:`.qp`) for the step ``dz``:

* costs: hand targets (position, m; optional orientation, rad); required rests (the
  resting point on its surface patch, m); a free hand on its thigh (one-handed
  strategies); the discomfort ``½ Σ C_j (z_j - zref_j)²``
  (weights per joint group, :data:`DEFAULT_WEIGHTS`, per rad²; base translations per m²
  about the foot or seat placement); a step damping ``½ Σ μ_j dz_j²``;
* bounds: ranges of motion mapped to ``z`` (:mod:`.reduced`), strategy bounds, and a
  largest step (a safety net, normally inactive);
* equalities: the feet placed flat on the floor (standing; :data:`FOOT_POINTS`);
* inequalities: the hamstrings' knee-dependent hip flexion limit per leg,
  ``A S dz <= b - A q`` (:func:`harsim_opt.body.coupled_limits`, exact: linear in ``q``);
  balance (the horizontal projection of the centre of mass of body and
  held object inside the support polygon — the convex hull of heel and toe points and of
  points resting on bearing surfaces — shrunk by a margin); optional rests above their
  surface's plane; non-penetration of hand, forearm, thigh, knee (and, for held objects,
  shank) points into obstacles, ``d + nᵀ J dz >= tissue`` with ``d, n`` the obstacle
  primitive's signed distance and normal (a conservative linearisation: these signed
  distances are convex). When the linearised constraints cannot all be met, the QP is
  re-solved in its elastic form (:mod:`.qp`).

Near the solution (and from a warm start near its targets) the task terms leave the
objective and become linearised equalities ``J dz = -e`` (the **exact form**, an SQP step
with its own OSQP object); the weighted form below brings a cold start there and is the
fallback when the targets cannot be met.

Design choices, each forced by a measurement on the lifting and table tasks:

* **Targets as equalities near the solution (exact form).** With weighted targets and
  shifts (next item) a warm sweep point needed 7 iterations: 2-3 to follow the moved
  target, then one per shift update, each cutting the target error by only 5-100x. Once
  the targets are close (a warm start within :attr:`Settings.newton_radius`, or a cold
  prediction whose weighted step fell below :attr:`Settings.exact_step`), the task rows
  are equality constraints and the curvature is the Lagrangian's Hessian: the
  discomfort's plus ``Σ y·∇²p`` with ``y`` the QP's multipliers of the task rows, of the
  feet equalities and of the balance rows (a centre-of-mass Hessian,
  :meth:`.fastkin.Kinematics.com_hessian`); a warm start takes the previous
  prediction's multipliers. Steps then converge quadratically: 3 iterations per warm
  sweep point (errors ~3e-2, 6e-4, 4e-7 rad). Two details were needed for that: (1) the
  Hessian is indefinite (eigenvalues down to -1 from the feet's reactions) and its
  projection onto the semidefinite cone bent the step, so ``ρ GᵀG`` of the equality rows
  (tasks and feet, ``ρ = 0.3 w``) is added, which changes no step (``G dz`` is fixed) and
  makes Cholesky succeed; it shifts the QP's multipliers by ``-ρ G dz``, which is put back
  before they enter the next Hessian (left in, the vertical hand force was 25x off after
  a 1 cm move, and the convergence linear); (2) no such penalty on inequalities: on an
  inactive balance row it left a spurious multiplier that decayed linearly (14
  iterations for 5 cm steps instead of 3). Infeasible exact QPs (a target beyond reach,
  or in conflict with a limit or balance), or exact steps that do not halve the target
  error, hand over to the weighted form for the rest of the prediction, restarted where
  the exact form was entered (posture and shifts) with as many iterations more: such tasks
  follow today's path and end as before, reported infeasible with their distances
  (continuing from the exact form's last posture with its multipliers as shifts settled
  at worse compromises: 3.2 cm instead of 6.7 mm for a P95 man at a low table).
  The exact QPs are harder for ADMM than the lifted weighted ones (on one degenerate QP
  ~450-1700 ADMM iterations to 1e-5, weighted 75-275), hence their looser first
  tolerance (below). Clarabel solved the same QPs robustly in 7-8 interior-point
  iterations but took ~1-1.5 ms each, no faster than OSQP's typical ~0.6 ms.
* **Moderate task weights plus multiplier shifts** (the approach from a cold start and the
  fallback). Weights of 10⁵ per m² (to meet a target
  within 1 mm by weight alone) make the QP so ill-conditioned that OSQP needs 10⁴ ADMM
  iterations or fails; at 300 per m² the median QP takes 75 iterations. Exactness then
  comes from the method of multipliers: once the step is small, each task residual is
  shifted by ``y / w`` with ``y <- w (e + y/w)`` (an augmented Lagrangian), which drives
  reachable targets to zero error in a few updates. When an update does not halve the
  errors the target is taken as not exactly reachable and the shifts freeze, so an
  unreachable task converges to the weighted compromise (and is reported infeasible).
* **Newton model near the solution.** At a compromise between targets and discomfort the
  weighted errors are multipliers of order 1, and the Gauss-Newton model misses their
  curvature ``Σ (w e)·∇²p``: iterations then converge linearly (ratio ~0.75 per step for
  the arm's elbow-shoulder valley). Once every task error is below
  :attr:`Settings.newton_radius` that curvature is added (:func:`.fastkin.Kinematics.
  force_hessian`), projected onto the positive semidefinite cone. The curvature shapes
  only the path, not the converged point (the gradient terms fix that), so through the
  multiplier phase (a step below :attr:`Settings.curvature_step` right after a shift
  update) the previous factor is kept: recomputing it (``force_hessian`` and ``eigh``,
  ~0.4 ms) in each iteration of a warm sweep point saved no iteration.
* **Levenberg-Marquardt damping with a watchdog**, not a box trust region: a box makes
  dozens of bounds active at once, where ADMM needs thousands of iterations and
  polishing fails. ``λ`` (per rad², per m²) is multiplied by 4 after a step that raised
  the merit ``f + ½ν|v|²`` (task errors and discomfort ``f``, constraint violations
  ``v``) and halved after one that lowered it; it damps the oscillation at singular
  configurations (a straight arm at its elbow limit). Merits before and after a shift
  update are not comparable, so after a shift update ``λ`` is halved as after an accepted
  step (left frozen, it damped the whole multiplier phase: one iteration more per warm
  sweep point; comparing the merits under the old shifts instead raised ``λ`` and froze
  the shifts of a reachable target 1 µm short).

Iterations stop when the largest step component is below
:attr:`Settings.step_tolerance` (1e-6 rad or m) and the shifts have settled (a change
below 1e-9), in the exact form also when the next step predicted from the last
contraction ratio (``size² / previous size``) is below it with the targets met to 1e-6 m
(under quadratic convergence the actual next step is far smaller: measured ~1e-8), or
after :attr:`Settings.max_iterations`. The step tolerance was 1e-8: once
the shifts have settled the remaining steps are below 1e-7, and stopping at 1e-6 saves
one iteration per warm sweep point and moves the postures by < 1e-7 rad. The result is a
:class:`PosturePrediction`: failures, unreachable targets and violated constraints are
reported in it, never raised.

Warm start. A previous :class:`PosturePrediction` as ``start`` passes on its posture and
its multipliers (:attr:`PosturePrediction.multipliers`, plain data: the predictor keeps
no state between predictions but its OSQP objects, which are reset); within the Newton
radius of its targets it starts in the exact form. For a reachable task the warm
prediction converges to the cold one's optimum (measured on the table sweep: within
1.2e-7 rad; the weighted form alone, ``exact_targets=False``, gives the same postures).
For an unreachable task the shifts freeze where an update stops cutting the errors,
which depends on the path: a warm and a cold prediction may settle at different
compromises (measured: up to 1.6 rad apart for hands 1.6 m ahead),
both reported infeasible with their distances. Also tried, and left out: carrying the
Levenberg-Marquardt ``λ`` over (the first step, undamped, overshoots along the flat
directions: 9 iterations instead of 7, weighted form) and warm-starting OSQP from the
previous prediction's last QP (its first QP still needs ~175 ADMM iterations, no gain).

Speed (P50 man, one core, ``harsim-opt bench posture``, a noisy 2-core machine shared with
other jobs): a warm sweep point (table height moved by 1 cm) takes a median of 3
iterations (was 7 with the weighted form alone), ~8-11 ms CPU and 9-11 ms wall across
runs (was 18-20 ms). The exact QPs have their own OSQP solver whose first attempt stops
at 1e-3 before the polish (which is exact when the active set is right; at 1e-5 they
took up to 3300 ADMM iterations: warm 12-14 ms, squat lift ~90 ms). Cold table tasks
take ~11 iterations (was 16), ~35-45 ms; crate lifts 15-23 (was 18-28), ~55-85 ms.

Determinism. Every prediction resets the OSQP state it uses (warm start, rho) and the
adaptive-rho interval is fixed, so the same task, workplace and start give bit-identical
postures from a fresh :class:`PosturePredictor` (and :func:`predict_posture`). A reused
predictor agrees to rounding (~1e-15 rad): OSQP keeps the data scaling of a structure's
first problem.

Restart. A cold start points the arms at their targets (``Settings.seed_arms``). For the
P95 man at a table near his hanging-hand height (0.79 m) that start leads to a second,
worse local solution (elbows bent 36-41 deg, trunk flexed: discomfort 0.5-0.6 against
0.14-0.18 with straight arms, peak IDP 1.2-1.5 against 0.66 MPa) where the watchdog
cycles with period 3 (λ 0.2 -> 0.8 -> 0.4, steps 0.07-0.14 rad, fingertips dipping
2-7 mm into the top) until ``max_iterations``, landing in a different phase for tables
2 mm apart: the study objective jumped from 0.665 to 1.28 MPa. So a cold prediction that
does not converge is repeated from the placed neutral with hanging arms, and in that run
a large step (at least ``shift_step``) that raises the merit is undone and ``λ`` raised,
so the merit only falls and no cycle forms; the prediction with the lower
:attr:`PosturePrediction.merit` (its own objective) is kept, with a note. Rejecting such
steps in every run instead made one stoop lift of the handling-strategies example miss
its target by more than 2 cm and cost 4 iterations per cold table task, so the first run
is as before.

The method is local: a hand that starts below a table top and must reach above it slides
along the nearest face and may stay blocked there (reported as infeasible).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.linalg
from scipy.spatial.transform import Rotation

from ..body import Skeleton, check_rom, coupled_limits, landmark, pose
from ..body.kinematics import segment_index
from ..constants import GRAVITY
from ..environment import Workplace
from ..environment.items import Obstacle
from ..environment.surfaces import Surface
from ..errors import InputError, RangeOfMotionWarning
from ..loads.model import PointLoad, Support
from ..names import SIDES
from .bodyparts import BodyPoint, body_point, expand_part, penetration_points, thigh_hand_rest
from .fastkin import Kinematics, KinState
from .qp import (
    ConstraintBlock,
    CostTerm,
    OsqpSolver,
    Pattern,
    QPMatrices,
    QPResult,
    QPTerms,
    assemble,
    solve_cvxpy,
)
from .reduced import ReducedMap, reduced_map
from .strategies import Strategy, resolve_strategy
from .task import HandTarget, Task

#: Discomfort weights per rad² (base translations per m²) by lookup key of
#: :class:`~.reduced.ReducedMap` (most specific key first). **Model assumption**: relative
#: values chosen so that reaching uses the arm before the trunk and the trunk before the
#: neck, and that lateral bending, axial rotation and the shoulder girdle are avoided; no
#: publication is behind the numbers.
DEFAULT_WEIGHTS: dict[str, float] = {
    "base_translation": 1.0, "base_rotation": 0.1,
    "spine_flexion": 1.0, "spine_lateral_bending": 4.0, "spine_axial_rotation": 4.0,
    "cervical": 2.0, "head": 2.0,
    "sternoclavicular": 4.0, "scapular": 2.0, "shoulder": 0.5, "shoulder_rotation": 1.0,
    "elbow": 0.2, "forearm": 0.5, "wrist": 1.0,
    "hip": 0.5, "hip_abduction": 2.0, "hip_rotation": 2.0, "knee": 0.5, "ankle": 2.0,
    "mtp": 5.0,
}

#: Where the ischia sit on a seat pan, in front of its rear edge, m (model assumption:
#: about 13 cm, capped at half the pan depth).
ISCHIA_FROM_BACKREST = 0.13

SLACK_GROUPS = ("feet", "balance", "rest", "penetration", "hamstrings")
#: Foot points held by equalities (standing): the heel (x, y and height), the ball (the
#: MTP joint: lateral position and height) and the toe tip (height), at their places in the
#: neutral stance moved to the foot placement; with the foot's roll (the z component of its
#: lateral axis) at zero these fix the foot and its toes. Heel and toe tip span the support
#: polygon.
FOOT_POINTS = ("heel", "mtp", "toe")
#: Weighted errors (per m) below which a point's second-order term is skipped.
FORCE_FLOOR = 1e-6
#: Penalty ``ρ`` of the exact form's equality rows per unit of their task weight (the
#: feet: of the rest weight): any ρ large enough for Cholesky gives the same step; near
#: ``ρ = 100`` per m² the exact QPs took the fewest ADMM iterations (on one degenerate QP:
#: ρ = 10: ~600, 100: ~450, 300: ~750, 1000: ~800); 0.3 x 300 = 90.
EXACT_GAIN = 0.3
QP_SOLVERS = ("osqp", "cvxpy")


@dataclass(frozen=True)
class Settings:
    """Numerical settings of posture prediction.

    Units: m and rad; weights per m² (positions) or per rad² (angles). Defaults are the
    values the module docstring's measurements led to.
    """

    # stopping and acceptance
    max_iterations: int = 100
    step_tolerance: float = 1e-6  # rad (m for base translations): stop criterion
    target_tolerance: float = 1e-3  # m: a target closer than this is reached
    angle_tolerance: float = np.radians(1.0)  # rad: an orientation target is reached
    rest_tolerance: float = 1e-3  # m: a rest (and the feet) is met
    constraint_tolerance: float = 1e-6  # m, rad: a bound or inequality counts as active
    # task weights (relative to the discomfort weights, which are of order 1 per rad²)
    target_weight: float = 300.0  # per m²
    orientation_weight: float = 10.0  # per rad²
    rest_weight: float = 300.0  # per m²
    # multiplier shifts (augmented Lagrangian)
    max_shift: float = 0.2  # m (rad): largest shift y / w of a task residual
    shift_tolerance: float = 1e-9  # m (rad): the shifts have settled
    shift_step: float = 1e-3  # rad (m): shifts are updated after steps smaller than this
    shift_progress: float = 0.5  # an update must cut the task errors to this fraction
    # step control
    damping: float = 1e-3  # per rad² (per m²): smallest step damping μ_min
    lm_start: float = 0.1  # initial Levenberg-Marquardt damping λ
    lm_min: float = 1e-3  # smallest λ
    lm_max: float = 1e4  # largest λ
    max_rotation_step: float = 0.5  # rad: largest angle change per iteration
    max_translation_step: float = 0.15  # m: largest base translation per iteration
    merit_penalty: float = 1e6  # per m² (per rad²): ν of the watchdog's merit function
    second_order: bool = True  # add the task errors' curvature near the solution
    exact_targets: bool = True  # targets as linearised equalities near the solution
    exact_step: float = 1e-3  # rad (m): ... after a weighted step below this (or warm)
    lm_exact: float = 1e-3  # λ on entering the exact form
    newton_radius: float = 0.1  # m (rad): ... once every task error is below this
    curvature_step: float = 1e-3  # rad (m): ... and kept after steps smaller than this
    # geometry of balance and contacts
    balance_margin: float = 0.02  # m: the support polygon is shrunk by this much
    balance_min_normal_z: float = 0.1  # rests on surfaces with a smaller normal z do not bear
    patch_margin: float = 0.01  # m: resting points are placed this far inside their patch
    touch_tolerance: float = 0.005  # m: an optional rest this close to its surface touches
    # elastic form of the QP
    slack_penalty: float = 1e2  # per m: linear penalty of the slacks
    slack_quadratic: float = 1e4  # per m²: quadratic penalty of the slacks
    # OSQP
    eps: float = 1e-7  # absolute and relative tolerance (when the first polish fails)
    eps_fast: float = 1e-5  # tolerance of the first, polished attempt
    eps_fast_exact: float = 1e-3  # ... in the exact form (its polish is exact)
    osqp_max_iter: int = 4000  # ADMM iterations per attempt (an unfinished step is used)
    polish: bool = True
    # model
    spread: str = "equal"  # zone spreading mode (body.spread_zone)
    weights: Mapping[str, float] = field(default_factory=dict)  # discomfort overrides
    qp_solver: str = "osqp"  # "osqp", or "cvxpy" (the slow readable reference)
    seed_arms: bool = True  # cold start: point the arms at their hand targets

    def __post_init__(self):
        if self.qp_solver not in QP_SOLVERS:
            raise InputError("settings.qp_solver", self.qp_solver,
                             f"must be one of {', '.join(QP_SOLVERS)}")
        if self.max_iterations < 1:
            raise InputError("settings.max_iterations", self.max_iterations, "must be >= 1")


@dataclass(frozen=True)
class PosturePrediction:
    """The predicted posture and the evidence of how well the task is met.

    Attributes
    ----------
    q : ndarray (N_DOF,)
        Posture, rad (base translations m).
    z : ndarray (52,)
        Reduced variables (displacements from ``neutral``).
    feasible : bool
        Every target reached (``Settings.target_tolerance``, ``angle_tolerance``), every
        required rest met and no optional rest sunk in (``rest_tolerance``), the feet on
        their places, the centre of mass inside the shrunk support polygon, no penetration
        and the hamstrings' limits kept (``constraint_tolerance``), and no QP failed.
    converged : bool
        The step fell below ``Settings.step_tolerance`` with settled shifts.
    status : str
        ``converged``, ``max_iterations`` or ``qp_failed: <solver status>``.
    iterations : int
        Gauss-Newton iterations (QPs solved): at most ``Settings.max_iterations`` plus
        those of an exact form that was abandoned.
    solve_time : float
        Wall time of the prediction, s.
    target_distance : dict
        Remaining distance per target label, m.
    target_angle : dict
        Remaining orientation error per oriented target, rad.
    rest_distance : dict
        Per required rest: the distance of its skin point from the surface patch, m; per
        optional rest: the signed gap to the surface's plane (+ lifted off, - sunk in), m.
    active : tuple of str
        Limits active at the result: DOF or zone bounds (``L1/L2_flexion upper``),
        strategy bounds, ``hamstrings_l``/``_r`` (the knee-dependent hip flexion limit),
        ``balance``, ``penetration <point> in <obstacle>``.
    balance_margin : float
        Distance of the (combined) centre of mass inside the unshrunk support polygon, m
        (negative outside; nan when there is no polygon).
    centre_of_mass : ndarray (3,)
        Centre of mass of body and held object, m.
    support_polygon : ndarray (k, 2)
        Vertices of the support polygon (counter-clockwise), m.
    clearance : float
        Smallest skin clearance to an obstacle, m (inf without obstacles).
    supports, loads : tuple
        :class:`~harsim_opt.loads.model.Support` and
        :class:`~harsim_opt.loads.model.PointLoad` objects for the evaluator.
    feet_on_floor : bool
        Whether the evaluator should clamp the feet to the floor.
    warnings : tuple
        Range-of-motion warnings of :func:`harsim_opt.body.check_rom`.
    qp_status : tuple of str
        Solver status of each QP.
    neutral, strategy : str
    notes : tuple of str
        Modelling notes (e.g. a free hand on the thigh gives no support).
    multipliers : dict
        Converged multipliers ``y`` per task term (the exact form's, or the weighted form's
        shifts: the same at convergence) and, from the exact form, of the balance rows:
        passed on when the prediction is the ``start`` of the next one in a sweep.
    merit : float
        The prediction's own objective at ``q``: discomfort plus weighted task errors
        (without shifts) plus ``½ ν |violations|²`` (the watchdog's merit function).
    """

    q: np.ndarray
    z: np.ndarray
    feasible: bool
    converged: bool
    status: str
    iterations: int
    solve_time: float
    target_distance: dict
    target_angle: dict
    rest_distance: dict
    active: tuple[str, ...]
    balance_margin: float
    centre_of_mass: np.ndarray
    support_polygon: np.ndarray
    clearance: float
    supports: tuple[Support, ...]
    loads: tuple[PointLoad, ...]
    feet_on_floor: bool
    warnings: tuple[RangeOfMotionWarning, ...]
    qp_status: tuple[str, ...]
    neutral: str
    strategy: str | None
    notes: tuple[str, ...] = ()
    multipliers: dict = field(default_factory=dict)
    merit: float = np.nan

    def evaluator_inputs(self) -> dict:
        """Keyword arguments for :func:`harsim_opt.evaluate.evaluate`: ``loads``,
        ``supports``, ``feet_on_floor``."""
        return {"loads": self.loads, "supports": self.supports,
                "feet_on_floor": self.feet_on_floor}


# --------------------------------------------------------------------------------------
# task resolution


@dataclass(frozen=True)
class _Target:
    label: str
    point: BodyPoint
    position: np.ndarray
    orientation: np.ndarray | None
    weight: float


@dataclass(frozen=True)
class _Rest:
    label: str
    point: BodyPoint
    surface: Surface
    support: bool
    stiffness: float | None
    on_floor: bool  # a foot point on the floor: the evaluator's floor clamp
    required: bool = True


@dataclass(frozen=True)
class _Resolved:
    stance: str
    neutral: str
    targets: tuple[_Target, ...]
    rests: tuple[_Rest, ...]
    thigh_hands: tuple[tuple[str, BodyPoint, BodyPoint], ...]
    feet: tuple[tuple[BodyPoint, np.ndarray], ...]
    hold: tuple[str, float, tuple[str, ...], np.ndarray] | None
    obstacles: tuple[Obstacle, ...]
    strategy: Strategy | None
    seat: Surface | None
    placement: tuple[float, float, float] | np.ndarray
    notes: tuple[str, ...]


def _resolve(sk: Skeleton, task: Task, wp: Workplace, strategy) -> _Resolved:
    strat = resolve_strategy(strategy if strategy is not None else task.strategy)
    one = strat is not None and strat.one_handed
    work, free = task.preferred_hand, "l" if task.preferred_hand == "r" else "r"
    notes: list[str] = []

    targets: list[_Target] = []
    for t in task.targets:
        if one and t.side == free:
            notes.append(f"target {t.label} dropped: one-handed with the {work} hand")
            continue
        pos = wp.point(t.position) if isinstance(t.position, str) else t.position
        targets.append(_Target(t.label, body_point(sk, t.landmark), np.asarray(pos, float),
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
                    targets.append(_Target(f"grip_{h} at {task.hold.item}.handle_{h}",
                                           body_point(sk, f"grip_{h}"),
                                           handles[f"handle_{h}"], None, 1.0))

    rests: list[_Rest] = []

    def add_rest(part, ref, support, stiffness, label, required=True):
        surf = wp.surface(ref)
        item = wp[ref.split(".")[0]]
        for p in expand_part(part):
            bp = body_point(sk, p)
            on_floor = item.kind == "floor" and p.split("_")[0] in ("heel", "toe")
            lab = label if len(expand_part(part)) == 1 else f"{p} on {ref}"
            rests.append(_Rest(lab, bp, surf, support, stiffness, on_floor, required))

    for r in task.rests:
        add_rest(r.part, r.surface, r.support, r.stiffness, r.label, r.required)

    thigh_hands: list[tuple[str, BodyPoint, BodyPoint]] = []
    if one and not any(t.point.name.endswith(f"_{free}") for t in targets):
        mode = strat.free_hand
        if mode == "table":
            tops = [n for n in wp if wp[n].kind in ("table", "shelf")]
            if tops:
                add_rest(f"grip_{free}", f"{tops[0]}.top", True, None,
                         f"grip_{free} on {tops[0]}.top")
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
    return _Resolved(task.stance, neutral, tuple(targets), tuple(rests), tuple(thigh_hands),
                     tuple(feet), hold, obstacles, strat, seat, placement, tuple(notes))


# --------------------------------------------------------------------------------------
# the problem: fixed structure, linearised each iteration


def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, no repeated vertex) of 2-D points (Andrew's
    monotone chain)."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) <= 2:
        return np.array(pts, float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-14:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-14:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], float)


def _edges(hull: np.ndarray, capacity: int) -> tuple[np.ndarray, np.ndarray, int]:
    """Inward unit normals ``(capacity, 2)`` and points ``(capacity, 2)`` of the hull's
    edges (a segment gives both its normals, a point four axis directions); unused rows
    are zero. Returns also the number of used rows."""
    normals = np.zeros((capacity, 2))
    points = np.zeros((capacity, 2))
    h = len(hull)
    if h >= 3:
        d = np.roll(hull, -1, axis=0) - hull
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.linalg.norm(d, axis=1)[:, None]
        normals[:h], points[:h] = nrm, hull
        return normals, points, h
    if h == 2:
        d = (hull[1] - hull[0]) / np.linalg.norm(hull[1] - hull[0])
        nrm = np.array([-d[1], d[0]])
        normals[:2], points[:2] = [nrm, -nrm], hull
        return normals, points, 2
    if h == 1:
        normals[:4] = [[1, 0], [-1, 0], [0, 1], [0, -1]]
        points[:4] = hull[0]
        return normals, points, 4
    return normals, points, 0


@dataclass
class _State:
    q: np.ndarray
    frames: np.ndarray
    points: np.ndarray  # (K, 3)
    J: np.ndarray  # (K, 6, n)
    com_body: np.ndarray
    com: np.ndarray  # with the held object
    J_com: np.ndarray  # (3, n)
    kin: KinState
    J_lin_dof: np.ndarray  # (K, 3, N_DOF)
    J_com_dof: np.ndarray  # (3, N_DOF): the body's centre of mass
    forces: np.ndarray | None = None  # weighted task errors at the points, set by terms()
    near: bool = False  # every task error within the Newton radius, set by terms()
    balance_normals: np.ndarray | None = None  # (edges, 2), set by terms()


class _Problem:
    """The structure of one task's QPs and their linearisation at a posture."""

    def __init__(self, sk: Skeleton, rmap: ReducedMap, res: _Resolved, settings: Settings,
                 kinematics: Kinematics | None = None):
        self.sk, self.rmap, self.res, self.set = sk, rmap, res, settings
        points: list[BodyPoint] = []

        def add(bp: BodyPoint) -> int:
            points.append(bp)
            return len(points) - 1

        self.i_target = [add(t.point) for t in res.targets]
        self.i_rest = [add(r.point) for r in res.rests]
        self.i_thigh = [(add(a), add(b)) for _, a, b in res.thigh_hands]
        self.i_feet = [add(bp) for bp, _ in res.feet]
        self.i_hold = [add(body_point(sk, f"grip_{h}")) for h in res.hold[2]] if res.hold else []
        pen = []
        for k, ob in enumerate(res.obstacles):
            for _, bp in penetration_points(sk, ob.groups):
                pen.append((k, add(bp), bp.thickness, f"{bp.name} in {ob.label}"))
        self.pen = pen
        self.points = points
        self.seg = np.array([segment_index(bp.segment) for bp in points], int)
        self.local = np.array([bp.local for bp in points]).reshape(-1, 3)
        self.rows = np.concatenate([sk.segment_row[self.seg], sk.segment_row]).astype(int)
        self.K = len(points)
        self.kin = kinematics if kinematics is not None else Kinematics(sk)
        self.on = self.kin.on(self.seg)
        #: multiplier estimates ``y`` per task term (augmented Lagrangian shifts: the
        #: term's residual is ``e + y / w``), updated near convergence
        self.shifts: dict[str, np.ndarray] = {}
        self.frozen = False
        self.last_error: float | None = None
        self.contact_forces = np.zeros((self.K, 3))
        self.deltas: dict[str, np.ndarray] = {}
        self.force_maps: dict[str, list] = {}
        self.task_weights: dict[str, np.ndarray] = {}

        # structural dependency of each point (and of the centre of mass) on z
        nz = (rmap.S != 0).astype(float)
        self.dep = (self.on @ nz) > 0  # (K, n)
        self.dep_com = nz[self.kin.moves_segment.any(axis=1)].any(axis=0)

        # rests that bear weight join the support polygon
        self.i_bearing = [j for j, r in enumerate(res.rests)
                          if r.surface.normal[2] >= settings.balance_min_normal_z]
        n_poly = sum(not bp.name.startswith("mtp") for bp, _ in res.feet) + len(self.i_bearing)
        self.poly_capacity = max(n_poly, 4) if n_poly else 0
        self.i_optional = [j for j, r in enumerate(res.rests) if not r.required]

        # weights, references, bounds
        strat = res.strategy
        sources = ([strat.weights] if strat else []) + [settings.weights, DEFAULT_WEIGHTS]
        self.C = np.array([_lookup(keys, sources, 1.0) for keys in rmap.keys])
        self.z_ref = np.zeros(rmap.n)
        lower, upper = rmap.lower.copy(), rmap.upper.copy()
        self.lower_source = list(rmap.lower_source)
        self.upper_source = list(rmap.upper_source)
        if strat:
            for j, keys in enumerate(rmap.keys):
                b = _lookup(keys, [strat.bounds], None)
                if b is None:
                    continue
                shift = 0.0 if rmap.names[j].split("_")[0] in ("lumbar", "thoracic",
                                                                "cervical") \
                    else rmap.q_neutral[rmap.S[:, j] != 0][0]
                lo, hi = b
                if lo is not None and lo - shift > lower[j]:
                    lower[j] = lo - shift
                    self.lower_source[j] = f"{rmap.names[j]} (strategy {strat.name})"
                if hi is not None and hi - shift < upper[j]:
                    upper[j] = hi - shift
                    self.upper_source[j] = f"{rmap.names[j]} (strategy {strat.name})"
                if lower[j] > upper[j]:
                    lower[j] = upper[j]
        self.lower, self.upper = lower, upper
        # limits joining two DOFs, A q <= b, as rows of z (one per leg: the hamstrings)
        A, self.coupled_b, rows = coupled_limits()
        self.coupled_A, self.coupled_G = A, A @ rmap.S
        self.coupled_labels = tuple(f"hamstrings_{dof.rsplit('_', 1)[1]}" for *_, dof in rows)
        self.largest = np.where(rmap.translation, settings.max_translation_step,
                                settings.max_rotation_step)
        self._place()
        self._feet_rows()
        #: without bearing rests the support polygon is the feet's, fixed
        self.fixed_edges = (_edges(self.polygon(None), self.poly_capacity)
                            if self.poly_capacity and not self.i_bearing else None)

    def _feet_rows(self):
        """The rows of the feet equalities: per foot seven independent equalities fix the
        foot (6 DOF) and the toes: heel x, y, z; ball (MTP) lateral position and z; toe-tip
        z; roll. ``feet_rows`` holds (point, direction) per row, None for a roll row."""
        c, sn = np.cos(self.res.placement[2]), np.sin(self.res.placement[2])
        ex, ey, ez = np.eye(3)
        lateral = np.array([-sn, c, 0.0])
        rows, labels, targets, heels, points = [], [], [], [], []
        for (bp, tgt), i in zip(self.res.feet, self.i_feet, strict=True):
            kind = bp.name.split("_")[0]
            for d in {"heel": (ex, ey, ez), "mtp": (lateral, ez), "toe": (ez,)}[kind]:
                rows.append((i, d))
                targets.append(tgt)
                labels.append(f"feet on floor {bp.name}")
            if kind == "heel":
                rows.append(None)
                heels.append(i)
                labels.append(f"foot roll {bp.name[-1]}")
            points += [i] * (len(rows) - len(points))
        self.feet_rows = rows
        self.feet_labels = tuple(labels)
        self.feet_lin = [k for k, r in enumerate(rows) if r is not None]
        self.feet_roll = [k for k, r in enumerate(rows) if r is None]
        self.feet_point = np.array([rows[k][0] for k in self.feet_lin], int)
        self.feet_dir = np.array([rows[k][1] for k in self.feet_lin]).reshape(-1, 3)
        self.feet_target = np.array(targets).reshape(-1, 3)
        self.feet_heel = np.array(heels, int)
        self.feet_mask = self.dep[points].reshape(-1, self.rmap.n)

    # placement of the neutral on the floor or the seat: the discomfort's base reference
    def _place(self):
        rmap, res = self.rmap, self.res
        iz = {n: rmap.index(n) for n in ("base_x", "base_y", "base_z", "base_yaw")}
        q0 = rmap.q_neutral
        if res.stance == "sitting":
            p = pose(self.sk, q0)
            mid = 0.5 * (landmark(self.sk, p, "seat_l")[0] + landmark(self.sk, p, "seat_r")[0])
            pan = res.seat
            back = pan.centre - pan.half_extent[0] * pan.u
            where = back + min(ISCHIA_FROM_BACKREST, pan.half_extent[0]) * pan.u
            shift = where - mid
            for k, name in enumerate(("base_x", "base_y", "base_z")):
                self.z_ref[iz[name]] = shift[k]
        x0, y0, yaw = self.res.placement
        if yaw or x0 or y0:
            bx, by = q0[[0, 1]] + self.z_ref[[iz["base_x"], iz["base_y"]]]
            c, s = np.cos(yaw), np.sin(yaw)
            self.z_ref[iz["base_x"]] += c * bx - s * by + x0 - bx
            self.z_ref[iz["base_y"]] += s * bx + c * by + y0 - by
            self.z_ref[iz["base_yaw"]] += yaw

    def start(self, start, seed: bool = True) -> np.ndarray:
        """Reduced start variables: the placed neutral (``seed``: its arms pointed at their
        targets), or a given posture, clipped into the ranges of motion (strategy bounds
        are approached step by step)."""
        if start is None:
            z = self.z_ref.copy()
            if self.set.seed_arms and seed:
                z = self._seed_arms(z)
        elif isinstance(start, PosturePrediction):
            z = self.rmap.reduce(start.q)
        else:
            q = np.asarray(start, float)
            if q.shape != (self.rmap.S.shape[0],) or not np.all(np.isfinite(q)):
                raise InputError("start", f"array of shape {q.shape}",
                                 f"must be one finite posture of {self.rmap.S.shape[0]} values")
            z = self.rmap.reduce(q)
        return np.clip(z, self.rmap.lower, self.rmap.upper)

    def _seed_arms(self, z: np.ndarray) -> np.ndarray:
        """Point each arm with a hand target at it (two-link arm, law of cosines): a cold
        start whose hands begin near their targets, above a table rather than under it.

        Shoulder flexion turns the arm forward from hanging, abduction outwards (the
        angles are composed approximately, in the world frame of the placed neutral);
        the elbow bends so that the shoulder-to-point distance matches the target's.
        """
        ks = self.kin.state(self.rmap.posture(z))
        frames = ks.frames
        z = z.copy()
        done = set()
        def world(segment: int, local: np.ndarray) -> np.ndarray:
            return frames[segment, :3, :3] @ local + frames[segment, :3, 3]

        for t in self.res.targets:
            seg = self.res_segment(t.point)
            if seg is None or seg[1] in done:
                continue
            side = seg[1]
            done.add(side)
            shoulder = world(*self.sk.landmarks[f"shoulder_{side}"])
            elbow = world(*self.sk.landmarks[f"elbow_{side}"])
            point = world(segment_index(t.point.segment), t.point.local)
            a = float(np.linalg.norm(elbow - shoulder))
            b = float(np.linalg.norm(point - elbow))
            v = t.position - shoulder
            dist = float(np.linalg.norm(v))
            if dist < 1e-6:
                continue
            d = min(max(dist, abs(a - b) + 1e-6), a + b)
            cos_e = (a * a + b * b - d * d) / (2 * a * b)
            elbow_flex = np.pi - float(np.arccos(np.clip(cos_e, -1.0, 1.0)))
            cos_s = (a * a + d * d - b * b) / (2 * a * d)
            alpha = float(np.arccos(np.clip(cos_s, -1.0, 1.0)))
            u = v / dist
            outward = 1.0 if side == "l" else -1.0
            flex = float(np.arctan2(u[0], -u[2])) - alpha
            abd = float(np.arcsin(np.clip(outward * u[1], 0.0, 1.0)))
            for name, value in ((f"shoulder_flexion_{side}", flex),
                                (f"shoulder_abduction_{side}", abd),
                                (f"elbow_flexion_{side}", elbow_flex)):
                j = self.rmap.index(name)
                z[j] = value - self.rmap.q_neutral[self.rmap.S[:, j] != 0][0]
        return np.clip(z, self.lower, self.upper)

    @staticmethod
    def res_segment(bp: BodyPoint) -> tuple[str, str] | None:
        """(segment kind, side) of a point on a hand or forearm, else None."""
        kind, _, side = bp.segment.rpartition("_")
        return (kind, side) if kind in ("hand", "forearm") and side in SIDES else None

    def advance(self, z: np.ndarray, dz: np.ndarray) -> np.ndarray:
        """``z + dz`` kept inside the bounds it had reached (rounding of the QP solution
        must not leave the range of motion)."""
        lo = np.where(z >= self.lower, self.lower, -np.inf)
        hi = np.where(z <= self.upper, self.upper, np.inf)
        znew = z + dz
        lo = np.where(znew >= self.lower, self.lower, lo)
        hi = np.where(znew <= self.upper, self.upper, hi)
        return np.clip(znew, lo, hi)

    def state(self, z: np.ndarray) -> _State:
        S, kin = self.rmap.S, self.kin
        q = self.rmap.posture(z)
        ks = kin.state(q)
        frames = ks.frames
        world = (np.einsum("kij,kj->ki", frames[self.seg, :3, :3], self.local)
                 + frames[self.seg, :3, 3])
        J_dof = kin.point_jacobians(ks, self.on, world)  # (K, 6, N_DOF)
        J = (J_dof.reshape(-1, S.shape[0]) @ S).reshape(self.K, 6, -1)  # one GEMM
        lin = J_dof[:, :3]
        J_com_dof = kin.com_jacobian(ks)
        J_com = J_com_dof @ S
        com_body = ks.body_com
        com = com_body
        if self.res.hold is not None and self.res.hold[1] > 0:
            _, m, _, offset = self.res.hold
            M = kin.M
            c_obj = world[self.i_hold].mean(axis=0) + offset
            J_obj = J[self.i_hold, :3].mean(axis=0)
            com = (M * com_body + m * c_obj) / (M + m)
            J_com = (M * J_com + m * J_obj) / (M + m)
        return _State(q, frames, world, J, com_body, com, J_com, ks, lin, J_com_dof)

    def polygon(self, st: _State) -> np.ndarray:
        """Support polygon vertices (counter-clockwise), m."""
        pts = [target[:2] for bp, target in self.res.feet if not bp.name.startswith("mtp")]
        for j in self.i_bearing:
            r, i = self.res.rests[j], self.i_rest[j]
            if r.required or r.surface.height(st.points[i]) - r.point.thickness \
                    <= self.set.touch_tolerance:
                pts.append(st.points[i][:2])
        return _hull(np.array(pts).reshape(-1, 2)) if pts else np.zeros((0, 2))

    def take_multipliers(self, duals: dict) -> None:
        """Keep the QP multipliers of the feet equalities as forces at the foot points
        (``y d`` per row)."""
        forces = np.zeros((self.K, 3))
        y = duals.get("feet on floor")
        if y is not None and len(y) == len(self.feet_rows):
            for yk, item in zip(y, self.feet_rows, strict=True):
                if item is not None:
                    forces[item[0]] += yk * item[1]
        self.contact_forces = forces

    def near(self, terms: QPTerms) -> bool:
        """Whether every task error (without its shift) is within the Newton radius."""
        for c in terms.costs:
            y = self.shifts.get(c.name)
            e = c.e if y is None else c.e - y / c.w
            if np.any(np.abs(e) > self.set.newton_radius):
                return False
        return True

    def true_error(self, terms: QPTerms) -> float:
        """Largest task error without the shifts, m (rad)."""
        out = 0.0
        for c in terms.costs:
            y = self.shifts.get(c.name)
            e = c.e if y is None else c.e - y / c.w
            out = max(out, float(np.max(np.abs(e))) if e.size else 0.0)
        return out

    def update_shifts(self, terms: QPTerms) -> float:
        """Method-of-multipliers update ``y <- w (e + y/w)`` of every task term (kept
        within ``Settings.max_shift`` m or rad of the target); returns the largest change
        of a shift ``y / w``. Once an update fails to cut the task errors to
        ``Settings.shift_progress`` of their value at the previous update, the targets are
        taken as not exactly reachable (a constraint or a limit is in the way) and the
        shifts are frozen: the prediction then converges to the weighted compromise."""
        if self.frozen:
            return 0.0
        err = self.true_error(terms)
        if self.last_error is not None and err > self.set.shift_progress * self.last_error:
            self.frozen = True
            return 0.0
        self.last_error = err
        change = 0.0
        cap = self.set.max_shift
        for c in terms.costs:
            old = self.shifts.get(c.name, np.zeros_like(c.e))
            new = np.clip(c.w * c.e, -cap * c.w, cap * c.w)
            change = max(change, float(np.max(np.abs(new - old) / c.w)))
            self.shifts[c.name] = new
            self.deltas[c.name] = new - old
        return change

    def reshift(self, terms: QPTerms, st: _State) -> QPTerms:
        """``terms`` (and ``st.forces``) with the residuals moved by the last shift update:
        what :meth:`terms` would return now, without re-linearising."""
        costs = []
        forces = np.zeros((self.K, 3))
        for c in terms.costs:
            d = self.deltas.get(c.name)
            e = c.e if d is None else c.e + d / c.w
            costs.append(replace(c, e=e))
            for i, B in self.force_maps.get(c.name, ()):
                forces[i] += B @ (c.w * e)
        self.deltas = {}
        st.forces = forces
        st.near = not costs or max(float(np.max(np.abs(c.e))) for c in costs) \
            < self.set.newton_radius
        return replace(terms, costs=costs)

    def _mask(self, i: int, rows: int) -> np.ndarray:
        return np.broadcast_to(self.dep[i], (rows, self.rmap.n))

    def terms(self, z: np.ndarray, st: _State, *, exact: bool = False) -> QPTerms:
        """The QP terms linearised at ``z``: task terms as weighted costs with their
        multiplier shifts or, ``exact``, as linearised equalities ``J dz = -e`` (hard
        constraint blocks named as the costs, listed first)."""
        s, res, n = self.set, self.res, self.rmap.n
        costs: list[CostTerm] = []
        blocks: list[ConstraintBlock] = []
        forces = np.zeros((self.K, 3))  # shifted weighted errors at the points (per m)

        def add(name, J, e, w, mask, at=()):
            """A task term with its multiplier shift; ``at`` lists (point, B) with the
            force on the point ``B @ (w e)``."""
            w = np.broadcast_to(np.asarray(w, float), e.shape).copy()
            if not exact:
                e = e + self.shifts.get(name, 0.0) / w
            costs.append(CostTerm(name, J, e, w, mask))
            self.force_maps[name] = at
            self.task_weights[name] = w
            for i, B in at:
                forces[i] += B @ (w * e)

        eye = np.eye(3)
        for t, i in zip(res.targets, self.i_target, strict=True):
            add(f"target {t.label}", st.J[i, :3], st.points[i] - t.position,
                s.target_weight * t.weight, self._mask(i, 3), [(i, eye)])
            if t.orientation is not None:
                rot = st.frames[self.seg[i], :3, :3]
                add(f"orientation {t.label}", st.J[i, 3:],
                    Rotation.from_matrix(rot @ t.orientation.T).as_rotvec(),
                    s.orientation_weight * t.weight, self._mask(i, 3))
        for r, i in zip(res.rests, self.i_rest, strict=True):
            if not r.required:
                continue
            # the gap to the surface's plane and, outside the patch (less a margin), the
            # tangential distance back onto it
            surf = r.surface
            axes = np.vstack([surf.normal, surf.tangents])  # (3, 3)
            loc = surf.local(st.points[i])
            half = np.asarray(surf.half_extent)
            inner = half - np.minimum(s.patch_margin, 0.5 * half)
            out = loc - np.clip(loc, -inner, inner)
            gain = np.array([1.0, *(out != 0.0)])
            e = np.array([surf.height(st.points[i]) - r.point.thickness, *out])
            add(f"rest {r.label}", gain[:, None] * (axes @ st.J[i, :3]), e, s.rest_weight,
                self._mask(i, 3), [(i, axes.T)])
        for (label, _, _), (a, b) in zip(res.thigh_hands, self.i_thigh, strict=True):
            add(f"rest {label}", st.J[a, :3] - st.J[b, :3], st.points[a] - st.points[b],
                s.rest_weight, self._mask(a, 3) | self._mask(b, 3), [(a, eye), (b, -eye)])
        if res.feet:
            rows, heels = self.feet_lin, self.feet_heel
            G = np.empty((len(self.feet_rows), n))
            e = np.empty(len(self.feet_rows))
            G[rows] = np.einsum("rj,rjn->rn", self.feet_dir, st.J[self.feet_point, :3])
            e[rows] = np.einsum("rj,rj->r", self.feet_dir,
                                st.points[self.feet_point] - self.feet_target)
            # roll: d(y_z)/dt = (ω × y)_z = ω_x y_y - ω_y y_x, y the foot's lateral axis
            y = st.frames[self.seg[heels], :3, 1]
            G[self.feet_roll] = y[:, 1, None] * st.J[heels, 3] - y[:, 0, None] * st.J[heels, 4]
            e[self.feet_roll] = y[:, 2]
            blocks.append(ConstraintBlock("feet on floor", G, -e, -e, self.feet_mask,
                                          SLACK_GROUPS.index("feet"), self.feet_labels))
        if self.poly_capacity:
            normals, corners, used = self.fixed_edges or _edges(self.polygon(st),
                                                                self.poly_capacity)
            st.balance_normals = normals
            G = normals @ st.J_com[:2]
            lower = s.balance_margin - np.einsum("ij,ij->i", normals, st.com[:2] - corners)
            lower[used:] = -np.inf
            G[used:] = 0.0
            mask = np.broadcast_to(self.dep_com, G.shape)
            blocks.append(ConstraintBlock("balance", G, lower, np.full(len(G), np.inf), mask,
                                          SLACK_GROUPS.index("balance"),
                                          tuple(f"balance edge {k}" for k in range(len(G)))))
        if self.i_optional:
            rows = [self.i_rest[j] for j in self.i_optional]
            surf = [res.rests[j].surface for j in self.i_optional]
            G = np.array([sf.normal @ st.J[i, :3] for sf, i in zip(surf, rows, strict=True)])
            lower = np.array([res.rests[j].point.thickness - sf.height(st.points[i])
                              for j, sf, i in zip(self.i_optional, surf, rows, strict=True)])
            blocks.append(ConstraintBlock(
                "optional rests", G, lower, np.full(len(rows), np.inf), self.dep[rows],
                SLACK_GROUPS.index("rest"),
                tuple(f"rest {res.rests[j].label}" for j in self.i_optional)))
        G = self.coupled_G
        blocks.append(ConstraintBlock("hamstrings", G, np.full(len(G), -np.inf),
                                      self.coupled_b - self.coupled_A @ st.q, G != 0,
                                      SLACK_GROUPS.index("hamstrings"), self.coupled_labels))
        if self.pen:
            G = np.zeros((len(self.pen), n))
            lower = np.zeros(len(self.pen))
            for k, ob in enumerate(res.obstacles):
                rows = [r for r, (ko, *_) in enumerate(self.pen) if ko == k]
                idx = np.array([self.pen[r][1] for r in rows])
                d, nrm = ob.primitive.distance_and_normal(st.points[idx])
                G[rows] = np.einsum("kj,kjn->kn", nrm, st.J[idx, :3])
                lower[rows] = np.array([self.pen[r][2] for r in rows]) - d
            mask = self.dep[[p[1] for p in self.pen]]
            blocks.append(ConstraintBlock("penetration", G, lower, np.full(len(G), np.inf),
                                          mask, SLACK_GROUPS.index("penetration"),
                                          tuple(p[3] for p in self.pen)))
        st.forces = forces
        st.near = not costs or max(float(np.max(np.abs(c.e))) for c in costs) \
            < s.newton_radius
        if exact:
            blocks = [ConstraintBlock(c.name, c.J, -c.e, -c.e, c.mask, None,
                                      tuple(f"{c.name} [{k}]" for k in range(len(c.e))))
                      for c in costs] + blocks
            costs = []
        return QPTerms(self.rmap.names, z.copy(), self.z_ref, self.C,
                       np.full(n, s.damping), self.lower - z, self.upper - z, costs, blocks,
                       SLACK_GROUPS, s.slack_penalty, s.slack_quadratic).with_step(self.largest)

    def merit(self, z: np.ndarray, st: _State) -> float:
        """The prediction's own objective at ``z``: discomfort, weighted task errors
        (without shifts) and the penalty of the constraint violations (:func:`_merit`)."""
        shifts, self.shifts = self.shifts, {}
        try:
            return _merit(self.terms(z, st), self.set.merit_penalty)
        finally:
            self.shifts = shifts

    def task_names(self) -> list[str]:
        """Names of the task terms (costs, or equality blocks in the exact form)."""
        return list(self.force_maps)

    def task_forces(self, y: Mapping[str, np.ndarray]) -> np.ndarray:
        """Forces ``(K, 3)`` at the body points of task multipliers ``y`` (per term)."""
        forces = np.zeros((self.K, 3))
        for name, at in self.force_maps.items():
            v = y.get(name)
            if v is not None:
                for i, B in at:
                    forces[i] += B @ v
        return forces

    def exact_error(self, terms: QPTerms) -> float:
        """Largest task error of exact-form terms, m (rad)."""
        out = 0.0
        for b in terms.blocks:
            if b.name in self.force_maps and b.lower.size:
                out = max(out, float(np.max(np.abs(b.lower))))
        return out

    def curvature(self, st: _State) -> np.ndarray | None:
        """The second-order curvature factor (Newton model) once every task error is
        within :attr:`Settings.newton_radius`; far away None, the Gauss-Newton model (large
        weighted errors make the second-order part dominate and mislead)."""
        if not (self.set.second_order and st.near):
            return None
        return self._curvature(st, st.forces)

    def exact_penalties(self, terms: QPTerms) -> dict[str, np.ndarray]:
        """Weights ``ρ`` per row of the exact form's equality blocks (tasks, feet): the
        curvature ``Σ ρ GᵀG`` added to the Hessian changes no step (``G dz`` is fixed by
        the equalities) but makes the Hessian positive definite wherever its part on
        their null space is; it moves their multipliers by ``-ρ G dz``
        (:meth:`exact_duals`). Inequalities get none: on an inactive row it would bend
        the step and leave a spurious multiplier that decays only linearly."""
        out = {}
        for b in terms.blocks:
            w = self.task_weights.get(b.name)
            if w is None and b.name == "feet on floor":
                w = np.full(len(b.lower), self.set.rest_weight)
            if w is not None:
                out[b.name] = EXACT_GAIN * w
        return out

    def exact_curvature(self, st: _State, terms: QPTerms, y: Mapping[str, np.ndarray],
                        penalties: Mapping[str, np.ndarray]) -> np.ndarray:
        """Curvature factor of the exact form: the Lagrangian's Hessian (the multipliers
        ``y`` of the tasks, the feet and balance as forces) plus the ``penalties``
        (:meth:`exact_penalties`)."""
        extra = np.zeros((self.rmap.n, self.rmap.n))
        for b in terms.blocks:
            rho = penalties.get(b.name)
            if rho is not None:
                extra += (b.G.T * rho) @ b.G
        forces, com_force = self.task_forces(y), None
        yb = y.get("balance")
        if yb is not None and st.balance_normals is not None:
            f = np.zeros(3)
            f[:2] = yb @ st.balance_normals  # the balance rows' force at the centre of mass
            com_force = f
            if self.res.hold is not None and self.res.hold[1] > 0:
                m, M = self.res.hold[1], self.kin.M
                com_force = f * M / (M + m)
                for i in self.i_hold:
                    forces[i] += f * m / (M + m) / len(self.i_hold)
        return self._curvature(st, forces, extra, com_force)

    def exact_duals(self, terms: QPTerms, duals: Mapping[str, np.ndarray], dz: np.ndarray,
                    penalties: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """The multipliers of the exact form's task and balance rows with the penalties'
        share ``ρ G dz`` put back (the feet's, likewise, become the contact forces)."""
        out = {}
        for b in terms.blocks:
            if b.name in self.task_weights or b.name in ("feet on floor", "balance"):
                v = np.asarray(duals.get(b.name, np.zeros(len(b.lower))), float)
                rho = penalties.get(b.name)
                out[b.name] = v if rho is None else v + rho * (b.G @ dz)
        self.take_multipliers(out)
        out.pop("feet on floor", None)
        return out

    def _curvature(self, st: _State, forces: np.ndarray,
                   extra: np.ndarray | None = None,
                   com_force: np.ndarray | None = None) -> np.ndarray:
        """Factor ``L`` of the positive semidefinite part of ``diag(C) + Sᵀ (Σ f_k·∇²p_k) S``
        with ``f_k`` the weighted errors acting at the body points (:mod:`.fastkin`) plus
        the multipliers of the feet equalities (the floor's reactions: the curvature of the
        closed leg chains, without which knee and pelvis converge only linearly)."""
        forces = forces + self.contact_forces
        active = np.flatnonzero(np.linalg.norm(forces, axis=1) > FORCE_FLOOR)
        H = np.diag(self.C).astype(float)
        if extra is not None:
            H = H + extra
        Hq = None
        if active.size:
            Hq = self.kin.force_hessian(st.kin, self.seg[active], st.J_lin_dof[active],
                                        forces[active])
        if com_force is not None and np.any(com_force):
            Hc = self.kin.com_hessian(st.kin, com_force, st.J_com_dof)
            Hq = Hc if Hq is None else Hq + Hc
        if Hq is not None:
            S = self.rmap.S
            H = H + S.T @ Hq @ S
        H = 0.5 * (H + H.T)
        try:  # positive definite: a Cholesky factor is ~20x cheaper than eigh
            return scipy.linalg.cholesky(H, lower=False)
        except np.linalg.LinAlgError:
            # negative curvature clipped to zero (a shift of every eigenvalue instead, as
            # in modified Cholesky, slows the convergence down twofold here); scipy's
            # LAPACK: numpy's threaded OpenBLAS takes ~40 ms for this 52 x 52 eigh
            lam, vec = scipy.linalg.eigh(H)
            return np.sqrt(np.maximum(lam, 0.0))[:, None] * vec.T

    # diagnostics at a posture
    def report(self, z: np.ndarray, st: _State) -> dict:
        s, res = self.set, self.res
        tol = s.constraint_tolerance
        out: dict = {"target_distance": {}, "target_angle": {}, "rest_distance": {}}
        ok = True
        for t, i in zip(res.targets, self.i_target, strict=True):
            d = float(np.linalg.norm(st.points[i] - t.position))
            out["target_distance"][t.label] = d
            ok &= d <= s.target_tolerance
            if t.orientation is not None:
                rot = st.frames[self.seg[i], :3, :3]
                a = float(np.linalg.norm(Rotation.from_matrix(rot @ t.orientation.T)
                                         .as_rotvec()))
                out["target_angle"][t.label] = a
                ok &= a <= s.angle_tolerance
        for r, i in zip(res.rests, self.i_rest, strict=True):
            gap = float(r.surface.height(st.points[i]) - r.point.thickness)
            if not r.required:  # signed gap: lifted off (+) or sinking in (-)
                out["rest_distance"][r.label] = gap
                ok &= gap >= -s.rest_tolerance
                continue
            outside = np.maximum(np.abs(r.surface.local(st.points[i]))
                                 - np.asarray(r.surface.half_extent), 0.0)
            d = float(np.hypot(gap, np.linalg.norm(outside)))
            out["rest_distance"][r.label] = d
            ok &= d <= s.rest_tolerance
        for (label, _, _), (a, b) in zip(res.thigh_hands, self.i_thigh, strict=True):
            d = float(np.linalg.norm(st.points[a] - st.points[b]))
            out["rest_distance"][label] = d
            ok &= d <= s.rest_tolerance
        for (_, tgt), i in zip(res.feet, self.i_feet, strict=True):
            ok &= float(np.linalg.norm(st.points[i] - tgt)) <= s.rest_tolerance
        active = []
        for j in range(self.rmap.n):
            if np.isfinite(self.lower[j]) and z[j] - self.lower[j] <= tol:
                active.append(f"{self.lower_source[j]} lower")
            if np.isfinite(self.upper[j]) and self.upper[j] - z[j] <= tol:
                active.append(f"{self.upper_source[j]} upper")
        gap = self.coupled_b - self.coupled_A @ st.q
        active += [lab for lab, g in zip(self.coupled_labels, gap, strict=True) if g <= tol]
        ok &= bool(np.all(gap >= -tol))
        poly = self.polygon(st)
        margin = np.nan
        if self.poly_capacity:
            normals, corners, used = _edges(poly, self.poly_capacity)
            dist = np.einsum("ij,ij->i", normals[:used], st.com[:2] - corners[:used])
            margin = float(dist.min()) if used else np.nan
            ok &= bool(used) and margin >= s.balance_margin - tol
            if used and margin <= s.balance_margin + tol:
                active.append("balance")
        clearance = np.inf
        for k, ob in enumerate(res.obstacles):
            rows = [r for r in self.pen if r[0] == k]
            d = ob.primitive.signed_distance(st.points[[r[1] for r in rows]])
            c = d - np.array([r[2] for r in rows])
            clearance = min(clearance, float(c.min()))
            active += [f"penetration {r[3]}" for r, ci in zip(rows, c, strict=True)
                       if ci <= tol]
        ok &= clearance >= -tol
        out.update(active=tuple(active), balance_margin=margin, support_polygon=poly,
                   clearance=clearance, ok=bool(ok))
        return out

    def supports_and_loads(self, st: _State):
        supports = []
        for r, i in zip(self.res.rests, self.i_rest, strict=True):
            if not r.support or r.on_floor:
                continue
            if not r.required and (r.surface.height(st.points[i]) - r.point.thickness
                                   > self.set.touch_tolerance):
                continue  # lifted off: no contact
            frame = st.frames[self.seg[i]]
            skin = st.points[i] - r.point.thickness * r.surface.normal
            local = frame[:3, :3].T @ (skin - frame[:3, 3])
            supports.append(Support(r.point.segment, "contact", r.surface.normal[None],
                                    point=local, stiffness=r.stiffness, label=r.label))
        loads = []
        if self.res.hold is not None:
            name, m, hands, _ = self.res.hold
            for h in hands:
                loads.append(PointLoad(f"hand_{h}", np.array([0.0, 0.0, -m * GRAVITY / len(hands)]),
                                       point=f"grip_{h}", label=f"{name} in hand_{h}"))
        return tuple(supports), tuple(loads)

    @property
    def feet_on_floor(self) -> bool:
        return bool(self.res.feet) or any(r.on_floor for r in self.res.rests)


def _merit(terms: QPTerms, nu: float, dz: np.ndarray | None = None) -> float:
    """Merit of a step (default: none): the model of task errors and discomfort plus the
    quadratic penalty ``½ ν Σ v²`` of the constraint violations ``v`` (smooth: with an ℓ1
    penalty every step, which re-creates a second-order violation of the feet
    constraints, would look like a failure)."""
    dz = np.zeros(terms.n) if dz is None else dz
    v = terms.violation(dz)
    return terms.model(dz) + 0.5 * nu * float(v @ v)


def _lookup(keys, sources, default):
    for src in sources:
        for k in keys:
            if k in src:
                return src[k]
    return default


# --------------------------------------------------------------------------------------
# public API


@dataclass(frozen=True)
class QPProblem:
    """One iteration's QP, built without solving (for inspection and tests): the readable
    ``terms``, the OSQP ``matrices`` (lifted, see :mod:`.qp`) and their fixed ``pattern``;
    ``z`` is the linearisation point and ``q`` its posture."""

    terms: QPTerms
    matrices: QPMatrices
    pattern: Pattern
    z: np.ndarray
    q: np.ndarray

    def csc(self):
        """``(P upper triangle, q, A, l, u)`` as OSQP takes them."""
        m = self.matrices
        return self.pattern.P(m.P), m.q, self.pattern.A(m.A), m.l, m.u

    def solve_osqp(self, settings: Settings | None = None) -> QPResult:
        """Solve with a fresh OSQP object; ``x[:n]`` is the step."""
        s = settings or Settings()
        return OsqpSolver(eps=s.eps, eps_fast=s.eps_fast, max_iter=s.osqp_max_iter,
                          polish=s.polish).solve(self.matrices, self.pattern)

    def solve_cvxpy(self) -> QPResult:
        """Solve the readable form with cvxpy (Clarabel); ``x[:n]`` is the step."""
        return solve_cvxpy(self.terms, elastic=self.matrices.elastic)


class PosturePredictor:
    """Posture prediction for one skeleton, keeping its OSQP solvers (one per problem
    structure) across calls: the way to run a sweep.

    >>> predictor = PosturePredictor(skeleton)                        # doctest: +SKIP
    >>> prev = None
    >>> for h in heights:                                             # doctest: +SKIP
    ...     prev = predictor.solve(task, wp.replace("table", height=h), start=prev)
    """

    def __init__(self, skeleton: Skeleton, workplace: Workplace | None = None, *,
                 strategy=None, settings: Settings | None = None):
        self.skeleton = skeleton
        self.workplace = workplace if workplace is not None else Workplace()
        self.strategy = strategy
        self.settings = settings or Settings()
        s = self.settings
        self._osqp = OsqpSolver(eps=s.eps, eps_fast=s.eps_fast, max_iter=s.osqp_max_iter,
                                polish=s.polish)
        self._osqp_exact = OsqpSolver(eps=s.eps, eps_fast=s.eps_fast_exact,
                                      max_iter=s.osqp_max_iter, polish=s.polish)
        self._maps: dict[tuple[str, str], ReducedMap] = {}
        self._patterns: dict = {}
        self._kin: Kinematics | None = None

    @property
    def solver_setups(self) -> int:
        """How many OSQP objects have been set up (one per problem structure)."""
        return self._osqp.setups + self._osqp_exact.setups

    def reduced_map(self, neutral: str) -> ReducedMap:
        key = (neutral, self.settings.spread)
        if key not in self._maps:
            self._maps[key] = reduced_map(self.skeleton, neutral, self.settings.spread)
        return self._maps[key]

    def _problem(self, task: Task, workplace, strategy) -> _Problem:
        if not isinstance(task, Task):
            raise InputError("task", task, "must be a harsim_opt.posture.Task")
        wp = workplace if workplace is not None else self.workplace
        strat = strategy if strategy is not None else self.strategy
        res = _resolve(self.skeleton, task, wp, strat)
        if self._kin is None:
            self._kin = Kinematics(self.skeleton)
        return _Problem(self.skeleton, self.reduced_map(res.neutral), res, self.settings,
                        self._kin)

    def _pattern(self, mats: QPMatrices) -> Pattern:
        key = (mats.A_mask.shape, mats.P_mask.tobytes(), mats.A_mask.tobytes())
        pat = self._patterns.get(key)
        if pat is None:
            pat = self._patterns[key] = Pattern(mats.P_mask, mats.A_mask)
        return pat

    def build_qp(self, task: Task, workplace: Workplace | None = None, *, start=None,
                 strategy=None, elastic: bool = False, exact: bool = False) -> QPProblem:
        """The first QP of a prediction (at ``start``), without solving it; ``elastic``
        gives its softened form, ``exact`` the form with the targets as equalities (and
        its curvature, with the multipliers of a :class:`PosturePrediction` ``start``)."""
        prob = self._problem(task, workplace, strategy)
        z = prob.start(start)
        st = prob.state(z)
        terms = prob.terms(z, st, exact=exact)
        if exact:
            y = dict(start.multipliers) if isinstance(start, PosturePrediction) else {}
            terms = replace(terms, curvature=prob.exact_curvature(
                st, terms, y, prob.exact_penalties(terms)))
        mats = assemble(terms, elastic=elastic)
        return QPProblem(terms, mats, self._pattern(mats), z, prob.rmap.posture(z))

    def _step(self, terms: QPTerms, reset: set, prob: _Problem | None = None, *,
              soften: bool = True) -> tuple[QPResult, bool]:
        """Solve one step's QP: the hard form, and (``soften``) the elastic form if that
        is infeasible. Returns the result and whether the elastic form was used; passes
        the multipliers to ``prob``."""
        if self.settings.qp_solver == "cvxpy":
            res, elastic = solve_cvxpy(terms), False
            if soften and not res.solved and "infeasible" in res.status:
                res, elastic = solve_cvxpy(terms, elastic=True), True
            if prob is not None and res.usable:
                prob.take_multipliers(res.duals)
            return res, elastic
        osqp = self._osqp if soften else self._osqp_exact
        for elastic in ((False, True) if soften else (False,)):
            mats = assemble(terms, elastic=elastic)
            pattern = self._pattern(mats)
            if pattern.key not in reset:  # first use in this prediction: forget history
                osqp.reset(pattern)
                reset.add(pattern.key)
            res = osqp.solve(mats, pattern)
            if res.usable or not res.infeasible:
                if prob is not None and res.usable:
                    prob.take_multipliers(res.duals)
                return res, elastic
        return res, soften

    def solve(self, task: Task, workplace: Workplace | None = None, *, start=None,
              strategy=None) -> PosturePrediction:
        """Predict the posture for ``task`` in ``workplace`` (default: the predictor's),
        starting from ``start`` (a posture ``(N_DOF,)`` or a previous
        :class:`PosturePrediction`; default: the placed neutral, arms seeded). A cold
        prediction that does not converge is repeated from the unseeded neutral with
        merit-raising steps rejected, and the one with the lower
        :attr:`PosturePrediction.merit` is kept (module docstring, "Restart")."""
        t0 = time.perf_counter()
        pred = self._solve(task, workplace, start, strategy, seed=True)
        if start is None and self.settings.seed_arms and not pred.converged:
            other = self._solve(task, workplace, None, strategy, seed=False)
            if other.merit < pred.merit:
                pred = replace(other, notes=other.notes + (
                    f"restarted with hanging arms: the seeded start did not converge "
                    f"(merit {pred.merit:.4g}, here {other.merit:.4g})",))
        return replace(pred, solve_time=time.perf_counter() - t0)

    def _solve(self, task: Task, workplace, start, strategy, *, seed: bool
               ) -> PosturePrediction:
        """One prediction from ``start``; ``seed``: a cold start's arms are seeded, and
        merit-raising large steps are kept (``False``: the restart, which rejects them)."""
        t0 = time.perf_counter()
        s = self.settings
        prob = self._problem(task, workplace, strategy)
        z = prob.start(start, seed)
        y: dict[str, np.ndarray] = {}  # multipliers of the exact form (tasks, balance)
        if isinstance(start, PosturePrediction) and start.multipliers:
            y = {k: np.array(v, float) for k, v in start.multipliers.items()}
        prob.shifts = {k: v for k, v in y.items() if k != "balance"}
        statuses: list[str] = []
        status, converged, n_elastic, unfinished = "max_iterations", False, 0, 0
        fallback = None  # why the exact form was left
        reset: set = set()
        nu = s.merit_penalty
        st = prob.state(z)
        exact = False
        if s.exact_targets and isinstance(start, PosturePrediction):
            terms = prob.terms(z, st, exact=True)
            exact = prob.exact_error(terms) < s.newton_radius  # warm, near its targets
        if not exact:
            terms = prob.terms(z, st)
        merit = _merit(terms, nu)
        lam = s.lm_start
        curvature, size, shifted, last = None, np.inf, 0.0, np.inf
        # the weighted form's state where the exact form was entered
        entry = (z, dict(prob.shifts), lam, size, len(statuses))
        if exact:
            lam = s.lm_exact
        budget = s.max_iterations

        def weighted(reason):
            """Leave the exact form for good: back to where it was entered, and on in the
            weighted form as if it had not been tried (with as many iterations more)."""
            nonlocal exact, fallback, terms, merit, lam, curvature, z, st, size, budget
            exact, fallback = False, reason
            z, shifts, lam, size, k = entry
            prob.shifts = dict(shifts)
            budget += len(statuses) - k
            st = prob.state(z)
            terms = prob.terms(z, st)
            merit, curvature = _merit(terms, nu), None

        while len(statuses) < budget:
            if (not exact and fallback is None and s.exact_targets
                    and size < s.exact_step and prob.near(terms)):
                exact = True  # the multiplier phase: the exact form from here
                entry = (z, dict(prob.shifts), lam, size, len(statuses))
                y = {c.name: c.w * c.e for c in terms.costs}
                terms = prob.terms(z, st, exact=True)
                merit, lam, last = _merit(terms, nu), s.lm_exact, np.inf
            damping = np.full(prob.rmap.n, lam + s.damping)
            elastic = False
            if exact:
                penalties = prob.exact_penalties(terms) if s.second_order else {}
                curvature = (prob.exact_curvature(st, terms, y, penalties) if s.second_order
                             else None)
                result, _ = self._step(
                    replace(terms, curvature=curvature).with_step(prob.largest, damping),
                    reset, prob, soften=False)
                if result.solved:
                    y = prob.exact_duals(terms, result.duals, result.x[:prob.rmap.n],
                                         penalties)
                else:  # the targets cannot all be met at once (beyond reach, or in
                    statuses.append("exact: " + result.status)  # conflict with limits)
                    weighted(result.status)
            if not exact:
                if not st.near:
                    curvature = None
                elif curvature is None or not shifted or size >= s.curvature_step:
                    curvature = prob.curvature(st)  # kept through the multiplier phase
                result, elastic = self._step(
                    replace(terms, curvature=curvature).with_step(prob.largest, damping),
                    reset, prob)
                n_elastic += elastic
            statuses.append(("exact: " if exact else "elastic: " if elastic else "")
                            + result.status)
            if not result.usable:
                status = f"qp_failed: {result.status}"
                break
            unfinished += not result.solved
            dz = result.x[:prob.rmap.n]
            size = float(np.max(np.abs(dz)))
            back = (z, st, terms)
            z = prob.advance(z, dz)
            st = prob.state(z)
            if exact:
                before = prob.exact_error(terms)
                terms = prob.terms(z, st, exact=True)
                after = prob.exact_error(terms)
                # converged: a step below the tolerance, or one whose successor (by the
                # last contraction ratio) would be, with the targets met
                if size < s.step_tolerance or (
                        size < last < np.inf and size * size < s.step_tolerance * last
                        and after < s.step_tolerance):
                    status, converged = "converged", True
                    break
                if after > s.shift_progress * before and after > s.shift_tolerance:
                    weighted("no progress")  # e.g. a target just beyond reach
                    continue
                last = size
                merit_new = _merit(terms, nu)
                lam = (min(4.0 * lam, s.lm_max) if merit_new > merit * (1 + 1e-12) + 1e-300
                       else max(0.5 * lam, s.lm_min))
                merit = merit_new
                continue
            terms = prob.terms(z, st)
            shifted = 0.0
            if (not seed and size >= s.shift_step
                    and _merit(terms, nu) > merit * (1 + 1e-12) + 1e-300):
                z, st, terms = back  # a large step that made things worse: retried from
                lam = min(4.0 * lam, s.lm_max)  # where it started, damped more
                continue
            if size < s.shift_step and prob.near(terms):
                shifted = prob.update_shifts(terms)
                if shifted > 0.0:
                    terms = prob.reshift(terms, st)
            merit_new = _merit(terms, nu)
            if size < s.step_tolerance and shifted <= s.shift_tolerance:
                status, converged = "converged", True
                break
            if shifted:  # the merits before and after a shift are not comparable: a
                lam = max(0.5 * lam, s.lm_min)  # small step near the solution is accepted
            else:  # watchdog: damp more after a step that made things worse
                lam = (min(4.0 * lam, s.lm_max) if merit_new > merit * (1 + 1e-12) + 1e-300
                       else max(0.5 * lam, s.lm_min))
            merit = merit_new
        multipliers = y if exact else prob.shifts
        rep = prob.report(z, st)
        supports, loads = prob.supports_and_loads(st)
        warnings = tuple(check_rom(self.skeleton, st.q))
        feasible = rep["ok"] and not status.startswith("qp_failed")
        notes = prob.res.notes
        if fallback is not None:
            notes += (f"the targets could not be met as linearised equalities ({fallback}): "
                      "the weighted form with multiplier shifts took over from where the "
                      "exact form was entered",)
        if n_elastic:
            notes += (f"{n_elastic} of {len(statuses)} steps needed the elastic (softened) QP: the "
                      "linearised constraints could not all be met",)
        if unfinished:
            notes += (f"{unfinished} of {len(statuses)} QPs stopped before OSQP converged "
                      "(their ADMM iterate was used as the step)",)
        return PosturePrediction(
            q=st.q, z=z, feasible=bool(feasible), converged=converged, status=status,
            iterations=len(statuses), solve_time=time.perf_counter() - t0,
            target_distance=rep["target_distance"], target_angle=rep["target_angle"],
            rest_distance=rep["rest_distance"], active=rep["active"],
            balance_margin=rep["balance_margin"], centre_of_mass=st.com,
            support_polygon=rep["support_polygon"], clearance=rep["clearance"],
            supports=supports, loads=loads, feet_on_floor=prob.feet_on_floor,
            warnings=warnings, qp_status=tuple(statuses), neutral=prob.res.neutral,
            strategy=prob.res.strategy.name if prob.res.strategy else None,
            notes=notes, multipliers={k: v.copy() for k, v in multipliers.items()},
            merit=prob.merit(z, st))


def predict_posture(skeleton: Skeleton, task: Task, workplace: Workplace | None = None, *,
                    strategy=None, start=None, settings: Settings | None = None
                    ) -> PosturePrediction:
    """Predict the posture of ``skeleton`` doing ``task`` in ``workplace`` (see
    :class:`PosturePredictor`; for sweeps keep one predictor and pass the previous result
    as ``start``)."""
    return PosturePredictor(skeleton, workplace, strategy=strategy, settings=settings).solve(
        task, start=start)


def build_qp(skeleton: Skeleton, task: Task, workplace: Workplace | None = None, *,
             strategy=None, start=None, settings: Settings | None = None,
             elastic: bool = False, exact: bool = False) -> QPProblem:
    """The first QP of a prediction, without solving it (:meth:`PosturePredictor.build_qp`)."""
    return PosturePredictor(skeleton, workplace, strategy=strategy,
                            settings=settings).build_qp(task, start=start, elastic=elastic,
                                                        exact=exact)


__all__ = ["DEFAULT_WEIGHTS", "HandTarget", "PosturePrediction", "PosturePredictor",
           "QPProblem", "Settings", "build_qp", "predict_posture"]
