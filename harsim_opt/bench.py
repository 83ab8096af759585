"""Speed benchmarks behind ``harsim-opt bench`` (never timed assertions in tests).

Each suite prints the best-of-``repeat`` wall time of one operation. ``benchmarks/``
holds thin scripts that call these functions.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np


def timed(label: str, fn: Callable, repeat: int = 3, per: int | None = None):
    """Run ``fn`` ``repeat`` times; print the best wall time (and per item if ``per``)."""
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    extra = f"   {1e3 * best / per:8.3f} ms each" if per else ""
    print(f"  {label:<52s} {best:8.3f} s{extra}")
    return out


def bench_evaluate(sizes=(1, 100, 1000, 10_000)) -> None:
    """Whole evaluation (FK, loads, spine FEM with relaxation, lower body, IDP)."""
    from .anthropometry import Subject
    from .body import build_skeleton
    from .evaluate import evaluate
    from .loads.model import PointLoad, Support

    sk = timed("build_skeleton (male 1.68 m 70 kg)",
               lambda: build_skeleton(Subject("male", 1.68, 70)))
    rng = np.random.default_rng(0)
    loads = [PointLoad("hand_l", [0, 0, -98.1], "grip_l"),
             PointLoad("hand_r", [0, 0, -98.1], "grip_r")]
    backrest = [Support("T8", "contact", [[1.0, 0, 0]], point=[-0.12, 0, 0])]
    for n in sizes:
        q = np.repeat(sk.neutral["standing"][None], n, axis=0)
        q[:, 6:] += rng.uniform(-0.1, 0.1, size=q[:, 6:].shape)
        timed(f"evaluate, {n} postures", lambda q=q: evaluate(sk, q, loads), per=n)
    q = np.repeat(sk.neutral["sitting"][None], 1000, axis=0)
    q[:, 6:] += rng.uniform(-0.05, 0.05, size=q[:, 6:].shape)
    timed("evaluate, 1000 sitting postures with a backrest contact",
          lambda: evaluate(sk, q, loads, backrest), per=1000, repeat=1)


def bench_fem(n: int = 10_000) -> None:
    """The spine frame solver alone: clamp only, with contacts, and the relaxation."""
    from .fem import (
        ChainModel,
        Clamp,
        Contact,
        element_axes,
        point_rows,
        relax_modulus,
        solve_chain,
    )

    rng = np.random.default_rng(0)
    steps = np.zeros((n, 24, 3))
    steps[..., 2] = 0.027
    steps[..., :2] = rng.normal(scale=0.006, size=(n, 24, 2))
    nodes = np.concatenate([np.zeros((n, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    t = np.linspace(0.0, 1.0, 24)
    Iy, Iz = 4.9e-6 * (1 - t) + 8e-8 * t, 2.0e-6 * (1 - t) + 4e-8 * t
    model = ChainModel(nodes, element_axes(nodes, [0.0, 1.0, 0.0]),
                       1.56e-3 * (1 - t) + 2.2e-4 * t, Iy, Iz, Iy + Iz)
    loads = np.zeros((n, 25, 6))
    loads[..., 2] = -rng.uniform(1.0, 3.0, size=(n, 25))
    loads[..., 0] = rng.normal(scale=0.3, size=(n, 25))
    timed(f"solve_chain, clamp only, {n} postures", lambda: solve_chain(
        model, 1e9, loads, [Clamp(0)]), per=n)
    back = [Contact(k, point_rows(model.nodes[:, k] + [-0.05, 0, 0], model.nodes[:, k],
                                  np.array([[1.0, 0.0, 0.0]]))) for k in (8, 12, 16)]
    timed(f"solve_chain, clamp + 3 contacts, {n} postures",
          lambda: solve_chain(model, 1e9, loads, [Clamp(0), *back]), repeat=1, per=n)
    timed(f"relax_modulus (closed form), {n} postures",
          lambda: relax_modulus(model, loads, [Clamp(0)]), repeat=1, per=n)


SUITES: dict[str, Callable[..., None]] = {"evaluate": bench_evaluate, "fem": bench_fem}


def run(names=None, *, quick: bool = False) -> None:
    """Run the named suites (all by default); ``quick`` uses small sizes."""
    for name in names or SUITES:
        print(f"[{name}]")
        if quick:
            {"evaluate": lambda: bench_evaluate((1, 100)), "fem": lambda: bench_fem(500)
             }.get(name, SUITES[name])()
        else:
            SUITES[name]()
