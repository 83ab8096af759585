"""Reports: the generic offline page builder, atomic writing, the work-surface guidance
bands, and the study report a designer reads."""

from __future__ import annotations

import html
import re
import textwrap

import pandas as pd
import plotly.graph_objects as go
import pytest
from test_study import ARMS, LUMBAR  # same folder: the explicit-angle test template

from harsim_opt.report import (
    BANDS,
    Heading,
    Paragraph,
    Table,
    atomic_target,
    build_page,
    guidance,
    study_page,
    write_atomic,
)
from harsim_opt.study import parse_study, run_study

STUDY = textwrap.dedent("""\
    [study]
    name = "report_test"
    description = "Standing at a table (explicit-angle test template)."

    [population]
    people = ["female P5", "male P95"]

    [scenario.posture]
    base = "standing"
    spine_deg = { lumbar = [LUMBAR", 0, 0] }
    joints_deg = { shoulder_flexion_l = ARMS, shoulder_flexion_r = ARMS }

    [[scenario.load]]
    segment = "hand_l"
    point = "grip_l"
    mass_kg = 2.5

    [scenario.options]
    strict = true

    [variables.table_height]
    min = 0.6
    max = 1.3
    unit = "m"
    role = "work_surface_height"
    work = ["light", "heavy"]

    [method]
    kind = "sweep"
    points = 15
    """).replace("LUMBAR", LUMBAR).replace("ARMS", ARMS)


def _figure(y):
    return go.Figure(go.Scatter(x=[1, 2, 3], y=y))


def test_page_inlines_plotly_once_and_works_offline():
    page = build_page("Title <1>", ["First & only paragraph."],
                      [Heading("Figures"), _figure([1, 2, 3]), _figure([3, 2, 1]),
                       Paragraph("a note", note=True),
                       pd.DataFrame({"name": ["<b>x</b>"], "value_MPa": [1.23456]}),
                       Table(pd.DataFrame({"h (cm)": [92.04]}), "caption", {"h (cm)": "{:.1f}"}),
                       "plain text"],
                      references=["Someone (2000). A book."])
    assert page.count("window.PlotlyConfig") == 1  # plotly.js inlined once
    assert page.count('class="plotly-graph-div"') == 2
    assert not re.search(r"<script[^>]+src=", page)  # nothing fetched from the network
    assert "Title &lt;1&gt;" in page and "First &amp; only paragraph." in page
    assert "&lt;b&gt;x&lt;/b&gt;" in page and "<b>x</b>" not in page
    assert "1.235" in page and "92.0" in page and "caption" in page
    assert "Someone (2000)" in page
    with pytest.raises(TypeError):
        build_page("x", [], [object()])


def test_page_without_figures_has_no_plotly():
    page = build_page("t", [], [pd.DataFrame({"a": [1]})])
    assert "window.PlotlyConfig" not in page and "<table" in page


def test_write_atomic(tmp_path):
    path = tmp_path / "sub" / "page.html"
    write_atomic(path, "one")
    assert path.read_text() == "one"
    write_atomic(path, b"two")
    assert path.read_bytes() == b"two"
    with pytest.raises(RuntimeError):
        with atomic_target(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("interrupted")
    assert path.read_text() == "two"  # untouched
    assert sorted(p.name for p in path.parent.iterdir()) == ["page.html"]  # no temp left
    assert oct(path.stat().st_mode & 0o777) != "0o600"


def test_guidance_bands():
    elbow = 1.00
    by = {(b.source, b.work): b.absolute(elbow) for b in BANDS}
    assert by[("Bodyspace", "precision")] == pytest.approx((1.05, 1.10))
    assert by[("Bodyspace", "light")] == pytest.approx((0.90, 0.95))
    assert by[("Bodyspace", "heavy")] == pytest.approx((0.75, 0.90))
    assert by[("Grandjean", "light")] == pytest.approx((0.85, 0.90))
    assert by[("Grandjean", "heavy")] == pytest.approx((0.60, 0.85))
    checks = {(c["source"], c["work"]): c["inside"] for c in guidance.check(0.92, elbow)}
    assert checks[("Bodyspace", "light")] and not checks[("Grandjean", "light")]
    assert [b.work for b in guidance.bands(["heavy"])] == ["heavy", "heavy"]
    assert "5-10 cm below elbow height" in BANDS[1].describe()


@pytest.fixture(scope="module")
def result():
    return run_study(parse_study(STUDY, "report_test.toml"), executor="local")


def test_study_report_reads_for_a_designer(result, tmp_path):
    from harsim_opt.report import write_study_report

    page = study_page(result)
    assert page.count("window.PlotlyConfig") == 1
    assert page.count('class="plotly-graph-div"') == 2  # objective per person, IDP per level
    summary = page[page.index('<div class="summary">'):page.index("</div>")]
    assert "(harsim pressure model)" in summary  # the model the numbers come from
    best_cm = f"{result.best['table_height'] * 100:.1f} cm"
    assert "Best single design for everyone: table height " + best_cm in summary
    for e in result.per_person:
        assert e["label"] in summary
        assert f"{e['best']['table_height'] * 100:.1f} cm" in summary
        assert f"standing elbow height {e['elbow_height_m'] * 100:.0f} cm" in summary
    assert "Bodyspace, light work: 5-10 cm below elbow height" in summary
    assert "Grandjean, heavy work: 15-40 cm below elbow height" in summary
    assert "Pheasant S, Haslegrave CM. Bodyspace" in page  # cited
    assert "Grandjean E. Fitting the task to the man" in page
    for heading in ("Per person", "Sensitivity", "Failures and warnings"):
        assert f"<h2>{heading}</h2>" in page
    assert "peak IDP (MPa)" in page and "(cm)" in page
    fails, warns = result.failures(), result.warning_summary()
    if len(fails):  # failures are listed with their reasons
        assert "Evaluations that failed, by reason" in page
        assert html.escape(str(fails.reason.iloc[0]))[:60] in page
    else:
        assert "No evaluation failed." in page
    assert ("Warnings (range of motion, balance), by count." in page) == bool(len(warns))
    path = tmp_path / "r.html"
    write_study_report(result, path)
    assert path.stat().st_size > 1e6 and path.read_text().startswith("<!DOCTYPE html>")


def test_study_report_when_nothing_is_feasible(result):
    import dataclasses

    table = result.table.copy()
    table["failed"] = True
    table["feasible"] = False
    table["reason"] = "posture prediction not available"
    from harsim_opt.study import derive

    r = derive(result.study, table, result.info)
    page = study_page(dataclasses.replace(r))
    assert r.best is None
    assert "No design could be evaluated as feasible" in page
    assert "posture prediction not available" in page
    assert page.count("window.PlotlyConfig") == 1
