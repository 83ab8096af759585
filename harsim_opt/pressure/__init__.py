"""Intradiscal pressure (IDP) models, pluggable by name.

Each model maps the compression ``N`` (N, positive in compression), the resultant bending
moment ``M`` (N·m, >= 0) and the level index to a pressure in Pa, batched over any shape.

``harsim``
    IDP = (N + |M|/d) / A with d = 0.0416 m and A = 1725 mm², one relation for every
    level. It is the least-squares fit to the printed rows of the seed paper's Table 3
    (case 2; L5/S1 excluded, its row does not follow the relation) and reproduces 23 of
    the 24 printed pressures within 0.017 MPa (tests/test_pressure.py recomputes this).
    N + |M|/d reads as the disc compression under one equivalent extensor muscle with a
    4.16 cm moment arm; A as a disc area.
``physiological``
    IDP = k · (N + |M|/d) / A_disc with each lumbar level's own disc area A_disc and the
    force-to-pressure factor k = 1.5 (Nachemson's in-vivo calibration range 1.3-1.7,
    as summarised in the project's reference notes). Lumbar disc areas 14-17 cm² (L1/L2
    ... L5/S1, :func:`harsim_opt.anthropometry.lumbar_disc_areas`, U: typical values);
    thoracic and cervical levels take the paper's vertebral cross-section of the vertebra
    above (Table 1), as a stand-in for the missing disc areas.

Pressures are never negative: a level in net tension has zero IDP.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..anthropometry import lumbar_disc_areas
from ..constants import DYNAMIC_FACTOR
from ..errors import InputError

#: Equivalent extensor moment arm, m, and area, m², of the ``harsim`` model (fit to the
#: seed paper's Table 3, see module docstring).
HARSIM_MOMENT_ARM = 0.0416
HARSIM_AREA = 1725e-6

#: Force-to-pressure factor of the ``physiological`` model (Nachemson, k = 1.3-1.7).
NACHEMSON_K = 1.5



def disc_compression(compression, moment, arm: float = HARSIM_MOMENT_ARM):
    """Disc compression N + |M|/d (N) under one equivalent extensor with moment arm d (m)."""
    return np.asarray(compression, float) + np.abs(moment) / arm


def harsim(compression, moment, areas=None):
    """Paper-faithful IDP (Pa): (N + |M|/0.0416) / 1725 mm², clipped at zero."""
    return np.maximum(disc_compression(compression, moment), 0.0) / HARSIM_AREA


def physiological(compression, moment, areas):
    """IDP (Pa) = 1.5 (N + |M|/d) / A_disc with per-level disc areas ``areas`` (m²)."""
    return NACHEMSON_K * np.maximum(disc_compression(compression, moment), 0.0) / areas


MODELS: dict[str, Callable] = {"harsim": harsim, "physiological": physiological}


def disc_areas(vertebra_areas: np.ndarray) -> np.ndarray:
    """Per-level disc areas (25,), m²: lumbar table values, elsewhere the area of the
    vertebra above the level (Table 1); C0/C1 takes C1's."""
    areas = np.append(np.asarray(vertebra_areas, float), vertebra_areas[-1])
    areas[:5] = lumbar_disc_areas()
    return areas


def intradiscal_pressure(compression, moment, *, model: str = "harsim", areas=None,
                         dynamic: bool = False):
    """IDP in Pa for compressions ``N`` and bending moments ``M`` (broadcast arrays).

    ``dynamic`` multiplies by 1.2 for rapid movements (McGill & Norman 1985, as the paper).
    """
    if model not in MODELS:
        raise InputError("pressure_model", model, f"must be one of {', '.join(MODELS)}")
    idp = MODELS[model](compression, moment, areas)
    return idp * (DYNAMIC_FACTOR if dynamic else 1.0)
