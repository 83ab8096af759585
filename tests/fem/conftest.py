"""Shared builders for the frame-chain tests: random chains and a banded-to-dense helper."""

from __future__ import annotations

import numpy as np
import pytest

from harsim_opt.fem import ChainModel, element_axes


def random_chain(rng: np.random.Generator, n: int, N: int, *, straight: bool = False,
                 length: tuple[float, float] = (0.01, 0.05), same_sections: bool = False
                 ) -> ChainModel:
    """A chain of ``N`` nodes for ``n`` postures: random directions and lengths (m).

    Sections are spine-like (Table 1 of the seed paper spans these ranges).
    """
    if straight:
        d = np.broadcast_to(rng.normal(size=(n, 1, 3)), (n, N - 1, 3))
    else:
        d = rng.normal(size=(n, N - 1, 3))
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    steps = d * rng.uniform(*length, size=(n, N - 1, 1))
    origin = rng.normal(scale=0.2, size=(n, 1, 3))
    nodes = np.concatenate([origin, origin + np.cumsum(steps, axis=1)], axis=1)
    hint = rng.normal(size=(n, N - 1, 3))
    axes = element_axes(nodes, hint)
    shape = (N - 1,) if same_sections else (n, N - 1)
    A = rng.uniform(2e-4, 1.6e-3, size=shape)
    Iy = rng.uniform(8e-8, 5e-6, size=shape)
    Iz = rng.uniform(4e-8, 2e-6, size=shape)
    J = rng.uniform(1e-7, 5e-6, size=shape)
    return ChainModel(nodes, axes, A, Iy, Iz, J)


def band_to_dense(ab: np.ndarray, u: int) -> np.ndarray:
    """Full symmetric matrix from LAPACK upper banded storage ``ab[u + i - j, j] = K[i, j]``."""
    M = ab.shape[1]
    K = np.zeros((M, M))
    for j in range(M):
        for i in range(max(0, j - u), j + 1):
            K[i, j] = K[j, i] = ab[u + i - j, j]
    return K


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20240611)


@pytest.fixture
def make_chain():
    return random_chain


@pytest.fixture
def dense():
    return band_to_dense
