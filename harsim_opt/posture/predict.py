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
* equalities: the feet placed flat on the floor (standing; :data:`.resolve.FOOT_POINTS`);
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
  feet equalities, of the balance rows (a centre-of-mass Hessian,
  :meth:`.fastkin.Kinematics.com_hessian`) and of the clearance rows (the obstacle's
  normal times the multiplier, at the point kept clear); a warm start takes the previous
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
  the exact form was entered (posture and shifts) with as many iterations more: such
  tasks follow the weighted path and end as they did before the exact form, reported
  infeasible with their distances (continuing from the exact form's last posture with
  its multipliers as shifts settled at worse compromises: 3.2 cm instead of 6.7 mm for a
  P95 man at a low table).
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
  force_hessian`), projected onto the positive semidefinite cone, together with that of
  the clearance rows (the last QP's multipliers, as forces along the obstacles'
  normals at the points kept clear; in the exact form likewise) and of the balance rows
  (their multipliers as a force at the centre of mass: the cold stoop lift then takes 18
  iterations instead of 23). Without the clearance rows' share, a target
  next to a table top (fingertips or forearms touching it) zig-zagged between the
  clearance rows: of 78 cold predictions of the workstation task (6 persons, tables
  0.60-1.20 m, ``harsim-opt bench posture``) 22 ran to the iteration cap (22 s); with it
  none (6 s, median 13 iterations instead of 21.5), 77 of them within 2 cm of the
  targets. The curvature shapes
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

Layout: :mod:`.settings` (:class:`Settings`, :data:`DEFAULT_WEIGHTS`), :mod:`.resolve`
(a task's body points and world positions), :mod:`.problem` (the QP terms and constraint
blocks at an iterate, shifts, curvature, the merit), :mod:`.result`
(:class:`PosturePrediction` and its diagnostics); this module holds the iteration loop.

The method is local: a hand that starts below a table top and must reach above it slides
along the nearest face and may stay blocked there (reported as infeasible).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..body import Skeleton, check_rom
from ..environment import Workplace
from ..errors import InputError
from .fastkin import Kinematics
from .problem import TaskProblem, watchdog_merit
from .qp import OsqpSolver, Pattern, QPMatrices, QPResult, QPTerms, assemble, solve_cvxpy
from .reduced import ReducedMap, reduced_map
from .resolve import resolve_task
from .result import PosturePrediction, diagnostics, supports_and_loads
from .settings import DEFAULT_WEIGHTS, Settings
from .task import HandTarget, Task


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

    def _problem(self, task: Task, workplace, strategy) -> TaskProblem:
        if not isinstance(task, Task):
            raise InputError("task", task, "must be a harsim_opt.posture.Task")
        wp = workplace if workplace is not None else self.workplace
        strat = strategy if strategy is not None else self.strategy
        res = resolve_task(self.skeleton, task, wp, strat)
        if self._kin is None:
            self._kin = Kinematics(self.skeleton)
        return TaskProblem(self.skeleton, self.reduced_map(res.neutral), res, self.settings,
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

    def _step(self, terms: QPTerms, reset: set, prob: TaskProblem | None = None, *,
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
        y: dict[str, np.ndarray] = {}  # multipliers of the exact form (tasks, balance,
        #                                clearance)
        if isinstance(start, PosturePrediction) and start.multipliers:
            y = {k: np.array(v, float) for k, v in start.multipliers.items()}
        prob.shifts = {k: v for k, v in y.items() if k not in ("balance", "penetration")}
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
        merit = watchdog_merit(terms, nu)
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
            merit, curvature = watchdog_merit(terms, nu), None

        while len(statuses) < budget:
            if (not exact and fallback is None and s.exact_targets
                    and size < s.exact_step and prob.near(terms)):
                exact = True  # the multiplier phase: the exact form from here
                entry = (z, dict(prob.shifts), lam, size, len(statuses))
                y = {c.name: c.w * c.e for c in terms.costs}
                terms = prob.terms(z, st, exact=True)
                merit, lam, last = watchdog_merit(terms, nu), s.lm_exact, np.inf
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
                merit_new = watchdog_merit(terms, nu)
                lam = _damping(lam, _worse(merit_new, merit), s)
                merit = merit_new
                continue
            terms = prob.terms(z, st)
            shifted = 0.0
            if not seed and size >= s.shift_step and _worse(watchdog_merit(terms, nu), merit):
                z, st, terms = back  # a large step that made things worse: retried from
                lam = _damping(lam, True, s)  # where it started, damped more
                continue
            if size < s.shift_step and prob.near(terms):
                shifted = prob.update_shifts(terms)
                if shifted > 0.0:
                    terms = prob.reshift(terms, st)
            merit_new = watchdog_merit(terms, nu)
            if size < s.step_tolerance and shifted <= s.shift_tolerance:
                status, converged = "converged", True
                break
            # watchdog: damp more after a step that made things worse; the merits before
            # and after a shift are not comparable: a small step near the solution is
            # accepted
            lam = _damping(lam, not shifted and _worse(merit_new, merit), s)
            merit = merit_new
        multipliers = y if exact else prob.shifts
        rep = diagnostics(prob, z, st)
        supports, loads = supports_and_loads(prob, st)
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



def _worse(merit_new: float, merit: float) -> bool:
    """Whether a step raised the watchdog's merit (beyond rounding)."""
    return merit_new > merit * (1 + 1e-12) + 1e-300


def _damping(lam: float, worse_step: bool, s: Settings) -> float:
    """Levenberg-Marquardt damping after a step: four times more after one that made
    things worse, half as much otherwise, within ``[lm_min, lm_max]``."""
    return min(4.0 * lam, s.lm_max) if worse_step else max(0.5 * lam, s.lm_min)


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

