"""The workstation-height example: each person's best table height rises with stature."""

from __future__ import annotations

import itertools
from pathlib import Path

from harsim_opt.study import load_study, run_study

STUDY = Path(__file__).parents[1] / "studies" / "workstation_height.toml"


def test_best_height_rises_with_stature(tmp_path, capsys):
    """The example's reduced run, with a third person between its smallest and tallest
    and a pre-scan of 9 points (the objective has several basins; coarser scans can miss
    the smallest woman's low one)."""
    text = STUDY.read_text().replace('people = ["female P5", "male P95"]',
                                     'people = ["female P5", "female P95", "male P95"]')
    text = text.replace("points = 4\nprescan = 7\n", "points = 4\nprescan = 9\n")
    assert "female P95" in text and "[variables.table_height]\nmin = 0.6\n" in text
    assert "prescan = 9\n" in text
    study = tmp_path / "workstation_height.toml"
    study.write_text(text)
    result = run_study(load_study(study), reduced=True, executor="local",
                       results_path=tmp_path / "ws")
    people = sorted(result.per_person, key=lambda p: p["stature_m"])
    heights = [p["best"]["table_height"] for p in people]
    with capsys.disabled():
        print("\nbest table heights by stature:",
              [(p["label"], round(h, 3)) for p, h in zip(people, heights, strict=True)])
    assert len(people) == 3
    v = result.study.variable("table_height")
    step = result.study.method.xatol * v.span
    assert all(v.lower + step < h < v.upper - step for h in heights)  # none on a bound
    assert all(a <= b + 1e-9 for a, b in itertools.pairwise(heights))
