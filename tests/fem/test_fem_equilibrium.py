"""Equilibrium of solved chains, statics of the determinate chain, batching."""

from __future__ import annotations

import numpy as np
from conftest import random_chain
from hypothesis import given, settings
from hypothesis import strategies as st

from harsim_opt.fem import (
    Clamp,
    Contact,
    Rigid,
    Spring,
    dof_rows,
    point_rows,
    solve_chain,
    take_postures,
)

SETTINGS = settings(max_examples=30, deadline=None, derandomize=True, database=None)


def random_supports(rng, model, n_springs, n_rigid, n_contacts, *, clamp=True):
    """Clamp at node 0, then springs, rigid rows and contacts on random other nodes."""
    n, N = model.n_postures, model.n_nodes
    supports = [Clamp(0)] if clamp else []
    free = rng.permutation(np.arange(1, N))

    def rows_at(node_set, r):
        point = model.nodes[:, node_set].mean(axis=1) + rng.normal(scale=0.03, size=(n, 3))
        dirs = rng.normal(size=(r, 3))
        if len(node_set) == 1:
            return point_rows(point, model.nodes[:, node_set[0]], dirs)
        return point_rows(point, model.nodes[:, node_set], dirs,
                          weights=rng.uniform(0.2, 1.0, len(node_set)))

    def node_set():
        a = int(rng.integers(1, N))
        span = int(rng.integers(1, 4))
        nodes = list(range(a, min(N, a + span)))
        return nodes

    for _ in range(n_springs):
        nodes = node_set()
        r = int(rng.integers(1, 3))
        supports.append(Spring(nodes if len(nodes) > 1 else nodes[0], rows_at(nodes, r),
                               rng.uniform(1e3, 1e6, size=r)))
    # Rigid rows on distinct single nodes so that they stay independent.
    for i in range(min(n_rigid, len(free))):
        node = int(free[i])
        supports.append(Rigid(node, rows_at([node], 1)))
    for _ in range(n_contacts):
        nodes = node_set()
        r = int(rng.integers(1, 3))
        gap = rng.uniform(-2e-5, 2e-5, size=(n, r))
        stiffness = None if rng.random() < 0.6 else rng.uniform(1e4, 1e6, size=r)
        rows = rows_at(nodes, r)
        supports.append(Contact(nodes if len(nodes) > 1 else nodes[0], rows, gap=gap,
                                stiffness=stiffness))
    return supports


def total_wrench(model, wrenches):
    """Resultant force and moment about the global origin of nodal wrenches ``(n, N, 6)``."""
    F = wrenches[..., :3].sum(axis=1)
    M = (np.cross(model.nodes, wrenches[..., :3]) + wrenches[..., 3:]).sum(axis=1)
    return F, M


def check_equilibrium(model, sol, tol=1e-9):
    applied = sol.nodal_loads.copy()
    reactions = sum(r.nodal for r in sol.support_reactions)
    F, M = total_wrench(model, applied + reactions)
    arm = 1.0 + np.abs(model.nodes).max()
    scale = arm * max(np.abs(applied).max(), np.abs(reactions).max())
    assert np.abs(F).max() <= tol * scale
    assert np.abs(M).max() <= tol * scale
    # Each element: forces balance, and moments about node i.
    f = sol.end_forces
    Fi, Mi, Fj, Mj = f[:, :, 0, :3], f[:, :, 0, 3:], f[:, :, 1, :3], f[:, :, 1, 3:]
    escale = np.abs(f).max() * arm
    assert np.abs(Fi + Fj).max() <= tol * escale
    Lx = np.zeros(Fj.shape)
    Lx[..., 0] = model.lengths
    assert np.abs(Mi + Mj + np.cross(Lx, Fj)).max() <= tol * escale


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), N=st.integers(2, 12), n=st.integers(1, 3),
       n_springs=st.integers(0, 2), n_rigid=st.integers(0, 2), n_contacts=st.integers(0, 3))
def test_equilibrium_random_chains(seed, N, n, n_springs, n_rigid, n_contacts):
    rng = np.random.default_rng(seed)
    model = random_chain(rng, n, N)
    supports = random_supports(rng, model, n_springs, n_rigid, n_contacts)
    loads = rng.normal(scale=50.0, size=(n, N, 6))
    loads[..., 3:] *= 0.05
    E = 10 ** rng.uniform(6, 9, size=n)
    sol = solve_chain(model, E, loads, supports)
    check_equilibrium(model, sol)
    # Contacts: non-negative forces, no penetration, complementarity.
    for r in sol.support_reactions:
        if isinstance(r.support, Contact):
            c = r.support
            slack = r.row_displacements + np.broadcast_to(c.g, r.values.shape)
            if c.compliant:
                slack = slack + r.values / np.broadcast_to(c.k, r.values.shape)
            fs = max(np.abs(r.values).max(), 1e-30)
            ds = max(np.abs(r.row_displacements).max(), np.abs(c.g).max())
            assert r.values.min() >= -1e-9 * fs
            assert slack.min() >= -1e-9 * ds
            assert np.abs(slack * r.values).max() <= 1e-9 * fs * ds
        if isinstance(r.support, Rigid):
            assert np.abs(r.row_displacements).max() <= 1e-9 * np.abs(sol.displacements).max()


@SETTINGS
@given(seed=st.integers(0, 2**32 - 1), N=st.integers(2, 25))
def test_determinate_chain_is_statics(seed, N):
    """Clamp only: each element carries the resultant of the loads above it, for any E."""
    rng = np.random.default_rng(seed)
    n = 2
    model = random_chain(rng, n, N)
    loads = rng.normal(scale=30.0, size=(n, N, 6))
    sols = [solve_chain(model, E, loads, [Clamp(0)]) for E in (1e9, 1e6)]
    x = model.nodes
    for k in range(N - 1):
        above = slice(k + 1, N)
        F = loads[:, above, :3].sum(axis=1)
        M = (np.cross(x[:, above] - x[:, k:k + 1], loads[:, above, :3])
             + loads[:, above, 3:]).sum(axis=1)
        R = model.axes[:, k]
        expected = -np.concatenate([(R @ F[..., None])[..., 0], (R @ M[..., None])[..., 0]],
                                   axis=-1)
        scale = np.abs(expected).max()
        for sol in sols:
            np.testing.assert_allclose(sol.internal_forces()[:, k], expected, rtol=0,
                                       atol=1e-9 * scale)
    np.testing.assert_allclose(sols[0].end_forces, sols[1].end_forces, rtol=0,
                               atol=1e-9 * np.abs(sols[0].end_forces).max())
    # Displacements scale as 1/E.
    np.testing.assert_allclose(sols[1].displacements, 1e3 * sols[0].displacements,
                               rtol=1e-9, atol=1e-9 * np.abs(sols[1].displacements).max())


def test_batched_equals_one_at_a_time(rng):
    n, N = 5, 10
    model = random_chain(rng, n, N)
    supports = random_supports(rng, model, 2, 1, 3)
    loads = rng.normal(scale=50.0, size=(n, N, 6))
    E = 10 ** rng.uniform(6, 9, size=n)
    batch = solve_chain(model, E, loads, supports)
    for p in range(n):
        one = solve_chain(model.take([p]), E[p], loads[p:p + 1],
                          [take_postures(s, [p]) for s in supports])
        np.testing.assert_allclose(one.displacements[0], batch.displacements[p], rtol=0,
                                   atol=1e-12 * np.abs(batch.displacements[p]).max())
        np.testing.assert_allclose(one.end_forces[0], batch.end_forces[p], rtol=0,
                                   atol=1e-12 * np.abs(batch.end_forces[p]).max())
        # Reactions relative to the posture's force level (the clamp's is a residual sum).
        force_scale = max(np.abs(batch.end_forces[p]).max(), np.abs(loads[p]).max())
        for a, b in zip(one.support_reactions, batch.support_reactions, strict=True):
            np.testing.assert_allclose(a.values[0], b.values[p], rtol=0,
                                       atol=1e-12 * force_scale)


def test_rigid_rows_on_a_free_chain_equal_a_clamp(rng):
    """Six rigid rows at node 0 (augmented-Lagrangian route) reproduce the clamp exactly."""
    model = random_chain(rng, 3, 8)
    loads = rng.normal(scale=20.0, size=(3, 8, 6))
    clamped = solve_chain(model, 1e9, loads, [Clamp(0)])
    rigid = solve_chain(model, 1e9, loads, [Rigid(0, dof_rows(*"ux uy uz rx ry rz".split()))])
    scale = np.abs(clamped.displacements).max()
    np.testing.assert_allclose(rigid.displacements, clamped.displacements, rtol=0,
                               atol=1e-9 * scale)
    np.testing.assert_allclose(rigid.support_reactions[0].values,
                               clamped.support_reactions[0].values, rtol=0,
                               atol=1e-9 * np.abs(loads).sum())
    check_equilibrium(model, rigid)


def test_spring_on_a_shared_point(rng):
    """A spring on a point shared by three nodes: force = -k times the point's motion."""
    model = random_chain(rng, 2, 6)
    p = model.nodes[:, 2:5].mean(axis=1) + np.array([0.04, 0.0, 0.0])
    rows = point_rows(p, model.nodes[:, 2:5], np.array([[0.0, 0.0, 1.0]]), weights=np.ones(3))
    loads = rng.normal(scale=20.0, size=(2, 6, 6))
    sol = solve_chain(model, 1e7, loads, [Clamp(0), Spring((2, 3, 4), rows, 3e4)])
    u = sol.displacements
    # The point's vertical motion: the mean over the nodes of u_z + (θ × (p - x))_z.
    motion = np.mean([u[:, a, 2] + np.cross(u[:, a, 3:], p - model.nodes[:, a])[:, 2]
                      for a in (2, 3, 4)], axis=0)
    np.testing.assert_allclose(sol.support_reactions[1].values[:, 0], -3e4 * motion,
                               rtol=1e-12)
    check_equilibrium(model, sol)


def test_row_forces_of_a_shared_point_are_its_wrench(rng):
    """Per-posture weights and moment axes: the nodal wrenches of unit row forces sum to
    a unit force along each direction at the point, and a unit moment about each axis."""
    n, k = 3, 4
    p, x = rng.normal(size=(n, 3)), rng.normal(size=(n, k, 3))
    d, e = rng.normal(size=(2, 3)), rng.normal(size=(1, 3))
    w = rng.uniform(0.1, 1.0, size=(n, k))
    rows = point_rows(p, x, d, weights=w, moments=e)               # (n, 3, k, 6)
    assert rows.shape == (n, 3, k, 6)
    force = rows[..., :3].sum(axis=2)                              # resultant force
    moment = (rows[..., 3:] + np.cross(x[:, None], rows[..., :3])).sum(axis=2)  # about 0
    du, eu = d / np.linalg.norm(d, axis=1)[:, None], e / np.linalg.norm(e)
    np.testing.assert_allclose(force[:, :2], np.broadcast_to(du, (n, 2, 3)), atol=1e-12)
    np.testing.assert_allclose(moment[:, :2], np.cross(p[:, None], du), atol=1e-12)
    np.testing.assert_allclose(force[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(moment[:, 2], np.broadcast_to(eu[0], (n, 3)), atol=1e-12)
