"""Speed of the spine frame solver (a benchmark, not a test).

Run ``python3 benchmarks/bench_fem.py [n_postures]``. Prints the wall time of a
clamp-only solve of ``n`` 25-node spine-like chains (default 10,000), of the same with
three backrest contacts, and of the relaxation of the modulus.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from harsim_opt.fem import (
    ChainModel,
    Clamp,
    Contact,
    element_axes,
    point_rows,
    relax_modulus,
    solve_chain,
)


def spine(n: int, rng: np.random.Generator) -> ChainModel:
    N = 25
    steps = np.zeros((n, N - 1, 3))
    steps[..., 2] = 0.027
    steps[..., :2] = rng.normal(scale=0.006, size=(n, N - 1, 2))
    nodes = np.concatenate([np.zeros((n, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    t = np.linspace(0.0, 1.0, N - 1)
    Iy = 4.9e-6 * (1 - t) + 8e-8 * t
    Iz = 2.0e-6 * (1 - t) + 4e-8 * t
    return ChainModel(nodes, element_axes(nodes, [0.0, 1.0, 0.0]),
                      1.56e-3 * (1 - t) + 2.2e-4 * t, Iy, Iz, Iy + Iz)


def timed(label: str, fn, repeat: int = 3):
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    print(f"{label:<48s} {best:8.3f} s")
    return out


def main(n: int = 10_000) -> None:
    rng = np.random.default_rng(0)
    model = spine(n, rng)
    loads = np.zeros((n, 25, 6))
    loads[..., 2] = -rng.uniform(1.0, 3.0, size=(n, 25))
    loads[..., 0] = rng.normal(scale=0.3, size=(n, 25))
    print(f"{n} postures, 25 nodes, 24 elements")
    timed("solve_chain, clamp only", lambda: solve_chain(model, 1e9, loads, [Clamp(0)]))
    back = []
    for node in (8, 12, 16):
        x = model.nodes[:, node] + np.array([-0.05, 0.0, 0.0])
        back.append(Contact(node, point_rows(x, model.nodes[:, node],
                                             np.array([[1.0, 0.0, 0.0]]))))
    sol = timed("solve_chain, clamp + 3 backrest contacts",
                lambda: solve_chain(model, 1e9, loads, [Clamp(0), *back]), repeat=1)
    closed = np.stack([r.active[:, 0] for r in sol.support_reactions[1:]], axis=1)
    print(f"    contacts closed per posture: {np.bincount(closed.sum(1), minlength=4)}")
    timed("relax_modulus, clamp only (closed form)",
          lambda: relax_modulus(model, loads, [Clamp(0)]), repeat=1)


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
