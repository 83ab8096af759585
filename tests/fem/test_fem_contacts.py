"""Unilateral contacts: textbook propped cantilevers, a QP reference, floating chains."""

from __future__ import annotations

import cvxpy as cp
import numpy as np
import pytest
from conftest import band_to_dense, random_chain
from scipy.spatial.transform import Rotation

from harsim_opt.errors import NumericalError, StructureError
from harsim_opt.fem import (
    ChainModel,
    Clamp,
    Contact,
    Rigid,
    assemble_stiffness,
    dof_rows,
    point_rows,
    solve_chain,
)

E, IZ, N_EL, L = 2.0e8, 1.3e-6, 10, 0.4


def beam(seed: int, n_el: int = N_EL) -> tuple[ChainModel, np.ndarray]:
    """A straight uniform beam of length L in a random orientation; its frame R."""
    R = Rotation.random(random_state=seed).as_matrix()
    nodes = np.linspace(0.0, L, n_el + 1)[:, None] * R[0]
    model = ChainModel(nodes[None], np.broadcast_to(R, (1, n_el, 3, 3)), np.full(n_el, 1e-3),
                       np.full(n_el, 2.0 * IZ), np.full(n_el, IZ), np.full(n_el, 2e-6))
    return model, R


def transverse_load(model, R, node, P):
    """``P`` along ``-y_local`` at a node (bending about z, second moment IZ)."""
    loads = np.zeros((1, model.n_nodes, 6))
    loads[0, node, :3] = -P * R[1]
    return loads


def tip_prop(model, R, **kw):
    tip = model.nodes[0, -1]
    return Contact(model.n_nodes - 1, point_rows(tip, tip, R[1][None]), **kw)


@pytest.mark.parametrize("qp_solver", ["osqp", "active-set"])
@pytest.mark.parametrize("seed,node", [(0, 4), (1, 7), (2, 10)])
def test_propped_cantilever_point_load(seed, node, qp_solver):
    """Prop reaction R = P a² (3L - a) / (2 L³) for a load P at distance a from the clamp."""
    model, R = beam(seed)
    P, a = 120.0, L * node / N_EL
    sol = solve_chain(model, E, transverse_load(model, R, node, P),
                      [Clamp(0), tip_prop(model, R)], qp_solver=qp_solver)
    prop = sol.support_reactions[1]
    np.testing.assert_allclose(prop.values[0, 0], P * a**2 * (3 * L - a) / (2 * L**3), rtol=1e-9)
    assert prop.active[0, 0]
    assert abs(prop.row_displacements[0, 0]) < 1e-12 * P * L**3 / (3 * E * IZ)


def test_contact_that_would_pull_carries_nothing():
    model, R = beam(3)
    loads = transverse_load(model, R, 6, -80.0)          # pushes the tip away from the prop
    free = solve_chain(model, E, loads, [Clamp(0)])
    sol = solve_chain(model, E, loads, [Clamp(0), tip_prop(model, R)])
    prop = sol.support_reactions[1]
    assert prop.values[0, 0] == 0.0 and not prop.active[0, 0]
    assert prop.row_displacements[0, 0] > 0.0
    np.testing.assert_allclose(sol.displacements, free.displacements, rtol=1e-12, atol=0)


def test_gap_and_cushion_closed_forms():
    """Tip load P at the tip: rigid prop behind a gap g, then a cushion of stiffness k."""
    model, R = beam(4)
    P = 60.0
    kb = 3.0 * E * IZ / L**3                               # cantilever tip stiffness
    loads = transverse_load(model, R, N_EL, P)
    delta = P / kb
    g = 0.3 * delta
    # Rows along -y_local measure the motion towards the surface: gap g above it.
    tip = model.nodes[0, -1]
    rows = point_rows(tip, tip, R[1][None])
    sol = solve_chain(model, E, loads, [Clamp(0), Contact(N_EL, rows, gap=g)])
    np.testing.assert_allclose(sol.support_reactions[1].values[0, 0], P - kb * g, rtol=1e-9)
    kc = 2.5 * kb
    sol = solve_chain(model, E, loads, [Clamp(0), Contact(N_EL, rows, gap=g, stiffness=kc)])
    np.testing.assert_allclose(sol.support_reactions[1].values[0, 0],
                               kc * (P - kb * g) / (kb + kc), rtol=1e-9)
    # A gap larger than the free deflection: the contact stays open.
    sol = solve_chain(model, E, loads, [Clamp(0), Contact(N_EL, rows, gap=1.01 * delta)])
    assert sol.support_reactions[1].values[0, 0] == 0.0


@pytest.mark.parametrize("qp_solver", ["osqp", "active-set"])
def test_floating_beam_on_two_contacts(qp_solver):
    """No clamp: a simply supported beam on two props, held sideways by rigid rows."""
    model, R = beam(5)
    P, node = 90.0, 3
    a = L * node / N_EL
    x0, x1 = model.nodes[0, 0], model.nodes[0, -1]
    supports = [
        Contact(0, point_rows(x0, x0, R[1][None])),
        Contact(N_EL, point_rows(x1, x1, R[1][None])),
        Rigid(0, np.concatenate([point_rows(x0, x0, R[[0, 2]]),
                                 np.concatenate([np.zeros(3), R[0]])[None]])),
        Rigid(N_EL, point_rows(x1, x1, R[2][None])),
    ]
    sol = solve_chain(model, E, transverse_load(model, R, node, P), supports,
                      qp_solver=qp_solver)
    np.testing.assert_allclose(sol.support_reactions[0].values[0, 0], P * (L - a) / L,
                               rtol=1e-9)
    np.testing.assert_allclose(sol.support_reactions[1].values[0, 0], P * a / L, rtol=1e-9)
    # Lifted off its props, the same beam is a mechanism.
    with pytest.raises(StructureError, match="mechanism"):
        solve_chain(model, E, transverse_load(model, R, node, -P), supports,
                    qp_solver=qp_solver)
    # Without the rigid rows it is a mechanism whatever the contacts do.
    with pytest.raises(StructureError, match="mechanism"):
        solve_chain(model, E, transverse_load(model, R, node, P), supports[:2])


def test_floating_beam_on_cushions():
    """On two compliant cushions the props' reactions are still the statics ones."""
    model, R = beam(7)
    P, node = 70.0, 8
    a = L * node / N_EL
    x0, x1 = model.nodes[0, 0], model.nodes[0, -1]
    supports = [
        Contact(0, point_rows(x0, x0, R[1][None]), stiffness=4e3),
        Contact(N_EL, point_rows(x1, x1, R[1][None]), stiffness=9e3, gap=1e-4),
        Rigid(0, np.concatenate([point_rows(x0, x0, R[[0, 2]]),
                                 np.concatenate([np.zeros(3), R[0]])[None]])),
        Rigid(N_EL, point_rows(x1, x1, R[2][None])),
    ]
    sol = solve_chain(model, E, transverse_load(model, R, node, P), supports)
    r0, r1 = (sol.support_reactions[i].values[0, 0] for i in (0, 1))
    np.testing.assert_allclose([r0, r1], [P * (L - a) / L, P * a / L], rtol=1e-9)
    # Each cushion is compressed by its force over its stiffness (beyond its gap).
    np.testing.assert_allclose(-sol.support_reactions[1].row_displacements[0, 0] - 1e-4,
                               r1 / 9e3, rtol=1e-9)


def both_routes(model, loads, supports, E=1e8):
    """The chain solved with both active-set guesses (OSQP and the slack-based one),
    which must agree; returns the OSQP route's solution."""
    a = solve_chain(model, E, loads, supports, qp_solver="osqp")
    b = solve_chain(model, E, loads, supports, qp_solver="active-set")
    np.testing.assert_allclose(a.displacements, b.displacements, rtol=0,
                               atol=1e-10 * np.abs(a.displacements).max())
    for ra, rb in zip(a.support_reactions, b.support_reactions, strict=True):
        if ra.active is not None:
            np.testing.assert_array_equal(ra.active, rb.active)
    return a


@pytest.mark.parametrize("seed", range(4))
def test_osqp_and_active_set_routes_agree(seed):
    rng = np.random.default_rng(100 + seed)
    n, N = 6, 12
    model = random_chain(rng, n, N)
    supports = [Clamp(0)]
    for node in rng.choice(np.arange(2, N), size=5, replace=False):
        x = model.nodes[:, node]
        supports.append(Contact(int(node), point_rows(x + 0.02, x, rng.normal(size=(2, 3))),
                                gap=rng.uniform(0.0, 1e-6, size=(n, 2))))
    both_routes(model, rng.normal(scale=30.0, size=(n, N, 6)), supports)


def reference_qp(model, E, loads, supports):
    """The primal contact QP in cvxpy (dense, free DOFs only), as the readable reference."""
    K = band_to_dense(assemble_stiffness(model, E, supports).ab, 11)
    free = np.ones(model.n_dof, dtype=bool)
    for s in supports:
        if isinstance(s, Clamp):
            free[6 * s.node:6 * s.node + 6] = False
    K = K[np.ix_(free, free)]
    f = loads.reshape(-1)[free]
    d = 1.0 / np.sqrt(np.diag(K))                          # variable scaling for the solver
    y = cp.Variable(K.shape[0])
    u = cp.multiply(d, y)
    objective = 0.5 * cp.quad_form(y, cp.psd_wrap(K * np.outer(d, d))) - (f * d) @ y
    constraints, duals = [], []
    for s in supports:
        if isinstance(s, Clamp):
            continue
        c = np.zeros((s.n_rows, model.n_dof))
        for a, node in enumerate(s.nodes):
            c[:, 6 * node:6 * node + 6] = s.coeffs[0, :, a]
        c = c[:, free]
        if isinstance(s, Rigid):
            constraints.append(-c @ u == 0)      # cvxpy's multiplier sign is ours negated
        elif s.compliant:
            t = cp.Variable(s.n_rows)
            objective = objective + 0.5 * cp.sum(cp.multiply(s.k[0], cp.square(t)))
            constraints.append(c @ u + t >= -s.g[0])
        else:
            constraints.append(c @ u >= -s.g[0])
        duals.append(constraints[-1])
    cp.Problem(cp.Minimize(objective), constraints).solve(solver="CLARABEL", tol_gap_abs=1e-12,
                                                          tol_gap_rel=1e-12, tol_feas=1e-12)
    disp = np.zeros(model.n_dof)
    disp[free] = d * y.value
    return disp.reshape(model.n_nodes, 6), [np.atleast_1d(c.dual_value) for c in duals]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_matches_cvxpy_reference(seed):
    rng = np.random.default_rng(seed)
    N = 7
    model = random_chain(rng, 1, N)
    x = model.nodes[0]
    supports = [Clamp(0), Rigid(3, point_rows(x[3] + 0.01, x[3], rng.normal(size=(1, 3))))]
    for node in (2, 5, 6):
        supports.append(Contact(node, point_rows(x[node], x[node], rng.normal(size=(2, 3))),
                                gap=rng.uniform(0, 5e-6, size=2)))
    supports.append(Contact((4, 5), point_rows(x[4:6].mean(0), x[4:6], rng.normal(size=(1, 3)),
                                               weights=[1, 1]), stiffness=3e4))
    loads = rng.normal(scale=40.0, size=(1, N, 6))
    sol = solve_chain(model, 1e7, loads, supports)
    ref_u, ref_forces = reference_qp(model, 1e7, loads, supports)
    scale = np.abs(ref_u).max()
    np.testing.assert_allclose(sol.displacements[0], ref_u, rtol=0, atol=1e-6 * scale)
    forces = np.concatenate([r.values[0] for r in sol.support_reactions[1:]])
    ref = np.concatenate(ref_forces)
    assert np.sum(forces > 0) >= 1                          # some contact is pressed
    np.testing.assert_allclose(forces, ref, rtol=0, atol=1e-6 * np.abs(ref).max())


def test_contact_on_node_rows_and_batched_rows():
    """Per-posture rows and gaps: one posture pressed, the other pulling."""
    model, R = beam(6)
    model = ChainModel(np.repeat(model.nodes, 2, 0), np.repeat(model.axes, 2, 0), model.A,
                       model.Iy, model.Iz, model.J)
    loads = np.repeat(transverse_load(model.take([0]), R, 5, 50.0), 2, 0)
    loads[1] *= -1.0
    tip = model.nodes[:, -1]
    rows = point_rows(tip, tip, np.broadcast_to(R[1], (2, 1, 3)))
    sol = solve_chain(model, E, loads, [Clamp(0), Contact(N_EL, rows, gap=np.zeros((2, 1)))])
    lam = sol.support_reactions[1].values[:, 0]
    assert lam[0] > 0.0 and lam[1] == 0.0
    # The same as a unit DOF row when the frame is the global one.
    assert dof_rows("uy").shape == (1, 6)


# --------------------------------------------------------------------------- sticking

def sticking_tip(model, R, **kw):
    """A contact pushing the tip along +y_local that also holds the tip along x and z."""
    tip = model.nodes[0, -1]
    return Contact(model.n_nodes - 1, point_rows(tip, tip, R[1][None]),
                   tangential=point_rows(tip, tip, np.stack([R[0], R[2]])), **kw)


@pytest.mark.parametrize("qp_solver", ["osqp", "active-set"])
def test_sticking_contact_takes_the_tangential_load_while_pressed(qp_solver):
    """Pressed tip: the normal row is the propped-cantilever reaction 5P/16 of a mid load
    and the tangential rows hold the tip, so an axial tip load goes wholly into the
    contact (the tip does not move along the beam)."""
    model, R = beam(3)
    P, T = 120.0, 40.0
    loads = transverse_load(model, R, N_EL // 2, P)
    loads[0, -1, :3] += T * R[0]
    sol = solve_chain(model, E, loads, [Clamp(0), sticking_tip(model, R)], qp_solver=qp_solver)
    tip = sol.support_reactions[1]
    np.testing.assert_allclose(tip.values[0, 0], 5 * P / 16, rtol=1e-9)
    np.testing.assert_allclose(tip.values[0, 1:], [-T, 0.0], atol=1e-9 * P)
    assert tip.active[0].all()
    assert np.abs(tip.row_displacements[0]).max() < 1e-15


@pytest.mark.parametrize("qp_solver", ["osqp", "active-set"])
def test_sticking_rows_are_free_while_the_contact_is_open(qp_solver):
    """Lifted off (load away from the surface): no normal force and no friction."""
    model, R = beam(4)
    loads = transverse_load(model, R, N_EL // 2, -120.0)
    loads[0, -1, :3] += 40.0 * R[0]
    sol = solve_chain(model, E, loads, [Clamp(0), sticking_tip(model, R)], qp_solver=qp_solver)
    tip = sol.support_reactions[1]
    assert not tip.active[0].any()
    np.testing.assert_array_equal(tip.values[0], 0.0)
    assert tip.row_displacements[0, 0] > 0.0


def test_a_floating_beam_stands_on_sticking_contacts_only():
    """No clamp: three sticking contacts (at three nodes, beside the axis) hold a loaded
    beam; the reactions balance the loads, the tangential rows carry the push along it,
    and without them the beam is a mechanism."""
    model, R = beam(5)
    P, T = 100.0, 30.0
    loads = transverse_load(model, R, 3, P)
    loads[0, 7, :3] += T * R[0]
    supports = []
    for node, side in ((0, 0.02), (2, -0.02), (N_EL, 0.02)):  # load inside the triangle
        at = model.nodes[0, node]
        x = at + side * R[2]
        supports.append(Contact(node, point_rows(x, at, R[1][None]),
                                tangential=point_rows(x, at, np.stack([R[0], R[2]]))))
    sol = solve_chain(model, E, loads, supports)
    v = np.stack([r.values[0] for r in sol.support_reactions])
    assert np.all(v[:, 0] >= 0.0)
    np.testing.assert_allclose(v[:, 0].sum(), P, rtol=1e-9)
    np.testing.assert_allclose(v[:, 1].sum(), -T, rtol=1e-9)
    np.testing.assert_allclose(v[:, 2].sum(), 0.0, atol=1e-9 * P)
    with pytest.raises(StructureError):  # frictionless, nothing holds it along the beam
        solve_chain(model, E, loads, [Contact(s.nodes, s.coeffs[:, :1]) for s in supports])


def test_tangential_rows_need_a_single_normal_row():
    model, R = beam(6)
    tip = model.nodes[0, -1]
    with pytest.raises(Exception, match="exactly one normal row"):
        Contact(N_EL, point_rows(tip, tip, np.stack([R[1], R[2]])),
                tangential=point_rows(tip, tip, R[0][None]))


def test_compliant_sticking_rows_share_a_node():
    """Two sticking points side by side on the tip node (rigid tangential rows along the
    beam would be redundant there): shear springs share the push equally and, with the
    clamp, balance it."""
    model, R = beam(7)
    P, T = 120.0, 25.0
    loads = transverse_load(model, R, N_EL // 2, P)
    loads[0, -1, :3] += T * R[2]
    tip = model.nodes[0, -1]

    def pads(**kw):
        return [Contact(N_EL, point_rows(tip + z * R[2], tip, R[1][None]),
                        tangential=point_rows(tip + z * R[2], tip, np.stack([R[0], R[2]])),
                        **kw) for z in (0.01, -0.01)]

    sol = solve_chain(model, E, loads, [Clamp(0)] + pads(tangential_stiffness=2e4))
    clamp, a, b = sol.support_reactions
    assert a.active[0].all() and b.active[0].all()
    np.testing.assert_allclose(a.values[0, 2], b.values[0, 2], rtol=1e-9)
    np.testing.assert_allclose(a.values[0, 2] + b.values[0, 2] + clamp.values[0, :3] @ R[2],
                               -T, rtol=1e-9)
    assert a.values[0, 2] < 0.0


@pytest.mark.parametrize("seed", range(4))
def test_sticking_law_holds_on_random_chains(seed):
    """Random clamped chains with sticking contacts (rigid and shear-compliant): each
    contact is open (no force on any row, gap >= 0) or closed (normal force >= 0, no
    normal gap) and then sticks (tangential rows held: no slip, or the spring law) or,
    where no sticking equilibrium exists, slides (no tangential force); both routes to
    the active set agree."""
    rng = np.random.default_rng(300 + seed)
    n, N = 5, 10
    model = random_chain(rng, n, N)
    supports = [Clamp(0)]
    for i, node in enumerate(rng.choice(np.arange(2, N), size=4, replace=False)):
        x = model.nodes[:, node]
        normal = rng.normal(size=3)
        t1 = np.cross(normal, rng.normal(size=3))
        t2 = np.cross(normal, t1)
        point = x + rng.normal(scale=0.01, size=3)
        supports.append(Contact(int(node), point_rows(point, x, normal[None]),
                                tangential=point_rows(point, x, np.stack([t1, t2])),
                                tangential_stiffness=None if i % 2 else 5e4,
                                gap=rng.uniform(0.0, 1e-6, size=(n, 1))))
    loads = rng.normal(scale=30.0, size=(n, N, 6))
    a = both_routes(model, loads, supports)
    force_scale = np.abs(loads).max()
    stuck = slid = 0
    for s, r in zip(supports[1:], a.support_reactions[1:], strict=True):
        gap = r.row_displacements[:, 0] + s.g[:, 0]
        on, stick = r.active[:, 0], r.active[:, 1]
        np.testing.assert_array_equal(r.active[:, 1], r.active[:, 2])
        assert not np.any(stick & ~on)
        np.testing.assert_array_equal(r.values[~on], 0.0)
        assert np.all(gap[~on] >= -1e-12)
        assert np.all(r.values[on, 0] >= -1e-9 * force_scale)
        np.testing.assert_allclose(gap[on], 0.0, atol=1e-12)
        slip = r.row_displacements[stick, 1:]
        held = (np.zeros_like(slip) if s.tangential_stiffness is None
                else -r.values[stick, 1:] / s.tangential_stiffness)
        np.testing.assert_allclose(slip, held, atol=1e-12)
        np.testing.assert_array_equal(r.values[on & ~stick, 1:], 0.0)
        stuck += int(stick.sum())
        slid += int((on & ~stick).sum())
    assert stuck > 0


@pytest.mark.parametrize("seed", range(12))
def test_floating_beams_on_sticking_contacts_keep_the_law(seed):
    """Unclamped beams held by four sticking contacts with tilted normals, pushed about:
    when they stand, an open contact carries nothing on any row and a sticking row is
    never held without its closed contact, the same by both routes; when no set of
    contacts can hold them, both routes say so."""
    rng = np.random.default_rng(seed)
    model, R = beam(seed % 7)
    supports = []
    for node in rng.choice(N_EL + 1, size=4, replace=False):
        at = model.nodes[0, node]
        x = at + rng.normal(scale=0.02) * R[2]
        normal = R[1] + 0.3 * rng.normal(size=3)
        supports.append(Contact(int(node), point_rows(x, at, normal[None]),
                                tangential=point_rows(x, at, np.stack([R[0], R[2]]))))
    loads = np.zeros((1, model.n_nodes, 6))
    loads[0, :, :3] = rng.normal(scale=20, size=(model.n_nodes, 3)) - 30 * R[1]
    try:
        sol = both_routes(model, loads, supports)
    except (StructureError, NumericalError):
        for route in ("osqp", "active-set"):
            with pytest.raises((StructureError, NumericalError)):
                solve_chain(model, 1e8, loads, supports, qp_solver=route)
        return
    for r in sol.support_reactions:
        on = r.active[0, 0]
        assert not (r.active[0, 1:].any() and not on)
        if not on:
            np.testing.assert_array_equal(r.values[0], 0.0)
