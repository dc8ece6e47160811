"""``ros2 run suspension_control analyze a.mcap [b.mcap ...]``: compare recorded runs.

Quarter-car bags, or full-vehicle bags (told apart by their ChassisState topic): then the
chassis KPIs, each corner's KPIs and figures (chassis_kpis.csv, corner_kpis.csv, <corner>/).
One comparison holds one kind: a quarter car and a full vehicle are refused together.
Checks every run's integrity (sequence gaps, duplicates, backward jumps, lockstep
timeouts, unanswered or repeated commands, foreign publishers), writes PNG figures,
kpis.csv, kpis.md, integrity.csv, report.md and report.html into ``--output`` and prints the KPI and
integrity tables. ``--window T0:T1`` takes the KPIs over ``T0 <= t <= T1`` seconds only
(either side may be left out: ``0:9``, ``10:``, ``:5``).

The actuator (docs/recording-analysis.md, "Actuator and semi-active damper"): the power drawn,
the energy and, with ``--speed`` (the scenario's speed [m/s]; the bag does not record it), the
energy per km, in actuator.csv and a table; a semi-active run (a damper level recorded) is
checked for forces that are not dissipative and, with ``--damper-file`` (the plant's damper map;
the bag does not record it either), for forces outside the map.

Exit status (src/suspension_core/suspension_core/cli.py): 0 every bag analysed and every
run complete; 1 a run is incomplete (one line per run on stderr naming the bag and what
was lost; ``--allow-incomplete`` makes these warnings and exits 0), a semi-active run applied a
force that is not dissipative or outside the damper's map (one line per run naming the bag and
the worst sample), some bags could not be analysed (the others are), or the report could not be
written; 2 bad input, nothing done (a bag missing, unreadable or not MCAP, an output folder that
cannot be written, a bad option or damper file, or no bag could be analysed).
"""
from __future__ import annotations

import argparse
import math
import sys
import warnings
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Sequence

from suspension_control.analysis.kpis import Window, check_window
from suspension_control.recording.reader import MAGIC
from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_input_file, check_output_dir,
                                 print_error)

if TYPE_CHECKING:
    from suspension_core.damper import DamperMap

PROG = "analyze"


def parse_window(text: str) -> Window:
    """``"T0:T1"`` [s] to ``(t0, t1)``; an empty side is None (open), e.g. ``"10:"`` -> ``(10.0, None)``.

    Raises
    ------
    argparse.ArgumentTypeError
        No colon, a side that is not a finite number, or ``t0 > t1``.
    """
    if text.count(":") != 1:
        raise argparse.ArgumentTypeError(f"expected T0:T1 in seconds (either side optional), got {text!r}")
    bounds: list[float | None] = []
    for side in text.split(":"):
        try:
            bounds.append(float(side) if side.strip() else None)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{side!r} in {text!r} is not a number of seconds") from None
    try:
        return check_window((bounds[0], bounds[1]))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def build_parser() -> argparse.ArgumentParser:
    """The command-line options."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
    parser.add_argument("bags", nargs="+", help="MCAP files of the runs to compare")
    parser.add_argument("--output", "-o", default="analysis", help="output folder (default: ./analysis)")
    parser.add_argument("--labels", nargs="+", help="one label per bag (default: strategy or file name)")
    parser.add_argument("--step-time", type=float, default=None,
                        help="time of the road step [s] (default: detected from the road height)")
    parser.add_argument("--settling-fraction", type=float, default=0.05,
                        help="settling band as a fraction of the step (default 0.05)")
    parser.add_argument("--window", type=parse_window, default=None, metavar="T0:T1",
                        help="KPIs over T0 <= t <= T1 seconds only, either side optional (e.g. 0:9, 10:); "
                             "figures show the whole runs")
    parser.add_argument("--no-figures", action="store_true", help="tables only")
    parser.add_argument("--expect-duration", type=float, default=None, metavar="SECONDS",
                        help="each run should reach this simulation time; one that ends earlier is incomplete")
    parser.add_argument("--damper-file", metavar="FILE",
                        help="the plant's semi-active damper map (semi_active_damper: block, e.g. "
                             "config/vehicle/semi_active_damper.yaml): the semi-active runs' forces are checked "
                             "against it (default: dissipativity only)")
    parser.add_argument("--speed", type=float, default=None, metavar="M/S",
                        help="the car's speed [m/s] (the scenario's road speed): the distance of the energy per km")
    parser.add_argument("--allow-incomplete", action="store_true",
                        help="report incomplete runs as warnings and exit 0 (default: exit 1)")
    return parser


def check_bag_file(path: str) -> Path:
    """Refuse a bag that is missing, not a regular readable file, empty or not MCAP (:class:`UsageError`)."""
    target = check_input_file(path, "bag")
    try:
        with open(target, "rb") as handle:
            head = handle.read(len(MAGIC))
    except OSError as exc:
        raise UsageError(f"bag {target}: cannot read: {exc.strerror or exc}") from None
    if not head:
        raise UsageError(f"bag {target}: file is empty")
    if head != MAGIC:
        raise UsageError(f"bag {target}: not an MCAP file (bad magic)")
    return target


def check_arguments(args: argparse.Namespace) -> None:
    """Every refusal that needs no bag read (:class:`UsageError`), bags and output folder last."""
    if args.labels and len(args.labels) != len(args.bags):
        raise UsageError(f"--labels: {len(args.labels)} labels for {len(args.bags)} bags")
    if not 0.0 < args.settling_fraction < 1.0:
        raise UsageError(f"--settling-fraction: must be in (0, 1), got {args.settling_fraction:g}")
    if args.expect_duration is not None and not (math.isfinite(args.expect_duration) and args.expect_duration > 0):
        raise UsageError(f"--expect-duration: must be a positive number of seconds, got {args.expect_duration:g}")
    if args.speed is not None and not (math.isfinite(args.speed) and args.speed > 0):
        raise UsageError(f"--speed: must be a positive speed in m/s, got {args.speed:g}")
    if args.damper_file is not None:
        args.damper = load_damper(args.damper_file)
    for bag in args.bags:
        check_bag_file(bag)
    check_output_dir(args.output)


def load_damper(path: str) -> "DamperMap":
    """The damper map of ``--damper-file`` (:class:`UsageError` naming the file and field)."""
    from suspension_core.damper import load_damper_map
    from suspension_core.errors import ConfigError
    from suspension_core.paths import resolve_path

    try:
        damper = load_damper_map(resolve_path(path, source="--damper-file", field="damper file"))
    except ConfigError as exc:
        raise UsageError(str(exc)) from None
    return replace(damper, source=path)  # the reports name the file as the user did


def full_vehicle_comparison(bags: Sequence[str]) -> bool:
    """True when every bag is a full-vehicle run, False when none is (:class:`UsageError` for a mix).

    A quarter car's KPIs are not those of a corner of the car (its own mass and no coupling
    through the chassis), and it has no chassis to compare: the two kinds are not put side by side.
    """
    from suspension_control.analysis.run_data import is_full_vehicle_bag
    from suspension_control.recording import BagReadError

    kinds = []
    for bag in bags:
        try:
            kinds.append(is_full_vehicle_bag(bag))
        except BagReadError as exc:
            raise UsageError(f"bag {bag}: {exc}") from None
    if len(set(kinds)) > 1:
        odd = next(bag for bag, kind in zip(bags, kinds) if kind != kinds[0])
        first, second = ("full-vehicle", "quarter-car") if kinds[0] else ("quarter-car", "full-vehicle")
        raise UsageError(f"bag {odd}: a {second} run cannot be compared with the {first} run of {bags[0]}; "
                         "analyse each kind on its own")
    return bool(kinds and kinds[0])


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    args = build_parser().parse_args(argv)
    args.damper = None
    output = Path(args.output)
    existed = output.exists()
    try:
        check_arguments(args)
        full_vehicle = full_vehicle_comparison(args.bags)
    except UsageError as exc:
        print_error(PROG, exc)
        if not existed and output.is_dir() and not any(output.iterdir()):
            output.rmdir()  # created by the check, nothing written: leave no trace
        return EXIT_USAGE
    # Imported once the input is checked: --help and bad input answer without scipy and matplotlib.
    from suspension_control.analysis.report import (ACTUATOR_COLUMNS, analyze_bags, analyze_full_vehicle_bags,
                                                    damper_check_text, full_vehicle_tables_text,
                                                    has_actuator_records, integrity_table_text, kpi_table_text)

    analyze = analyze_full_vehicle_bags if full_vehicle else analyze_bags
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = analyze(args.bags, output, args.labels, step_time_s=args.step_time,
                             settling_fraction=args.settling_fraction, figures=not args.no_figures,
                             window_s=args.window, expected_duration_s=args.expect_duration,
                             damper=args.damper, speed_m_s=args.speed)
    except OSError as exc:  # the folder was writable at the check; a full disk, for example
        print_error(PROG, f"output folder {output}: cannot write {Path(exc.filename or output).name}: "
                          f"{exc.strerror or exc}")
        return EXIT_FAILURE
    for run in result.runs:
        for note in run.warnings:
            print(f"{PROG}: warning: {run.label}: {note}", file=sys.stderr)
    for error in result.errors:
        print_error(PROG, error)
    if not result.runs:
        if not existed:  # created by the check, nothing written: leave no trace
            try:
                output.rmdir()
            except OSError:
                pass
        return EXIT_USAGE
    print(full_vehicle_tables_text(result) if full_vehicle else kpi_table_text(result.kpis))
    print("\nrun integrity:")
    print(integrity_table_text(result.integrity))
    if has_actuator_records(result.actuator_kpis):
        print("\nactuator:")
        print(kpi_table_text(result.actuator_kpis, ACTUATOR_COLUMNS))
        checks = damper_check_text(result.damper_checks)
        if checks:
            print("\nsemi-active damper:")
            print(checks)
    print(f"\nreport: {result.output_dir / 'report.md'}")
    print(f"HTML report (open in a browser): {result.output_dir / 'report.html'}")
    for check in result.incomplete:
        text = f"{check.path}: incomplete run ({check.label}): {'; '.join(check.reasons)}"
        if args.allow_incomplete:
            print(f"{PROG}: warning: {text}", file=sys.stderr)
        else:
            print_error(PROG, text)
    for check in result.damper_failures:
        print_error(PROG, f"{check.path}: semi-active run ({check.label}): {check.verdict}")
    if result.errors or result.damper_failures or (result.incomplete and not args.allow_incomplete):
        return EXIT_FAILURE
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
