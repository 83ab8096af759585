"""harsim_opt: whole-body postural loading (HARSIM rebuilt) and workplace optimisation.

The Python API mirrors the ``harsim-opt`` command:

* ``Subject`` (anthropometry) and ``build_skeleton`` (the kinematic model) — ``subject``;
* ``evaluate`` (joint loads and IDP of postures), ``load_scenario`` and
  ``evaluate_scenario`` — ``evaluate``;
* ``predict_posture`` (task-driven posture prediction);
* ``load_study`` and ``run_study`` — ``run`` (``write_study_report`` its page);
  ``run_validation`` — ``validate`` (``write_validation_report``).

Names are imported on first use, except ``evaluate``, which shares its name with its
module and is bound here so that ``harsim_opt.evaluate`` is always the function.
"""

from __future__ import annotations

import importlib

from .evaluate import evaluate  # noqa: F401  (bound here: see the docstring)

__version__ = "0.1.0"

_API = {
    "Subject": "harsim_opt.anthropometry",
    "build_skeleton": "harsim_opt.body",
    "Evaluation": "harsim_opt.evaluate",
    "PointLoad": "harsim_opt.loads.model",
    "Support": "harsim_opt.loads.model",
    "load_scenario": "harsim_opt.scenario",
    "evaluate_scenario": "harsim_opt.scenario",
    "predict_posture": "harsim_opt.posture",
    "load_study": "harsim_opt.study",
    "run_study": "harsim_opt.study",
    "run_validation": "harsim_opt.validation.run",
    "write_study_report": "harsim_opt.report",
    "write_validation_report": "harsim_opt.validation.report",
}

__all__ = sorted([*_API, "evaluate"])


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'harsim_opt' has no attribute {name!r}")
