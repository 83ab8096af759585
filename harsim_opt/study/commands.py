"""The ``harsim-opt run`` and ``harsim-opt new`` sub-commands (argparse).

``harsim-opt run STUDY.toml [--out reports/NAME.html] [--json] [--quiet]
[--executor auto|local|process|dask] [--workers N] [--scheduler ADDRESS] [--reduced]
[--fresh]`` runs a study, writes its HTML report (default ``reports/<study name>.html``,
``reports/<study name>-reduced.html`` for ``--reduced``) with the CSV and Parquet tables
beside it, and prints a summary (or, with ``--json``, an object with ``best`` and
``per_person``). Exit status 0 when a feasible design was found, 1 when none was, 2 for
bad input (raised as :class:`~harsim_opt.errors.HarsimError`, turned into one line by
the CLI), 130 when interrupted (the finished chunks are kept: run again to resume).

``harsim-opt new`` asks what the task is, who the population is and which variables and
ranges to use, writes a commented study file and runs it. Every question has a flag
(``--task``, ``--population``, ``--variable NAME=MIN:MAX`` or ``NAME=A,B``, ``--method``,
``--name``, ``--out-study``, ``--no-run``); without a terminal, missing answers take their
defaults and the command says so.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..errors import InputError

EXIT_OK, EXIT_NO_DESIGN, EXIT_INTERRUPTED = 0, 1, 130


# --------------------------------------------------------------------------- run


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="HTML",
                   help="report file (default reports/<study name>.html); the CSV and "
                        "Parquet tables are written beside it")
    p.add_argument("--json", action="store_true",
                   help="print the results as JSON (best, per_person, sensitivity, ...)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--executor", default="auto",
                   help="auto (default: a process pool for sweeps with several chunks), "
                        "local, process or dask")
    p.add_argument("--workers", type=int, help="worker processes (default: the CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler address (with --executor dask; default: a "
                        "LocalCluster)")
    p.add_argument("--reduced", action="store_true",
                   help="a quick run with fewer people and points (the study's [reduced])")
    p.add_argument("--fresh", action="store_true",
                   help="recompute everything instead of reusing earlier results")


def configure_run(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``harsim-opt run``."""
    parser.add_argument("study", help="study file (TOML), e.g. studies/workstation_height.toml")
    _add_run_options(parser)


def _paths(study, out: str | None, reduced: bool) -> tuple[Path, Path]:
    if out:
        html = Path(out)
        if html.suffix.lower() not in (".html", ".htm"):
            raise InputError("--out", out, "must be an .html file name")
    else:
        html = Path("reports") / f"{study.name}{'-reduced' if reduced else ''}.html"
    return html, html.with_suffix("")


def run_and_report(study, args) -> int:
    """Run a parsed study with the run options of ``args``; print and write the report."""
    from ..report.study import summary, write_study_report
    from .runner import run_study

    html, stem = _paths(study, args.out, args.reduced)
    try:
        result = run_study(study, executor=args.executor, workers=args.workers,
                           address=args.scheduler, reduced=args.reduced,
                           results_path=stem, fresh=args.fresh,
                           progress=not args.quiet)
    except KeyboardInterrupt:
        print(f"harsim-opt run: interrupted; finished chunks are kept in {stem}.parts: run "
              "the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.info["reused"] and not args.quiet:
        print(f"harsim-opt run: reused {result.info['reused']} earlier results; --fresh to "
              "recompute", file=sys.stderr)
    write_study_report(result, html)
    result.paths["report"] = html
    if args.json:
        print(json.dumps(result.to_json(), indent=2, default=str))
    elif not args.quiet:
        print("\n".join(summary(result)))
        print(f"report: {html}\ntables: {result.paths['csv']}, {result.paths['parquet']}")
    if result.best is None:
        reasons = result.failures()
        why = reasons["reason"].iloc[0] if len(reasons) else "every design violates a constraint"
        print(f"harsim-opt run: no feasible design for the whole population ({why})",
              file=sys.stderr)
        return EXIT_NO_DESIGN
    return EXIT_OK


def cmd_run(args: argparse.Namespace) -> int:
    """``harsim-opt run``: returns the exit status."""
    from .parse import load_study

    return run_and_report(load_study(args.study), args)


# --------------------------------------------------------------------------- new


def configure_new(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``harsim-opt new`` (each answers one of its questions)."""
    from .templates import TASKS

    parser.add_argument("--task", help=f"what the study is about: {', '.join(TASKS)}")
    parser.add_argument("--population", help='who: "default" (female P5, P50, P95 and male '
                                             'P5, P50, P95) or a list such as "female P5, '
                                             'male P95"')
    parser.add_argument("--variable", action="append", metavar="NAME=MIN:MAX",
                        help="a variable's range (NAME=MIN:MAX) or values (NAME=A,B); "
                             "repeatable; the others keep their defaults")
    parser.add_argument("--method", help="optimize, sweep or rank (default: the task's)")
    parser.add_argument("--name", help="study name (default: the --out-study file name, or "
                                       "the task)")
    parser.add_argument("--out-study", metavar="TOML",
                        help="where to write the study (default studies/<name>.toml)")
    parser.add_argument("--force", action="store_true", help="overwrite an existing file")
    parser.add_argument("--no-run", action="store_true", help="write the study, do not run it")
    _add_run_options(parser)


class _Asker:
    """Answers from flags, else from the terminal, else defaults (said on stderr)."""

    def __init__(self, interactive: bool):
        self.interactive = interactive
        self.defaulted: list[str] = []

    def ask(self, given, question: str, default: str, what: str) -> str:
        if given is not None:
            return given
        if self.interactive:
            answer = input(f"{question} [{default}]: ").strip()
            return answer or default
        self.defaulted.append(f"{what} = {default}")
        return default


def _people(text: str) -> list[str] | None:
    from .people import parse_person

    if text.strip().lower() in ("", "default"):
        return None
    labels = [s.strip() for s in text.split(",") if s.strip()]
    if not labels:
        raise InputError("--population", text, 'give people such as "female P5, male P95"')
    return [parse_person(s, "--population").label for s in labels]


def cmd_new(args: argparse.Namespace) -> int:
    """``harsim-opt new``: the guided study. Returns the exit status."""
    from .parse import parse_study
    from .templates import DEFAULT_TASK, TASKS, parse_variable_option, render_study

    interactive = sys.stdin is not None and sys.stdin.isatty()
    a = _Asker(interactive)
    if interactive and args.task is None:
        print("What is the task?")
        for key, t in TASKS.items():
            print(f"  {key:22s} {t.question}")
    task_key = a.ask(args.task, "task", DEFAULT_TASK, "--task").strip()
    if task_key not in TASKS:
        raise InputError("--task", task_key, f"must be one of {', '.join(TASKS)}")
    task = TASKS[task_key]
    people = _people(a.ask(args.population,
                           "who is the population (default, or e.g. \"female P5, male P95\")",
                           "default", "--population"))
    overrides = {}
    for text in args.variable or []:
        name, spec = parse_variable_option(text, task)
        overrides[name] = spec
    for v in task.variables:
        if v.name in overrides or args.variable:
            continue
        if v.range is not None:
            default = f"{v.range[0]:g}:{v.range[1]:g}"
            prompt = f"{v.comment}: range MIN:MAX in {v.unit}"
        else:
            default = ",".join(v.values)
            prompt = f"{v.comment}: values"
        answer = a.ask(None, prompt, default, f"--variable {v.name}") if interactive else None
        if answer is None:
            a.defaulted.append(f"--variable {v.name}={default}")
            continue
        overrides[v.name] = parse_variable_option(f"{v.name}={answer}", task)[1]
    name = args.name or (Path(args.out_study).stem if args.out_study
                         else task_key.replace("-", "_"))
    path = Path(args.out_study) if args.out_study else Path("studies") / f"{name}.toml"
    if path.suffix != ".toml":
        raise InputError("--out-study", str(path), "must be a .toml file name")
    text = render_study(task_key, name=name, path=str(path), people=people,
                        variables=overrides, method=args.method)
    study = parse_study(text, str(path), default_name=name)  # a template bug shows here
    if path.exists() and not args.force:
        if interactive:
            if a.ask(None, f"{path} exists; overwrite? (y/n)", "n", "").lower() != "y":
                print("nothing written")
                return EXIT_OK
        else:
            raise InputError("--out-study", str(path), "exists; use --force to overwrite it")
    if a.defaulted:
        print("harsim-opt new: no terminal: using the defaults "
              + ", ".join(a.defaulted), file=sys.stderr)
    from ..report.io import write_atomic

    write_atomic(path, text)
    if not args.quiet and not args.json:
        print(f"wrote {path}")
    run = not args.no_run
    if interactive and not args.no_run:
        run = a.ask(None, "run it now? (y/n)", "y", "").lower().startswith("y")
    if not run:
        if not args.quiet and not args.json:
            print(f"run it with: harsim-opt run {path}")
        return EXIT_OK
    return run_and_report(study, args)
