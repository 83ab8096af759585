"""The assembled banded stiffness: symmetry, rigid-body modes, clamps and springs."""

from __future__ import annotations

import numpy as np
import pytest

from harsim_opt.fem import (
    Clamp,
    Spring,
    assemble_stiffness,
    local_stiffness,
    point_rows,
    shear_modulus,
    transformation,
)


def test_band_matches_direct_dense_assembly(rng, make_chain, dense):
    """The band equals a plain dense loop over the elements, Kᵉ = Tᵀ kᵉ T."""
    model = make_chain(rng, 2, 6)
    E = np.array([1e9, 3e6])
    K = assemble_stiffness(model, E, clamp=False)
    assert K.bandwidth == 11 and K.ab.shape == (12, 2 * 36)
    full = dense(K.ab, K.bandwidth)
    for p in range(2):
        ref = np.zeros((36, 36))
        for k in range(5):
            ke = local_stiffness(E[p], shear_modulus(E[p], model.nu), model.section("A")[p, k],
                                 model.section("Iy")[p, k], model.section("Iz")[p, k],
                                 model.section("J")[p, k], model.lengths[p, k])
            T = transformation(model.axes[p, k])
            ref[6 * k:6 * k + 12, 6 * k:6 * k + 12] += T.T @ ke @ T
        np.testing.assert_allclose(full[36 * p:36 * (p + 1), 36 * p:36 * (p + 1)], ref,
                                   rtol=1e-13, atol=1e-13 * np.abs(ref).max())
    # No coupling between postures.
    assert not full[:36, 36:].any()


def test_symmetric_six_rigid_modes_then_definite(rng, make_chain, dense):
    model = make_chain(rng, 1, 9)
    K = dense(assemble_stiffness(model, 1e9, clamp=False).ab, 11)
    np.testing.assert_array_equal(K, K.T)
    d = 1.0 / np.sqrt(np.diag(K))
    w = np.linalg.eigvalsh(K * np.outer(d, d))            # unit-diagonal scaling
    assert np.sum(np.abs(w) < 1e-10 * w.max()) == 6
    assert w[6] > 1e-8 * w.max()
    # The rigid-body modes: translations and rotations about the origin do no work.
    x = model.nodes[0]
    for axis in range(3):
        t = np.zeros((9, 6))
        t[:, axis] = 1.0
        r = np.zeros((9, 6))
        e = np.eye(3)[axis]
        r[:, :3] = np.cross(e, x)
        r[:, 3 + axis] = 1.0
        for mode in (t, r):
            assert np.abs(K @ mode.ravel()).max() < 1e-12 * np.abs(K).max()
    Kc = dense(assemble_stiffness(model, 1e9, [Clamp(0)]).ab, 11)
    assert np.linalg.eigvalsh(Kc).min() > 0.0
    np.linalg.cholesky(Kc)
    # The clamp keeps the band and leaves identity rows and columns.
    np.testing.assert_array_equal(Kc[:6, :6], np.eye(6))
    assert not Kc[:6, 6:].any()


def test_spring_rows_add_k_c_cT(rng, make_chain, dense):
    model = make_chain(rng, 1, 7)
    nodes = (2, 3, 4)
    rows = point_rows(np.array([0.05, 0.0, 0.1]), model.nodes[0, list(nodes)],
                      np.array([[1.0, 0.0, 0.0], [0.0, 0.3, 1.0]]), weights=np.ones(3))
    k = np.array([2.0e4, 5.0e5])
    bare = dense(assemble_stiffness(model, 1e9, clamp=False).ab, 11)
    with_spring = assemble_stiffness(model, 1e9, [Spring(nodes, rows, k)], clamp=False)
    assert with_spring.bandwidth == 17                     # three nodes: 6 * 2 + 5
    c = np.zeros((2, 42))
    for a, node in enumerate(nodes):
        c[:, 6 * node:6 * node + 6] = rows[:, a]
    np.testing.assert_allclose(dense(with_spring.ab, 17) - bare, c.T @ (k[:, None] * c),
                               rtol=1e-9, atol=1e-9 * k.max())


@pytest.mark.parametrize("E", [1e9, 1e6])
def test_stiffness_scales_with_E(rng, make_chain, E):
    model = make_chain(rng, 1, 5)
    K1 = assemble_stiffness(model, 1.0, clamp=False).ab
    np.testing.assert_allclose(assemble_stiffness(model, E, clamp=False).ab, E * K1,
                               rtol=1e-14)
