"""Population studies: study files, design variables, objectives, the optimiser, sweeps,
executors and results.

Public API::

    from harsim_opt.study import load_study, run_study
    study = load_study("studies/workstation_height.toml")
    result = run_study(study, executor="process", results_path="reports/workstation_height")
    result.best             # {'table_height': 0.93, 'objective_MPa': 0.71, ...}
    result.per_person       # every person's own best design
    result.table            # every evaluation (pandas DataFrame)
    result.sensitivity      # objective range and slope along each variable

See :mod:`harsim_opt.study.parse` for the file format, :mod:`harsim_opt.study.runner` for
the methods and :mod:`harsim_opt.study.results` for the table's columns.
"""

from .executors import EXECUTORS, Executor, make_executor
from .model import Constraint, Method, Objective, Study, Variable
from .parse import load_study, parse_study
from .people import Person, default_population, parse_person
from .results import StudyResult, derive, read_table, write_table
from .runner import run_study, sweep_designs

__all__ = [
    "EXECUTORS", "Constraint", "Executor", "Method", "Objective", "Person", "Study",
    "StudyResult", "Variable", "default_population", "derive", "load_study",
    "make_executor", "parse_person", "parse_study", "read_table", "run_study",
    "sweep_designs", "write_table",
]
