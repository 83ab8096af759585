"""Segment masses and inertial fractions over the 44 segments of ``names.SEGMENTS``.

Mass partition (% of body mass, before normalisation):

- head 4.7 and cervical slices C1-C7 0.6, 0.7, 0.5, 0.5, 0.5, 0.6, 0.7: Ivancic et al.
  2006 as reproduced in Vette et al. 2015 Table 3 (``trunk_slices.csv``, V3);
- thoracic and lumbar slices T1-L5 (1.1 at T1 ... 2.6 at L5; T1-T12 sum 18.6, L1-L5
  12.3): Pearsall, Reid & Livingston 1996 (Ann Biomed Eng 24:198-210) per-level %BM as
  reproduced in Vette et al. 2015 (``trunk_slices.csv`` ``mass_pct_body``; V2 thoracic,
  V3 lumbar);
- pelvis: Pearsall 1996 lower trunk (umbilicus to pubis/hip), 10.7 (abstract, V1);
- upper arm, forearm, hand, thigh, shank, foot per side: de Leva 1996 (J Biomech
  29:1223-1230, Table 4) by sex (``segment_inertia_deleva.csv``, V2);
- clavicle, scapula and toes: 0. The shoulder-girdle mass lies inside Pearsall's CT
  thoracic slices, and the toes inside de Leva's foot (HEEL-TTIP).

The percentages are then divided by their sum so that the segment masses add up to
the body mass: the male set sums to 100.0 % exactly (factor 1), the female set to
101.14 % (factor 0.98873, because de Leva's female limbs are heavier than the male
ones while the trunk sources are not sex-specific); see
:func:`mass_normalisation_factor`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from harsim_opt.anthropometry import _data
from harsim_opt.anthropometry.dimensions import dimensions, stature_fractions
from harsim_opt.anthropometry.subject import normalise_sex
from harsim_opt.names import SEGMENTS, SIDES, VERTEBRAE

if TYPE_CHECKING:
    from harsim_opt.anthropometry.subject import Subject

#: Row label of Pearsall's lower trunk in ``trunk_slices.csv`` (the pelvis mass).
_PELVIS_ROW = "lower_trunk (umbilicus-pubis/hip)"

#: de Leva definition used per segment, as (origin, other) endpoint columns of
#: ``segment_inertia_deleva.csv`` (names are not used: BMClab's 'Shank' is KJC-AJC),
#: and the matching dimension of ``dimensions.Dimensions``. The shank is KJC-AJC
#: (knee to ankle joint centre), consistent with the kinematic ankle joint; the hand
#: WJC-MET3; the foot HEEL-TTIP; the head VERT-CERV (head with neck, as de Leva).
DELEVA_DEFINITIONS: dict[str, tuple[str, str, str]] = {
    "head": ("VERT", "CERV", "head_neck"),
    "upper_arm": ("SJC", "EJC", "upper_arm"),
    "forearm": ("EJC", "WJC", "forearm"),
    "hand": ("WJC", "MET3", "hand"),
    "thigh": ("HJC", "KJC", "thigh"),
    "shank": ("KJC", "AJC", "shank"),
    "foot": ("HEEL", "TTIP", "foot_length"),
}

#: Proximal endpoint (kinematic parent side) per de Leva segment. De Leva measures the
#: head from the vertex (VERT); here the head's proximal end is CERV, so its CoM
#: fraction is 1 - de Leva's.
_PROXIMAL = {"head": "CERV"}


def _deleva_row(sex: str, segment: str):
    origin, other, _ = DELEVA_DEFINITIONS[segment]
    df = _data.table("segment_inertia_deleva")
    row = df[(df.sex == sex) & (df.origin_endpoint == origin) & (df.other_endpoint == other)]
    if len(row) != 1:
        raise LookupError(f"de Leva {origin}-{other} {sex}: {len(row)} rows")
    return row.iloc[0]


@functools.cache
def mass_percentages(sex: str) -> np.ndarray:
    """(44,) segment mass, % of body mass, over SEGMENTS, before normalisation.

    Parameters
    ----------
    sex : str
        ``'male'``/``'female'`` or an alias. Only the limb segments differ by sex.
    """
    sex = normalise_sex(sex)
    slices = _data.table("trunk_slices").set_index("level").mass_pct_body.astype(float)
    pct = np.zeros(len(SEGMENTS))
    index = {name: k for k, name in enumerate(SEGMENTS)}
    pct[index["pelvis"]] = slices[_PELVIS_ROW]
    pct[index["head"]] = slices["head"]
    for vertebra in VERTEBRAE:
        pct[index[vertebra]] = slices[vertebra]
    for segment in ("upper_arm", "forearm", "hand", "thigh", "shank", "foot"):
        value = float(_deleva_row(sex, segment).mass_pct_body)
        for side in SIDES:
            pct[index[f"{segment}_{side}"]] = value
    pct.setflags(write=False)
    return pct


def mass_normalisation_factor(sex: str) -> float:
    """100 / (sum of the tabulated percentages): 1.0 male, 0.98873 female.

    The factor every percentage is multiplied by so that the segments sum to the body
    mass.
    """
    return 100.0 / float(mass_percentages(sex).sum())


def segment_masses(subject: Subject) -> np.ndarray:
    """(44,) segment masses, kg, over SEGMENTS, summing to ``subject.mass_kg``.

    See the module docstring for the partition and its sources.
    """
    pct = mass_percentages(subject.sex)
    return pct / pct.sum() * subject.mass_kg


@dataclass(frozen=True, eq=False)
class SegmentInertial:
    """de Leva 1996 CoM and radii of gyration, as fractions of a segment length.

    Arrays run over SEGMENTS; where ``has_inertia`` is False (pelvis, vertebrae,
    clavicles, scapulae, toes) the values are 0, never NaN.

    Attributes
    ----------
    com_fraction : (44,) ndarray
        CoM distance from the proximal endpoint / segment length.
    radii_fraction : (44, 3) ndarray
        Radii of gyration about the CoM (de Leva's sagittal, transverse, longitudinal
        columns) / segment length. De Leva's axis labels are ambiguous for
        3-D tensors: check the original before relying on the axis assignment.
    ref_length_m : (44,) ndarray
        The subject's length of the de Leva definition, m: de Leva's mean length scaled
        by stature / de Leva's sample stature (1741 mm male, 1735 mm female), times
        the ratio own / scaled length where the subject overrides the matching
        dimension.
    has_inertia : (44,) bool ndarray
    proximal_endpoint, distal_endpoint : tuple[str, ...]
        de Leva landmark names (``''`` where not applicable).
    """

    com_fraction: np.ndarray
    radii_fraction: np.ndarray
    ref_length_m: np.ndarray
    has_inertia: np.ndarray
    proximal_endpoint: tuple[str, ...]
    distal_endpoint: tuple[str, ...]


def segment_inertial(subject: Subject) -> SegmentInertial:
    """de Leva inertial fractions of the head and the limb segments of a subject.

    Definitions (endpoint columns of de Leva's Table 4, by sex): head VERT-CERV with the
    CoM measured from CERV (the neck end; de Leva's head includes the neck, whereas the
    head mass here is Ivancic's head alone), upper arm SJC-EJC, forearm EJC-WJC, hand
    WJC-MET3, thigh HJC-KJC, shank KJC-AJC, foot HEEL-TTIP.
    """
    n = len(SEGMENTS)
    com = np.zeros(n)
    radii = np.zeros((n, 3))
    length = np.zeros(n)
    mask = np.zeros(n, dtype=bool)
    prox = [""] * n
    dist = [""] * n
    dims = dimensions(subject).as_dict()
    fractions = stature_fractions(subject.sex)
    index = {name: k for k, name in enumerate(SEGMENTS)}
    for segment, (origin, other, dim_name) in DELEVA_DEFINITIONS.items():
        row = _deleva_row(subject.sex, segment)
        c = float(row.com_pct_from_origin) / 100.0
        reverse = _PROXIMAL.get(segment, origin) != origin
        r = np.array([row.rg_sagittal_pct, row.rg_transverse_pct,
                      row.rg_longitudinal_pct], dtype=float) / 100.0
        own_ratio = dims[dim_name] / (fractions[dim_name] * subject.stature_m)
        ref = float(row.mean_length_mm / row.ref_stature_mm) * subject.stature_m * own_ratio
        names = [segment] if segment == "head" else [f"{segment}_{s}" for s in SIDES]
        for name in names:
            k = index[name]
            com[k] = 1.0 - c if reverse else c
            radii[k] = r
            length[k] = ref
            mask[k] = True
            prox[k], dist[k] = (other, origin) if reverse else (origin, other)
    for a in (com, radii, length, mask):
        a.setflags(write=False)
    return SegmentInertial(com, radii, length, mask, tuple(prox), tuple(dist))
