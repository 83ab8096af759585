"""Mechanisms, bad input and redundant constraints are reported, never returned as garbage."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_chain

from harsim_opt.errors import InputError, StructureError
from harsim_opt.fem import (
    ChainModel,
    Clamp,
    Contact,
    Rigid,
    Spring,
    dof_rows,
    element_axes,
    point_rows,
    solve_chain,
    take_postures,
)


def test_unsupported_chain_is_a_mechanism(rng):
    model = random_chain(rng, 2, 6)
    loads = rng.normal(size=(2, 6, 6))
    with pytest.raises(StructureError, match=r"posture\(s\) 0, 1: the structure is a mechanism"):
        solve_chain(model, 1e9, loads)


def test_mechanism_in_one_posture_only(rng):
    """A free chain held at both ends: in posture 1 the rotation about the end line is free."""
    n, N = 3, 6
    model = random_chain(rng, n, N)
    x0, x1 = model.nodes[:, 0], model.nodes[:, -1]
    axis = (x1 - x0) / np.linalg.norm(x1 - x0, axis=-1, keepdims=True)
    end_rows = np.zeros((n, 4, 6))
    end_rows[:, :3, :3] = np.eye(3)
    end_rows[:, 3, 3:] = axis                  # rotation about the end-to-end line ...
    end_rows[1, 3] = 0.0
    end_rows[1, 3, 0] = 1.0                    # ... except posture 1: ux twice
    end_rows[1, 3, 1] = 1e-3
    supports = [Rigid(0, point_rows(x0, x0, np.eye(3))), Rigid(N - 1, end_rows)]
    loads = rng.normal(size=(n, N, 6))
    with pytest.raises(StructureError, match=r"posture\(s\) 1: the structure is a mechanism"):
        solve_chain(model, 1e9, loads, supports)
    ok = [take_postures(supports[0], [0, 2]), Rigid(N - 1, end_rows[[0, 2]])]
    solve_chain(model.take([0, 2]), 1e9, loads[[0, 2]], ok)


def test_near_mechanism_is_caught_by_the_pivots(rng):
    """Springs far too soft to hold the rigid-body modes: the scaled pivots say so."""
    model = random_chain(rng, 1, 5)
    rows = dof_rows(*"ux uy uz rx ry rz".split())
    loads = rng.normal(size=(1, 5, 6))
    with pytest.raises(StructureError, match="mechanism"):
        solve_chain(model, 1e9, loads, [Spring(0, rows, 1e-6)])
    sol = solve_chain(model, 1e9, loads, [Spring(0, rows, 1e2)])   # soft but fine
    assert np.all(np.isfinite(sol.displacements))


def test_redundant_rigid_rows(rng):
    model = random_chain(rng, 1, 4)
    rows = dof_rows("uz", "uz")
    with pytest.raises(StructureError, match="linearly dependent"):
        solve_chain(model, 1e9, np.zeros((1, 4, 6)), [Clamp(0), Rigid(2, rows)])


def test_bad_loads_and_modulus(rng):
    model = random_chain(rng, 2, 4)
    loads = np.zeros((2, 4, 6))
    loads[1, 2, 4] = np.nan
    with pytest.raises(InputError, match="posture 1, node 2"):
        solve_chain(model, 1e9, loads, [Clamp(0)])
    with pytest.raises(InputError, match="loads.shape"):
        solve_chain(model, 1e9, np.zeros((2, 5, 6)), [Clamp(0)])
    for E in (0.0, -1.0, np.inf, np.array([1e9, np.nan])):
        with pytest.raises(InputError, match="E"):
            solve_chain(model, E, np.zeros((2, 4, 6)), [Clamp(0)])
    with pytest.raises(InputError, match="qp_solver"):
        solve_chain(model, 1e9, np.zeros((2, 4, 6)), [Clamp(0)], qp_solver="cvxopt")


def test_bad_models():
    nodes = np.array([[0, 0, 0], [0, 0, 0.03], [0.01, 0, 0.06]], dtype=float)
    axes = element_axes(nodes, [0, 1, 0])
    ones = np.ones(2)
    ChainModel(nodes, axes, ones, ones, ones, ones)
    with pytest.raises(InputError, match=r"axes\[0, 1, 0\]"):
        ChainModel(nodes, axes[[0, 0]], ones, ones, ones, ones)
    left = axes.copy()
    left[:, 2] *= -1.0
    with pytest.raises(InputError, match="right-handed"):
        ChainModel(nodes, left, ones, ones, ones, ones)
    with pytest.raises(InputError, match="A.shape"):
        ChainModel(nodes, axes, np.ones(3), ones, ones, ones)
    with pytest.raises(InputError, match="J"):
        ChainModel(nodes, axes, ones, ones, ones, np.array([1.0, 0.0]))
    with pytest.raises(InputError, match="zero length"):
        ChainModel(nodes[[0, 0, 1]], axes, ones, ones, ones, ones)
    with pytest.raises(InputError, match="nu"):
        ChainModel(nodes, axes, ones, ones, ones, ones, nu=0.7)


def test_bad_supports(rng):
    model = random_chain(rng, 2, 4)
    zero = np.zeros((2, 4, 6))
    with pytest.raises(InputError, match="must be < 4"):
        solve_chain(model, 1e9, zero, [Clamp(4)])
    with pytest.raises(InputError, match="node indices must be < 4"):
        solve_chain(model, 1e9, zero, [Clamp(0), Rigid((2, 4), np.ones((1, 2, 6)))])
    with pytest.raises(InputError, match="leading posture axis"):
        solve_chain(model, 1e9, zero, [Clamp(0), Rigid(2, np.ones((3, 1, 6)))])
    with pytest.raises(InputError, match="redundant"):
        solve_chain(model, 1e9, zero, [Clamp(0), Rigid(0, dof_rows("ux"))])
    with pytest.raises(InputError, match="stiffness"):
        Spring(1, dof_rows("ux"), -3.0)
    with pytest.raises(InputError, match="non-zero"):
        Contact(1, np.zeros(6))
    with pytest.raises(InputError, match="gap"):
        Contact(1, dof_rows("ux"), gap=np.nan)
    with pytest.raises(InputError, match="dof"):
        dof_rows("uw")
    with pytest.raises(InputError, match="weights"):
        point_rows(np.zeros(3), np.zeros((2, 3)), np.eye(3), weights=[1.0, -1.0])
