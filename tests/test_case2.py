"""The case-2 scenario (20 kg crate 60 cm in front of the chest) against the paper's
Table 3. The model is NOT tuned to these numbers: the test prints the differences and
checks only what must hold whatever the tuning."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from harsim_opt.scenario import evaluate_scenario, load_scenario
from harsim_opt.validation.compare import table3_comparison

SCENARIO = Path(__file__).parents[1] / "studies" / "scenarios" / "wilke_case2_crate_60cm.toml"


def test_case2_compared_level_by_level_with_table3(capsys):
    ev, _ = evaluate_scenario(load_scenario(SCENARIO))
    cmp = table3_comparison(ev)
    with capsys.disabled(), pd.option_context("display.width", 200):
        print("\ncase 2 vs Table 3 (ours - paper):")
        print(cmp[["level", "axial_N", "paper_axial_N", "moment_Nm", "paper_moment_Nm",
                   "idp_MPa", "paper_idp_MPa", "diff_idp_MPa"]].round(3).to_string(index=False))
    assert len(cmp) == 24 and np.all(np.isfinite(cmp.select_dtypes("number")))
    # statics that hold whatever the tuning: the lumbar levels carry the upper body
    # (35-45 kg of a 70 kg man) plus the 20 kg crate, and a forward (flexion) moment
    lumbar = cmp.iloc[:5]
    assert np.all(lumbar.axial_N > 9.81 * (20 + 25)) and np.all(lumbar.axial_N < 9.81 * 70)
    assert np.all(ev.loads[0, :5, 4] > 0)
    # the crate reaches the spine at T1-T3, as in Table 3: C7/T1 carries the head and
    # neck only (under 8 kg), without the crate's moment
    c7t1 = cmp.set_index("level").loc["C7/T1"]
    assert c7t1.axial_N < 9.81 * 8 and abs(c7t1.moment_Nm) < 5.0
