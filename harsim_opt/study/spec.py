"""Study files: a population, a scenario template, design variables, an objective,
constraints and a search method (TOML, read with :mod:`tomllib`).

Layout (SI units; keys carry their unit where it is not obvious)::

    [study]
    name = "workstation_height"          # default: the file name
    description = "Standing at a table, hands on the work surface ..."

    [population]                         # default: female P5, P50, P95, male P5, P50, P95
    sexes = ["female", "male"]           #   (stature percentiles; body mass at P50)
    stature_percentiles = [5, 50, 95]
    mass_percentiles = [50]              # or "same": mass at the stature percentile
    age_groups = ["20+"]                 # NHANES age groups
    people = ["male P50 mass P75"]       # or named people (instead of, or beside, a grid)
    [[population.person]]                # or own measurements (the keys of a
    label = "operator A"                 # scenario's [subject], and a label)
    sex = "male"
    stature_m = 1.80
    mass_kg = 85
    segment_lengths_m = { thigh = 0.47 } # optional own lengths

    [scenario]                           # a scenario file's layout (harsim_opt.scenario,
    [scenario.task]                      # harsim_opt.task_file) nested under "scenario";
    stance = "standing"                  # no [scenario.subject]: the population supplies
    [[scenario.task.targets]]            # the subjects
    landmark = "grip_r"
    position = [0.35, -0.12, "${table_height} + 0.06"]
    [scenario.workplace.table]
    height = "${table_height}"           # a design variable (see harsim_opt.study.expr)
    position = [0.20, 0.0]
    [[scenario.load]]
    segment = "hand_r"
    point = "grip_r"
    mass_kg = "2.5 * ${parts}"           # an expression of design variables

    [variables.table_height]             # continuous: min, max (unit is a label)
    min = 0.70
    max = 1.20
    unit = "m"
    role = "work_surface_height"         # the report shows the published guidance band
    work = "light"                       # precision | light | heavy
    [variables.parts]                    # integer
    type = "integer"
    min = 1
    max = 4
    [variables.strategy]                 # categorical: values, and optional sub-tables
    values = ["stoop", "squat"]          # merged into the scenario for each value
    [variables.strategy.when.squat.task]
    strategy = "squat"

    [objective]                          # peak IDP over the levels (default: all discs)
    levels = ["L4/L5", "L5/S1"]          # aggregated over the population by
    aggregate = "percentile"             # worst (default) | mean | percentile
    percentile = 90                      #   (only with, and implying, "percentile")

    [[constraint]]                       # a design violating one is infeasible
    kind = "max_joint_moment"            # max_joint_moment (joint, max_Nm)
    joint = "shoulder"                   # max_joint_force (joint, max_N)
    max_Nm = 20                          # max_compression (levels, max_N)
                                         # max_idp (levels, max_MPa)
                                         # range_of_motion | balance
                                         # reachable (tolerance_m, default 0.02)

    [method]
    kind = "optimize"                    # optimize | sweep | rank
    seed = 1
    algorithm = "auto"                   # auto | brent | differential_evolution | shgo
    sampling = "grid"                    # sweep: grid (points) | lhs (samples)
    points = 11

    [reduced]                            # what --reduced runs (default: the first and
    people = ["female P5", "male P95"]   # the last person, at most 5 points a variable,
    points = 4                           # short optimisations; every optimiser, shgo
                                         # too, starts no batch of designs after popsize *
                                         # variables * (maxiter + 1) evaluations, what
                                         # differential evolution takes)

A categorical variable's ``when`` sub-tables are deep-merged into the scenario: tables
merge key by key, arrays of tables (``[[...support]]``, ``[[...load]]``) are appended,
any other value is replaced.

Every error is an :class:`~harsim_opt.errors.InputError` naming the file, the field with
its line (found in the text, see :mod:`harsim_opt.locate`), the value and what is
allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ..anthropometry import AGE_GROUPS, Subject, check_percentile, dimensions, normalise_sex
from ..constants import NIOSH_COMPRESSION_DESIGN
from ..errors import HarsimError, InputError
from ..evaluate import DISC_LEVELS
from ..names import ARM_JOINTS, JOINTS, LEG_JOINTS, LEVELS
from ..reader import Reader, subject_from_table
from ..scenario import read_text
from . import expr

TOP_KEYS = ("study", "population", "scenario", "variables", "objective", "constraint",
            "method", "reduced")
STUDY_KEYS = ("name", "description")
POPULATION_KEYS = ("sexes", "stature_percentiles", "mass_percentiles", "age_groups", "people",
                   "person")
VARIABLE_KEYS = ("type", "min", "max", "unit", "label", "points", "step", "values", "value",
                 "when", "role", "work", "description")
VARIABLE_TYPES = ("continuous", "integer", "categorical")
ROLES = ("work_surface_height",)
WORK_KINDS = ("precision", "light", "heavy")
OBJECTIVE_KEYS = ("measure", "levels", "aggregate", "percentile")
MEASURES = ("peak_idp",)
AGGREGATES = ("worst", "mean", "percentile")
METHODS = ("optimize", "sweep", "rank")
ALGORITHMS = ("auto", "brent", "differential_evolution", "shgo")
SAMPLINGS = ("grid", "lhs")
METHOD_KEYS = ("kind", "seed", "algorithm", "prescan", "xatol", "maxiter", "popsize", "polish",
               "sampling", "points", "samples", "chunk_size")
REDUCED_KEYS = ("people", "points", "samples", "maxiter", "popsize", "prescan", "xatol",
                "polish")

#: Constraint kinds, their parameters (beyond ``kind`` and ``label``) and which of them
#: are required.
CONSTRAINTS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "max_joint_moment": (("joint", "max_Nm"), ("joint", "max_Nm")),
    "max_joint_force": (("joint", "max_N"), ("joint", "max_N")),
    "max_compression": (("levels", "max_N"), ()),
    "max_idp": (("levels", "max_MPa"), ("max_MPa",)),
    "range_of_motion": ((), ()),
    "balance": ((), ()),
    "reachable": (("tolerance_m",), ()),
}

#: Largest remaining target distance, m, of a predicted posture that still counts as
#: reaching its targets (``reachable`` constraint; model assumption: a hand width).
REACH_TOLERANCE_M = 0.02

#: Default population: the 5th-percentile woman to the 95th-percentile man, by stature,
#: each at the median body mass of their sex (NHANES 2021-2023, all adults).
DEFAULT_SEXES = ("female", "male")
DEFAULT_STATURE_PERCENTILES = (5.0, 50.0, 95.0)
DEFAULT_MASS_PERCENTILES = (50.0,)

#: Largest grid a study may ask for (design points per person).
MAX_GRID = 20000
#: Reduced runs (``--reduced``): largest number of points per variable and of samples,
#: and the optimiser's limits.
REDUCED_POINTS = 5
REDUCED_SAMPLES = 8
REDUCED_MAXITER = 6
REDUCED_POPSIZE = 5
REDUCED_PRESCAN = 5
REDUCED_XATOL = 0.01
#: Largest pre-scan of a one-variable optimisation (evaluations per person).
MAX_PRESCAN = 1000
#: Largest values a ``[reduced]`` block may give: a reduced run is a quick check.
_REDUCED_MAXIMA = {"points": 20, "samples": 200, "maxiter": 100, "popsize": 50,
                   "prescan": 50}
#: Categorical combinations a study may have for every one to be checked when it is read
#: (more: each value once, see :func:`_check_designs`).
_CHECK_COMBINATIONS = 64

_PERSON_LABEL = re.compile(
    r"^\s*(?P<sex>[A-Za-z]+)\s+P(?P<ps>\d+(?:\.\d+)?)"
    r"(?:\s+mass\s+P(?P<pm>\d+(?:\.\d+)?))?(?:\s+(?P<age>\d\d(?:-\d\d|\+)))?\s*$")


# --------------------------------------------------------------------------- people


@dataclass(frozen=True)
class Person:
    """One person of a study's population: a label and a
    :class:`~harsim_opt.anthropometry.Subject` (plain data, picklable). The subject's
    percentiles are None for people given by their own measurements."""

    label: str
    body: Subject

    sex = property(lambda self: self.body.sex)
    stature_m = property(lambda self: self.body.stature_m)
    mass_kg = property(lambda self: self.body.mass_kg)
    age_group = property(lambda self: self.body.age_group)
    stature_percentile = property(lambda self: self.body.stature_percentile)
    mass_percentile = property(lambda self: self.body.mass_percentile)

    def subject(self) -> Subject:
        """The :class:`~harsim_opt.anthropometry.Subject` of this person."""
        return self.body

    @property
    def key(self) -> str:
        """Stable identity of the body (not of the label), for case ids and the skeleton
        cache: every field of the subject that shapes the body (own segment lengths and
        vertebra scaling only where given, so that other keys stay as they were)."""
        b = self.body
        own = ([sorted((k, repr(float(v))) for k, v in (b.segment_lengths or {}).items()),
                b.scale_vertebrae] if b.segment_lengths or b.scale_vertebrae else [])
        return json.dumps([self.sex, repr(self.stature_m), repr(self.mass_kg), self.age_group,
                           *own])

    def references(self) -> dict[str, float]:
        """``person.*`` values a template may reference: body dimensions, m, and mass, kg."""
        dims = dimensions(self.subject()).as_dict()
        out = {f"person.{k}": float(v) for k, v in dims.items()}
        out["person.mass_kg"] = float(self.mass_kg)
        return out

    @classmethod
    def from_percentiles(cls, sex: str, stature_percentile: float,
                         mass_percentile: float = 50.0, age_group: str = "20+",
                         label: str | None = None) -> Person:
        """A person of the NHANES 2021-2023 population (see ``Subject.from_percentiles``).

        The default label names the sex and stature percentile (``'female P5'``), then
        the mass percentile where it is neither 50 nor the stature percentile, and the
        age group where it is not 20+.
        """
        s = Subject.from_percentiles(sex, stature_percentile, mass_percentile, age_group)
        return cls(person_label(s) if label is None else label, s)


def person_label(s: Subject) -> str:
    """The default label of a person: for one of the population, the sex and stature
    percentile (``'female P5'``), then the mass percentile where it is neither 50 nor the
    stature percentile, and the age group where it is not 20+; else ``Subject.label``."""
    if s.stature_percentile is None:
        return s.label
    label = f"{s.sex} P{s.stature_percentile:g}"
    if s.mass_percentile not in (50.0, s.stature_percentile):
        label += f" mass P{s.mass_percentile:g}"
    if s.age_group != "20+":
        label += f" {s.age_group}"
    return label


def parse_person(text: str, field_name: str = "person") -> Person:
    """A person from a label such as ``'female P5'``, ``'male P95 mass P75'`` or
    ``'female P50 60-69'`` (stature percentile; mass P50 unless given)."""
    m = _PERSON_LABEL.match(text) if isinstance(text, str) else None
    if not m:
        raise InputError(field_name, text, "must read like 'female P5' or 'male P95 mass P75' "
                                           "(sex, stature percentile, optional mass "
                                           "percentile and age group)")
    try:
        return Person.from_percentiles(normalise_sex(m.group("sex")), float(m.group("ps")),
                                       float(m.group("pm") or 50.0), m.group("age") or "20+")
    except InputError as exc:
        raise InputError(field_name, text, f"{exc.field} {exc.allowed}") from None


def default_population() -> tuple[Person, ...]:
    """Female P5, P50, P95 and male P5, P50, P95 (stature), at mass P50."""
    return tuple(Person.from_percentiles(sex, p, DEFAULT_MASS_PERCENTILES[0])
                 for sex in DEFAULT_SEXES for p in DEFAULT_STATURE_PERCENTILES)


DEFAULT_POPULATION_NOTE = ("default population: the 5th-, 50th- and 95th-percentile woman and "
                           "man by stature, each at the median body mass of their sex "
                           "(NHANES 2021-2023, all adults)")


# --------------------------------------------------------------------------- parts


@dataclass(frozen=True)
class Variable:
    """A design variable.

    ``kind`` is continuous (``lower``..``upper``), integer (whole numbers in
    ``lower``..``upper``) or categorical (``values``, each with an optional scenario
    patch in ``when``). ``unit`` labels values (SI: lengths in m; angles in degrees, as
    the scenario format has them). ``role = 'work_surface_height'`` makes reports show the
    standing work-surface guidance band beside it, for ``work`` kinds.
    """

    name: str
    kind: str
    lower: float | None = None
    upper: float | None = None
    values: tuple = ()
    unit: str = ""
    label: str = ""
    points: int | None = None
    step: float | None = None
    value: object = None
    when: Mapping = field(default_factory=dict)
    role: str = ""
    work: tuple[str, ...] = ()
    description: str = ""

    @property
    def title(self) -> str:
        """Readable name with unit, e.g. ``'table height (m)'``."""
        text = self.label or self.name.replace("_", " ")
        return f"{text} ({self.unit})" if self.unit else text

    @property
    def span(self) -> float:
        return float(self.upper - self.lower) if self.kind != "categorical" else 0.0

    @property
    def baseline(self):
        """The fixed value (``value``), else the middle of the range / the first value."""
        if self.value is not None:
            return self.value
        if self.kind == "categorical":
            return self.values[0]
        if self.kind == "integer":
            return int(round((self.lower + self.upper) / 2))
        return 0.5 * (self.lower + self.upper)

    def grid(self, points: int | None = None) -> list:
        """Values of a grid sweep, ``lower`` to ``upper`` inclusive: the variable's own
        ``points`` evenly spaced, else every ``step``, else ``points`` (the method's,
        default 11); integers: every one (every ``step``; thinned to ``points`` if the
        variable gives it); categories: every value."""
        if self.kind == "categorical":
            return list(self.values)
        if self.kind == "integer":
            values = list(range(int(self.lower), int(self.upper) + 1, max(1, int(self.step or 1))))
            if self.points is not None and len(values) > self.points:
                idx = sorted({round(i * (len(values) - 1) / (self.points - 1))
                              for i in range(self.points)})
                values = [values[i] for i in idx]
            return values
        if self.points is None and self.step:
            n = int(math.floor(self.span / self.step + 1e-9)) + 1
            return [self.lower + i * self.step for i in range(n)]
        n = self.points or points or 11
        return [self.upper if i == n - 1 else self.lower + i * self.span / (n - 1)
                for i in range(n)]

    def grid_size(self, points: int | None = None) -> int:
        """How many values :meth:`grid` gives, counted without building them."""
        if self.kind == "categorical":
            return len(self.values)
        if self.kind == "integer":
            n = (int(self.upper) - int(self.lower)) // max(1, int(self.step or 1)) + 1
            return min(n, self.points) if self.points is not None else n
        if self.points is None and self.step:
            return int(math.floor(self.span / self.step + 1e-9)) + 1
        return self.points or points or 11

    def clip(self, x: float):
        """A continuous or integer value from the optimiser, inside the bounds."""
        x = min(max(float(x), self.lower), self.upper)
        return int(round(x)) if self.kind == "integer" else x


@dataclass(frozen=True)
class Objective:
    """Peak IDP over ``levels`` per person, aggregated over the population."""

    levels: tuple[str, ...] = DISC_LEVELS
    aggregate: str = "worst"
    percentile: float | None = None
    measure: str = "peak_idp"

    def describe(self) -> str:
        where = ("all disc levels" if tuple(self.levels) == tuple(DISC_LEVELS)
                 else ", ".join(self.levels))
        how = {"worst": "the worst person", "mean": "the population mean"}.get(
            self.aggregate, f"the {self.percentile or 0:g}th percentile of the population")
        return f"peak intradiscal pressure over {where}, for {how}"


@dataclass(frozen=True)
class Constraint:
    """A limit every person must respect at a feasible design (SI units)."""

    kind: str
    params: Mapping = field(default_factory=dict)
    label: str = ""

    def describe(self) -> str:
        p = self.params
        text = {
            "max_joint_moment": lambda: f"{p['joint']} moment at most {p['max_Nm']:g} N·m",
            "max_joint_force": lambda: f"{p['joint']} force at most {p['max_N']:g} N",
            "max_compression": lambda: (f"compression at {', '.join(p['levels'])} at most "
                                        f"{p['max_N']:g} N"),
            "max_idp": lambda: f"IDP at {_levels_text(p['levels'])} at most {p['max_MPa']:g} MPa",
            "range_of_motion": lambda: "every joint within its range of motion",
            "balance": lambda: "the posture is balanced (no foot pulled to the floor)",
            "reachable": lambda: ("the predicted posture reaches every target (within "
                                  f"{p['tolerance_m'] * 100:g} cm)"),
        }[self.kind]()
        return self.label or text


def _levels_text(levels) -> str:
    return "all disc levels" if tuple(levels) == tuple(DISC_LEVELS) else ", ".join(levels)


@dataclass(frozen=True)
class Method:
    """How the design space is searched (see the module docstring)."""

    kind: str = "optimize"
    seed: int = 0
    algorithm: str = "auto"
    prescan: int = 7
    xatol: float = 1e-3
    maxiter: int = 40
    popsize: int = 8
    polish: bool = True
    sampling: str = "grid"
    points: int = 11
    samples: int = 32
    chunk_size: int = 16
    #: Most designs one search evaluates before it stops (None: as many as its algorithm
    #: takes); set by :meth:`Study.reduced`.
    max_evaluations: int | None = None


@dataclass(frozen=True, eq=False)
class Study:
    """A parsed, validated study file."""

    name: str
    description: str
    source: str
    text: str
    population: tuple[Person, ...]
    population_note: str
    template: dict
    variables: tuple[Variable, ...]
    objective: Objective
    constraints: tuple[Constraint, ...]
    method: Method
    reduced_spec: Mapping = field(default_factory=dict)
    is_reduced: bool = False

    def variable(self, name: str) -> Variable:
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(v.name for v in self.variables)

    @property
    def task_based(self) -> bool:
        """True if the template uses posture prediction (a ``[scenario.task]`` table)."""
        return "task" in self.template or any(
            "task" in patch for v in self.variables for patch in v.when.values())

    def fill(self, design: Mapping, person: Person, refs: Mapping | None = None) -> dict:
        """The scenario data (without ``subject``) of ``design`` for ``person``."""
        return fill_template(self.template, self.variables, design,
                             refs if refs is not None else person.references())

    @property
    def eval_hash(self) -> str:
        """Hash of everything that decides one evaluation's row (template, patches,
        objective levels, constraints, package version): part of every case id."""
        from importlib import metadata

        try:
            version = metadata.version("harsim-opt")
        except metadata.PackageNotFoundError:
            version = "dev"
        payload = {"template": self.template,
                   "when": {v.name: v.when for v in self.variables},
                   "levels": list(self.objective.levels),
                   "constraints": [[c.kind, dict(c.params)] for c in self.constraints],
                   "version": version}
        return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()
                              ).hexdigest()[:16]

    def reduced(self) -> Study:
        """The study at reduced size: the ``[reduced]`` people (default: the first and the
        last person), at most :data:`REDUCED_POINTS` grid points a variable,
        :data:`REDUCED_SAMPLES` samples, and a short optimisation (coarser ``xatol``, no
        polish) unless ``[reduced]`` says otherwise. Every search, whatever its algorithm
        (shgo's local searches have no iteration limit of their own), starts no batch of
        designs after the evaluations of that differential evolution, ``popsize *
        variables * (maxiter + 1)``."""
        r = self.reduced_spec
        if "people" in r:
            by_label = {p.label: p for p in self.population}
            people = tuple(by_label.get(lbl) or parse_person(lbl, "reduced.people")
                           for lbl in r["people"])
        else:
            people = (self.population if len(self.population) <= 2
                      else (self.population[0], self.population[-1]))
        m = self.method
        method = dataclasses.replace(
            m, points=int(r.get("points", min(m.points, REDUCED_POINTS))),
            samples=int(r.get("samples", min(m.samples, REDUCED_SAMPLES))),
            maxiter=int(r.get("maxiter", min(m.maxiter, REDUCED_MAXITER))),
            popsize=int(r.get("popsize", min(m.popsize, REDUCED_POPSIZE))),
            prescan=int(r.get("prescan", min(m.prescan, REDUCED_PRESCAN))),
            xatol=float(r.get("xatol", max(m.xatol, REDUCED_XATOL))),
            polish=bool(r.get("polish", False)))
        searched = max(1, sum(v.kind != "categorical" for v in self.variables))
        method = dataclasses.replace(
            method, max_evaluations=method.popsize * searched * (method.maxiter + 1))
        variables = tuple(
            dataclasses.replace(v, points=method.points, step=None)
            if v.kind != "categorical" and len(v.grid(method.points)) > method.points else v
            for v in self.variables)
        return dataclasses.replace(self, population=people, method=method,
                                   variables=variables, is_reduced=True,
                                   population_note=self.population_note + " (reduced run: "
                                   + ", ".join(p.label for p in people) + ")")


# --------------------------------------------------------------------------- templates


def deep_merge(base: dict, patch: Mapping) -> dict:
    """``base`` updated by ``patch`` in place: tables merge, arrays of tables append,
    anything else is replaced. Returns ``base``."""
    for k, v in patch.items():
        if isinstance(v, Mapping) and isinstance(base.get(k), dict):
            deep_merge(base[k], v)
        elif (isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v)
              and isinstance(base.get(k), list)):
            base[k] = base[k] + copy.deepcopy(v)
        else:
            base[k] = copy.deepcopy(v)
    return base


def _substitute(node, values: Mapping, where: str):
    if isinstance(node, dict):
        return {k: _substitute(v, values, f"{where}.{k}") for k, v in node.items()}
    if isinstance(node, list):
        return [_substitute(v, values, f"{where}[{i}]") for i, v in enumerate(node)]
    if expr.is_expression(node):
        return expr.evaluate(node, values, where)
    return node


def fill_template(template: Mapping, variables: Sequence[Variable], design: Mapping,
                  refs: Mapping) -> dict:
    """Scenario data of one design: categorical patches merged, then every ``${...}``
    replaced by its value (``design`` by variable name, ``refs`` the ``person.*``
    values)."""
    data = copy.deepcopy(dict(template))
    for v in variables:
        if v.kind == "categorical" and v.when:
            patch = v.when.get(_value_key(design[v.name]))
            if patch:
                deep_merge(data, patch)
    values = {**refs, **{v.name: design[v.name] for v in variables}}
    return _substitute(data, values, "scenario")


def _value_key(value) -> str:
    """TOML table key of a categorical value (keys are strings)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value).lower() if isinstance(value, bool) else str(value)


def _walk_refs(node, where: str, out: list):
    if isinstance(node, dict):
        for k, v in node.items():
            _walk_refs(v, f"{where}.{k}", out)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            _walk_refs(v, f"{where}[{i}]", out)
    elif expr.is_expression(node):
        out.append((where, node, expr.references(node)))


# --------------------------------------------------------------------------- reader


class _Reader(Reader):
    """A study file's fields; adds strings, lists and spinal levels to :class:`Reader`."""

    def string(self, t: Mapping, key: str, where: str, default: str | None = None) -> str:
        v = t.get(key, default)
        if not isinstance(v, str):
            self.fail(f"{where}.{key}", v, "must be a string")
        return v

    def number_list(self, t: Mapping, key: str, where: str, default) -> list[float]:
        v = t.get(key, default)
        if (not isinstance(v, list) or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
            self.fail(f"{where}.{key}", v, "must be a list of numbers")
        return [float(x) for x in v]

    def string_list(self, t: Mapping, key: str, where: str, default) -> list[str]:
        v = t.get(key, default)
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            self.fail(f"{where}.{key}", v, "must be a list of strings")
        return list(v)

    def levels(self, t: Mapping, key: str, where: str, default,
               allowed: Sequence[str] = LEVELS) -> tuple[str, ...]:
        """Spinal level names from ``allowed`` (intradiscal pressure: the disc levels)."""
        levels = self.string_list(t, key, where, list(default))
        if not levels:
            self.fail(f"{where}.{key}", levels, "must name at least one spinal level")
        for lv in levels:
            if lv not in LEVELS:
                self.fail(f"{where}.{key}", lv, "unknown spinal level; allowed: "
                          f"{', '.join(allowed)} (upper vertebra first)")
            if lv not in allowed:
                self.fail(f"{where}.{key}", lv, "has no intervertebral disc (no pressure "
                          f"there); allowed: {', '.join(allowed)}")
        return tuple(levels)


# --------------------------------------------------------------------------- parsing


def load_study(path: str | Path) -> Study:
    """Read and validate a study file.

    Raises
    ------
    InputError
        The file is not valid TOML or a field is not allowed (file, field, line, value
        and what is allowed in the message).
    FileNotFoundError
        There is no such file.
    """
    path = Path(path)
    return parse_study(read_text(path), str(path), default_name=path.stem)


def parse_study(text: str, source: str = "<study>", *, default_name: str = "study") -> Study:
    """Parse study TOML text; ``source`` names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+)", str(exc))
        line = getattr(exc, "lineno", None) or (int(m.group(1)) if m else None)
        raise InputError("TOML", str(exc).split(" (at")[0], "must be valid TOML",
                         source=source, line=line) from None
    r = _Reader(source, text)
    r.keys(data, TOP_KEYS, "")
    head = r.table(data, "study")
    r.keys(head, STUDY_KEYS, "study")
    name = r.string(head, "name", "study", default_name)
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.\-]*", name):
        r.fail("study.name", name, "must be a file-name-like word: letters, digits, _ . -")
    description = r.string(head, "description", "study", "").strip()
    population, note = _population(r, data)
    if "scenario" not in data:
        r.fail("scenario", None, "is required: the scenario template ([scenario] with "
                                 "[scenario.posture], [[scenario.load]], ...)")
    template = r.table(data, "scenario")
    if "subject" in template:
        r.fail("scenario.subject", template["subject"],
               "not allowed in a study: the [population] supplies the subjects")
    variables = _variables(r, data)
    objective = _objective(r, r.table(data, "objective"))
    constraints = _constraints(r, data)
    method = _method(r, r.table(data, "method"), variables)
    reduced = r.table(data, "reduced")
    _reduced(r, reduced, population)
    study = Study(name, description, source, text, population, note, template, variables,
                  objective, constraints, method, reduced)
    _check_template(r, study)
    return study


def _population(r: _Reader, data: Mapping) -> tuple[tuple[Person, ...], str]:
    if "population" not in data:
        return default_population(), DEFAULT_POPULATION_NOTE
    t = r.table(data, "population")
    r.keys(t, POPULATION_KEYS, "population")
    w = "population"
    people: list[Person] = []
    grid_keys = ("sexes", "stature_percentiles", "mass_percentiles", "age_groups")
    explicit = "people" in t or "person" in t
    notes = []
    if any(k in t for k in grid_keys) or not explicit:
        sexes = r.string_list(t, "sexes", w, list(DEFAULT_SEXES))
        for i, s in enumerate(sexes):
            try:
                sexes[i] = normalise_sex(s)
            except InputError:
                r.fail(f"{w}.sexes", s, "must be 'female' or 'male'")
        ps = r.number_list(t, "stature_percentiles", w, list(DEFAULT_STATURE_PERCENTILES))
        same = t.get("mass_percentiles") == "same"
        pm = ([] if same else
              r.number_list(t, "mass_percentiles", w, list(DEFAULT_MASS_PERCENTILES)))
        ages = r.string_list(t, "age_groups", w, ["20+"])
        for key, values in (("sexes", sexes), ("stature_percentiles", ps),
                            ("mass_percentiles", [0] if same else pm), ("age_groups", ages)):
            if not values:
                r.fail(f"{w}.{key}", values, "is empty: the population needs at least one "
                                             "person")
        for key, values in (("stature_percentiles", ps), ("mass_percentiles", pm)):
            for p in values:
                try:
                    check_percentile(f"{w}.{key}", p)
                except InputError as exc:
                    r.fail(exc.field, p, exc.allowed)
        for a in ages:
            if a not in AGE_GROUPS:
                r.fail(f"{w}.age_groups", a, f"must be one of {', '.join(AGE_GROUPS)}")
        for sex, age, p in itertools.product(sexes, ages, ps):
            for m in ([p] if same else pm):
                people.append(Person.from_percentiles(sex, p, m, age))
        notes.append(f"{', '.join(sexes)} at stature percentiles "
                     f"{', '.join(f'P{p:g}' for p in ps)}, body mass "
                     + ("at the same percentile" if same else
                        "at " + ", ".join(f"P{m:g}" for m in pm))
                     + f", age group {', '.join(ages)} (NHANES 2021-2023)")
    named = r.string_list(t, "people", w, [])
    for i, lbl in enumerate(named):
        try:
            people.append(parse_person(lbl, f"{w}.people[{i}]"))
        except InputError as exc:
            r.fail(f"{w}.people", lbl, exc.allowed)
    if "people" in t:
        notes.append(f"{', '.join(named)} (stature percentiles; body mass at P50 unless "
                     "given; NHANES 2021-2023)")
    persons = t.get("person", [])
    if not isinstance(persons, list) or not all(isinstance(p, dict) for p in persons):
        r.fail(f"{w}.person", persons, "must be an array of tables ([[population.person]])")
    for i, p in enumerate(persons):
        where = f"{w}.person[{i}]"
        body = subject_from_table(r, p, where, extra=("label",))
        people.append(Person(r.string(p, "label", where, person_label(body)), body))
    if persons:
        notes.append("people given by their own measurements")
    if not people:
        r.fail(w, "[]", "is empty: give sexes and stature_percentiles, people, or "
                        "[[population.person]] tables")
    seen = set()
    for p in people:
        if p.label in seen:
            r.fail(w, p.label, "two people have the same label; give each a label")
        seen.add(p.label)
    return tuple(people), "; ".join(notes)


def _variables(r: _Reader, data: Mapping) -> tuple[Variable, ...]:
    t = r.table(data, "variables")
    out = []
    reserved = set(_reserved_columns())
    for name, spec in t.items():
        where = f"variables.{name}"
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in reserved:
            r.fail(where, name, "a variable name must be a word (letters, digits, _) and not "
                                "one of the result columns: " + ", ".join(sorted(reserved)))
        if not isinstance(spec, dict):
            r.fail(where, spec, "must be a table ([variables.NAME] with min/max or values)")
        r.keys(spec, VARIABLE_KEYS, where)
        kind = spec.get("type", "categorical" if "values" in spec else "continuous")
        if kind not in VARIABLE_TYPES:
            r.fail(f"{where}.type", kind, f"must be one of {', '.join(VARIABLE_TYPES)}")
        common = dict(unit=r.string(spec, "unit", where, ""),
                      label=r.string(spec, "label", where, ""),
                      description=r.string(spec, "description", where, ""))
        role = r.choice(spec, "role", where, ("",) + ROLES, "")
        work = tuple(r.string_list(spec, "work", where, []))
        for w in work:
            if w not in WORK_KINDS:
                r.fail(f"{where}.work", w, f"must be one of {', '.join(WORK_KINDS)}")
        if kind == "categorical":
            values = spec.get("values")
            if (not isinstance(values, list) or not values or not all(
                    isinstance(x, (str, int, float)) and not isinstance(x, bool)
                    for x in values)):
                r.fail(f"{where}.values", values, "must be a non-empty list of strings or "
                                                  "numbers")
            if len({_value_key(x) for x in values}) != len(values):
                r.fail(f"{where}.values", values, "must not repeat a value")
            for key in ("min", "max", "points", "step"):
                if key in spec:
                    r.fail(f"{where}.{key}", spec[key], "not allowed for a categorical "
                                                        "variable (it has values)")
            when = r.table(spec, "when", f"{where}.")
            keys = {_value_key(x) for x in values}
            for k, patch in when.items():
                if k not in keys:
                    r.fail(f"{where}.when.{k}", k, f"is not one of the values: "
                                                   f"{', '.join(map(str, values))}")
                if not isinstance(patch, dict):
                    r.fail(f"{where}.when.{k}", patch, "must be a table merged into the "
                                                       "scenario")
                if "subject" in patch:
                    r.fail(f"{where}.when.{k}.subject", patch["subject"],
                           "not allowed: the [population] supplies the subjects")
            value = spec.get("value")
            if value is not None and _value_key(value) not in keys:
                r.fail(f"{where}.value", value, f"must be one of the values: "
                                                f"{', '.join(map(str, values))}")
            out.append(Variable(name, kind, values=tuple(values), value=value, when=when,
                                role=role, work=work, **common))
            continue
        if "values" in spec:
            r.fail(f"{where}.values", spec["values"], f"not allowed for a {kind} variable "
                                                      "(it has min and max)")
        if "when" in spec:
            r.fail(f"{where}.when", spec["when"], "only categorical variables have when")
        integer = kind == "integer"
        lo = r.number(spec, "min", where, integer=integer)
        hi = r.number(spec, "max", where, integer=integer)
        if not hi > lo:
            r.fail(f"{where}.max", spec["max"], f"must be greater than min = {spec['min']!r}")
        points = (r.number(spec, "points", where, integer=True, minimum=2)
                  if "points" in spec else None)
        step = r.number(spec, "step", where, positive=True) if "step" in spec else None
        value = None
        if "value" in spec:
            value = r.number(spec, "value", where, integer=integer)
            if not lo <= value <= hi:
                r.fail(f"{where}.value", value, f"must lie in [min, max] = [{lo:g}, {hi:g}]")
        var = Variable(name, kind, lo, hi, points=points, step=step, value=value,
                       role=role, work=work, **common)
        if var.grid_size() > MAX_GRID:
            key = "step" if step is not None and points is None else (
                "points" if points is not None else "max")
            r.fail(f"{where}.{key}", spec.get(key), f"gives {var.grid_size()} values; at most "
                                                    f"{MAX_GRID} (a coarser step or fewer points)")
        out.append(var)
    if not out:
        r.fail("variables", None, "a study needs at least one design variable "
                                  "([variables.NAME])")
    return tuple(out)


def _objective(r: _Reader, t: Mapping) -> Objective:
    w = "objective"
    r.keys(t, OBJECTIVE_KEYS, w)
    r.choice(t, "measure", w, MEASURES, "peak_idp")
    levels = r.levels(t, "levels", w, DISC_LEVELS, DISC_LEVELS)
    default = "percentile" if "percentile" in t else "worst"
    aggregate = r.choice(t, "aggregate", w, AGGREGATES, default)
    percentile = None
    if aggregate == "percentile":
        percentile = r.number(t, "percentile", w, minimum=0, maximum=100)
    elif "percentile" in t:
        r.fail(f"{w}.percentile", t["percentile"],
               f"only with aggregate = \"percentile\" (aggregate is {aggregate!r})")
    return Objective(levels, aggregate, percentile)


def _joint(r: _Reader, t: Mapping, where: str) -> str:
    j = r.string(t, "joint", where)
    sideless = set(ARM_JOINTS) | set(LEG_JOINTS)
    if j not in JOINTS and j not in sideless:
        r.fail(f"{where}.joint", j, "unknown joint; allowed: a spinal level (L4/L5), a limb "
                                    "joint with side (shoulder_l) or without (shoulder: both "
                                    "sides)")
    return j


def _constraints(r: _Reader, data: Mapping) -> tuple[Constraint, ...]:
    items = data.get("constraint", [])
    if not isinstance(items, list) or not all(isinstance(c, dict) for c in items):
        r.fail("constraint", items, "must be an array of tables ([[constraint]])")
    out = []
    for i, c in enumerate(items):
        where = f"constraint[{i}]"
        kind = r.choice(c, "kind", where, tuple(CONSTRAINTS), None)
        allowed, required = CONSTRAINTS[kind]
        r.keys(c, ("kind", "label") + allowed, where)
        for key in required:
            if key not in c:
                r.fail(f"{where}.{key}", None, f"is required for kind = {kind!r}")
        params: dict = {}
        if "joint" in allowed:
            params["joint"] = _joint(r, c, where)
        if "levels" in allowed:
            default = ("L4/L5", "L5/S1") if kind == "max_compression" else DISC_LEVELS
            params["levels"] = r.levels(c, "levels", where, default,
                                        DISC_LEVELS if kind == "max_idp" else LEVELS)
        if "tolerance_m" in allowed:
            params["tolerance_m"] = r.number(c, "tolerance_m", where, positive=True,
                                             default=REACH_TOLERANCE_M)
        for key in ("max_Nm", "max_N", "max_MPa"):
            if key in allowed:
                default = NIOSH_COMPRESSION_DESIGN if kind == "max_compression" else None
                params[key] = r.number(c, key, where, positive=True, default=default)
        out.append(Constraint(kind, params, r.string(c, "label", where, "")))
    return tuple(out)


def _method(r: _Reader, t: Mapping, variables) -> Method:
    w = "method"
    r.keys(t, METHOD_KEYS, w)
    kind = r.choice(t, "kind", w, METHODS, "optimize")
    d = Method()
    m = Method(
        kind=kind,
        seed=r.number(t, "seed", w, default=d.seed, integer=True, minimum=0),
        algorithm=r.choice(t, "algorithm", w, ALGORITHMS, d.algorithm),
        prescan=r.number(t, "prescan", w, default=d.prescan, integer=True, minimum=3,
                         maximum=MAX_PRESCAN),
        xatol=r.number(t, "xatol", w, default=d.xatol, positive=True, maximum=0.5),
        maxiter=r.number(t, "maxiter", w, default=d.maxiter, integer=True, minimum=1),
        popsize=r.number(t, "popsize", w, default=d.popsize, integer=True, minimum=2),
        polish=r.boolean(t, "polish", w, d.polish),
        sampling=r.choice(t, "sampling", w, SAMPLINGS, d.sampling),
        points=r.number(t, "points", w, default=d.points, integer=True, minimum=2,
                        maximum=MAX_GRID),
        samples=r.number(t, "samples", w, default=d.samples, integer=True, minimum=2,
                         maximum=MAX_GRID),
        chunk_size=r.number(t, "chunk_size", w, default=d.chunk_size, integer=True,
                            minimum=1))
    continuous = [v for v in variables if v.kind == "continuous"]
    if kind == "rank":
        if not any(v.kind == "categorical" for v in variables):
            r.fail(f"{w}.kind", kind, "rank needs at least one categorical variable "
                                      "(values = [...]): its values are the alternatives")
        for v in variables:
            if v.kind != "categorical" and v.value is None:
                r.fail(f"variables.{v.name}.value", None,
                       "rank ranks the categorical alternatives: give the other variables a "
                       "fixed value")
    searched = [v for v in variables if v.kind in ("continuous", "integer")]
    if m.algorithm == "brent" and (len(continuous) != 1 or len(searched) != 1):
        r.fail(f"{w}.algorithm", m.algorithm, "brent searches one continuous variable; "
                                              "use auto, differential_evolution or shgo")
    if m.algorithm == "shgo" and any(v.kind == "integer" for v in variables):
        r.fail(f"{w}.algorithm", m.algorithm, "shgo cannot search integer variables; use "
                                              "auto or differential_evolution")
    size = 1
    for v in variables:
        if v.kind == "categorical" or (kind == "optimize" and v.kind == "integer"
                                       and not continuous):
            size *= v.grid_size()
        elif kind == "sweep" and m.sampling == "grid":
            size *= v.grid_size(m.points)
    if kind == "sweep" and m.sampling == "lhs":
        size *= m.samples
    if size > MAX_GRID:
        r.fail(f"{w}.points", m.points, f"the study would evaluate {size} designs per person; "
                                        f"at most {MAX_GRID} (use fewer points or values, or "
                                        "sampling = \"lhs\")")
    return m


def _reduced(r: _Reader, t: Mapping, population) -> None:
    r.keys(t, REDUCED_KEYS, "reduced")
    labels = r.string_list(t, "people", "reduced", [])
    known = {p.label for p in population}
    for lbl in labels:
        if lbl not in known:
            try:
                parse_person(lbl)
            except InputError:
                r.fail("reduced.people", lbl, f"is neither a person of the population "
                                              f"({', '.join(sorted(known))}) nor a label like "
                                              "'female P5'")
    if "people" in t and not labels:
        r.fail("reduced.people", labels, "is empty")
    for key in ("points", "samples", "maxiter", "popsize", "prescan"):
        if key in t:
            r.number(t, key, "reduced", integer=True,
                     minimum=3 if key == "prescan" else 2 if key != "maxiter" else 1,
                     maximum=_REDUCED_MAXIMA[key])
    if "xatol" in t:
        r.number(t, "xatol", "reduced", positive=True, maximum=0.5)
    r.boolean(t, "polish", "reduced", False)


def _reserved_columns() -> tuple[str, ...]:
    from .results import FIXED_COLUMNS

    return FIXED_COLUMNS


def _check_strategy(r: _Reader, data: Mapping, design: Mapping) -> None:
    """A task's handling strategy must be a posture-prediction preset."""
    task = data.get("task")
    if not isinstance(task, dict) or task.get("strategy") is None:
        return
    try:
        from ..posture import STRATEGIES
    except ImportError:  # posture prediction not installed: it will say so per point
        return
    names = task["strategy"] if isinstance(task["strategy"], list) else [task["strategy"]]
    for n in names:
        if n not in STRATEGIES:
            source = next((f"variables.{k}.values" for k, v in design.items() if v == n),
                          "scenario.task.strategy")
            r.fail(source, n, f"unknown handling strategy; allowed: {', '.join(STRATEGIES)}")


def _check_designs(variables: Sequence[Variable]) -> list[dict]:
    """The designs whose filled templates are checked when a study is read: every
    categorical combination if there are at most :data:`_CHECK_COMBINATIONS`, else each
    value of each categorical variable once (the others at their first value), so that
    the checks grow with the number of values, not of combinations; each with the other
    variables at their lower and at their upper bound."""
    cats = [v for v in variables if v.kind == "categorical"]
    nums = [v for v in variables if v.kind != "categorical"]
    ends = ("lower", "upper") if nums else ("lower",)
    if math.prod(len(v.values) for v in cats) <= _CHECK_COMBINATIONS:
        combos = [dict(zip([v.name for v in cats], c))
                  for c in itertools.product(*[v.values for v in cats])]
    else:
        first = {v.name: v.values[0] for v in cats}
        combos = [first] + [{**first, v.name: x} for v in cats for x in v.values[1:]]
    return [{**c, **{v.name: v.clip(getattr(v, end)) for v in nums}}
            for c in combos for end in ends]


def _check_template(r: _Reader, study: Study) -> None:
    """Every reference known, every variable used, every filled template a valid scenario
    (the designs of :func:`_check_designs`)."""
    from ..scenario import scenario_from_dict

    person = study.population[0]
    refs = person.references()
    known = set(refs) | set(study.names)
    used: set[str] = set()
    found: list = []
    _walk_refs(study.template, "scenario", found)
    for v in study.variables:
        for key, patch in v.when.items():
            _walk_refs(patch, f"variables.{v.name}.when.{key}", found)
    for where, text, names in found:
        for n in names:
            if n not in known:
                r.fail(where, text, f"unknown reference ${{{n}}}; variables: "
                                    f"{', '.join(study.names)}; person.*: "
                                    f"{', '.join(sorted(k[7:] for k in refs))}")
            used.add(n)
    for v in study.variables:
        if v.name not in used and not (v.kind == "categorical" and v.when):
            r.fail(f"variables.{v.name}", v.name, "is not used: reference it in [scenario] as "
                                                  f"\"${{{v.name}}}\" (or give it when "
                                                  "tables)")
    subject = {"sex": person.sex, "stature_m": person.stature_m, "mass_kg": person.mass_kg}
    for design in _check_designs(study.variables):
        try:
            data = study.fill(design, person, refs)
            scenario_from_dict({**data, "subject": subject})
            _check_strategy(r, data, design)
        except InputError as exc:
            if exc.source == r.source:
                raise
            name = exc.field if exc.field.startswith(("scenario", "variables")) \
                else f"scenario.{exc.field}"
            at = ", ".join(f"{k} = {v!r}" for k, v in design.items())
            r.fail(name, exc.value, f"{exc.allowed} (with {at})")
        except HarsimError as exc:
            r.fail("scenario", None, f"{exc}")
