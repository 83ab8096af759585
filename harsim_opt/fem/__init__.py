"""Spine and limb structural model: 3D frame elements in chains, supports, relaxation.

Public names, by layer (physical entities first, then the algorithms):

* :mod:`~harsim_opt.fem.element` — ``local_stiffness``, ``local_end_forces``,
  ``transformation``, ``shear_modulus``, ``ellipse_torsion_constant``;
* :mod:`~harsim_opt.fem.model` — ``ChainModel``, ``element_axes``;
* :mod:`~harsim_opt.fem.supports` — ``Clamp``, ``Spring``, ``Rigid``, ``Contact``,
  ``point_rows``, ``dof_rows``, ``take_postures``;
* :mod:`~harsim_opt.fem.banded` — ``BandedStiffness`` (banded storage, Cholesky);
* :mod:`~harsim_opt.fem.assembly` — ``assemble_stiffness``;
* :mod:`~harsim_opt.fem.chain` — ``solve_chain``, ``ChainSolution``, ``SupportReaction``
  (the solver; its contact forces come from :mod:`~harsim_opt.fem.contacts`, postures
  that only contacts hold from :mod:`~harsim_opt.fem.floating`);
* :mod:`~harsim_opt.fem.relaxation` — ``relax_modulus``, ``Relaxation``, ``deformation``.
"""

from harsim_opt.fem.assembly import assemble_stiffness
from harsim_opt.fem.banded import BandedStiffness
from harsim_opt.fem.chain import ChainSolution, SupportReaction, solve_chain
from harsim_opt.fem.element import (
    ellipse_torsion_constant,
    local_end_forces,
    local_stiffness,
    shear_modulus,
    transformation,
)
from harsim_opt.fem.model import ChainModel, element_axes
from harsim_opt.fem.relaxation import Relaxation, deformation, relax_modulus
from harsim_opt.fem.supports import (
    DOF_NAMES,
    Clamp,
    Contact,
    Rigid,
    Spring,
    dof_rows,
    point_rows,
    take_postures,
)

__all__ = [
    "DOF_NAMES",
    "BandedStiffness",
    "ChainModel",
    "ChainSolution",
    "Clamp",
    "Contact",
    "Relaxation",
    "Rigid",
    "Spring",
    "SupportReaction",
    "assemble_stiffness",
    "deformation",
    "dof_rows",
    "element_axes",
    "ellipse_torsion_constant",
    "local_end_forces",
    "local_stiffness",
    "point_rows",
    "relax_modulus",
    "shear_modulus",
    "solve_chain",
    "take_postures",
    "transformation",
]
