"""Pressure models against the seed paper's Table 3, and the case-2 comparison."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from harsim_opt.errors import InputError
from harsim_opt.pressure import (
    FLEXOR_MOMENT_ARM,
    HARSIM_AREA,
    HARSIM_MOMENT_ARM,
    disc_compression,
    intradiscal_pressure,
    muscle_force,
)
from harsim_opt.validation.paper import table3


def test_harsim_model_reproduces_table3_within_0_017_mpa():
    t = table3()  # every level bends forward (the crate in front): the printed signs
    # follow the paper's frames
    idp = intradiscal_pressure(t.axial_force_N.to_numpy(),
                               np.abs(t.bending_moment_Nm.to_numpy())) / 1e6
    err = np.abs(idp - t.intradiscal_pressure_MPa.to_numpy())
    assert t.level[0] == "L5/S1" and err[0] > 0.5  # the row that does not follow it
    assert np.all(err[1:] < 0.017), err[1:].max()  # as harsim_opt.pressure says


def test_harsim_constants_are_the_least_squares_fit():
    """Refit d and A to the printed rows (L5/S1 excluded): IDP·A = N + |M|/d is linear
    in (1/A, 1/(A d))."""
    t = table3().iloc[1:]
    X = np.c_[t.axial_force_N, np.abs(t.bending_moment_Nm)]
    coef, *_ = np.linalg.lstsq(X, t.intradiscal_pressure_MPa * 1e6, rcond=None)
    area = 1 / coef[0]
    arm = coef[0] / coef[1]
    assert area == pytest.approx(HARSIM_AREA, rel=0.01)
    assert arm == pytest.approx(HARSIM_MOMENT_ARM, rel=0.01)


def test_pressure_never_negative_and_dynamic_factor():
    assert intradiscal_pressure(-100.0, 0.0) == 0.0
    assert intradiscal_pressure(100.0, 1.0, dynamic=True) == pytest.approx(
        1.2 * intradiscal_pressure(100.0, 1.0))


def test_physiological_model_uses_level_areas():
    areas = np.array([17e-4, 14e-4])
    idp = intradiscal_pressure(np.array([500.0, 500.0]), 0.0, model="physiological",
                               areas=areas)
    assert idp[1] > idp[0]
    assert idp[0] == pytest.approx(1.5 * 500 / 17e-4)


def test_extension_moments_meet_the_flexor_arm_in_sided_models_only():
    """harsim is the paper's N + |M|/d on both sides; sided and physiological balance an
    extension moment by the abdominal wall at 8.5 cm; lateral moments combine with the
    sagittal pull as a resultant, so a flexion-and-lateral moment is |M|/d everywhere."""
    N, M = 300.0, 40.0
    assert intradiscal_pressure(N, -M) == pytest.approx((N + M / HARSIM_MOMENT_ARM)
                                                        / HARSIM_AREA)
    assert intradiscal_pressure(N, -M, model="sided") == pytest.approx(
        (N + M / FLEXOR_MOMENT_ARM) / HARSIM_AREA)
    for model in ("harsim", "sided"):
        assert intradiscal_pressure(N, 0.6 * M, 0.8 * M, model=model) == pytest.approx(
            (N + M / HARSIM_MOMENT_ARM) / HARSIM_AREA)
        assert intradiscal_pressure(N, M, model=model) == intradiscal_pressure(N, M)
    physio = intradiscal_pressure(N, -M, model="physiological", areas=17e-4)
    assert physio == pytest.approx(1.5 * (N + M / FLEXOR_MOMENT_ARM) / 17e-4)


@given(st.floats(-2000, 2000), st.floats(-300, 300), st.floats(-300, 300),
       st.floats(-300, 300))
def test_the_muscle_pull_is_continuous_and_grows_with_the_moment(N, My, Mz, T):
    """The equivalent muscle's pull (two-sided, as ``sided``) is >= 0, equal on either side
    of M_y = 0 at the limit, and does not fall when any moment component (lateral
    bending, torsion) grows in magnitude; without a flexor arm it is the paper's |M|/d of
    the whole moment, torsion included."""
    def pull(a, b, c):
        return muscle_force(a, b, c, flexor_arm=FLEXOR_MOMENT_ARM)

    f = pull(My, Mz, T)
    assert f >= 0.0
    assert pull(1e-9, Mz, T) == pytest.approx(pull(-1e-9, Mz, T), abs=1e-6)
    assert pull(My * 1.1, Mz, T) >= f - 1e-9
    assert pull(My, Mz * 1.1, T) >= f - 1e-9
    assert pull(My, Mz, T * 1.1) >= f - 1e-9
    assert disc_compression(N, My, Mz, T, flexor_arm=FLEXOR_MOMENT_ARM) == pytest.approx(N + f)
    assert muscle_force(My, Mz, T) == pytest.approx(
        np.linalg.norm([My, Mz, T]) / HARSIM_MOMENT_ARM)


@given(st.floats(-2000, 2000), st.floats(-300, 300), st.floats(0, 5))
def test_the_cocontraction_floor_raises_the_pull_to_c_times_the_compression(N, My, c):
    """With the floor the pull is max(F_m, c N+): never below the moment's own pull, equal
    to it where the moment asks for more, and c N where the spine is compressed and the
    moment asks for less; a level in tension keeps the moment's pull."""
    f = muscle_force(My, 0.0, flexor_arm=FLEXOR_MOMENT_ARM)
    total = disc_compression(N, My, 0.0, flexor_arm=FLEXOR_MOMENT_ARM, cocontraction=c)
    assert total == pytest.approx(N + max(f, c * max(N, 0.0)))
    assert total >= N + f - 1e-9
    if N <= 0.0 or f >= c * N:
        assert total == pytest.approx(N + f)


def test_a_per_level_model_without_areas_is_an_input_error():
    with pytest.raises(InputError, match="areas"):
        intradiscal_pressure(500.0, 10.0, model="physiological")
    with pytest.raises(InputError, match="pressure_model"):
        intradiscal_pressure(500.0, 10.0, model="nope")
