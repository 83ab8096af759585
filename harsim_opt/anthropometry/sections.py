"""Cross-sections of the 24 spine elements, from the seed paper's Table 1.

The paper models each vertebra as an elliptical cylinder and prints, L5 to C2, the
area, the major (lateral) axis ``ry``, the minor (antero-posterior) axis ``rz`` and
the second moments ``Iy = pi/4 rz ry^3`` and ``Iz = pi/4 ry rz^3``
(``data/table1_vertebra_geometry.csv``, copied unchanged).

Mapping to the frame element (local x along the spine, y lateral, z antero-posterior):

- sagittal bending (flexion/extension, about the lateral axis) uses the printed
  ``Iz`` (the AP dimension cubed): ``I_sagittal = Iz``;
- lateral bending (about the AP axis) uses the printed ``Iy``: ``I_lateral = Iy``;
- torsion uses the Saint-Venant constant of a solid ellipse of semi-axes a, b,
  ``J = pi a^3 b^3 / (a^2 + b^2)`` (:func:`harsim_opt.fem.ellipse_torsion_constant`,
  cited there), with ``a = ry``, ``b = rz`` as printed.

Table 1 is internally inconsistent: its areas are ``pi/4 ry rz`` (ry, rz full axes)
while its second moments use the semi-axis formula on the full axes (16 times the
full-axis value). The printed values are kept as the paper-faithful default; ``J``
follows the second moments' convention so that bending and torsion stay consistent.

Table 1 stops at C2; C1 takes C2's values (the atlas has no vertebral body; a
paper-faithful choice, not a published figure).

With ``scale=True`` (or ``Subject.scale_vertebrae``) the axes are multiplied by
``s = stature / REFERENCE_STATURE_M``: areas by s^2, second moments and J by s^4.
**The reference stature 1.75 m is an assumption** (the paper does not state the size
of its skeleton).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from harsim_opt.anthropometry import _data
from harsim_opt.errors import InputError
from harsim_opt.fem.element import ellipse_torsion_constant
from harsim_opt.names import VERTEBRAE

if TYPE_CHECKING:
    from harsim_opt.anthropometry.subject import Subject

#: Stature, m, that Table 1's vertebrae are assumed to belong to (assumption: the
#: paper does not state it). Used only when scaling the sections.
REFERENCE_STATURE_M = 1.75


@dataclass(frozen=True, eq=False)
class Sections:
    """Section properties per vertebra, VERTEBRAE order (L5 first ... C1).

    Attributes
    ----------
    A : (24,) ndarray
        Area, m^2 (printed).
    I_sagittal : (24,) ndarray
        Second moment for sagittal bending (about the lateral axis), m^4 (printed Iz).
    I_lateral : (24,) ndarray
        Second moment for lateral bending (about the AP axis), m^4 (printed Iy).
    J : (24,) ndarray
        Torsion constant, m^4.
    ry, rz : (24,) ndarray
        Lateral (major) and antero-posterior (minor) axis as printed, m.
    """

    A: np.ndarray
    I_sagittal: np.ndarray
    I_lateral: np.ndarray
    J: np.ndarray
    ry: np.ndarray
    rz: np.ndarray


@functools.cache
def _table1() -> dict[str, np.ndarray]:
    df = _data.table("table1_vertebra_geometry").set_index("vertebra")
    order = [v if v != "C1" else "C2" for v in VERTEBRAE]  # C1 takes C2's row
    cols = {"A": "area_m2", "ry": "major_axis_ry_m", "rz": "minor_axis_rz_m",
            "Iy": "Iy_m4", "Iz": "Iz_m4"}
    out = {}
    for key, col in cols.items():
        a = df.loc[order, col].to_numpy(dtype=float)
        a.setflags(write=False)
        out[key] = a
    return out


def vertebra_sections(subject: Subject | None = None, scale: bool | None = None) -> Sections:
    """Table 1 sections, optionally scaled to the subject's stature.

    Parameters
    ----------
    subject : Subject, optional
        Needed only for scaling.
    scale : bool, optional
        Scale with stature; ``None`` takes ``subject.scale_vertebrae`` (False without a
        subject).

    Returns
    -------
    Sections
    """
    if scale is None:
        scale = bool(subject.scale_vertebrae) if subject is not None else False
    if not isinstance(scale, bool | np.bool_):
        raise InputError("scale", scale, "must be True, False or None")
    t = _table1()
    s = 1.0
    if scale:
        if subject is None:
            raise InputError("subject", None, "a Subject is required when scale is True")
        s = subject.stature_m / REFERENCE_STATURE_M
    ry, rz = t["ry"] * s, t["rz"] * s
    return Sections(A=t["A"] * s**2, I_sagittal=t["Iz"] * s**4, I_lateral=t["Iy"] * s**4,
                    J=ellipse_torsion_constant(t["ry"], t["rz"]) * s**4, ry=ry, rz=rz)
