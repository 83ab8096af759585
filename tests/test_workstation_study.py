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


def test_the_tallest_man_is_not_left_stooping_by_the_seeded_start():
    """At a 0.78 m table the seeded cold start converges to a stoop (merit about 0.59,
    peak IDP 1.5 MPa); the hanging-arm start finds the straight-arm posture the
    prediction's own objective prefers (merit about 0.12, 2-3 mm from the grips with the
    fingertips on the top). The prediction keeps that one, so the example's objective
    has no cliff there."""
    import dataclasses

    from harsim_opt.scenario import evaluate_scenario, scenario_from_dict
    from harsim_opt.study.engine import skeleton_of

    study = load_study(STUDY)
    man = next(p for p in study.population if p.label == "male P95")
    sk = skeleton_of(man)
    data = study.fill({"table_height": 0.78}, man, man.references())
    subject = {"sex": man.sex, "stature_m": man.stature_m, "mass_kg": man.mass_kg,
               "age_group": man.age_group}
    scenario = dataclasses.replace(scenario_from_dict({**data, "subject": subject}),
                                   subject=sk.subject)
    ev, _ = evaluate_scenario(scenario, sk)
    assert ev.idp[0].max() < 1.0e6
    assert max(ev.prediction["target_distance"].values()) < 5e-3
