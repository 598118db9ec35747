"""Run experiment files: results.csv (streamed), run.json (provenance, status, real-time
factor) and figures in each run directory, optionally a report of them all. Every file is
validated, and every run directory checked, before the first runs: a directory that holds
another run is refused unless --force (which first removes that run's files: results.csv,
run.json and its PNGs, nothing else). A run's figures are drawn in a forked process while the
next run steps (and the report's, one process per run); all are waited for before the report
line and the exit. A figure that cannot be drawn is one line (``error: figures of DIR: …``)
and does not stop the other runs or the report. Exit code 0 complete (or stopped by a block),
1 a run failed (or its figures, by an error in the drawing), 2 bad input or an output that
cannot be written (a figure's too), 130 / 143 interrupted by SIGINT / SIGTERM
(docs/run_files.md)."""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
from pathlib import Path

from cdrm_cosim.running.background import Background
from cdrm_cosim.running.collector import freeze_for_forks, paused
from cdrm_cosim.commands._experiment_args import add_experiment_arguments, load_from_arguments
from cdrm_cosim.errors import UsageError
from cdrm_cosim.running.limits import resolve_limits
from cdrm_cosim.running.parallel_parts import parse_jobs
from cdrm_cosim.running.runner import check_columns, prepare_run_directory, remove_files, run_directory, run_experiment
from cdrm_cosim.loading.start_note import note_if_slow

NAME = "run"
HELP = "run an experiment file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_experiment_arguments(parser)
    parser.add_argument("--out", type=Path, help="run directory (default runs/<experiment name>); with several "
                                                 "experiments, the directory that holds one run directory each")
    parser.add_argument("--report", type=Path, metavar="REPORT.md", help="then write a report of the runs (cdrm-cosim report)")
    parser.add_argument("--no-figures", action="store_true", help="skip the runs' PNG figures (a --report still draws its own)")
    parser.add_argument("--force", action="store_true",
                        help="replace a previous run in the run directory (its results.csv, run.json and PNGs)")
    parser.add_argument("--jobs", default="auto", metavar="N|auto",
                        help="step an experiment's independent parts (the loops of a comparison) in up to N "
                             "processes; auto (default): one per part, at most one per usable CPU; 1: serially. "
                             "The files are the same either way")
    parser.add_argument("--realtime", type=float, nargs="?", const=1.0, default=None, metavar="FACTOR",
                        help="pace simulated time at FACTOR x wall time (default 1), tick by tick, every part in "
                             "this process; run.json's realtime records the overruns (ticks that ended late), "
                             "the lateness p50/p99/max and the achieved factor, the progress line shows them")


def command_line(args: argparse.Namespace) -> list[str]:
    """The command line of this run, for run.json: ``args.argv`` when the caller set it, else
    ``sys.argv`` when it is what ``args`` was parsed from (``cdrm-cosim run …``), else the
    equivalent command rebuilt from ``args`` (``cli.main([...])`` called in-process)."""
    given = getattr(args, "argv", None)
    if given:
        return [str(a) for a in given]
    parser = argparse.ArgumentParser(add_help=False)
    add_arguments(parser)
    argv = [str(a) for a in sys.argv]
    if argv[1:2] == [NAME]:
        try:
            with contextlib.redirect_stderr(io.StringIO()):
                parsed = parser.parse_args(argv[2:])
        except SystemExit:
            parsed = None
        if parsed is not None and all(getattr(args, key, None) == value for key, value in vars(parsed).items()):
            return argv
    rebuilt = ["cdrm-cosim", NAME, *map(str, args.experiments)]
    if args.fidelity is not None:
        rebuilt += ["--fidelity", args.fidelity]
    for override in args.overrides:
        rebuilt += ["--set", override]
    for flag, value in (("--out", args.out), ("--report", args.report)):
        if value is not None:
            rebuilt += [flag, str(value)]
    rebuilt += [flag for flag, on in (("--no-figures", args.no_figures), ("--force", args.force),
                                      ("--fmu-form", args.fmu_forms)) if on]
    if args.jobs != "auto":
        rebuilt += ["--jobs", str(args.jobs)]
    if args.realtime is not None:
        rebuilt += ["--realtime", str(args.realtime)]
    return rebuilt


def run(args: argparse.Namespace) -> int:
    jobs = parse_jobs(args.jobs)
    if args.realtime is not None and not args.realtime > 0:
        raise UsageError(f"--realtime: the factor must be > 0, got {args.realtime:g}")
    with Background() as figures:  # a run's figures are drawn while the next run steps
        return _run(args, jobs, figures)


def plot_run(out_dir: Path) -> list[Path]:
    """A run's figures (:func:`cdrm_cosim.reporting.figures.plot_run`)."""
    from cdrm_cosim.reporting.figures import plot_run as plot

    return plot(out_dir)


#: said on a terminal when loading takes more than a moment (a cold first run)
PREPARING = ("preparing the run: building plant FMUs and compiling kernels where this machine has not yet "
             "(the first run takes up to a minute; later runs reuse them)")


def _run(args: argparse.Namespace, jobs: int | None, figures: Background) -> int:
    with paused(), note_if_slow(PREPARING):  # loading: no collections while the experiments' objects pile up
        plan = _plan(args)
        freeze_for_forks()  # then collected once; the parts' and the figures' processes scan only their own
    exit_code, run_dirs = 0, []
    for experiment, out_dir, previous in plan:
        remove_files(previous)
        outcome = run_experiment(experiment, out_dir, argv=command_line(args), jobs=jobs, realtime=args.realtime)
        run_dirs.append(out_dir)
        if not args.no_figures and outcome.rows:
            # beside a later run's stepping at a lower priority, so that the stepping keeps its pace
            figures.submit(str(out_dir), plot_run, out_dir, nice=10 if out_dir != plan[-1][1] else 0)
        line = f"{outcome.status}: {outcome.rows} rows in {out_dir / 'results.csv'}"
        if outcome.reason:
            line += f" — {outcome.reason}"
        print(line, file=sys.stderr if outcome.status not in ("complete", "stopped") else sys.stdout)
        exit_code = max(exit_code, outcome.exit_code)
        if outcome.status == "interrupted":
            return outcome.exit_code
    report = None
    try:
        if args.report:
            from cdrm_cosim.reporting.report import write_report

            report = write_report(run_dirs, args.report, parallel=True)
    except Exception:
        _wait_for(figures)  # the runs' figures are finished (and their errors said) before the report's error
        raise
    exit_code = max(exit_code, _wait_for(figures))
    if report is not None:
        print(f"report: {report}")
    return exit_code


def _plan(args: argparse.Namespace) -> list[tuple]:
    """Every experiment loaded and checked, its run directory checked and the files of a
    previous run there listed (to remove with --force): (experiment, run directory, files)."""
    if args.report or not args.no_figures:  # matplotlib and pandas (~0.6 s) only for a command that draws,
        import cdrm_cosim.reporting.report  # noqa: F401 - and before the runs, not between them
    experiments = load_from_arguments(args)
    several = len(experiments) > 1
    plan, seen = [], {}
    for experiment in experiments:  # every check before anything runs or is removed
        resolve_limits(experiment)
        check_columns(experiment)
        name = experiment.spec.experiment.name
        out_dir = run_directory(args.out, name, several)
        key = out_dir.resolve()
        if key in seen:
            raise UsageError(f"experiments {seen[key]} and {experiment.path} are both named {name!r}: "
                             f"their runs would share {out_dir}")
        seen[key] = experiment.path
        plan.append((experiment, out_dir, prepare_run_directory(experiment, out_dir, not args.no_figures, args.force)))
    if args.report:
        from cdrm_cosim.reporting.report import check_report_target

        check_report_target(args.report, "--report")
    return plan


def _wait_for(figures: Background) -> int:
    """Wait for the runs' figures; one line per run whose figures failed; the worst exit code."""
    code = 0
    for drawn in figures.wait():
        if drawn.error is not None:
            print(f"error: figures of {drawn.label}: {drawn.error}", file=sys.stderr)
        code = max(code, drawn.exit_code)
    return code
