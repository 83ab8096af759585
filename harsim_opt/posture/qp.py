"""One step of posture prediction as a QP: its readable terms, OSQP and cvxpy.

The step ``dz`` of the reduced variables solves

    minimise   ½ Σ_t Σ_r w_r (e_r + J_r dz)²             task errors (m², rad²)
             + ½ Σ_j C_j (z_j - zref_j)² + Σ_j C_j (z_j - zref_j) dz_j
             + ½ |L dz|²                                 discomfort curvature
             + ½ Σ_j μ_j dz_j²                           step damping (Levenberg-Marquardt)
    subject to lo_j <= dz_j <= hi_j                      ranges of motion ∩ largest step
               lo_b <= G_b dz <= hi_b                    constraint blocks

as in mink/pink (``H = (WJ)ᵀ(WJ) + μI``, ``c = (We)ᵀ(WJ)``). ``LᵀL`` is the discomfort's
curvature ``diag(C)`` (``L = diag(√C)``, the default) or, near the solution, that plus the
task errors' second-order part ``Σ (w e)·∇²p`` made positive semidefinite (a Newton model;
see :mod:`.predict`).

When the linearised constraints cannot all be met (a posture inside a table, a centre of
mass too far out for one step) the **elastic** form softens the blocks that have a slack
group: ``G_b dz + s_g >= lo_b`` (and ``G_b dz - s_g <= hi_b``) with ``s >= 0`` and a
penalty ``ρ Σ s + ½ ε Σ s²``; the slacks then measure the violation and the task is
reported infeasible instead of failing.

:class:`QPTerms` holds the terms. :func:`assemble` gives OSQP a *lifted*, equivalent form:
one extra variable per task-error row, ``r = e + J dz`` (equality rows ``J dz - r = -e``),
so that P's task part is the diagonal ``w`` and the Jacobians sit in ``A`` (the dense
``JᵀWJ`` block conditions ADMM worse). ``P`` and ``A`` sit on **fixed sparsity patterns**
built from masks known before any value: P's step block from an all-ones mask (its
curvature may fill it), the rest diagonal; A from which reduced variables can move each
body point (:mod:`harsim_opt.body` tree structure). One ``osqp.OSQP`` object is therefore
set up once per problem structure and only ``update``-d afterwards (:class:`OsqpSolver`).
:func:`solve_cvxpy` states the same QP from the terms, unlifted, in cvxpy: the readable
reference of the tests.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

#: OSQP's infinity (bounds beyond it are treated as absent).
OSQP_INFINITY = 1e30


@dataclass(frozen=True)
class CostTerm:
    """Least-squares task term ``½ Σ w (e + J dz)²``: ``J (m, n)``, ``e (m,)`` (m or rad),
    ``w (m,)`` (per m² or per rad²); ``mask (m, n)`` is the structural pattern of ``J``."""

    name: str
    J: np.ndarray
    e: np.ndarray
    w: np.ndarray
    mask: np.ndarray | None = None


@dataclass(frozen=True)
class ConstraintBlock:
    """Linear constraint rows ``lower <= G dz <= upper`` (``G (m, n)``).

    With ``slack`` (a slack group index) the elastic form softens them to
    ``G dz + s_slack >= lower`` and ``G dz - s_slack <= upper``. ``mask (m, n)`` is the
    structural non-zero pattern of ``G`` (entries outside it are exactly zero), fixed for
    a problem structure. ``labels`` name the rows.
    """

    name: str
    G: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    mask: np.ndarray
    slack: int | None = None
    labels: tuple[str, ...] = ()


@dataclass(frozen=True)
class QPTerms:
    """All terms of one step's QP (module docstring). ``names`` are the reduced variables;
    ``bound_lower``/``bound_upper`` are the ranges of motion as bounds on ``dz``;
    ``step_lower``/``step_upper`` the bounds the QP uses (those ∩ a largest step, see
    :meth:`with_step`); ``damping`` (n,) the step damping μ per variable."""

    names: tuple[str, ...]
    z: np.ndarray
    z_ref: np.ndarray
    discomfort: np.ndarray
    damping: np.ndarray
    bound_lower: np.ndarray
    bound_upper: np.ndarray
    costs: list[CostTerm] = field(default_factory=list)
    blocks: list[ConstraintBlock] = field(default_factory=list)
    slack_names: tuple[str, ...] = ()
    slack_penalty: float = 1e3
    slack_quadratic: float = 1e6
    step_lower: np.ndarray | None = None
    step_upper: np.ndarray | None = None
    curvature: np.ndarray | None = None

    def with_step(self, largest: np.ndarray, damping: np.ndarray | None = None) -> QPTerms:
        """These terms with the step bounds ``bounds ∩ [-largest, largest]`` (a posture
        outside a bound approaches it by at most ``largest`` per step) and, if given, a new
        ``damping``."""
        lo = np.clip(self.bound_lower, -largest, largest)
        hi = np.maximum(np.minimum(self.bound_upper, largest), lo)
        out = replace(self, step_lower=lo, step_upper=hi)
        return out if damping is None else replace(out, damping=np.asarray(damping, float))

    def violation(self, dz: np.ndarray) -> np.ndarray:
        """Violations (>= 0) of the bounds and of the linearised block rows after step
        ``dz``, one entry per bound and row (m or rad)."""
        parts = [np.maximum(self.bound_lower - dz, 0.0), np.maximum(dz - self.bound_upper, 0.0)]
        for b in self.blocks:
            g = b.G @ dz
            parts += [np.maximum(b.lower - g, 0.0), np.maximum(g - b.upper, 0.0)]
        return np.concatenate(parts)

    @property
    def curvature_factor(self) -> np.ndarray:
        """``L (m, n)`` with ``LᵀL`` the curvature of the discomfort and of the task errors'
        second-order part (default: the discomfort weights, ``L = diag(√C)``)."""
        if self.curvature is None:
            return np.diag(np.sqrt(self.discomfort))
        return self.curvature

    def model(self, dz: np.ndarray) -> float:
        """Quadratic model of the task errors and discomfort after step ``dz`` (the
        objective without damping and slacks); at ``dz = 0`` their true value."""
        val = 0.0
        for t in self.costs:
            val += 0.5 * float(np.sum(t.w * (t.e + t.J @ dz) ** 2))
        d = self.z - self.z_ref
        L = self.curvature_factor
        return (val + 0.5 * float(np.sum(self.discomfort * d * d))
                + float((self.discomfort * d) @ dz) + 0.5 * float(np.sum((L @ dz) ** 2)))

    @property
    def n(self) -> int:
        return len(self.names)

    @property
    def n_slack(self) -> int:
        return len(self.slack_names)

    def objective(self, dz: np.ndarray, s: np.ndarray | None = None) -> float:
        """Value of the QP objective at a step (and slacks)."""
        val = self.model(dz) + 0.5 * float(np.sum(self.damping * dz * dz))
        if s is not None:
            val += float(self.slack_penalty * s.sum() + 0.5 * self.slack_quadratic * s @ s)
        return val


@dataclass(frozen=True)
class QPMatrices:
    """The QP in OSQP form ``min ½xᵀPx + qᵀx, l <= Ax <= u`` with ``x = [dz; r; s]``
    (step, lifted task errors, slacks of the elastic form).

    ``P`` and ``A`` are dense here; ``P_mask`` and ``A_mask`` are their fixed structural
    patterns (entries outside them are exactly zero). ``n`` is the number of step
    variables, ``elastic`` whether slacks are present.
    """

    P: np.ndarray
    q: np.ndarray
    A: np.ndarray
    l: np.ndarray  # noqa: E741 (OSQP's name)
    u: np.ndarray
    P_mask: np.ndarray
    A_mask: np.ndarray
    row_names: tuple[str, ...]
    n: int
    elastic: bool
    block_rows: dict = field(default_factory=dict)  # block name -> its rows in A (per side)

    def block_duals(self, y: np.ndarray) -> dict[str, np.ndarray]:
        """Multipliers of each constraint block's rows from OSQP's ``y`` (both sides of an
        elastic row added). Sign as OSQP and cvxpy: ``Px + q + Aᵀy = 0``."""
        out = {}
        for name, sides in self.block_rows.items():
            out[name] = sum(y[np.asarray(r, int)] for r in sides)
        return out

    def step(self, x: np.ndarray) -> np.ndarray:
        """The step ``dz`` part of a solution ``x``."""
        return x[:self.n]


def assemble(terms: QPTerms, *, elastic: bool = False) -> QPMatrices:
    """The lifted OSQP matrices of ``terms`` (module docstring); ``elastic`` adds the
    slacks of the blocks that have a slack group."""
    n = terms.n
    mc = sum(len(t.e) for t in terms.costs)
    g = terms.n_slack if elastic else 0
    N = n + mc + g
    pdiag = np.concatenate([terms.damping] + [t.w for t in terms.costs]
                           + [np.full(g, terms.slack_quadratic)])
    q = np.concatenate([terms.discomfort * (terms.z - terms.z_ref), np.zeros(mc),
                        np.full(g, terms.slack_penalty)])

    rows, masks, lo, hi, names = [], [], [], [], []
    block_rows: dict[str, list] = {}

    def add(block, mask, lower, upper, labels, name=None):
        if name is not None:
            block_rows.setdefault(name, []).append(
                list(range(len(names), len(names) + len(labels))))
        rows.append(block)
        masks.append(mask)
        lo.append(lower)
        hi.append(upper)
        names.extend(labels)

    eye_n = np.eye(n)
    box = np.hstack([eye_n, np.zeros((n, mc + g))])
    add(box, box != 0, terms.step_lower, terms.step_upper, [f"step {v}" for v in terms.names])
    k = n
    for t in terms.costs:
        m = len(t.e)
        block = np.zeros((m, N))
        block[:, :n] = t.J
        block[:, k:k + m] = -np.eye(m)
        mask = block != 0
        mask[:, :n] = True if t.mask is None else t.mask
        add(block, mask, -t.e, -t.e, [f"{t.name} [{i}]" for i in range(m)])
        k += m
    for b in terms.blocks:
        m = b.G.shape[0]
        block = np.zeros((m, N))
        block[:, :n] = b.G
        mask = np.zeros((m, N), bool)
        mask[:, :n] = b.mask
        labels = list(b.labels) if b.labels else [f"{b.name}[{i}]" for i in range(m)]
        if elastic and b.slack is not None:
            col = n + mc + b.slack
            mask[:, col] = True
            if np.any(np.isfinite(b.lower)):
                low = block.copy()
                low[:, col] = 1.0
                add(low, mask, b.lower, np.full(m, np.inf), labels, b.name)
            if np.any(np.isfinite(b.upper)):  # two-sided rows relax both ways
                high = block.copy()
                high[:, col] = -1.0
                add(high, mask.copy(), np.full(m, -np.inf), b.upper,
                    [f"{x} (upper)" for x in labels], b.name)
        else:
            add(block, mask, b.lower, b.upper, labels, b.name)
    if g:
        block = np.hstack([np.zeros((g, n + mc)), np.eye(g)])
        add(block, block != 0, np.zeros(g), np.full(g, np.inf),
            [f"slack {s}" for s in terms.slack_names])
    A = np.vstack(rows)
    lower = np.clip(np.concatenate(lo), -OSQP_INFINITY, OSQP_INFINITY)
    upper = np.clip(np.concatenate(hi), -OSQP_INFINITY, OSQP_INFINITY)
    P = np.diag(pdiag)
    L = terms.curvature_factor
    P[:n, :n] += L.T @ L
    P_mask = np.eye(N, dtype=bool)
    P_mask[:n, :n] = True  # all-ones: the curvature block's pattern never changes
    return QPMatrices(P, q, A, lower, upper, P_mask, np.vstack(masks), tuple(names), n,
                      elastic, block_rows)


class Pattern:
    """Fixed CSC patterns of P (upper triangle of its mask) and A, with the index arrays
    that pick ``Px``/``Ax`` (in CSC data order) out of dense matrices."""

    def __init__(self, P_mask: np.ndarray, A_mask: np.ndarray):
        self.shape = A_mask.shape
        N = A_mask.shape[1]
        upper = sp.csc_matrix(np.triu(P_mask).astype(float))
        upper.sort_indices()
        self.P_indptr, self.P_indices = upper.indptr, upper.indices
        self.P_cols = np.repeat(np.arange(N), np.diff(upper.indptr))
        A = sp.csc_matrix(A_mask.astype(float))
        A.sort_indices()
        self.A_indptr, self.A_indices = A.indptr, A.indices
        self.A_cols = np.repeat(np.arange(N), np.diff(A.indptr))
        self.key = (A_mask.shape, P_mask.tobytes(), A_mask.tobytes())

    @staticmethod
    def of(mats: QPMatrices) -> Pattern:
        return Pattern(mats.P_mask, mats.A_mask)

    def Px(self, P: np.ndarray) -> np.ndarray:
        return P[self.P_indices, self.P_cols]

    def Ax(self, A: np.ndarray) -> np.ndarray:
        return A[self.A_indices, self.A_cols]

    def P(self, P: np.ndarray) -> sp.csc_matrix:
        N = P.shape[0]
        return sp.csc_matrix((self.Px(P), self.P_indices, self.P_indptr), shape=(N, N))

    def A(self, A: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((self.Ax(A), self.A_indices, self.A_indptr), shape=self.shape)


@dataclass(frozen=True)
class QPResult:
    """Solution of one QP: ``x = [dz; s]``, the solver's status text, whether it counts as
    solved, its iterations and run time (s), and whether the polish step succeeded."""

    x: np.ndarray
    y: np.ndarray
    status: str
    solved: bool
    iterations: int
    run_time: float
    polished: bool
    infeasible: bool = False
    usable: bool = True
    duals: dict = field(default_factory=dict)  # block name -> multipliers of its rows


class OsqpSolver:
    """OSQP solvers kept per problem structure (fixed sparsity) and updated in place.

    Each QP is solved to ``eps_fast`` and polished (OSQP's polish solves the KKT system of
    the active set it has found, which is exact when that set is right); when the polish
    fails the same solver continues, warm, to ``eps`` and polishes again. Measured on the
    lifting tasks: the polish succeeds for ~98 % of the QPs at ``eps_fast = 1e-5``, where
    the median QP needs 75 ADMM iterations instead of 150 at 1e-7. The adaptive-rho
    interval is fixed (not timing-based) so that results do not depend on the machine.
    """

    def __init__(self, *, eps: float = 1e-7, eps_fast: float = 1e-5, max_iter: int = 4000,
                 polish: bool = True, rho: float = 0.1, adaptive_rho_interval: int = 25):
        self.eps, self.eps_fast = eps, max(eps_fast, eps)
        self.options = dict(eps_abs=self.eps_fast, eps_rel=self.eps_fast, max_iter=max_iter,
                            polishing=polish, warm_starting=True, verbose=False, rho=rho,
                            adaptive_rho_interval=adaptive_rho_interval, delta=1e-9,
                            polish_refine_iter=10)
        self._solvers: dict = {}
        self.setups = 0

    def reset(self, pattern: Pattern) -> None:
        """Forget warm-start data and adapted rho for a structure: the next solve then
        depends only on its data (determinism across a sweep's history)."""
        s = self._solvers.get(pattern.key)
        if s is not None:
            s.warm_start(x=np.zeros(pattern.shape[1]), y=np.zeros(pattern.shape[0]))
            s.update_settings(rho=self.options["rho"])

    def solve(self, mats: QPMatrices, pattern: Pattern) -> QPResult:
        import osqp

        solver = self._solvers.get(pattern.key)
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(pattern.P(mats.P), mats.q, pattern.A(mats.A), mats.l, mats.u,
                         **self.options)
            self._solvers[pattern.key] = solver
            self.setups += 1
        else:
            solver.update(Px=pattern.Px(mats.P), Ax=pattern.Ax(mats.A), q=mats.q, l=mats.l,
                          u=mats.u)
        res = solver.solve(raise_error=False)
        iters, run_time = int(res.info.iter), float(res.info.run_time)
        S = osqp.SolverStatus
        solved = (S.OSQP_SOLVED, S.OSQP_SOLVED_INACCURATE)
        if (res.info.status_val in solved + (S.OSQP_MAX_ITER_REACHED,)
                and res.info.status_polish != 1 and self.options["polishing"]
                and self.eps < self.eps_fast):
            solver.update_settings(eps_abs=self.eps, eps_rel=self.eps)
            res = solver.solve(raise_error=False)
            solver.update_settings(eps_abs=self.eps_fast, eps_rel=self.eps_fast)
            iters += int(res.info.iter)
            run_time += float(res.info.run_time)
        code = res.info.status_val
        ok = code in solved
        # an unfinished ADMM iterate is still a usable step: the outer loop judges it
        usable = ok or (code == S.OSQP_MAX_ITER_REACHED and res.x is not None
                        and np.all(np.isfinite(res.x)))
        infeasible = code in (S.OSQP_PRIMAL_INFEASIBLE, S.OSQP_PRIMAL_INFEASIBLE_INACCURATE)
        x = np.array(res.x, float) if usable else np.zeros(pattern.shape[1])
        y = np.array(res.y, float) if usable else np.zeros(pattern.shape[0])
        return QPResult(x, y, str(res.info.status), bool(ok), iters, run_time,
                        res.info.status_polish == 1, bool(infeasible), bool(usable),
                        mats.block_duals(y) if usable else {})


#: Clarabel tolerances for the reference: the QP has flat directions (curvature ~ the
#: smallest damping), so a default-accuracy interior point solution can be 1e-4 rad off.
CLARABEL_OPTIONS = dict(tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12,
                        tol_ktratio=1e-10, max_iter=500)


def solve_cvxpy(terms: QPTerms, *, elastic: bool = False, solver: str = "CLARABEL"
                ) -> QPResult:
    """The same QP stated from its terms in cvxpy (the readable reference); ``x`` holds
    the step and, when ``elastic``, the slacks."""
    import time

    import cvxpy as cp

    n, g = terms.n, (terms.n_slack if elastic else 0)
    dz = cp.Variable(n, name="dz")
    s = cp.Variable(g, name="slack") if g else None
    cost = 0
    for t in terms.costs:
        cost += 0.5 * cp.sum(cp.multiply(t.w, cp.square(t.e + t.J @ dz)))
    d = terms.z - terms.z_ref
    cost += 0.5 * float(np.sum(terms.discomfort * d * d)) + (terms.discomfort * d) @ dz
    cost += 0.5 * cp.sum_squares(terms.curvature_factor @ dz)
    cost += 0.5 * cp.sum(cp.multiply(terms.damping, cp.square(dz)))
    cons = []
    lo, hi = terms.step_lower, terms.step_upper
    fin_lo, fin_hi = np.isfinite(lo), np.isfinite(hi)
    if fin_lo.any():
        cons.append(dz[np.flatnonzero(fin_lo)] >= lo[fin_lo])
    if fin_hi.any():
        cons.append(dz[np.flatnonzero(fin_hi)] <= hi[fin_hi])
    if g:
        cost += terms.slack_penalty * cp.sum(s) + 0.5 * terms.slack_quadratic * cp.sum_squares(s)
        cons.append(s >= 0)
    block_cons: list[tuple[str, np.ndarray, object, float]] = []  # (block, rows, con, sign)
    for b in terms.blocks:
        fl, fu = np.isfinite(b.lower), np.isfinite(b.upper)
        if elastic and b.slack is not None:
            if fl.any():
                cons.append(b.G[fl] @ dz + s[b.slack] >= b.lower[fl])
                block_cons.append((b.name, np.flatnonzero(fl), cons[-1], -1.0))
            if fu.any():
                cons.append(b.G[fu] @ dz - s[b.slack] <= b.upper[fu])
                block_cons.append((b.name, np.flatnonzero(fu), cons[-1], 1.0))
            continue
        eq = fl & fu & (b.lower == b.upper)
        if eq.any():
            cons.append(b.G[eq] @ dz == b.lower[eq])
            block_cons.append((b.name, np.flatnonzero(eq), cons[-1], 1.0))
        if (fl & ~eq).any():
            cons.append(b.G[fl & ~eq] @ dz >= b.lower[fl & ~eq])
            block_cons.append((b.name, np.flatnonzero(fl & ~eq), cons[-1], -1.0))
        if (fu & ~eq).any():
            cons.append(b.G[fu & ~eq] @ dz <= b.upper[fu & ~eq])
            block_cons.append((b.name, np.flatnonzero(fu & ~eq), cons[-1], 1.0))
    prob = cp.Problem(cp.Minimize(cost), cons)
    t0 = time.perf_counter()
    try:
        prob.solve(solver=solver, **(CLARABEL_OPTIONS if solver == "CLARABEL" else {}))
        status = str(prob.status)
    except cp.error.SolverError as exc:  # reported as data, like OSQP failures
        status = f"solver error: {exc}"
    ok = status in ("optimal", "optimal_inaccurate")
    x = np.concatenate([dz.value, s.value if g else np.zeros(0)]) if ok else np.zeros(n + g)
    duals: dict[str, np.ndarray] = {}
    if ok:  # cvxpy's inequality duals are >= 0; OSQP's sign is that of the active side
        for b in terms.blocks:
            duals[b.name] = np.zeros(b.G.shape[0])
        for name, rows, con, sign in block_cons:
            duals[name][rows] += sign * np.asarray(con.dual_value, float).reshape(-1)
    return QPResult(x, np.zeros(0), status, ok, 0, time.perf_counter() - t0, True,
                    "infeasible" in status, ok, duals)
