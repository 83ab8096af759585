"""Level-by-level comparison of an evaluation with the seed paper's Table 3 / Table 4."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..names import LEVELS
from .paper import table3, table4


def table3_comparison(ev, posture: int = 0) -> pd.DataFrame:
    """Our axial force, shear (resultant), bending moment (resultant) and IDP beside the
    paper's Table 3 values at its 24 levels, with the differences (ours - paper).

    The paper prints one shear and one signed bending moment per level without saying
    which axes; we compare magnitudes (resultant shear, resultant bending moment).
    """
    t = table3()
    k = [LEVELS.index(lv) for lv in t.level]
    loads = ev.loads[posture, k]
    ours = pd.DataFrame({
        "level": t.level,
        "axial_N": loads[:, 0],
        "paper_axial_N": t.axial_force_N,
        "shear_N": np.linalg.norm(loads[:, 1:3], axis=1),
        "paper_shear_N": t.shear_force_N.abs(),
        "moment_Nm": np.linalg.norm(loads[:, 4:6], axis=1),
        "paper_moment_Nm": t.bending_moment_Nm.abs(),
        "idp_MPa": ev.idp[posture, k] / 1e6,
        "paper_idp_MPa": t.intradiscal_pressure_MPa,
    })
    for q in ("axial_N", "shear_N", "moment_Nm", "idp_MPa"):
        ours[f"diff_{q}"] = ours[q] - ours[f"paper_{q}"]
    return ours


def table4_comparison(ev, posture: int = 0) -> pd.DataFrame:
    """Our IDP beside the paper's Table 4 (sitting, 20 kg, flexed arms)."""
    t = table4()
    k = [LEVELS.index(lv) for lv in t.level]
    return pd.DataFrame({"level": t.level, "idp_MPa": ev.idp[posture, k] / 1e6,
                         "paper_idp_MPa": t.idp_mpa,
                         "diff_idp_MPa": ev.idp[posture, k] / 1e6 - t.idp_mpa})
