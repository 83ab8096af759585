"""Body dimensions of a subject, m: stature fractions, own overrides, vertebra heights.

Every length is ``fraction x stature`` with the fraction read from the package CSVs
(so the code and the cited tables cannot drift apart), unless the subject gives its
own value in ``Subject.segment_lengths``:

=====================  ==========================================  ==================
name                   definition                                  source (fraction)
=====================  ==========================================  ==================
ankle_height           floor to ankle joint                        Drillis & Contini
                                                                   1966 via Winter
                                                                   Fig. 4.1 (0.039, V2)
shank                  knee to ankle                               ANSUR knee height
                                                                   less ankle height
thigh                  hip to knee                                 D&C hip height
                                                                   (0.530, V2) less
                                                                   ANSUR knee height
foot_length            heel to toe tip                             idem (0.152, V2)
foot_breadth           foot width                                  idem (0.055, V2)
upper_arm              shoulder to elbow                           idem (0.186, V2)
forearm                elbow to wrist                              idem (0.146, V2)
hand                   wrist to fingertip                          idem (0.108, V2)
shoulder_height        floor to shoulder                           idem (0.818, V2)
elbow_height           floor to elbow                              idem (0.630, V3)
biacromial_breadth     acromion to acromion                        ANSUR II by sex
hip_breadth            hip breadth, standing                       ANSUR II by sex
knee_height            floor to mid-patella                        ANSUR II by sex
sitting_height         seat to vertex                              ANSUR II by sex
acromial_height        floor to acromion                           ANSUR II by sex
cervicale_height       floor to C7 spinous process                 ANSUR II by sex
chest_height           floor to the chest point (nipple level)     ANSUR II by sex
chest_depth            chest depth at the chest point              ANSUR II by sex
head_neck              vertex to cervicale (de Leva VERT-CERV)     de Leva 1996 by sex
eye_height_sitting     seat to the inner corner of the eye         ANSUR II by sex
head_length            glabella to the back of the head            ANSUR II by sex
trunk_cerv_midh        cervicale to mid-hip (de Leva CERV-MIDH)    de Leva 1996 by sex
=====================  ==========================================  ==================

The knee joint stands at ANSUR's sex-specific mid-patella height and the hip joint at
Drillis & Contini's unisex hip height (their thigh 0.245 and shank 0.246 put the knee at
0.285 H, 2.5 % above ANSUR's men and 3.4 % above its women).

ANSUR II ratios are ``mean_ratio_to_stature`` of ``ansur_summary.csv`` (computed from
the raw public ANSUR II data, Gordon et al. 2014, unweighted), e.g. biacromial 0.2368
male / 0.2244 female, hip 0.1970 / 0.2174, knee 0.2780 / 0.2756, sitting 0.5231 /
0.5262, acromial 0.8203 / 0.8198, cervicale 0.8639 / 0.8570, chest height 0.7351 /
0.7194, chest depth 0.1446 / 0.1520, eye height sitting 0.4582 / 0.4593, head length
0.1137 / 0.1167. De Leva ratios are mean
segment length / mean sample stature (1741 mm male, 1735 mm female) of
``segment_inertia_deleva.csv``: VERT-CERV 0.1395 / 0.1405, CERV-MIDH 0.3465 / 0.3544.

``vertebra_heights_raw_m`` is, per vertebra (``VERTEBRAE`` order), the mid
vertebral-body height plus the mid height of the disc below it, from the
``vertebral_body_height_mid`` and ``disc_height_mid`` rows of ``spine_geometry.csv``.
**Those rows are U (typed from memory, approximate adult-male magnitudes)**; replace
them with Panjabi 1991/1992, Gilad & Nissan 1986 or Busscher 2010 tables when
available. C1 and C2 have no body-height row: C2 takes C3's (assumption), C1 takes C3's
value as its segment height with no disc below (the C1/C2 joint is synovial, it has no
intervertebral disc; the 14 mm atlas height is an assumption). The heights are
returned unscaled (adult-male magnitudes): the body model scales them to the subject.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from harsim_opt.anthropometry import _data
from harsim_opt.names import VERTEBRAE

if TYPE_CHECKING:
    from harsim_opt.anthropometry.subject import Subject

#: Where each stature fraction comes from: (table, key...) — see the module docstring.
FRACTION_SOURCES: dict[str, tuple[str, ...]] = {
    "ankle_height": ("drillis", "ankle_height"),
    "shank": ("derived",),
    "thigh": ("derived",),
    "foot_length": ("drillis", "foot_length"),
    "foot_breadth": ("drillis", "foot_breadth"),
    "upper_arm": ("drillis", "upper_arm_length"),
    "forearm": ("drillis", "forearm_length"),
    "hand": ("drillis", "hand_length"),
    "biacromial_breadth": ("ansur", "biacromialbreadth"),
    "hip_breadth": ("ansur", "hipbreadth"),
    "shoulder_height": ("drillis", "shoulder_height"),
    "elbow_height": ("drillis", "elbow_height"),
    "knee_height": ("ansur", "kneeheightmidpatella"),
    "sitting_height": ("ansur", "sittingheight"),
    "acromial_height": ("ansur", "acromialheight"),
    "cervicale_height": ("ansur", "cervicaleheight"),
    "chest_height": ("ansur", "chestheight"),
    "chest_depth": ("ansur", "chestdepth"),
    "head_neck": ("deleva", "VERT", "CERV"),
    "eye_height_sitting": ("ansur", "eyeheightsitting"),
    "head_length": ("ansur", "headlength"),
    "trunk_cerv_midh": ("deleva", "CERV", "MIDH"),
}

#: Names a subject may override through ``Subject.segment_lengths`` (all the
#: stature-scaled lengths; stature itself is ``Subject.stature_m``).
OVERRIDABLE: tuple[str, ...] = tuple(FRACTION_SOURCES)

#: Assumed height of the atlas segment (C1/C2 joint to C0/C1), m: C3's mid body height
#: (a U row) reused, no disc. Not a published figure.
C1_SEGMENT_HEIGHT_M = 0.014


@dataclass(frozen=True, eq=False)
class Dimensions:
    """Named body lengths of one subject, m (see the module docstring for sources)."""

    stature: float
    ankle_height: float
    shank: float
    thigh: float
    foot_length: float
    foot_breadth: float
    upper_arm: float
    forearm: float
    hand: float
    biacromial_breadth: float
    hip_breadth: float
    shoulder_height: float
    elbow_height: float
    knee_height: float
    sitting_height: float
    acromial_height: float
    cervicale_height: float
    chest_height: float
    chest_depth: float
    head_neck: float
    trunk_cerv_midh: float
    eye_height_sitting: float
    head_length: float
    #: (24,) vertebral-body + disc-below height per vertebra, VERTEBRAE order, unscaled.
    vertebra_heights_raw_m: np.ndarray

    def as_dict(self) -> dict[str, float]:
        """The scalar lengths by name (without the vertebra heights)."""
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != "vertebra_heights_raw_m"}


@functools.cache
def stature_fractions(sex: str) -> dict[str, float]:
    """Length / stature for every name of :data:`OVERRIDABLE`, read from the CSVs.

    Parameters
    ----------
    sex : {'male', 'female'}
    """
    from harsim_opt.anthropometry.subject import normalise_sex

    sex = normalise_sex(sex)
    lengths = _data.table("segment_lengths")
    drillis = lengths[lengths.model == "Drillis-Contini/Winter"].set_index("item")
    ansur = _data.table("ansur_summary")
    ansur = ansur[(ansur.sex == sex) & (ansur.age_group == "17-58 (all)")].set_index("dimension")
    deleva = _data.table("segment_inertia_deleva")
    deleva = deleva[deleva.sex == sex]
    out: dict[str, float] = {}
    for name, (kind, *key) in FRACTION_SOURCES.items():
        if kind == "derived":
            continue
        if kind == "drillis":
            out[name] = float(drillis.loc[key[0], "fraction_of_stature"])
        elif kind == "ansur":
            out[name] = float(ansur.loc[key[0], "mean_ratio_to_stature"])
        else:
            row = deleva[(deleva.origin_endpoint == key[0]) & (deleva.other_endpoint == key[1])]
            out[name] = float(row.mean_length_mm.iloc[0] / row.ref_stature_mm.iloc[0])
    hip = float(drillis.loc["hip_height", "fraction_of_stature"])
    out["shank"] = out["knee_height"] - out["ankle_height"]
    out["thigh"] = hip - out["knee_height"]
    return out


@functools.cache
def vertebra_heights_raw() -> np.ndarray:
    """(24,) mid body height + mid height of the disc below, m, VERTEBRAE order.

    From the U placeholder rows of ``spine_geometry.csv``; C2 uses C3's body height,
    C1 is :data:`C1_SEGMENT_HEIGHT_M` (both assumptions). Read-only array.
    """
    geo = _data.table("spine_geometry")
    body = geo[geo.parameter == "vertebral_body_height_mid"].set_index("level").value
    disc = geo[geo.parameter == "disc_height_mid"].set_index("level").value
    body = body.astype(float) * 1e-3
    disc = disc.astype(float) * 1e-3
    below = ("S1",) + VERTEBRAE[:-1]
    heights = []
    for vertebra, lower in zip(VERTEBRAE, below, strict=True):
        if vertebra == "C1":
            heights.append(C1_SEGMENT_HEIGHT_M)
            continue
        vbh = body["C3"] if vertebra == "C2" else body[vertebra]
        heights.append(vbh + disc[f"{vertebra}-{lower}"])
    out = np.asarray(heights, dtype=float)
    out.setflags(write=False)
    return out


@functools.cache
def lumbar_disc_areas() -> np.ndarray:
    """(5,) lumbar disc cross-sections L5/S1, L4/L5, L3/L4, L2/L3, L1/L2, m².

    The ``disc_cross_sectional_area`` rows of ``spine_geometry.csv`` (U: typical adult
    values typed from memory, to be replaced by a measured table). Read-only array.
    """
    geo = _data.table("spine_geometry")
    area = geo[geo.parameter == "disc_cross_sectional_area"].set_index("level").value
    out = np.array([float(area[f"{VERTEBRAE[k]}-{VERTEBRAE[k - 1] if k else 'S1'}"])
                    for k in range(5)]) * 1e-4
    out.setflags(write=False)
    return out


def dimensions(subject: Subject) -> Dimensions:
    """The subject's named lengths, m: stature fractions unless overridden.

    Parameters
    ----------
    subject : Subject
        Its ``segment_lengths`` (already validated against :data:`OVERRIDABLE`)
        replace the scaled values.
    """
    fractions = stature_fractions(subject.sex)
    own = dict(subject.segment_lengths or {})
    values = {name: own.get(name, fraction * subject.stature_m)
              for name, fraction in fractions.items()}
    return Dimensions(stature=subject.stature_m, vertebra_heights_raw_m=vertebra_heights_raw(),
                      **values)
