"""The Python API: the names the package exports, and the CLI's options as arguments."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import harsim_opt as h

ROOT = Path(__file__).resolve().parents[1]
CASE2 = ROOT / "studies" / "scenarios" / "wilke_case2_crate_60cm.toml"


def test_every_exported_name_resolves_and_is_listed():
    for name in h.__all__:
        assert getattr(h, name) is not None, name
    assert set(h.__all__) <= set(dir(h))
    assert callable(h.evaluate)  # the function, not its module
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        h.nothing  # noqa: B018


def test_a_scenario_built_in_code_takes_the_default_options():
    sc = h.Scenario("standing", h.Subject("male", 1.75, 78), {"base": "standing"}, (), ())
    assert sc.options == {"pressure_model": "harsim", "dynamic": False, "strict": False,
                          "feet_on_floor": True, "modulus": None}
    ev, q = h.evaluate_scenario(sc)
    assert ev.pressure_model == "harsim" and np.all(np.isfinite(ev.idp))
    with pytest.raises(h.InputError, match="Scenario.options = 'modulus_Pa': must be one of"):
        h.Scenario("x", sc.subject, {}, (), (), {"modulus_Pa": 1e9})


def test_evaluate_scenario_pressure_model_is_the_cli_option():
    sc = h.load_scenario(CASE2)
    default, _ = h.evaluate_scenario(sc)
    sided, _ = h.evaluate_scenario(sc, pressure_model="sided")
    assert (default.pressure_model, sided.pressure_model) == ("harsim", "sided")
    assert np.allclose(sided.loads, default.loads)
    with pytest.raises(h.InputError, match="pressure_model = 'guess': must be one of"):
        h.evaluate_scenario(sc, pressure_model="guess")


def test_report_writers_write_html_pages_only(tmp_path):
    sc = h.load_scenario(CASE2)
    sk = h.build_skeleton(sc.subject)
    ev, q = h.evaluate_scenario(sc, sk)
    page = h.write_evaluation_report(tmp_path / "case2.html", ev, sk, q, sc)
    text = page.read_text()
    assert sc.title in text and "plotly" in text
    target = tmp_path / "page.txt"
    for write in (lambda: h.write_evaluation_report(target, ev, sk, q, sc),
                  lambda: h.write_study_report(None, target),
                  lambda: h.write_validation_report(None, target)):
        with pytest.raises(h.InputError, match="path = .*page.txt.*: must be an .html file"):
            write()
        assert not target.exists()


def test_study_parts_built_in_code_are_checked_like_a_file():
    import dataclasses

    from harsim_opt.study import Constraint, Method, Objective, Variable

    bad = [(lambda: Method(kind="bogus"), "method.kind = 'bogus': must be one of optimize"),
           (lambda: Method(points=-3), "method.points = -3: must be a whole number >= 2"),
           (lambda: Method(chunk_size=0), "method.chunk_size = 0"),
           (lambda: Variable("h", "continous", 0.6, 1.2), "variables.h.type = 'continous'"),
           (lambda: Variable("h", "continuous", 1.2, 0.6), "must be a number greater than min"),
           (lambda: Objective(levels=("L4L5",)), "objective.levels = 'L4L5': must be one of"),
           (lambda: Objective(aggregate="median"), "objective.aggregate = 'median'"),
           (lambda: Constraint("reach"), "constraint.kind = 'reach': must be one of"),
           (lambda: Constraint("max_idp"), "constraint.max_MPa = None: is required")]
    for make, message in bad:
        with pytest.raises(h.InputError) as info:
            make()
        assert message in str(info.value)
    assert Constraint("reachable").params == {"tolerance_m": 0.02}  # the file's default
    study = h.load_study(ROOT / "studies" / "workstation_height.toml")
    renamed = dataclasses.replace(study, variables=tuple(
        dataclasses.replace(v, name="table") for v in study.variables))
    with pytest.raises(h.InputError, match=r"unknown reference \$\{table_height\}"):
        h.run_study(renamed)


def test_inputs_given_in_code_are_checked_as_in_a_file():
    sk = h.build_skeleton(h.Subject("male", 1.75, 78))
    q = sk.neutral["standing"]
    bad = [(lambda: h.Subject("male", 1.75, 80, segment_lengths={"thigh": 45}),
            "did you give cm? 45 cm is 0.45 m"),
           (lambda: h.PointLoad("hand_l", [0, 0, -1e9]), "load.force = [0, 0, -1000000000.0]"),
           (lambda: h.PointLoad("hand_l", [0, 0, -10], point=[50, 0, 0]),
            "must lie within +-10 (a sanity bound)"),
           (lambda: h.evaluate(sk, q, dynamic="yes"), "dynamic = 'yes': must be True or False"),
           (lambda: h.evaluate(sk, q, modulus=-1), "modulus = -1: must be a Young's modulus"),
           (lambda: h.evaluate(sk, q).peak_idp(["L4L5"]), "levels = 'L4L5': must be spinal")]
    for make, message in bad:
        with pytest.raises(h.InputError) as info:
            make()
        assert message in str(info.value)


def test_a_study_run_from_code_shows_progress_and_plain_values(capsys):
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_study import GOOD

    study = h.parse_study(GOOD.replace('kind = "sweep"', 'kind = "optimize"'), "s.toml")
    result = h.run_study(study, executor="local", progress=True)
    assert "table_test" in capsys.readouterr().err  # the bar, though not on a terminal
    best = result.info["optimisations"][0]["best"]
    assert isinstance(best["table_height"], float) and best == {
        k: v for k, v in result.best.items() if k in best}
    sweep = h.run_study(h.parse_study(GOOD.replace("points = 5", "points = 8"), "s.toml"),
                        executor="local")  # 0.6 to 1.3 m: 0.1 m apart
    assert sorted(set(sweep.table["table_height"])) == [0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2,
                                                        1.3]
    assert not capsys.readouterr().err  # progress=False: quiet
