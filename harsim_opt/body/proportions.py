"""Skeletal proportions and neutral spinal alignment, each with its source.

Segment lengths that published tables give come from :mod:`harsim_opt.anthropometry`
(Drillis & Contini via Winter, ANSUR II, de Leva). This module holds the remaining
geometry of the skeleton — where joints sit relative to each other — and the neutral
sagittal curvature of the spine. Values marked *model assumption* have no published figure
in the project's reference data; they are round anatomical estimates and should be
replaced when a source is found. Lengths are fractions of stature unless stated.
"""

from __future__ import annotations

import numpy as np

from ..names import VERTEBRAE

# --- pelvis -----------------------------------------------------------------------------

#: Pelvic incidence, rad: 50.5 deg, mean of n = 324 standing radiographs (Sci Rep 2022,
#: s41598-022-21840-x, Table 2; reference/data/spine_geometry.csv, V1). It fixes the
#: direction from the S1 endplate centre to the hip joint centres in the pelvis frame.
PELVIC_INCIDENCE = np.radians(50.5)

#: Pelvic radius (S1 endplate centre to the midpoint of the hip joint centres) / stature.
#: Model assumption: about 0.12 m in adults of 1.75 m.
PELVIC_RADIUS = 0.07

#: Distance between the hip joint centres / ANSUR hip breadth. Model assumption (the
#: joint centres lie well inside the soft-tissue breadth).
HIP_CENTRES_OVER_HIP_BREADTH = 0.45

#: Ischial tuberosity below the hip joint centre in standing / stature: the gluteal fold
#: at 0.485 H against the hip at 0.530 H (Drillis & Contini via Winter, V3, flagged as
#: doubtful in reference/anthropometry.md). Posterior offset: model assumption.
ISCHIUM_BELOW_HIP = 0.045
ISCHIUM_BEHIND_HIP = 0.02
ISCHIUM_LATERAL = 0.035

#: Compressed soft tissue between the ischial tuberosities and a firm seat / stature.
#: Model assumption (about 1.5 cm).
SEAT_SOFT_TISSUE = 0.009

# --- shoulder girdle ----------------------------------------------------------------------

#: Sternoclavicular joint relative to the T1/T2 level, in neutral standing / stature:
#: anterior, lateral, below. Model assumption: the depth is a round anatomical estimate;
#: the drop below T1/T2 is chosen so that the acromion lands at ANSUR's acromial height
#: (0.820 H) when C7/T1 stands at ANSUR's cervicale height (0.864 H) — the acromial
#: height is therefore not an independent check of the model.
STERNOCLAVICULAR_ANTERIOR = 0.04
STERNOCLAVICULAR_LATERAL = 0.012
STERNOCLAVICULAR_BELOW_T1T2 = 0.045

#: Acromioclavicular joint relative to the sternoclavicular joint / stature: backwards
#: and upwards (clavicle retroversion and elevation). Model assumption. Its lateral
#: position is half the ANSUR biacromial breadth.
ACROMION_POSTERIOR = 0.02
ACROMION_SUPERIOR = 0.015

#: Glenohumeral centre below the acromion / stature. Model assumption chosen so that the
#: Drillis-Contini shoulder (0.818 H) and elbow (0.630 H) heights and the ANSUR acromial
#: height (0.820 H) are all met within 1 %.
GLENOHUMERAL_BELOW_ACROMION = 0.005

# --- foot ---------------------------------------------------------------------------------

#: Heel behind the ankle joint and metatarsophalangeal joint in front of it, as fractions
#: of foot length; MTP joint height above the sole / stature. Model assumption.
HEEL_BEHIND_ANKLE = 0.22
MTP_BEFORE_ANKLE = 0.55
MTP_HEIGHT = 0.012

#: Grip centre of the hand from the wrist, fraction of the wrist-fingertip length.
#: Model assumption (centre of a power grip, about the proximal phalanges).
GRIP_FROM_WRIST = 0.45

# --- neutral sagittal alignment, flexion positive, rad per joint ----------------------------


def _neutral_flexion(lumbar, thoracolumbar, thoracic, cervical) -> np.ndarray:
    """Per-joint flexion (VERTEBRAE order: the joint below each vertebra) from zone values."""
    out = np.zeros(len(VERTEBRAE))
    out[0:5] = lumbar  # L5/S1 ... L1/L2
    out[5:8] = thoracolumbar  # T12/L1, T11/T12, T10/T11
    out[8:17] = thoracic  # T9/T10 ... T1/T2
    out[17] = 0.0  # C7/T1
    out[18:23] = cervical  # C6/C7 ... C2/C3
    out[23] = 0.0  # C1/C2
    return np.radians(out)


#: Segmental lumbar lordosis in standing, L5/S1, L4/L5, L3/L4, L2/L3, L1/L2:
#: 21.6, 12.7, 9.1, 5.9, 1.2 deg (Sci Rep 2022 s41598-022-21840-x Table 2, n = 324, V1),
#: as extension (negative flexion).
_LUMBAR_STANDING = -np.array([21.6, 12.7, 9.1, 5.9, 1.2])

#: Thoracic kyphosis T5-T12 24.1 deg standing, 22.8 deg seated over 7 joints; cervical
#: lordosis C2-C7 4.7 deg standing, -0.5 deg seated, over 5 joints; thoracolumbar kyphosis
#: T10-L2 5.7 deg standing, 12.5 deg seated (Nishida et al. 2020 via VIVA+ docs, V3).
#: The thoracolumbar kyphosis less the L1/L2 lordosis is spread over the three joints
#: T10/T11 ... T12/L1, so that T10-L2 sums to the cited value; the thoracic per-joint
#: value (T5-T12 over 7 joints) is used at the nine joints T1/T2 ... T9/T10, giving a
#: T1-T12 kyphosis of about 38 deg standing (textbook typical value about 40 deg, U).
_KYPHOSIS_STANDING = 24.1 / 7
_KYPHOSIS_SEATED = 22.8 / 7
_TL_STANDING = (5.7 - _LUMBAR_STANDING[-1]) / 3
_CERVICAL_STANDING = -4.7 / 5
_CERVICAL_SEATED = 0.5 / 5

#: Seated lumbar lordosis L1-L5 (superior endplates, so the joints L1/L2 ... L4/L5):
#: 0.7 deg against 35.6 deg standing (Nishida 2020 via VIVA+, V3). Those four joints
#: together keep that fraction of their standing lordosis, the loss shared equally among
#: them (Nishida gives only the total). L5/S1, outside the measurement, keeps its
#: standing value (no seated figure found).
_SEATED_LORDOSIS_FRACTION = 0.7 / 35.6
_LUMBAR_SEATED = _LUMBAR_STANDING.copy()
_LUMBAR_SEATED[1:] -= (1 - _SEATED_LORDOSIS_FRACTION) * _LUMBAR_STANDING[1:].sum() / 4
_TL_SEATED = (12.5 - _LUMBAR_SEATED[-1]) / 3

_STANDING = _neutral_flexion(_LUMBAR_STANDING, _TL_STANDING, _KYPHOSIS_STANDING,
                             _CERVICAL_STANDING)

#: Neutral per-joint flexion by posture. ``sitting`` is relaxed sitting (Nishida's seated
#: radiographs); ``sitting_erect`` keeps the standing curvature on a seat, as in the
#: anthropometric protocol for sitting height (erect, looking ahead).
NEUTRAL_SPINE_FLEXION = {
    "standing": _STANDING,
    "sitting_erect": _STANDING,
    "sitting": _neutral_flexion(_LUMBAR_SEATED, _TL_SEATED, _KYPHOSIS_SEATED,
                                _CERVICAL_SEATED),
}
