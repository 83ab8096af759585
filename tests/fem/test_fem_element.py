"""One frame element against closed-form beam results, in arbitrary orientations."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from harsim_opt.errors import InputError
from harsim_opt.fem import (
    ChainModel,
    Clamp,
    element_axes,
    ellipse_torsion_constant,
    local_end_forces,
    local_stiffness,
    shear_modulus,
    solve_chain,
    transformation,
)

E, NU = 1.0e9, 0.46
A, IY, IZ, J = 1.2e-3, 3.1e-6, 1.4e-6, 2.2e-6


def cantilever(R: np.ndarray, L: float, n_el: int = 1) -> ChainModel:
    """A straight clamped-free chain of ``n_el`` equal elements along ``R[0]``."""
    origin = np.array([0.1, -0.2, 0.3])
    nodes = origin + np.linspace(0.0, L, n_el + 1)[:, None] * R[0]
    return ChainModel(nodes[None], np.broadcast_to(R, (1, n_el, 3, 3)), np.full(n_el, A),
                      np.full(n_el, IY), np.full(n_el, IZ), np.full(n_el, J), NU)


def tip_local(R, L, local_load, n_el=1):
    """Tip displacement in the local frame for a local tip load (force, moment)."""
    model = cantilever(R, L, n_el)
    loads = np.zeros((1, n_el + 1, 6))
    loads[0, -1, :3] = R.T @ local_load[:3]
    loads[0, -1, 3:] = R.T @ local_load[3:]
    d = solve_chain(model, E, loads, [Clamp(0)]).displacements[0, -1]
    return np.concatenate([R @ d[:3], R @ d[3:]])


@pytest.fixture(params=range(4))
def frame(request):
    R = Rotation.random(random_state=request.param).as_matrix()
    L = 0.01 + 0.04 * (request.param + 1) / 4
    return R, L


@pytest.mark.parametrize("n_el", [1, 4])
def test_bending_about_z(frame, n_el):
    R, L = frame
    P = 37.0
    d = tip_local(R, L, np.array([0, P, 0, 0, 0, 0.0]), n_el)
    np.testing.assert_allclose(d[1], P * L**3 / (3 * E * IZ), rtol=1e-9)
    np.testing.assert_allclose(d[5], P * L**2 / (2 * E * IZ), rtol=1e-9)
    assert abs(d[2]) + abs(d[4]) < 1e-12 * abs(d[1])


@pytest.mark.parametrize("n_el", [1, 4])
def test_bending_about_y(frame, n_el):
    R, L = frame
    P = 23.0
    d = tip_local(R, L, np.array([0, 0, P, 0, 0, 0.0]), n_el)
    np.testing.assert_allclose(d[2], P * L**3 / (3 * E * IY), rtol=1e-9)
    # A positive ry turns +x towards -z: the slope of a beam bent towards +z is -ry.
    np.testing.assert_allclose(d[4], -P * L**2 / (2 * E * IY), rtol=1e-9)


def test_axial_and_torsion(frame):
    R, L = frame
    P, T = -410.0, 3.3
    d = tip_local(R, L, np.array([P, 0, 0, T, 0, 0.0]))
    np.testing.assert_allclose(d[0], P * L / (E * A), rtol=1e-9)
    np.testing.assert_allclose(d[3], T * L / (shear_modulus(E, NU) * J), rtol=1e-9)
    assert np.abs(d[[1, 2, 4, 5]]).max() < 1e-12 * abs(d[0])


def test_tip_moment(frame):
    R, L = frame
    M = 1.7
    d = tip_local(R, L, np.array([0, 0, 0, 0, 0, M]))
    np.testing.assert_allclose(d[5], M * L / (E * IZ), rtol=1e-9)
    np.testing.assert_allclose(d[1], M * L**2 / (2 * E * IZ), rtol=1e-9)


def test_stiffness_symmetric_and_end_forces(rng):
    L = rng.uniform(0.01, 0.05, size=(3, 5))
    ke = local_stiffness(E, shear_modulus(E, NU), A, IY, IZ, J, L)
    assert ke.shape == (3, 5, 12, 12)
    np.testing.assert_array_equal(ke, ke.swapaxes(-1, -2))
    d = rng.normal(size=(3, 5, 12))
    f = local_end_forces(E, shear_modulus(E, NU), A, IY, IZ, J, L, d)
    np.testing.assert_allclose(f, (ke @ d[..., None])[..., 0], rtol=1e-13, atol=1e-6)
    # Rigid-body motions of the element carry no force.
    rigid = np.zeros(12)
    rigid[[1, 7]] = 1.0                        # translation along y
    assert np.abs(ke[0, 0] @ rigid).max() < 1e-6 * ke[0, 0, 1, 1]


def test_transformation_orthonormal(rng):
    R = Rotation.random(6, random_state=3).as_matrix()
    T = transformation(R)
    np.testing.assert_allclose(T @ T.swapaxes(-1, -2), np.broadcast_to(np.eye(12), T.shape),
                               atol=1e-14)
    v = rng.normal(size=12)
    np.testing.assert_allclose((T @ v)[0, 3:6], R[0] @ v[3:6])
    with pytest.raises(InputError):
        transformation(np.eye(4))


def test_section_formulas():
    a = 0.021
    # A circle: J is the polar moment pi a^4 / 2.
    np.testing.assert_allclose(ellipse_torsion_constant(a, a), np.pi * a**4 / 2, rtol=1e-14)
    # A very flat ellipse tends to pi a b^3 (thin strip limit of the exact formula).
    np.testing.assert_allclose(ellipse_torsion_constant(1.0, 1e-4), np.pi * 1e-12, rtol=1e-7)
    np.testing.assert_allclose(shear_modulus(1.0e9, 0.46), 1.0e9 / 2.92, rtol=1e-15)


def _clamped_both_ends(R, L, n_el, node, local_load):
    """Clamp wrenches (local frame, on the beam) at both ends of a straight beam of
    ``n_el`` elements along ``R[0]`` clamped at both ends, for a local load on ``node``."""
    model = cantilever(R, L, n_el)
    loads = np.zeros((1, n_el + 1, 6))
    loads[0, node, :3] = R.T @ local_load[:3]
    loads[0, node, 3:] = R.T @ local_load[3:]
    sol = solve_chain(model, E, loads, [Clamp(0), Clamp(n_el)])
    return [np.concatenate([R @ r.values[0, :3], R @ r.values[0, 3:]])
            for r in sol.support_reactions]


@pytest.mark.parametrize("component", [0, 3])  # an axial force, a torque
def test_clamped_both_ends_axial_and_torsion_split_by_distance(frame, component):
    """A force P (torque T) at a from one clamp: P (L - a) / L there, P a / L at the
    other, whatever EA (GJ): the statically indeterminate split of a uniform bar."""
    R, L = frame
    n_el, node = 5, 2
    a = L * node / n_el
    load = np.zeros(6)
    load[component] = 55.0
    near, far = _clamped_both_ends(R, L, n_el, node, load)
    np.testing.assert_allclose(-near[component], 55.0 * (L - a) / L, rtol=1e-9)
    np.testing.assert_allclose(-far[component], 55.0 * a / L, rtol=1e-9)


@pytest.mark.parametrize("plane", ["xy", "xz"])
def test_clamped_both_ends_central_load(frame, plane):
    """A central transverse load P on a beam clamped at both ends: each end carries P/2
    and a moment P L / 8 (Roark: fixed-fixed beam, centre load), in either bending plane
    (the x-z plane checks the sign of the y rotations)."""
    R, L = frame
    P = 80.0
    axis, moment_axis = (1, 5) if plane == "xy" else (2, 4)
    load = np.zeros(6)
    load[axis] = P
    near, far = _clamped_both_ends(R, L, 4, 2, load)
    for end in (near, far):
        np.testing.assert_allclose(-end[axis], P / 2, rtol=1e-9)
        np.testing.assert_allclose(abs(end[moment_axis]), P * L / 8, rtol=1e-9)
    assert near[moment_axis] == pytest.approx(-far[moment_axis], rel=1e-9)
    others = [i for i in range(6) if i not in (axis, moment_axis)]
    assert np.abs(np.concatenate([near[others], far[others]])).max() < 1e-9 * P * L


def test_tip_moment_about_y(frame):
    R, L = frame
    M = 1.3
    d = tip_local(R, L, np.array([0, 0, 0, 0, M, 0]))
    np.testing.assert_allclose(d[4], M * L / (E * IY), rtol=1e-9)
    np.testing.assert_allclose(d[2], -M * L**2 / (2 * E * IY), rtol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_quarter_circle_cantilever_against_castigliano(seed):
    """A quarter-circle cantilever of radius r (curved like a spine; 100 straight
    elements), clamped at one end, a tip load P. By Castigliano (bending, axial and
    torsion energy): a load along the clamped end's tangent normal, in the plane,
    moves the tip along it by P r³ (3π/4 - 2)/(EI) + π P r / (4 EA); one out of the
    plane by P r³ (π/4 / (EI) + (3π/4 - 2) / (GJ)). In a random orientation."""
    r, n, P, second = 0.3, 100, 10.0, 2e-7
    Q = Rotation.random(random_state=seed).as_matrix()
    th = np.linspace(0.0, np.pi / 2, n + 1)
    nodes = np.stack([r * np.cos(th), np.zeros_like(th), r * np.sin(th)], axis=-1) @ Q.T
    axes = element_axes(nodes[None], Q @ [0.0, 1.0, 0.0])
    model = ChainModel(nodes[None], axes, np.full(n, A), np.full(n, second), np.full(n, second),
                       np.full(n, J), NU)
    G = shear_modulus(E, NU)
    for direction, closed in (
            ([1.0, 0.0, 0.0], P * r**3 * (3 * np.pi / 4 - 2) / (E * second)
             + np.pi * P * r / (4 * E * A)),
            ([0.0, 1.0, 0.0], P * r**3 * (np.pi / 4 / (E * second)
                                          + (3 * np.pi / 4 - 2) / (G * J)))):
        world = Q @ np.array(direction)
        loads = np.zeros((1, n + 1, 6))
        loads[0, -1, :3] = P * world
        tip = solve_chain(model, E, loads, [Clamp(0)]).displacements[0, -1, :3]
        np.testing.assert_allclose(tip @ world, closed, rtol=1e-3)
