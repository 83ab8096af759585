"""The effective Young's modulus by relaxation: closed form, root finding, edge cases."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_chain

from harsim_opt.constants import E_START, RELAX_MAX_DISPLACEMENT, RELAX_MAX_ROTATION
from harsim_opt.errors import InputError
from harsim_opt.fem import (
    ChainModel,
    Clamp,
    Contact,
    Spring,
    element_axes,
    point_rows,
    relax_modulus,
    solve_chain,
)
from harsim_opt.fem.relaxation import deformation


def spine_like(rng, n):
    """25 nodes rising 0.6 m with small kinks, Table-1-like sections (L5 ... C1)."""
    N = 25
    steps = np.zeros((n, N - 1, 3))
    steps[..., 2] = 0.027
    steps[..., :2] = rng.normal(scale=0.006, size=(n, N - 1, 2))
    nodes = np.concatenate([np.zeros((n, 1, 3)), np.cumsum(steps, axis=1)], axis=1)
    axes = element_axes(nodes, [0.0, 1.0, 0.0])
    t = np.linspace(0.0, 1.0, N - 1)
    A = 1.56e-3 * (1 - t) + 2.2e-4 * t
    Iy = 4.9e-6 * (1 - t) + 8e-8 * t
    Iz = 2.0e-6 * (1 - t) + 4e-8 * t
    return ChainModel(nodes, axes, A, Iy, Iz, Iy + Iz)


def ratios(sol):
    md, mr = deformation(sol)
    return md / RELAX_MAX_DISPLACEMENT, mr / RELAX_MAX_ROTATION


def check_limits(relax):
    """The binding limit is met within 1e-6 relative, the other is not exceeded."""
    rd, rr = ratios(relax.solution)
    for p, b in enumerate(relax.binding):
        if b == "displacement":
            assert abs(rd[p] - 1.0) <= 1e-6 and rr[p] <= 1.0 + 1e-12
        elif b == "rotation":
            assert abs(rr[p] - 1.0) <= 1e-6 and rd[p] <= 1.0 + 1e-12
    np.testing.assert_array_equal(relax.max_displacement, deformation(relax.solution)[0])


def brute_force_E(model, loads, supports, iterations=90):
    """Bisection on log E for every posture at once, one full solve per step."""
    lo = np.full(model.n_postures, np.log(1.0))
    hi = np.full(model.n_postures, np.log(E_START))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        phi = np.maximum(*ratios(solve_chain(model, np.exp(mid), loads, supports)))
        lo = np.where(phi >= 1.0, mid, lo)
        hi = np.where(phi >= 1.0, hi, mid)
    return np.exp(0.5 * (lo + hi))


def body_loads(rng, model, scale=0.1):
    n, N = model.n_postures, model.n_nodes
    loads = np.zeros((n, N, 6))
    loads[..., 2] = -scale * rng.uniform(10.0, 30.0, size=(n, N))       # slice weights
    loads[..., 0] = scale * rng.normal(scale=3.0, size=(n, N))
    loads[..., 4] = scale * rng.normal(scale=0.5, size=(n, N))          # torques
    return loads


def test_closed_form_against_brute_force(rng):
    model = spine_like(rng, 4)
    loads = body_loads(rng, model)
    relax = relax_modulus(model, loads, [Clamp(0)])
    assert relax.closed_form
    assert set(relax.binding) <= {"displacement", "rotation"}
    check_limits(relax)
    np.testing.assert_allclose(relax.E, brute_force_E(model, loads, [Clamp(0)]), rtol=1e-8)
    assert np.all(relax.E < E_START)


def test_rotation_can_bind(rng):
    """A short chain with an end moment: θ = ML/EI reaches 0.0085 rad before δ = ML²/2EI."""
    model = random_chain(rng, 1, 4, straight=True, length=(0.01, 0.015))
    loads = np.zeros((1, 4, 6))
    loads[0, -1, 3:] = [0.0, 0.0, 2.0]
    relax = relax_modulus(model, loads, [Clamp(0)])
    assert relax.binding[0] == "rotation"
    check_limits(relax)


def test_start_and_floor(rng):
    model = spine_like(rng, 3)
    loads = body_loads(rng, model)
    loads[1] *= 1e5                     # already past the limits at 1 GPa
    loads[2] = 0.0                      # nothing deforms
    relax = relax_modulus(model, loads, [Clamp(0)])
    assert list(relax.binding) == [relax.binding[0], "start", "floor"]
    assert relax.binding[0] in ("displacement", "rotation")
    assert relax.E[1] == E_START and relax.max_displacement[1] > RELAX_MAX_DISPLACEMENT
    assert relax.E[2] == E_START * 1e-9 and relax.max_displacement[2] == 0.0


def test_rigid_contact_keeps_the_closed_form(rng):
    model = spine_like(rng, 2)
    loads = body_loads(rng, model)
    x = model.nodes[:, 12]
    back = Contact(12, point_rows(x, x, np.array([[1.0, 0.0, 0.0]])))
    relax = relax_modulus(model, loads, [Clamp(0), back])
    assert relax.closed_form
    check_limits(relax)
    np.testing.assert_allclose(relax.E, brute_force_E(model, loads, [Clamp(0), back]),
                               rtol=1e-8)


@pytest.mark.parametrize("k", [2e2, 5e3])
def test_spring_needs_the_root_finder(rng, k):
    model = spine_like(rng, 3)
    loads = body_loads(rng, model)
    x = model.nodes[:, 18]
    spring = Spring(18, point_rows(x, x, np.eye(3)[:2]), k)
    supports = [Clamp(0), spring]
    relax = relax_modulus(model, loads, supports)
    assert not relax.closed_form
    check_limits(relax)
    reference = relax_modulus(model, loads, supports, method="brentq")
    np.testing.assert_allclose(relax.E, reference.E, rtol=1e-8)
    np.testing.assert_allclose(relax.E, brute_force_E(model, loads, supports), rtol=1e-8)
    # The spring makes E matter: the scaling rule would give another modulus.
    plain = relax_modulus(model, loads, [Clamp(0)])
    assert np.all(np.abs(relax.E / plain.E - 1.0) > 1e-3)
    with pytest.raises(InputError, match="closed form"):
        relax_modulus(model, loads, supports, method="closed-form")


def test_bad_arguments(rng):
    model = spine_like(rng, 1)
    with pytest.raises(InputError, match="max_disp"):
        relax_modulus(model, np.zeros((1, 25, 6)), [Clamp(0)], max_disp=0.0)
    with pytest.raises(InputError, match="E_min"):
        relax_modulus(model, np.zeros((1, 25, 6)), [Clamp(0)], E_min=2 * E_START)
