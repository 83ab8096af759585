"""harsim_opt: whole-body postural loading (HARSIM rebuilt) and workplace optimisation.

The Python API mirrors the ``harsim-opt`` command:

* ``Subject`` (anthropometry), ``build_skeleton`` (the kinematic model) and
  ``describe_subject`` — ``subject``;
* ``evaluate`` (joint loads and IDP of postures), ``load_scenario`` /
  ``parse_scenario`` / ``scenario_from_dict`` and ``evaluate_scenario`` (its
  ``pressure_model=`` is ``--pressure-model``), ``write_evaluation_report`` (``--report``)
  — ``evaluate``; ``scenario_posture`` turns a scenario's angles into a posture ``q``;
* ``predict_posture`` (task-driven posture prediction) with ``Task``, ``HandTarget``,
  ``Hold``, ``Rest`` and the workplace (``Workplace``, ``Table``, ``Seat``, ``Shelf``,
  ``Crate``);
* ``load_study`` / ``parse_study`` and ``run_study`` — ``run`` (``write_study_report``
  its page; ``read_table`` and ``derive`` rebuild a ``StudyResult`` from saved rows);
  ``run_validation`` — ``validate`` (``write_validation_report``);
* ``HarsimError`` and ``InputError``: what a bad input raises (the CLI's exit status 2).

Names are imported on first use, except ``evaluate``, which shares its name with its
module and is bound here so that ``harsim_opt.evaluate`` is always the function.
"""

from __future__ import annotations

import importlib

from .evaluate import evaluate  # noqa: F401  (bound here: see the docstring)

__version__ = "0.1.0"

_API = {
    **dict.fromkeys(("Subject",), "harsim_opt.anthropometry"),
    **dict.fromkeys(("build_skeleton",), "harsim_opt.body"),
    **dict.fromkeys(("describe_subject",), "harsim_opt.describe"),
    **dict.fromkeys(("Evaluation",), "harsim_opt.evaluate"),
    **dict.fromkeys(("PointLoad", "Support"), "harsim_opt.loads.model"),
    **dict.fromkeys(("Scenario", "load_scenario", "parse_scenario", "scenario_from_dict",
                     "evaluate_scenario", "scenario_posture"), "harsim_opt.scenario"),
    **dict.fromkeys(("write_evaluation_report",), "harsim_opt.report.evaluation"),
    **dict.fromkeys(("predict_posture", "Task", "HandTarget", "Hold", "Rest"),
                    "harsim_opt.posture"),
    **dict.fromkeys(("Workplace", "Table", "Seat", "Shelf", "Crate"),
                    "harsim_opt.environment"),
    **dict.fromkeys(("Study", "StudyResult", "load_study", "parse_study", "run_study",
                     "read_table", "derive"), "harsim_opt.study"),
    **dict.fromkeys(("write_study_report",), "harsim_opt.report"),
    **dict.fromkeys(("run_validation",), "harsim_opt.validation.run"),
    **dict.fromkeys(("write_validation_report",), "harsim_opt.validation.report"),
    **dict.fromkeys(("HarsimError", "InputError"), "harsim_opt.errors"),
}

__all__ = sorted([*_API, "evaluate"])


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'harsim_opt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
