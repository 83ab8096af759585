"""Trunk mass per vertebra (one slice per vertebra) and its anterior CoM offset.

Each vertebra carries one slice of the trunk (seed paper: trunk weight in one slice
per vertebra acting at the slice's centre of mass). Slice masses are exactly the
vertebra entries of :func:`harsim_opt.anthropometry.segments.segment_masses`. The
slice CoM lies anterior to the vertebral body centre by:

- T1-T12: ``com_ap_offset_x_seglen`` x that vertebra's segment height; the factors
  (0.80 at T1 rising to 2.30 at T8-T10) are Pearsall et al. 1996 as coded in the
  CusToM toolbox (``trunk_slices.csv``, V3: single transcription, axis inferred);
- L1-L5: 0.010 m, Pearsall et al. 1996 abstract (V1): the middle-trunk CoM lies about
  1.0 cm anterior to L3/L4; the same offset is used at every lumbar level
  (assumption: no per-level lumbar figure was found);
- C1-C7: 0 (no figure found; the neck slices are small, 0.5-0.7 % body mass each).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from harsim_opt.anthropometry import _data
from harsim_opt.anthropometry.segments import segment_masses
from harsim_opt.errors import InputError
from harsim_opt.names import SEGMENTS, VERTEBRAE, ZONES

if TYPE_CHECKING:
    from harsim_opt.anthropometry.subject import Subject

#: Anterior offset of every lumbar slice CoM, m (Pearsall et al. 1996, abstract:
#: middle trunk CoM ~1.0 cm anterior to L3/L4).
LUMBAR_ANTERIOR_OFFSET_M = 0.010

#: Anterior offset of the cervical slices, m: no published figure found.
CERVICAL_ANTERIOR_OFFSET_M = 0.0


@dataclass(frozen=True, eq=False)
class TrunkSlices:
    """One trunk slice per vertebra, VERTEBRAE order (L5 first).

    Attributes
    ----------
    vertebra : tuple[str, ...]
        ``names.VERTEBRAE``.
    mass_kg : (24,) ndarray
        Slice masses, kg.
    anterior_offset_m : (24,) ndarray
        Slice CoM offset anterior to the vertebral body centre, m (local AP axis).
    """

    vertebra: tuple[str, ...]
    mass_kg: np.ndarray
    anterior_offset_m: np.ndarray


def thoracic_offset_factors() -> np.ndarray:
    """(12,) CusToM/Pearsall CoM AP offset factors for T12 ... T1 (ZONES order)."""
    df = _data.table("trunk_slices").set_index("level")
    return df.loc[list(ZONES["thoracic"]), "com_ap_offset_x_seglen"].to_numpy(dtype=float)


def trunk_slices(subject: Subject, vertebra_heights_m: np.ndarray) -> TrunkSlices:
    """Slice masses and anterior CoM offsets of the subject's trunk.

    Parameters
    ----------
    subject : Subject
    vertebra_heights_m : (24,) array_like
        Segment height of each vertebra (body plus disc), m, VERTEBRAE order, as used
        by the body model (e.g. ``Dimensions.vertebra_heights_raw_m`` scaled). The
        thoracic offsets are multiples of it.
    """
    h = np.asarray(vertebra_heights_m, dtype=float)
    if h.shape != (len(VERTEBRAE),) or not np.all(np.isfinite(h)) or np.any(h <= 0.0):
        raise InputError("vertebra_heights_m", vertebra_heights_m,
                         f"must be {len(VERTEBRAE)} positive finite heights in m "
                         "(VERTEBRAE order)")
    masses = segment_masses(subject)
    index = {name: k for k, name in enumerate(SEGMENTS)}
    mass = masses[[index[v] for v in VERTEBRAE]]
    offset = np.empty(len(VERTEBRAE))
    vindex = {v: k for k, v in enumerate(VERTEBRAE)}
    lumbar = [vindex[v] for v in ZONES["lumbar"]]
    thoracic = [vindex[v] for v in ZONES["thoracic"]]
    cervical = [vindex[v] for v in ZONES["cervical"]]
    offset[lumbar] = LUMBAR_ANTERIOR_OFFSET_M
    offset[thoracic] = thoracic_offset_factors() * h[thoracic]
    offset[cervical] = CERVICAL_ANTERIOR_OFFSET_M
    return TrunkSlices(vertebra=VERTEBRAE, mass_kg=mass, anterior_offset_m=offset)
