"""Pressure models against the seed paper's Table 3, and the case-2 comparison."""

from __future__ import annotations

import numpy as np
import pytest

from harsim_opt.pressure import HARSIM_AREA, HARSIM_MOMENT_ARM, intradiscal_pressure
from harsim_opt.validation.paper import table3


def test_harsim_model_reproduces_table3_within_0_02_mpa():
    t = table3()
    idp = intradiscal_pressure(t.axial_force_N.to_numpy(), t.bending_moment_Nm.to_numpy()) / 1e6
    err = np.abs(idp - t.intradiscal_pressure_MPa.to_numpy())
    assert t.level[0] == "L5/S1" and err[0] > 0.5  # the row that does not follow it
    assert np.all(err[1:] < 0.02), err[1:].max()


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
