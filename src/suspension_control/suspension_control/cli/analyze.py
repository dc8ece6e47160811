"""``ros2 run suspension_control analyze a.mcap [b.mcap ...]``: compare recorded runs.

Writes PNG figures, kpis.csv, kpis.md and report.md into ``--output`` and prints the KPI
table. ``--window T0:T1`` takes the KPIs over ``T0 <= t <= T1`` seconds only (either side
may be left out: ``0:9``, ``10:``, ``:5``). Exit status: 0 when every bag was analysed,
1 when some could not be read (the others are still analysed), 2 when none could.
"""
from __future__ import annotations

import argparse
import sys
import warnings
from typing import Sequence

from suspension_control.analysis import analyze_bags, kpi_table_text
from suspension_control.analysis.kpis import Window, check_window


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
    parser = argparse.ArgumentParser(prog="analyze", description=__doc__.split("\n")[0])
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
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point."""
    args = build_parser().parse_args(argv)
    if args.labels and len(args.labels) != len(args.bags):
        print(f"analyze: error: {len(args.labels)} labels for {len(args.bags)} bags", file=sys.stderr)
        return 2
    if not 0.0 < args.settling_fraction < 1.0:
        print("analyze: error: --settling-fraction must be in (0, 1)", file=sys.stderr)
        return 2
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = analyze_bags(args.bags, args.output, args.labels, step_time_s=args.step_time,
                              settling_fraction=args.settling_fraction, figures=not args.no_figures,
                              window_s=args.window)
    for run in result.runs:
        for note in run.warnings:
            print(f"analyze: warning: {run.label}: {note}", file=sys.stderr)
    for error in result.errors:
        print(f"analyze: error: {error}", file=sys.stderr)
    if not result.runs:
        return 2
    print(kpi_table_text(result.kpis))
    print(f"\nreport: {result.output_dir / 'report.md'}")
    return 1 if result.errors else 0


if __name__ == "__main__":
    sys.exit(main())
