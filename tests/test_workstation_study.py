"""The workstation-height example: each person's best table height rises with stature."""

from __future__ import annotations

from pathlib import Path

from harsim_opt.study import load_study, run_study

STUDY = Path(__file__).parents[1] / "studies" / "workstation_height.toml"


def test_best_height_rises_with_stature(tmp_path, capsys):
    """The example's reduced run, with a third person between its smallest and tallest."""
    text = STUDY.read_text().replace('people = ["female P5", "male P95"]',
                                     'people = ["female P5", "female P95", "male P95"]')
    assert "female P95" in text
    study = tmp_path / "workstation_height.toml"
    study.write_text(text)
    result = run_study(load_study(study), reduced=True, executor="local",
                       results_path=tmp_path / "ws")
    people = sorted(result.per_person, key=lambda p: p["stature_m"])
    heights = [p["best"]["table_height"] for p in people]
    with capsys.disabled():
        print("\nbest table heights by stature:",
              [(p["label"], round(h, 3)) for p, h in zip(people, heights)])
    assert len(people) == 3
    assert all(a <= b + 1e-9 for a, b in zip(heights, heights[1:]))
