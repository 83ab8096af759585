"""The 3D Euler-Bernoulli space-frame element: local stiffness and transformation.

Textbook element of the direct stiffness method (McGuire, Gallagher & Ziemian,
*Matrix Structural Analysis*, 2nd ed., 2000, eq. 4.34; Logan, *A First Course in the
Finite Element Method*, ch. 5): two nodes, six degrees of freedom each, no shear
deformation, no warping, uncoupled St Venant torsion, principal axes.

Local frame of an element: ``x`` along the element axis from node *i* to node *j*,
``y`` and ``z`` its principal axes (right-handed, ``z = x × y``). DOF order, *i* end
then *j* end: ``ux uy uz rx ry rz``, i.e. forces ``Fx Fy Fz Mx My Mz``.

Every function broadcasts over leading axes, so stacks of ``(n_postures, n_elements)``
elements are built at once.
"""

from __future__ import annotations

import numpy as np

from harsim_opt.errors import InputError

__all__ = [
    "ellipse_torsion_constant",
    "local_end_forces",
    "local_stiffness",
    "shear_modulus",
    "transformation",
]


def shear_modulus(E, nu):
    """Shear modulus of an isotropic linear elastic material.

    Parameters
    ----------
    E : array_like
        Young's modulus, Pa.
    nu : array_like
        Poisson's ratio, dimensionless, in (-1, 0.5].

    Returns
    -------
    numpy.ndarray
        ``G = E / (2 (1 + nu))``, Pa.
    """
    return np.asarray(E, dtype=float) / (2.0 * (1.0 + np.asarray(nu, dtype=float)))


def ellipse_torsion_constant(a, b):
    """St Venant torsion constant of a solid elliptical section.

    ``J = pi a³ b³ / (a² + b²)`` for semi-axes ``a`` and ``b``, so that the twist rate
    is ``T / (G J)`` (Timoshenko & Goodier, *Theory of Elasticity*, 3rd ed., 1970,
    § 105, torsion of a bar of elliptic cross section; Young & Budynas, *Roark's
    Formulas for Stress and Strain*, 7th ed., Table 10.1, case 2).

    Parameters
    ----------
    a, b : array_like
        Semi-axes of the ellipse, m (half the full axis lengths).

    Returns
    -------
    numpy.ndarray
        Torsion constant, m⁴.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.pi * a**3 * b**3 / (a**2 + b**2)


def local_stiffness(E, G, A, Iy, Iz, J, L):
    """Local stiffness matrix ``ke`` of 3D Euler-Bernoulli frame elements.

    Parameters
    ----------
    E : array_like
        Young's modulus, Pa.
    G : array_like
        Shear modulus, Pa.
    A : array_like
        Cross-sectional area, m².
    Iy : array_like
        Second moment of area about the local ``y`` axis (bending in the local x-z
        plane, displacement ``uz`` and rotation ``ry``), m⁴.
    Iz : array_like
        Second moment of area about the local ``z`` axis (bending in the local x-y
        plane, displacement ``uy`` and rotation ``rz``), m⁴.
    J : array_like
        St Venant torsion constant, m⁴.
    L : array_like
        Element length, m.

    Returns
    -------
    numpy.ndarray
        ``(..., 12, 12)``, the broadcast shape of the inputs followed by the matrix, in
        the local DOF order ``ux uy uz rx ry rz`` (node *i*), then the same for node
        *j*. Units N/m, N/rad, N·m/m and N·m/rad by block. Local end forces are
        ``f = ke d`` (the forces the nodes exert on the element).
    """
    E, G, A, Iy, Iz, J, L = np.broadcast_arrays(
        *(np.asarray(v, dtype=float) for v in (E, G, A, Iy, Iz, J, L))
    )
    k = np.zeros(E.shape + (12, 12))
    for (r, c), value in _upper_entries(E, G, A, Iy, Iz, J, L).items():
        k[..., r, c] = value
        k[..., c, r] = value
    return k


def local_end_forces(E, G, A, Iy, Iz, J, L, d_local):
    """Local end forces ``f = ke d`` without forming ``ke``.

    Parameters
    ----------
    E, G, A, Iy, Iz, J, L : array_like
        As :func:`local_stiffness`.
    d_local : array_like
        ``(..., 12)`` local end displacements and rotations (m, rad), DOF order of
        :func:`local_stiffness`.

    Returns
    -------
    numpy.ndarray
        ``(..., 12)`` local end forces ``Fx Fy Fz Mx My Mz`` at *i* then *j* (N, N·m), the
        forces the nodes exert on the element.
    """
    d = np.asarray(d_local, dtype=float)
    entries = _upper_entries(*(np.asarray(v, dtype=float) for v in (E, G, A, Iy, Iz, J, L)))
    shape = np.broadcast_shapes(d.shape[:-1], *(np.shape(v) for v in entries.values()))
    f = np.zeros(shape + (12,))
    for (r, c), value in entries.items():
        f[..., r] += value * d[..., c]
        if r != c:
            f[..., c] += value * d[..., r]
    return f


def _upper_entries(E, G, A, Iy, Iz, J, L) -> dict:
    """Non-zero upper-triangle entries of ``ke`` (McGuire et al. eq. 4.34)."""
    axial = E * A / L
    torsion = G * J / L
    # Bending in the local x-y plane (uy, rz), about z: Iz.
    z12 = 12.0 * E * Iz / L**3
    z6 = 6.0 * E * Iz / L**2
    z4 = 4.0 * E * Iz / L
    z2 = 2.0 * E * Iz / L
    # Bending in the local x-z plane (uz, ry), about y: Iy. A positive ry turns +x
    # towards -z, hence the opposite signs of the 6EI/L² couplings.
    y12 = 12.0 * E * Iy / L**3
    y6 = 6.0 * E * Iy / L**2
    y4 = 4.0 * E * Iy / L
    y2 = 2.0 * E * Iy / L
    return {
        (0, 0): axial, (0, 6): -axial, (6, 6): axial,
        (3, 3): torsion, (3, 9): -torsion, (9, 9): torsion,
        (1, 1): z12, (1, 5): z6, (1, 7): -z12, (1, 11): z6,
        (5, 5): z4, (5, 7): -z6, (5, 11): z2,
        (7, 7): z12, (7, 11): -z6, (11, 11): z4,
        (2, 2): y12, (2, 4): -y6, (2, 8): -y12, (2, 10): -y6,
        (4, 4): y4, (4, 8): y6, (4, 10): y2,
        (8, 8): y12, (8, 10): y6, (10, 10): y4,
    }


def transformation(R):
    """12×12 transformation matrices ``T`` of frame elements.

    Parameters
    ----------
    R : array_like
        ``(..., 3, 3)`` rotation matrices whose rows are the element's local ``x``,
        ``y`` and ``z`` unit vectors in global coordinates, so that a vector's local
        components are ``v_local = R v_global``.

    Returns
    -------
    numpy.ndarray
        ``(..., 12, 12)`` block-diagonal matrices ``diag(R, R, R, R)``, with
        ``d_local = T d_global``. ``T`` is orthonormal: the global stiffness is
        ``Ke = Tᵀ ke T`` and global end forces are ``Tᵀ f`` (never invert ``T``).
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise InputError("R.shape", R.shape, "must be (..., 3, 3)")
    T = np.zeros(R.shape[:-2] + (12, 12))
    for b in range(4):
        T[..., 3 * b:3 * b + 3, 3 * b:3 * b + 3] = R
    return T
