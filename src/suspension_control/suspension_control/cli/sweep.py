"""``sweep``: a Monte Carlo or design sweep on the sweep engine, its results and report (docs/sweeps.md).

::

    ros2 run suspension_control sweep config/sweeps/monte_carlo_small.yaml --output out/sweep_small
    ros2 run suspension_control sweep CONFIG --scheduler tcp://HOST:8786     # on an existing Dask cluster

The sweep file's ``sweep:`` block has ``kind: monte_carlo`` (:mod:`suspension_control.sweeps.monte_carlo`)
or ``kind: design`` (:mod:`suspension_control.sweeps.design_sweep`). ``--output DIR`` gets
``results.parquet`` (one row per task, a ``task_id`` column; a second run with the same folder
computes only the tasks it lacks) and ``report.md`` with its figures.

Exit status (src/suspension_core/suspension_core/cli.py): 0 every task done and the report written;
2 bad input, nothing done (the sweep file, an option, the output folder or one another sweep wrote,
an unreachable scheduler); 1 the sweep ran but a task failed (each is recorded with its error and
listed in the report), did not finish (cancelled, lost to the cluster: a new run computes it) or an
output could not be written.
"""
from __future__ import annotations

import argparse
import functools
import sys
from pathlib import Path
from typing import Any, Sequence

from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_input_file, check_output_dir,
                                 print_error)
from suspension_core.errors import ConfigError

PROG = "sweep"
RESULTS_FILE = "results.parquet"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    parser.add_argument("config", help="sweep file (YAML, a sweep: block)")
    parser.add_argument("--output", default=None, help="output folder (default out/sweeps/<config name>)")
    parser.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT "
                        "(default: an embedded cluster on this machine)")
    parser.add_argument("--workers", type=int, default=None, help="embedded cluster: worker processes "
                        "(default: one per core)")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def load_sweep(path: str | Path) -> tuple[str, Any, list[dict[str, Any]], Any, str]:
    """The sweep of a sweep file: ``(kind, sweep, tasks, task function, fingerprint)``.

    The fingerprint (:func:`~suspension_control.sweeps.engine.sweep_fingerprint`) covers the checked
    ``sweep:`` block and the contents of every file the sweep reads (vehicle, controller, params and
    design files), so that a resumed output is refused when any of them changed. ConfigError naming
    the file and the field.
    """
    from suspension_control.sweeps.engine import sweep_fingerprint
    from suspension_control.sweeps.design_sweep import evaluate_design_task, load_design_sweep
    from suspension_control.sweeps.monte_carlo import evaluate_task, load_monte_carlo, load_sweep_block
    from suspension_core.fields import MappingFields

    block, source, base = load_sweep_block(path)
    kind = MappingFields(block, source, "sweep").choice("kind", ("monte_carlo", "design"))
    if kind == "monte_carlo":
        sweep = load_monte_carlo(block, source, base)
        function = functools.partial(evaluate_task, sweep)
    else:
        sweep = load_design_sweep(block, source, base)
        function = functools.partial(evaluate_design_task, sweep)
    return kind, sweep, sweep.tasks(), function, sweep_fingerprint(dict(block), sweep.files())


def rows_of(columns: dict[str, Any]) -> list[dict[str, Any]]:
    """:func:`~suspension_control.sweeps.engine.load_results`'s columns as one mapping per task."""
    names = list(columns)
    count = len(columns["task_id"])
    return [{name: columns[name][i] for name in names} for i in range(count)]


def main(args: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 done, 2 bad input, 1 a failed task or write)."""
    opts = build_parser().parse_args(args)
    from suspension_control.sweeps import engine

    try:
        if opts.workers is not None and opts.workers < 1:
            raise UsageError(f"--workers: must be >= 1, got {opts.workers}")
        if opts.scheduler is not None and opts.workers is not None:
            raise UsageError("--workers: sizes the embedded cluster, not one given by --scheduler")
        config = check_input_file(opts.config, "sweep file")
        kind, sweep, tasks, function, fingerprint = load_sweep(config)
        out = check_output_dir(opts.output or Path("out/sweeps") / config.stem)
    except (UsageError, ConfigError, engine.SweepError) as exc:
        print_error(PROG, exc)
        return EXIT_USAGE
    command = " ".join(["ros2 run suspension_control sweep", str(opts.config)]
                       + ([f"--output {opts.output}"] if opts.output else []))
    try:
        run = engine.run_sweep(tasks, function, out / RESULTS_FILE, scheduler=opts.scheduler,
                               workers=opts.workers, progress=not opts.quiet, label=f"{kind} {config.stem}",
                               fingerprint=fingerprint)
        rows = rows_of(engine.load_results(out / RESULTS_FILE))
    except engine.SweepIncomplete as exc:   # started: a task did not finish or a record was not written
        print_error(PROG, exc)
        return EXIT_FAILURE
    except engine.SweepError as exc:   # an unreachable scheduler, another sweep's output: nothing done
        print_error(PROG, exc)
        return EXIT_USAGE
    except OSError as exc:   # the output folder failing under the run (os.replace of a part, a full disk)
        print_error(PROG, f"output folder {out}: {exc.strerror or exc}"
                    + (f" ({Path(exc.filename).name})" if exc.filename else ""))
        return EXIT_FAILURE
    from suspension_control.sweeps.report import failed, write_design_report, write_monte_carlo_report

    try:
        if kind == "monte_carlo":
            written = write_monte_carlo_report(out, rows, sweep, command)
        else:
            written = write_design_report(out, rows, list(sweep.axes), command, sweep.design_file)
    except OSError as exc:
        print_error(PROG, f"output folder {out}: cannot write {Path(exc.filename or out).name}: {exc.strerror or exc}")
        return EXIT_FAILURE
    failures = [r for r in rows if failed(r)]
    print(f"sweep: {run.total} tasks ({run.computed} computed, {run.skipped} already recorded) in "
          f"{out / RESULTS_FILE}, {run.elapsed_s:.1f} s, report {written[0]}"
          + (f", {len(failures)} failed" if failures else ""))
    if failures:
        print_error(PROG, f"{len(failures)} of {len(rows)} tasks failed, the first {failures[0]['task_id']}: "
                          f"{failures[0]['error']} (every one in {written[0]})")
        return EXIT_FAILURE
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
