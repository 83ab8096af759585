"""Tests of harsim_opt.anthropometry: subjects, masses, inertia, trunk, sections, lengths."""

from __future__ import annotations

import math
import subprocess
import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from harsim_opt.anthropometry import (
    AGE_GROUPS,
    OVERRIDABLE,
    REFERENCE_STATURE_M,
    SUPPORTED_PERCENTILES,
    Subject,
    dimensions,
    mass_normalisation_factor,
    percentile_value,
    segment_inertial,
    segment_masses,
    trunk_slices,
    vertebra_heights_raw,
    vertebra_sections,
)
from harsim_opt.anthropometry.subject import MASS_RANGE_KG, STATURE_RANGE_M
from harsim_opt.errors import InputError
from harsim_opt.names import SEGMENTS, VERTEBRAE

COLS = ["p05", "p10", "p15", "p25", "p50", "p75", "p85", "p90", "p95"]
PS = [5, 10, 15, 25, 50, 75, 85, 90, 95]
IDX = {name: k for k, name in enumerate(SEGMENTS)}


def nhanes(measure: str, sex: str, age: str) -> pd.Series:
    """The NHANES row straight from the packaged CSV (independent of the code)."""
    path = resources.files("harsim_opt.anthropometry").joinpath("data",
                                                                "stature_mass_percentiles.csv")
    df = pd.read_csv(str(path))
    row = df[(df.survey == "NHANES Aug2021-Aug2023") & (df.measure == measure)
             & (df.sex == sex) & (df.age_group == age)]
    assert len(row) == 1
    return row.iloc[0]


TO_SI = {"stature": 0.01, "body_mass": 1.0}
CASES = [(m, s, a) for m in ("stature", "body_mass") for s in ("male", "female")
         for a in AGE_GROUPS]


# ---------------------------------------------------------------- percentiles

@pytest.mark.parametrize("measure,sex,age", CASES)
def test_tabulated_percentiles_are_exact(measure, sex, age):
    row = nhanes(measure, sex, age)
    for col, p in zip(COLS, PS, strict=True):
        if np.isfinite(row[col]):
            assert percentile_value(measure, sex, p, age) == row[col] * TO_SI[measure]


def test_p50_and_ends_through_subject():
    for sex in ("male", "female"):
        for age in AGE_GROUPS:
            s = Subject.from_percentiles(sex, 50, 50, age)
            assert s.stature_m == nhanes("stature", sex, age).p50 * 0.01
            assert s.mass_kg == nhanes("body_mass", sex, age).p50
    lo = Subject.from_percentiles("female", 5, 5)
    hi = Subject.from_percentiles("female", 95, 95)
    assert lo.stature_m == pytest.approx(1.496, abs=1e-12)
    assert lo.mass_kg == 50.7
    assert hi.stature_m == pytest.approx(1.725, abs=1e-12)
    assert hi.mass_kg == 119.2


def test_interpolation_is_linear_in_z():
    row = nhanes("stature", "male", "20+")
    z15, z25, z20 = norm.ppf([0.15, 0.25, 0.20])
    expected = (row.p15 + (z20 - z15) * (row.p25 - row.p15) / (z25 - z15)) * 0.01
    assert percentile_value("stature", "male", 20) == pytest.approx(expected, rel=1e-14)
    # and not linear in p
    assert abs(percentile_value("stature", "male", 20) - (row.p15 + row.p25) / 2 * 0.01) > 1e-5


def test_extrapolation_uses_end_segment_slope():
    row = nhanes("body_mass", "female", "20+")
    z1, z5, z10 = norm.ppf([0.01, 0.05, 0.10])
    expected = row.p05 + (z1 - z5) * (row.p10 - row.p05) / (z10 - z5)
    assert percentile_value("body_mass", "female", 1) == pytest.approx(expected, rel=1e-14)
    z99, z90, z95 = norm.ppf([0.99, 0.90, 0.95])
    expected = row.p95 + (z99 - z95) * (row.p95 - row.p90) / (z95 - z90)
    assert percentile_value("body_mass", "female", 99) == pytest.approx(expected, rel=1e-14)


def test_missing_cell_uses_neighbouring_percentiles():
    row = nhanes("stature", "male", "80+")
    assert not np.isfinite(row.p95)
    z85, z90, z95 = norm.ppf([0.85, 0.90, 0.95])
    expected = (row.p90 + (z95 - z90) * (row.p90 - row.p85) / (z90 - z85)) * 0.01
    assert percentile_value("stature", "male", 95, "80+") == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("measure,sex,age", CASES)
def test_beyond_p5_p95(measure, sex, age):
    assert percentile_value(measure, sex, 1, age) < percentile_value(measure, sex, 5, age)
    assert percentile_value(measure, sex, 99, age) > percentile_value(measure, sex, 95, age)


@pytest.mark.parametrize("sex", ["male", "female"])
@pytest.mark.parametrize("age", AGE_GROUPS)
def test_the_supported_percentile_range_gives_plausible_bodies(sex, age):
    """[1, 99] inclusive, and its ends lie inside the plausibility bounds for every sex and
    age group (so no percentile in the range is refused for its stature or mass)."""
    assert SUPPORTED_PERCENTILES == (1.0, 99.0)
    for p in SUPPORTED_PERCENTILES:
        s = Subject.from_percentiles(sex, p, p, age)
        assert STATURE_RANGE_M[0] < s.stature_m < STATURE_RANGE_M[1]
        assert MASS_RANGE_KG[0] < s.mass_kg < MASS_RANGE_KG[1]


@settings(max_examples=200, deadline=None)
@given(measure=st.sampled_from(["stature", "body_mass"]), sex=st.sampled_from(["male", "female"]),
       age=st.sampled_from(AGE_GROUPS),
       p=st.floats(1, 99), q=st.floats(1, 99))
def test_monotone_in_percentile(measure, sex, age, p, q):
    a, b = sorted((p, q))
    va, vb = percentile_value(measure, sex, a, age), percentile_value(measure, sex, b, age)
    if b - a > 1e-9:
        assert va < vb
    else:
        assert va == pytest.approx(vb)


def test_rows_selected_by_sex_and_age():
    assert Subject.from_percentiles("male", 50, 50, "80+").stature_m == pytest.approx(1.699)
    assert Subject.from_percentiles("female", 50, 50, "20-29").mass_kg == 68.9
    assert Subject.from_percentiles("male", 50, 50, "40-49").mass_kg == 88.4
    assert Subject.from_percentiles("female", 95, 95, "60-69").mass_kg == 109.3
    assert Subject.from_percentiles("male", 5, 5, "70-79").stature_m == pytest.approx(1.595)


@pytest.mark.parametrize("alias,canonical", [("M", "male"), ("man", "male"), ("Male", "male"),
                                             ("F", "female"), ("Woman", "female"),
                                             (" female ", "female")])
def test_sex_aliases(alias, canonical):
    s = Subject.from_percentiles(alias, 25, 75)
    assert s.sex == canonical
    assert s == Subject.from_percentiles(canonical, 25, 75)


def test_labels():
    assert Subject.from_percentiles("female", 5, 5).label == "female P5 mass P5"
    assert Subject.from_percentiles("female", 5, 50).label == "female P5"
    assert Subject.from_percentiles("m").label == "male P50"
    assert Subject("male", 1.68, 70).label == "male 1.68 m 70 kg"
    assert Subject.from_percentiles("m", 5, 95).label == "male P5 mass P95"
    assert Subject.from_percentiles("f", 2.5, 50, "60-69").label == "female P2.5 60-69"


def test_subject_is_hashable_and_frozen():
    a = Subject("f", 1.6, 60, segment_lengths={"thigh": 0.4})
    b = Subject("female", 1.6, 60, segment_lengths={"thigh": 0.4})
    assert a == b and hash(a) == hash(b)
    with pytest.raises(AttributeError):
        a.mass_kg = 3.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        a.segment_lengths["thigh"] = 1.0  # type: ignore[index]


def test_import_reads_no_data():
    code = ("import harsim_opt.anthropometry, harsim_opt.anthropometry._data as d;"
            "print(d._parsed.cache_info().currsize)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(Path(__file__).resolve().parents[1]))
    assert out.stdout.strip() == "0"


# ---------------------------------------------------------------- bad input

BAD = [
    (lambda: Subject("x", 1.7, 70), "sex", "'x'"),
    (lambda: Subject(None, 1.7, 70), "sex", "None"),
    (lambda: Subject.from_percentiles("robot"), "sex", "robot"),
    (lambda: Subject.from_percentiles("m", age_group="19-25"), "age_group", "19-25"),
    (lambda: Subject("m", 1.7, 70, age_group="adult"), "age_group", "adult"),
    (lambda: Subject.from_percentiles("m", 0), "stature_percentile", "0"),
    (lambda: Subject.from_percentiles("m", 100), "stature_percentile", "100"),
    (lambda: Subject.from_percentiles("m", -5), "stature_percentile", "-5"),
    (lambda: Subject.from_percentiles("m", float("nan")), "stature_percentile", "nan"),
    (lambda: Subject.from_percentiles("m", 50, 120), "mass_percentile", "120"),
    (lambda: Subject.from_percentiles("m", 0.5), "stature_percentile", "0.5"),
    (lambda: Subject.from_percentiles("m", 50, 99.5), "mass_percentile", "99.5"),
    (lambda: percentile_value("stature", "m", 0.5), "percentile", "0.5"),
    (lambda: Subject.from_percentiles("m", 50, "50"), "mass_percentile", "'50'"),
    (lambda: Subject("m", 1.7, 70, stature_percentile=100.0), "stature_percentile", "100"),
    (lambda: Subject("m", -1.7, 70), "stature_m", "-1.7"),
    (lambda: Subject("m", 0.0, 70), "stature_m", "0.0"),
    (lambda: Subject("m", float("inf"), 70), "stature_m", "inf"),
    (lambda: Subject("m", float("nan"), 70), "stature_m", "nan"),
    (lambda: Subject("m", 175, 70), "stature_m", "175"),
    (lambda: Subject("m", 0.3, 70), "stature_m", "0.3"),
    (lambda: Subject("m", 1.75, 700), "mass_kg", "700"),
    (lambda: Subject("m", 1.75, 10), "mass_kg", "10"),
    (lambda: Subject("m", 1.75, 0), "mass_kg", "0"),
    (lambda: Subject("m", 1.75, -70.0), "mass_kg", "-70.0"),
    (lambda: Subject("m", 1.75, float("nan")), "mass_kg", "nan"),
    (lambda: Subject("m", 1.75, 70, segment_lengths={"femur": 0.4}), "segment_lengths",
     "femur"),
    (lambda: Subject("m", 1.75, 70, segment_lengths={"thigh": -0.4}), "thigh", "-0.4"),
    (lambda: Subject("m", 1.75, 70, segment_lengths={"thigh": 0}), "thigh", "0"),
    (lambda: Subject("m", 1.75, 70, segment_lengths={"stature": 1.8}), "segment_lengths",
     "stature"),
    (lambda: Subject("m", 1.75, 70, scale_vertebrae="yes"), "scale_vertebrae", "yes"),
    (lambda: percentile_value("height", "m", 50), "measure", "height"),
    (lambda: vertebra_sections(scale="yes"), "scale", "yes"),
    (lambda: vertebra_sections(None, scale=True), "subject", "None"),
    (lambda: trunk_slices(Subject("m", 1.75, 70), np.ones(23) * 0.02), "vertebra_heights_m",
     "0.02"),
    (lambda: trunk_slices(Subject("m", 1.75, 70), -np.ones(24)), "vertebra_heights_m", "-1."),
]


@pytest.mark.parametrize("call,field,value", BAD)
def test_bad_input_names_parameter_and_value(call, field, value):
    with pytest.raises(InputError) as info:
        call()
    message = str(info.value)
    assert field in message
    assert value in message


def test_unknown_length_lists_allowed_names():
    with pytest.raises(InputError) as info:
        Subject("m", 1.75, 70, segment_lengths={"femur": 0.4})
    for name in OVERRIDABLE:
        assert name in str(info.value)


# ---------------------------------------------------------------- masses

# people of any stature and body-mass index the model accepts (BMI_RANGE)
subjects = st.builds(lambda sex, h, bmi: Subject(sex, h, bmi * h * h),
                     st.sampled_from(["male", "female"]), st.floats(1.2, 2.2),
                     st.floats(14.0, 60.0))


@settings(max_examples=200, deadline=None)
@given(subject=subjects)
def test_masses_sum_to_body_mass(subject):
    m = segment_masses(subject)
    assert m.shape == (len(SEGMENTS),)
    assert np.all(m >= 0.0)
    assert abs(m.sum() - subject.mass_kg) <= 1e-12 * subject.mass_kg


def test_normalisation_factors():
    assert mass_normalisation_factor("male") == pytest.approx(1.0, abs=1e-3)
    assert mass_normalisation_factor("female") == pytest.approx(100.0 / 101.14, rel=1e-12)


def test_mass_partition_values():
    m = Subject("male", 1.75, 100.0)
    mm = segment_masses(m)
    assert mm[IDX["head"]] == pytest.approx(4.7)
    assert mm[IDX["pelvis"]] == pytest.approx(10.7)
    assert mm[IDX["C1"]] == pytest.approx(0.6)
    assert mm[IDX["T1"]] == pytest.approx(1.1)
    assert mm[IDX["L5"]] == pytest.approx(2.6)
    assert mm[IDX["thigh_l"]] == pytest.approx(14.16)
    assert mm[IDX["shank_r"]] == pytest.approx(4.33)
    for name in ("clavicle_l", "scapula_r", "toes_l", "toes_r"):
        assert mm[IDX[name]] == 0.0
    f = segment_masses(Subject("female", 1.6, 101.14))
    assert f[IDX["thigh_r"]] == pytest.approx(14.78)
    assert f[IDX["head"]] == pytest.approx(4.7)


def test_trunk_slices_equal_vertebra_masses():
    s = Subject.from_percentiles("female", 30, 80)
    h = vertebra_heights_raw() * 1.1
    ts = trunk_slices(s, h)
    m = segment_masses(s)
    assert ts.vertebra == VERTEBRAE
    np.testing.assert_array_equal(ts.mass_kg, m[[IDX[v] for v in VERTEBRAE]])
    off = dict(zip(VERTEBRAE, ts.anterior_offset_m, strict=True))
    hh = dict(zip(VERTEBRAE, h, strict=True))
    assert off["L3"] == 0.010 and off["L5"] == 0.010
    assert off["C4"] == 0.0
    assert off["T1"] == pytest.approx(0.8 * hh["T1"])
    assert off["T9"] == pytest.approx(2.3 * hh["T9"])
    assert off["T12"] == pytest.approx(1.64 * hh["T12"])


# ---------------------------------------------------------------- inertia

def test_segment_inertial():
    s = Subject("male", 1.741, 73.0)
    si = segment_inertial(s)
    assert si.com_fraction.shape == (44,) and si.radii_fraction.shape == (44, 3)
    assert si.has_inertia.sum() == 13
    for a in (si.com_fraction, si.radii_fraction, si.ref_length_m):
        assert np.all(np.isfinite(a))
    assert np.all(si.com_fraction[~si.has_inertia] == 0.0)
    assert np.all(si.radii_fraction[~si.has_inertia] == 0.0)
    k = IDX["shank_l"]  # KJC-AJC, not KJC-LMAL
    assert (si.proximal_endpoint[k], si.distal_endpoint[k]) == ("KJC", "AJC")
    assert si.com_fraction[k] == pytest.approx(0.4395)
    assert si.ref_length_m[k] == pytest.approx(0.4403)  # at de Leva's own stature
    k = IDX["hand_r"]
    assert si.com_fraction[k] == pytest.approx(0.79)
    np.testing.assert_allclose(si.radii_fraction[k], [0.628, 0.513, 0.401])
    assert si.ref_length_m[k] == pytest.approx(0.0862)
    k = IDX["head"]  # VERT-CERV measured from CERV
    assert si.proximal_endpoint[k] == "CERV"
    assert si.com_fraction[k] == pytest.approx(1 - 0.5002)
    assert si.ref_length_m[k] == pytest.approx(dimensions(s).head_neck)
    f = segment_inertial(Subject("female", 1.735, 61.9))
    assert f.com_fraction[IDX["thigh_l"]] == pytest.approx(0.3612)


def test_inertial_length_follows_override():
    base = segment_inertial(Subject("male", 1.8, 80))
    own = segment_inertial(Subject("male", 1.8, 80, segment_lengths={"shank": 0.5}))
    k = IDX["shank_r"]
    shank = (0.2780 - 0.039) * 1.8
    assert own.ref_length_m[k] == pytest.approx(base.ref_length_m[k] * 0.5 / shank)
    assert own.ref_length_m[IDX["thigh_r"]] == base.ref_length_m[IDX["thigh_r"]]


# ---------------------------------------------------------------- sections

def test_sections_printed_values():
    sec = vertebra_sections()
    for a in (sec.A, sec.I_sagittal, sec.I_lateral, sec.J, sec.ry, sec.rz):
        assert a.shape == (24,)
        assert a[-1] == a[-2]  # C1 takes C2's values
    assert sec.A[0] == 0.0015634
    assert sec.I_sagittal[0] == 1.99e-06  # printed Iz (AP axis cubed)
    assert sec.I_lateral[0] == 4.88e-06  # printed Iy
    assert sec.ry[0] == 0.05584 and sec.rz[0] == 0.03565
    assert np.all(sec.I_sagittal < sec.I_lateral)  # AP axis is the minor axis
    assert sec.A[VERTEBRAE.index("C2")] == 0.0002158
    assert sec.I_sagittal[VERTEBRAE.index("T12")] == 1.11e-06
    a, b = 0.05584, 0.03565
    assert sec.J[0] == pytest.approx(math.pi * a**3 * b**3 / (a**2 + b**2), rel=1e-14)


def test_table1_second_moments_are_16_times_the_full_axes_ellipse():
    """Table 1's inconsistency, kept on purpose (harsim_opt.anthropometry.sections): its
    areas are pi/4 ry rz with ry, rz the full axes, its second moments pi/4 rz ry^3 on
    those full axes, i.e. 16 times the ellipse's (pi/4 (ry/2)(rz/2)^3). A change of
    convention must be a decision, and fail here."""
    sec = vertebra_sections()
    np.testing.assert_allclose(sec.A, math.pi / 4 * sec.ry * sec.rz, rtol=1e-3)
    full_axes = math.pi / 4 * (sec.ry / 2) * (sec.rz / 2) ** 3  # about the lateral axis
    np.testing.assert_allclose(sec.I_sagittal / full_axes, 16.0, rtol=5e-3)  # 3 digits


def test_sections_scaled():
    s = Subject("female", REFERENCE_STATURE_M * 0.9, 60, scale_vertebrae=True)
    base = vertebra_sections()
    sc = vertebra_sections(s)
    np.testing.assert_allclose(sc.A, base.A * 0.81, rtol=1e-13)
    np.testing.assert_allclose(sc.I_sagittal, base.I_sagittal * 0.9**4, rtol=1e-13)
    np.testing.assert_allclose(sc.I_lateral, base.I_lateral * 0.9**4, rtol=1e-13)
    np.testing.assert_allclose(sc.J, base.J * 0.9**4, rtol=1e-13)
    np.testing.assert_allclose(sc.ry, base.ry * 0.9, rtol=1e-13)
    off = vertebra_sections(s, scale=False)
    np.testing.assert_array_equal(off.A, base.A)
    on = vertebra_sections(Subject("female", REFERENCE_STATURE_M * 0.9, 60), scale=True)
    np.testing.assert_allclose(on.A, sc.A, rtol=1e-15)


# ---------------------------------------------------------------- dimensions

EXPECTED_FRACTIONS = {  # (male, female), as listed in the design brief
    "ankle_height": (0.039, 0.039), "shank": (0.2780 - 0.039, 0.2756 - 0.039),
    "thigh": (0.530 - 0.2780, 0.530 - 0.2756),
    "foot_length": (0.152, 0.152), "foot_breadth": (0.055, 0.055),
    "upper_arm": (0.186, 0.186), "forearm": (0.146, 0.146), "hand": (0.108, 0.108),
    "biacromial_breadth": (0.237, 0.224), "hip_breadth": (0.197, 0.217),
    "shoulder_height": (0.818, 0.818), "elbow_height": (0.630, 0.630),
    "knee_height": (0.278, 0.276), "sitting_height": (0.523, 0.526),
    "acromial_height": (0.820, 0.820), "cervicale_height": (0.864, 0.857),
    "chest_height": (0.7351, 0.7194), "chest_depth": (0.1446, 0.1520),
    "head_neck": (0.1395, 0.1405), "trunk_cerv_midh": (0.3465, 0.3544),
    "eye_height_sitting": (0.4582, 0.4593), "head_length": (0.1137, 0.1167),
}


@pytest.mark.parametrize("sex", ["male", "female"])
def test_dimension_fractions(sex):
    d = dimensions(Subject(sex, 2.0, 80)).as_dict()
    assert set(d) == set(EXPECTED_FRACTIONS) | {"stature"}
    assert set(OVERRIDABLE) == set(EXPECTED_FRACTIONS)
    assert d["stature"] == 2.0
    for name, pair in EXPECTED_FRACTIONS.items():
        assert d[name] / 2.0 == pytest.approx(pair[sex == "female"], abs=5e-4), name


def test_dimension_override():
    base = dimensions(Subject("male", 1.8, 80))
    own = dimensions(Subject("male", 1.8, 80, segment_lengths={"thigh": 0.47, "hand": 0.2}))
    assert own.thigh == 0.47 and own.hand == 0.2
    assert own.shank == base.shank == pytest.approx((0.2780 - 0.039) * 1.8)


def test_vertebra_heights():
    h = vertebra_heights_raw()
    assert h.shape == (24,)
    hv = dict(zip(VERTEBRAE, h, strict=True))
    assert hv["L5"] == pytest.approx(0.027 + 0.011)  # L5 body + L5/S1 disc
    assert hv["T12"] == pytest.approx(0.024 + 0.008)  # T12 body + T12/L1 disc
    assert hv["C2"] == pytest.approx(0.014 + 0.005)  # C3's body + C2/C3 disc
    assert hv["C1"] == pytest.approx(0.014)
    # unscaled: independent of the subject
    a = dimensions(Subject("male", 2.0, 80)).vertebra_heights_raw_m
    b = dimensions(Subject("female", 1.5, 50)).vertebra_heights_raw_m
    np.testing.assert_array_equal(a, b)
    with pytest.raises(ValueError):
        h[0] = 1.0
