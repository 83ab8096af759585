"""Intradiscal pressure (IDP) models, pluggable by name.

Every model is one relation, IDP = k (N + F_m) / A, with ``N`` the compression (N,
positive in compression) and ``F_m`` the pull of one equivalent trunk muscle that
balances the level's moment (:func:`muscle_force`): flexion moments (``M_y > 0``, loads
in front) by the extensors behind the disc at the arm ``d``, extension moments by a muscle
at the model's flexor arm, lateral moments (``M_z``) and axial torsion (``T``) at ``d``.
Pressures are never negative: a level in net tension has zero IDP. Batched over any
shape.

Torsion is a model assumption: the paper's cases are symmetric (no torsion), and its
relation is read with ``|M|`` the whole moment at the level. The trunk's rotators are the
oblique abdominal muscles, the back muscles give about 5 % of its axial torque
(Macintosh JE, Pearcy MJ, Bogduk N (1993) The axial torque of the lumbar back muscles:
torsion strength of the back muscles. Aust N Z J Surg 63, abstract), and twisting raises
the muscles' co-activation beyond that of sagittal lifting (Granata KP, Marras WS (1995)
A biomechanical assessment of axial twisting exertions. Proc Hum Factors Ergon Soc Annu
Meet 39, abstract). No figure for the compression per N·m of torsion was found, so the
obliques' pull is taken at the same equivalent arm ``d`` as a bending moment's. Without
it a one-sided push could trade bending for torsion at no cost.

``harsim``
    k = 1, d = 0.0416 m, A = 1725 mm² at every level, and extension moments at ``d`` as
    well: the paper's ``(N + |M|/d) / A``. It is the least-squares fit to the printed rows
    of the seed paper's Table 3 (case 2, all flexion; L5/S1 excluded, its row does not
    follow the relation) and reproduces 23 of the 24 printed pressures within 0.017 MPa
    (tests/test_pressure.py recomputes this). N + |M|/d reads as the disc compression
    under one equivalent extensor with a 4.16 cm moment arm; A as a disc area.
``sided``
    ``harsim`` with the extension moments balanced by the abdominal wall in front of the
    disc, at :data:`FLEXOR_MOMENT_ARM` (8.5 cm) instead of by extensors, which cannot
    pull that way. It differs from ``harsim`` only where a level bends backwards: a
    person leaning back, or legs hanging from the pelvis while the arms lift the body.
``physiological``
    k = 1.5 (Nachemson A (1960) Lumbar intradiscal pressure, Acta Orthop Scand Suppl 43;
    the range 1.3-1.7 of ``reference/validation.md``) on each level's own disc area, with
    the abdominal wall for extension moments as ``sided``. Lumbar disc areas 14-17 cm²
    (L1/L2 ... L5/S1, :func:`harsim_opt.anthropometry.lumbar_disc_areas`, typical values,
    not a measured table); thoracic and cervical levels take the paper's vertebral
    cross-section of the vertebra above (Table 1), as a stand-in for the missing disc
    areas.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..anthropometry import lumbar_disc_areas
from ..constants import DYNAMIC_FACTOR
from ..errors import InputError

#: Equivalent extensor moment arm, m, and area, m², of the ``harsim`` model (fit to the
#: seed paper's Table 3, see module docstring).
HARSIM_MOMENT_ARM = 0.0416
HARSIM_AREA = 1725e-6

#: Equivalent flexor moment arm, m: the sagittal moment arm of the rectus abdominis about
#: L4/L5 in upright standing, 8.5 cm (Jorgensen MJ, Marras WS, Smith FW, Pope MH (2005)
#: Sagittal plane moment arms of the female lumbar region rectus abdominis in an upright
#: neutral torso posture. Clin Biomech 20:242-246; five women, MRI; supine scans give
#: smaller arms; from its abstract, not in the project's reference folder). The paper
#: gives 9.7, 9.1, 8.5, 8.5 and 9.8 cm at L1/L2 ... L5/S1; one value, the validation
#: level's, serves every level and person (model assumption: no male figure, and the
#: thoracic and cervical levels, which the rectus does not span, take it too). Putting
#: the whole extension moment on the rectus at its long arm gives the least compression
#: the abdominal wall could add (the obliques share it at other arms).
FLEXOR_MOMENT_ARM = 0.085

#: Force-to-pressure factor of the ``physiological`` model (Nachemson 1960, k = 1.3-1.7).
NACHEMSON_K = 1.5


def muscle_force(flexion, lateral=0.0, torsion=0.0, *, arm: float = HARSIM_MOMENT_ARM,
                 flexor_arm: float | None = None):
    """Pull (N) of the one equivalent trunk muscle that balances the level's moment:
    ``|(M_y / a, M_z / arm, T / arm)|`` with ``a = arm`` (m) for flexion (``M_y >= 0``,
    N·m) and ``a = flexor_arm`` (m; None: ``arm``, the paper's relation) for extension;
    ``M_z`` the lateral moment and ``T`` the axial torsion, N·m. With both arms equal it
    is ``|M| / arm``."""
    flexor_arm = arm if flexor_arm is None else flexor_arm
    flexion = np.asarray(flexion, float)
    sagittal = np.where(flexion >= 0.0, flexion / arm, -flexion / flexor_arm)
    return np.hypot(np.hypot(sagittal, np.asarray(lateral, float) / arm),
                    np.asarray(torsion, float) / arm)


def disc_compression(compression, flexion, lateral=0.0, torsion=0.0, *,
                     arm: float = HARSIM_MOMENT_ARM, flexor_arm: float | None = None,
                     cocontraction: float = 0.0):
    """Disc compression N + F (N): ``F`` the trunk muscles' pull, that of the equivalent
    muscle (:func:`muscle_force`) but at least ``cocontraction`` times the compression
    N (N, positive in compression), the co-contraction that keeps an upright spine
    stable (:class:`PressureModel`)."""
    n = np.asarray(compression, float)
    pull = muscle_force(flexion, lateral, torsion, arm=arm, flexor_arm=flexor_arm)
    if cocontraction:
        pull = np.maximum(pull, cocontraction * np.maximum(n, 0.0))
    return n + pull


@dataclass(frozen=True)
class PressureModel:
    """IDP = ``k`` max(0, N + F) / A with the equivalent muscle's extensor ``arm`` and
    ``flexor_arm`` (m); A is ``area`` (m²) at every level, or each level's disc area
    where ``area`` is None.

    ``cocontraction`` (c, dimensionless) makes the muscles' pull F at least c N where the
    moment asks for less: the osteoligamentous lumbar spine buckles under about 90 N
    (Crisco JJ, Panjabi MM, Yamamoto I, Oxland TR (1992) Euler stability of the human
    ligamentous lumbar spine, part II: experiment. Clin Biomech 7:27-32), so muscles must
    stiffen it, and the stiffness needed grows with the load it carries (Bergmark A
    (1989) Stability of the lumbar spine. Acta Orthop Scand Suppl 230). A muscle of
    pull F, length L and moment arm r adds the rotational stiffness q F r² / L (q about
    10-40, Bergmark; Cholewicki J, McGill SM (1996) Mechanical stability of the in vivo
    lumbar spine. Clin Biomech 11:1-15); a load N at height h above the level needs N h,
    so c = h L / (q r²): 0.75-3 for h 0.3 m, L 0.25 m, r 0.05 m (one joint, one muscle:
    a plausibility range, not a derivation; the q range is from those papers, not in the
    project's reference folder). None of the named models uses it (c = 0); the
    validation fits it (:mod:`harsim_opt.validation.run`).
    """

    name: str
    k: float
    arm: float
    flexor_arm: float
    area: float | None
    cocontraction: float = 0.0

    def per_newton(self, areas=None) -> np.ndarray:
        """Pressure per newton of disc compression, Pa/N: ``k / A`` at every level (with
        each level's ``areas``, m², where ``area`` is None)."""
        if self.area is None and areas is None:
            raise InputError("areas", None, f"the {self.name} model needs each level's disc "
                             "area, m² (pressure.disc_areas)")
        return self.k / np.asarray(areas if self.area is None else self.area, float)

    def __call__(self, compression, flexion, lateral=0.0, torsion=0.0, *, areas=None):
        """IDP, Pa (module docstring); ``areas`` (m², per level) where ``area`` is None."""
        force = disc_compression(compression, flexion, lateral, torsion, arm=self.arm,
                                 flexor_arm=self.flexor_arm, cocontraction=self.cocontraction)
        return self.per_newton(areas) * np.maximum(force, 0.0)


MODELS: dict[str, PressureModel] = {m.name: m for m in (
    PressureModel("harsim", 1.0, HARSIM_MOMENT_ARM, HARSIM_MOMENT_ARM, HARSIM_AREA),
    PressureModel("sided", 1.0, HARSIM_MOMENT_ARM, FLEXOR_MOMENT_ARM, HARSIM_AREA),
    PressureModel("physiological", NACHEMSON_K, HARSIM_MOMENT_ARM, FLEXOR_MOMENT_ARM, None),
)}


def pressure_model(name: str, *, field: str = "pressure_model") -> PressureModel:
    """The model of that name, with a clear error for unknown names (naming ``field``)."""
    if name not in MODELS:
        raise InputError(field, name, f"must be one of {', '.join(MODELS)}")
    return MODELS[name]


def disc_areas(vertebra_areas: np.ndarray) -> np.ndarray:
    """Per-level disc areas (25,), m²: lumbar table values, elsewhere the area of the
    vertebra above the level (Table 1); C0/C1 takes C1's."""
    areas = np.append(np.asarray(vertebra_areas, float), vertebra_areas[-1])
    areas[:5] = lumbar_disc_areas()
    return areas


def intradiscal_pressure(compression, flexion, lateral=0.0, torsion=0.0, *,
                         model: str = "harsim", areas=None, dynamic: bool = False):
    """IDP in Pa for compressions ``N``, sagittal moments ``M_y`` (+ flexion), lateral
    moments ``M_z`` and axial torsion ``T`` (N, N·m; broadcast arrays) by the named model.
    ``areas`` (m², per level) are needed by the ``physiological`` model.

    ``dynamic`` multiplies by 1.2 for rapid movements (McGill & Norman 1985, as the paper).
    """
    idp = pressure_model(model)(compression, flexion, lateral, torsion, areas=areas)
    return idp * (DYNAMIC_FACTOR if dynamic else 1.0)
