"""The subject: sex, stature, body mass and optional own segment lengths.

A :class:`Subject` is either given directly (stature and mass of a real person) or
generated from the US adult population by :meth:`Subject.from_percentiles`, using the
NHANES August 2021 - August 2023 tables (Fryar CD, Gu Q, Afful J, Carroll MD, Ogden
CL. *Anthropometric reference data for children and adults: United States, August
2021-August 2023.* Vital Health Stat 3(50), NCHS 2025, Tables 3 and 7; rows of
``data/stature_mass_percentiles.csv`` with survey ``NHANES Aug2021-Aug2023``, V1).

Stature and mass percentiles are independent inputs: percentiles of different body
dimensions are not additive, a "P5 person" is a convention, not a real body.
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from scipy.special import ndtri  # the standard normal quantile, as scipy.stats.norm.ppf

from harsim_opt.anthropometry import _data
from harsim_opt.errors import InputError
from harsim_opt.lengths import implausible

#: How far a person's own segment length may lie from the stature's value (model
#: assumption: a plausibility bound, far wider than people's spread of lengths at one
#: stature, not a measured limit).
OWN_LENGTH_FACTORS = (0.6, 1.5)
#: Shares of the stature the trunk (hip joints to C7/T1) may take with own lengths (the
#: stature fractions give about 0.30; model assumption, a plausibility bound).
TRUNK_SHARE = (0.15, 0.45)

#: Canonical sexes and the spellings accepted for them (case-insensitive).
SEX_ALIASES: dict[str, str] = {
    "male": "male", "m": "male", "man": "male",
    "female": "female", "f": "female", "woman": "female",
}
SEXES: tuple[str, ...] = ("male", "female")

#: NHANES 2021-2023 adult age groups (years).
AGE_GROUPS: tuple[str, ...] = (
    "20+", "20-29", "30-39", "40-49", "50-59", "60-69", "70-79", "80+",
)

#: Plausibility bounds of a directly given stature (m) and body mass (kg). They are
#: wide guards against unit mistakes (cm for m, lb for kg), not population limits.
STATURE_RANGE_M: tuple[float, float] = (0.5, 2.5)
MASS_RANGE_KG: tuple[float, float] = (20.0, 300.0)
#: Plausibility bounds of the body-mass index, kg/m² (a guard against a mass and a
#: stature that cannot belong together; the population tables' P5-P95 span about 18-45).
BMI_RANGE: tuple[float, float] = (10.0, 100.0)

#: Percentiles printed in the NHANES tables, and their column names.
TABULATED_PERCENTILES: tuple[float, ...] = (5.0, 10.0, 15.0, 25.0, 50.0, 75.0, 85.0, 90.0, 95.0)
_PERCENTILE_COLUMNS = ("p05", "p10", "p15", "p25", "p50", "p75", "p85", "p90", "p95")

#: Percentiles a subject may be drawn at (inclusive): the tables give P5 to P95 and
#: :func:`percentile_value` extrapolates beyond them; further out than P1 and P99 the
#: extrapolated tails are not trusted.
SUPPORTED_PERCENTILES: tuple[float, float] = (1.0, 99.0)

_NHANES = "NHANES Aug2021-Aug2023"
_MEASURES = {"stature": ("stature", 0.01), "body_mass": ("body_mass", 1.0)}  # unit -> SI


def normalise_sex(sex: object) -> str:
    """``'male'`` or ``'female'`` from any accepted spelling.

    Raises
    ------
    InputError
        ``sex`` is not one of :data:`SEX_ALIASES` (case-insensitive).
    """
    key = sex.strip().lower() if isinstance(sex, str) else None
    if key not in SEX_ALIASES:
        raise InputError("sex", sex, "must be 'male' or 'female' (also 'm', 'f', 'man', "
                                     "'woman', any case)")
    return SEX_ALIASES[key]


def _check_age_group(age_group: object) -> str:
    if not isinstance(age_group, str) or age_group.strip() not in AGE_GROUPS:
        raise InputError("age_group", age_group, f"must be one of {', '.join(AGE_GROUPS)}")
    return age_group.strip()


def check_percentile(field: str, p: object) -> float:
    """``p`` as a float; an InputError naming ``field`` unless it is a number in
    :data:`SUPPORTED_PERCENTILES`."""
    lo, hi = SUPPORTED_PERCENTILES
    if isinstance(p, bool) or not isinstance(p, numbers.Real) or not lo <= float(p) <= hi:
        raise InputError(field, p, f"must be a percentile in [{lo:g}, {hi:g}] (the tables "
                                   "give P5 to P95; beyond them values are extrapolated)")
    return float(p)


def _check_quantity(field: str, value: object, bounds: tuple[float, float], unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(float(value)) or float(value) <= 0.0:
        raise InputError(field, value, f"must be a positive finite number of {unit}")
    v = float(value)
    if not bounds[0] <= v <= bounds[1]:
        cm = (f" (did you give cm? {v:g} cm is {v / 100:g} m)"
              if unit == "m" and bounds[0] <= v / 100 <= bounds[1] else "")
        raise InputError(field, value, f"implausible: must lie in [{bounds[0]:g}, "
                                       f"{bounds[1]:g}] {unit}{cm}")
    return v


@functools.cache
def _percentile_row(measure: str, sex: str, age_group: str) -> tuple[np.ndarray, np.ndarray]:
    """Tabulated (percentiles, values in SI) of one NHANES row, missing cells dropped."""
    name, to_si = _MEASURES[measure]
    df = _data.table("stature_mass_percentiles")
    row = df[(df.survey == _NHANES) & (df.measure == name) & (df.sex == sex)
             & (df.age_group == age_group)]
    if len(row) != 1:  # the table is fixed package data: this is a packaging bug
        raise LookupError(f"NHANES row {measure}/{sex}/{age_group}: {len(row)} matches")
    values = row[list(_PERCENTILE_COLUMNS)].to_numpy(dtype=float)[0]
    keep = np.isfinite(values)
    ps = np.asarray(TABULATED_PERCENTILES)[keep]
    vs = values[keep] * to_si
    ps.setflags(write=False)
    vs.setflags(write=False)
    return ps, vs


def percentile_value(measure: str, sex: str, percentile: float, age_group: str = "20+") -> float:
    """Stature (m) or body mass (kg) at a population percentile, NHANES 2021-2023.

    Between the tabulated percentiles (P5, P10, P15, P25, P50, P75, P85, P90, P95) the
    value is interpolated piecewise-linearly in normal z-score space
    (``z = scipy.stats.norm.ppf(p / 100)``), which follows the near-normal shape of the
    distributions better than linear-in-p. Beyond the outermost tabulated percentiles
    (P5 and P95, or the nearest available cell where the report shows none, e.g. 80+
    P95 stature) it is extrapolated linearly in z with the slope of the end segment.
    Tabulated percentiles return the printed value exactly.

    Parameters
    ----------
    measure : {'stature', 'body_mass'}
    sex : str
        ``'male'`` / ``'female'`` or an alias (see :func:`normalise_sex`).
    percentile : float
        In :data:`SUPPORTED_PERCENTILES`, [1, 99].
    age_group : str
        One of :data:`AGE_GROUPS`.

    Returns
    -------
    float
        Stature in m or body mass in kg.
    """
    if measure not in _MEASURES:
        raise InputError("measure", measure, "must be 'stature' or 'body_mass'")
    sex = normalise_sex(sex)
    age_group = _check_age_group(age_group)
    p = check_percentile("percentile", percentile)
    ps, vs = _percentile_row(measure, sex, age_group)
    hit = np.flatnonzero(ps == p)
    if hit.size:
        return float(vs[hit[0]])
    z = ndtri(ps / 100.0)
    zq = float(ndtri(p / 100.0))
    if zq < z[0]:
        return float(vs[0] + (zq - z[0]) * (vs[1] - vs[0]) / (z[1] - z[0]))
    if zq > z[-1]:
        return float(vs[-1] + (zq - z[-1]) * (vs[-1] - vs[-2]) / (z[-1] - z[-2]))
    return float(np.interp(zq, z, vs))


@dataclass(frozen=True)
class Subject:
    """One person: sex, stature, body mass and optional own segment lengths.

    Parameters
    ----------
    sex : str
        ``'male'`` or ``'female'`` (aliases ``'m'``, ``'f'``, ``'man'``, ``'woman'``,
        any case; stored canonical). Selects the sex-specific proportions.
    stature_m : float
        Standing height, m, in [0.5, 2.5].
    mass_kg : float
        Body mass, kg, in [20, 300].
    age_group : str
        NHANES age group the subject was drawn from (``'20+'`` = all adults).
    stature_percentile, mass_percentile : float or None
        Population percentiles the stature and mass came from (for labels only).
    segment_lengths : Mapping[str, float] or None
        Own lengths, m, overriding the stature-scaled ones; names from
        :data:`harsim_opt.anthropometry.dimensions.OVERRIDABLE`.
    scale_vertebrae : bool
        Scale the vertebral sections of the paper's Table 1 with stature
        (see :func:`harsim_opt.anthropometry.sections.vertebra_sections`).
    """

    sex: str
    stature_m: float
    mass_kg: float
    age_group: str = "20+"
    stature_percentile: float | None = None
    mass_percentile: float | None = None
    segment_lengths: Mapping[str, float] | None = None
    scale_vertebrae: bool = False

    def __post_init__(self) -> None:
        from harsim_opt.anthropometry.dimensions import OVERRIDABLE

        s = object.__setattr__
        s(self, "sex", normalise_sex(self.sex))
        s(self, "age_group", _check_age_group(self.age_group))
        s(self, "stature_m", _check_quantity("stature_m", self.stature_m, STATURE_RANGE_M, "m"))
        s(self, "mass_kg", _check_quantity("mass_kg", self.mass_kg, MASS_RANGE_KG, "kg"))
        bmi = self.mass_kg / self.stature_m**2
        if not BMI_RANGE[0] <= bmi <= BMI_RANGE[1]:
            raise InputError("mass_kg", self.mass_kg,
                             f"with stature {self.stature_m:g} m gives a body-mass index of "
                             f"{bmi:.0f} kg/m², not a person's (allowed {BMI_RANGE[0]:g} to "
                             f"{BMI_RANGE[1]:g})")
        for field in ("stature_percentile", "mass_percentile"):
            value = getattr(self, field)
            if value is not None:
                s(self, field, check_percentile(field, value))
        if not isinstance(self.scale_vertebrae, bool | np.bool_):
            raise InputError("scale_vertebrae", self.scale_vertebrae, "must be True or False")
        s(self, "scale_vertebrae", bool(self.scale_vertebrae))
        if self.segment_lengths is not None:
            if not isinstance(self.segment_lengths, Mapping):
                raise InputError("segment_lengths", self.segment_lengths,
                                 "must be a mapping of segment-length name to metres")
            clean: dict[str, float] = {}
            for name, length in self.segment_lengths.items():
                if name not in OVERRIDABLE:
                    raise InputError("segment_lengths", name,
                                     f"unknown length name; allowed: {', '.join(OVERRIDABLE)}")
                if isinstance(length, bool) or not isinstance(length, numbers.Real) \
                        or not math.isfinite(float(length)) or float(length) <= 0.0:
                    raise InputError(f"segment_lengths[{name!r}]", length,
                                     "must be a positive finite length in m")
                wrong = implausible(float(length), "body")
                if wrong:
                    raise InputError(f"segment_lengths[{name!r}]", length, wrong)
                clean[name] = float(length)
            s(self, "segment_lengths", MappingProxyType(clean))
            self._check_own_lengths()

    def _check_own_lengths(self) -> None:
        """Own lengths within a factor :data:`OWN_LENGTH_FACTORS` of what the stature
        gives, and leaving the trunk (hip joints to C7/T1) :data:`TRUNK_SHARE` of the
        stature: beyond, the body cannot be built (a spine of negative height) or is not
        a person's."""
        from .dimensions import dimensions, stature_fractions

        H = self.stature_m
        fractions = stature_fractions(self.sex)
        lo, hi = OWN_LENGTH_FACTORS
        for name, length in self.segment_lengths.items():
            typical = fractions[name] * H
            if not lo * typical <= length <= hi * typical:
                raise InputError(f"segment_lengths[{name!r}]", length,
                                 f"is implausible for a {H:.2f} m {self.sex}: the stature "
                                 f"gives {typical:.3f} m, and own lengths may differ from "
                                 f"it by a factor {lo:g} to {hi:g}")
        d = dimensions(self)
        trunk = d.cervicale_height - d.ankle_height - d.shank - d.thigh
        lo, hi = TRUNK_SHARE
        if not lo * H <= trunk <= hi * H:
            given = ", ".join(f"{k} = {v:g}" for k, v in self.segment_lengths.items())
            raise InputError("segment_lengths", given,
                             f"leave {trunk:.3f} m from the hip joints to C7/T1 "
                             "(cervicale_height - ankle_height - shank - thigh), where a "
                             f"{H:.2f} m person has {lo * H:.2f} to {hi * H:.2f} m")

    def __hash__(self) -> int:
        lengths = tuple(sorted(self.segment_lengths.items())) if self.segment_lengths else None
        return hash((self.sex, self.stature_m, self.mass_kg, self.age_group,
                     self.stature_percentile, self.mass_percentile, lengths,
                     self.scale_vertebrae))

    @classmethod
    def from_percentiles(cls, sex: str, stature_percentile: float = 50.0,
                         mass_percentile: float = 50.0, age_group: str = "20+", *,
                         segment_lengths: Mapping[str, float] | None = None,
                         scale_vertebrae: bool = False) -> Subject:
        """A subject of the US adult population (NHANES 2021-2023) by percentiles.

        Stature and mass are taken independently at their own percentiles, see
        :func:`percentile_value` for the interpolation (linear in normal z between
        tabulated P5..P95, linear-in-z extrapolation with the end segment's slope
        beyond them; missing table cells are skipped).

        Parameters
        ----------
        sex : str
            ``'male'`` / ``'female'`` or an alias.
        stature_percentile, mass_percentile : float
            In :data:`SUPPORTED_PERCENTILES`, [1, 99].
        age_group : str
            One of :data:`AGE_GROUPS`.
        segment_lengths, scale_vertebrae
            Passed to :class:`Subject`.
        """
        sex = normalise_sex(sex)
        age_group = _check_age_group(age_group)
        ps = check_percentile("stature_percentile", stature_percentile)
        pm = check_percentile("mass_percentile", mass_percentile)
        stature = percentile_value("stature", sex, ps, age_group)
        mass = percentile_value("body_mass", sex, pm, age_group)
        return cls(sex=sex, stature_m=stature, mass_kg=mass, age_group=age_group,
                   stature_percentile=ps, mass_percentile=pm,
                   segment_lengths=segment_lengths, scale_vertebrae=scale_vertebrae)

    @property
    def label(self) -> str:
        """Short name for reports: ``'female P5'``, ``'male P50'``, ``'male 1.68 m 70 kg'``.

        The percentile is the stature's; a mass percentile other than 50 follows
        (``'male P5 mass P95'``), and an age group other than ``'20+'``
        (``'female P50 60-69'``): the labels that name people in studies
        (:func:`harsim_opt.study.people.parse_person` reads them back).
        """
        ps, pm = self.stature_percentile, self.mass_percentile
        if ps is not None and pm is not None:
            text = f"{self.sex} P{ps:g}" + ("" if pm == 50 else f" mass P{pm:g}")
        else:
            text = f"{self.sex} {self.stature_m:.2f} m {self.mass_kg:.0f} kg"
        if self.age_group != "20+":
            text += f" {self.age_group}"
        return text
