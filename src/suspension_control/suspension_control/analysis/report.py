"""KPI and integrity tables (Markdown, CSV) and the report folder of an analysis.

:func:`analyze_bags` loads runs, checks their integrity (:mod:`.integrity`), computes their
KPIs, writes ``kpis.csv``, ``kpis.md``, ``integrity.csv``, the figures and ``report.md``
into one folder and returns the KPIs and the integrity of each run. Every file is written
to a temporary name and renamed, so a failed write never leaves half a file.

:func:`analyze_full_vehicle_bags` does the same for full-vehicle runs: the chassis KPIs
(``chassis_kpis.csv``), each corner's quarter-car KPIs (``corner_kpis.csv``), the integrity
of the chassis and of each corner (``integrity.csv``), the figures
(:func:`.figures.full_vehicle_figures`) and ``report.md`` with their tables.

When a run's actuator recorded its power or the damper's setting (an actuator file on the
plant, :mod:`.actuator`), both also write ``actuator.csv`` (the power and energy KPIs and the
semi-active damper's check, one row per run or corner) and a section of ``report.md``.
"""
from __future__ import annotations

import csv
import io
import math
import warnings
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Sequence

from suspension_core.cli import write_text_atomically
from suspension_core.damper import DamperMap, load_damper_map

from .actuator import (DISSIPATIVE_TOLERANCE_W, MAP_TOLERANCE_N, ActuatorKpis, DamperCheck, check_damper,
                       compute_actuator_kpis)
from .document import Block, Bullets, Figures, Heading, Paragraph, Table, markdown
from .integrity import RunIntegrity, check_integrity, check_streams, run_mode
from .kpis import ChassisKpis, RunKpis, Window, compute_chassis_kpis, compute_kpis
from .run_data import FullVehicleRun, RunData, is_full_vehicle_bag, load_full_vehicle_run, load_run

# (field, column header, scale, format): the Markdown table shows friendlier units.
COLUMNS = (
    ("rms_accel_m_s2", "RMS z_s'' [m/s²]", 1.0, "{:.3f}"),
    ("peak_accel_m_s2", "peak |z_s''| [m/s²]", 1.0, "{:.2f}"),
    ("wk_rms_accel_m_s2", "a_w (Wk) [m/s²]", 1.0, "{:.3f}"),
    ("peak_sprung_displacement_m", "peak |Δz_s| [mm]", 1e3, "{:.1f}"),
    ("sprung_overshoot_m", "overshoot z_s [mm]", 1e3, "{:.1f}"),
    ("settling_time_s", "settling [s]", 1.0, "{:.3f}"),
    ("peak_abs_deflection_m", "peak |z_def| [mm]", 1e3, "{:.1f}"),
    ("end_stop_time_s", "end stop [s]", 1.0, "{:.3f}"),
    ("tire_force_std_ratio", "std F_t / F_static", 1.0, "{:.4f}"),
    ("tire_force_peak_ratio", "peak ΔF_t / F_static", 1.0, "{:.3f}"),
    ("contact_loss_time_s", "no contact [s]", 1.0, "{:.3f}"),
    ("rms_actuator_force_n", "RMS force [N]", 1.0, "{:.1f}"),
    ("mean_abs_actuator_power_w", "mean |P| [W]", 1.0, "{:.2f}"),
    ("final_deflection_m", "final z_def [mm]", 1e3, "{:.1f}"),
)


def _cell(value: float, scale: float, fmt: str) -> str:
    return "n/a" if not math.isfinite(value) else fmt.format(value * scale)


#: The chassis KPIs' columns of the Markdown and terminal tables (as :data:`COLUMNS`).
CHASSIS_COLUMNS = (
    ("rms_heave_accel_m_s2", "RMS heave z'' [m/s²]", 1.0, "{:.3f}"),
    ("rms_pitch_rate_deg_s", "RMS pitch rate [deg/s]", 1.0, "{:.3f}"),
    ("rms_roll_rate_deg_s", "RMS roll rate [deg/s]", 1.0, "{:.3f}"),
    ("peak_abs_heave_m", "peak |heave| [mm]", 1e3, "{:.1f}"),
    ("peak_abs_pitch_rad", "peak |pitch| [deg]", math.degrees(1.0), "{:.3f}"),
    ("peak_abs_roll_rad", "peak |roll| [deg]", math.degrees(1.0), "{:.3f}"),
    ("wk_rms_seat_accel_m_s2", "seat a_w,z (Wk) [m/s²]", 1.0, "{:.3f}"),
    ("we_rms_roll_accel_rad_s2", "a_w,rx (We) [rad/s²]", 1.0, "{:.3f}"),
    ("we_rms_pitch_accel_rad_s2", "a_w,ry (We) [rad/s²]", 1.0, "{:.3f}"),
    ("seat_vibration_total_m_s2", "seat a_v [m/s²]", 1.0, "{:.3f}"),
)


#: The actuator KPIs' columns (as :data:`COLUMNS`; energy shown in Wh per km).
ACTUATOR_COLUMNS = (
    ("rms_actuator_power_w", "RMS P drawn [W]", 1.0, "{:.2f}"),
    ("peak_actuator_power_w", "peak |P| [W]", 1.0, "{:.1f}"),
    ("actuator_energy_j", "energy [J]", 1.0, "{:.1f}"),
    ("energy_per_km_j", "energy [Wh/km]", 1.0 / 3600.0, "{:.3f}"),
    ("rms_damper_level", "RMS damper level", 1.0, "{:.3f}"),
)


def kpi_table(kpis: Sequence[RunKpis | ChassisKpis | ActuatorKpis], columns: Sequence[tuple] = COLUMNS, *,
              table_id: str = "kpis") -> Table:
    """One row per run, one column per KPI (the cells of the Markdown and HTML tables)."""
    rows = [[k.label, *(_cell(getattr(k, f), s, fmt) for f, _, s, fmt in columns)] for k in kpis]
    return Table(table_id, ("run", *(c[1] for c in columns)), rows, "l" + "r" * len(columns))


def kpi_table_markdown(kpis: Sequence[RunKpis | ChassisKpis | ActuatorKpis], columns: Sequence[tuple] = COLUMNS) -> str:
    """One row per run, one column per KPI (Markdown); ``columns`` :data:`CHASSIS_COLUMNS` for the chassis."""
    return kpi_table(kpis, columns).markdown()


def kpi_table_csv(kpis: Sequence[RunKpis | ChassisKpis | ActuatorKpis], *, corners: Sequence[str] | None = None) -> str:
    """All KPI fields in SI units, one row per run (CSV); ``corners``: a first column naming each row's corner."""
    names = [f.name for f in fields(type(kpis[0]) if kpis else RunKpis)]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(names if corners is None else ["corner", *names])
    for index, k in enumerate(kpis):
        row = [getattr(k, n) if not isinstance(getattr(k, n), float) else repr(getattr(k, n)) for n in names]
        writer.writerow(row if corners is None else [corners[index], *row])
    return out.getvalue()


def kpi_table_text(kpis: Sequence[RunKpis | ChassisKpis | ActuatorKpis], columns: Sequence[tuple] = COLUMNS) -> str:
    """A fixed-width table for a terminal (the main columns)."""
    cols = [("run", None)] + [(c[1], c) for c in columns]
    rows = [[k.label] + [_cell(getattr(k, c[0]), c[2], c[3]) for c in columns] for k in kpis]
    widths = [max(len(name), *(len(r[i]) for r in rows)) for i, (name, _) in enumerate(cols)]
    lines = ["  ".join(name.ljust(w) for (name, _), w in zip(cols, widths))]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)) for r in rows]
    return "\n".join(lines)


def format_window(window_s: Window) -> str:
    """``t0 <= t <= t1`` in words, e.g. ``t in [0, 9] s`` or ``t >= 10 s``."""
    start, end = window_s
    if start is not None and end is not None:
        return f"t in [{start:g}, {end:g}] s"
    if start is not None:
        return f"t >= {start:g} s"
    return f"t <= {end:g} s" if end is not None else "the whole run"


# (field, column header) of the integrity tables; the CSV has every field of RunIntegrity.
INTEGRITY_COLUMNS = (
    ("mode", "mode"), ("samples", "samples"), ("first_sequence", "first"), ("last_sequence", "last"),
    ("missing", "missing"), ("duplicates", "duplicates"), ("backward_jumps", "back"),
    ("lockstep_timeouts", "timeouts"), ("commands", "commands"), ("unanswered_measurements", "unanswered"),
    ("repeated_answers", "repeated"), ("orphan_commands", "orphans"),
)
_INTEGRITY_CSV_SKIP = ("path", "label", "gap_ranges", "bag_problems", "reasons", "foreign_signs")


def _integrity_rows(checks: Sequence[RunIntegrity]) -> tuple[list[str], list[list[str]]]:
    header = ["run", *(c[1] for c in INTEGRITY_COLUMNS), "verdict"]
    rows = [[c.label, *(str(getattr(c, f) or "-") if f == "mode" else str(getattr(c, f)) for f, _ in INTEGRITY_COLUMNS),
             "complete" if c.complete else "INCOMPLETE"] for c in checks]
    return header, rows


def integrity_blocks(checks: Sequence[RunIntegrity]) -> list[Block]:
    """The integrity table (one row per run), then the verdict of each run."""
    header, rows = _integrity_rows(checks)
    return [Table("integrity", tuple(header), rows, "l" + "r" * len(INTEGRITY_COLUMNS) + "l"),
            Bullets([f"{c.label} ({c.path.name}): {c.verdict}" for c in checks])]


def integrity_table_text(checks: Sequence[RunIntegrity]) -> str:
    """A fixed-width integrity table for a terminal, then one line per incomplete run."""
    header, rows = _integrity_rows(checks)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths))]
    lines += ["  ".join(cell.ljust(w) for cell, w in zip(r, widths)) for r in rows]
    lines += [f"{c.label}: {c.verdict}" for c in checks if not c.complete]
    return "\n".join(lines)


def integrity_table_markdown(checks: Sequence[RunIntegrity]) -> str:
    """One row per run (Markdown), then the verdict of each run."""
    return markdown(integrity_blocks(checks))


def integrity_table_csv(checks: Sequence[RunIntegrity]) -> str:
    """Every count of every run, the gap ranges, the verdict and its reasons (CSV)."""
    names = [f.name for f in fields(RunIntegrity) if f.name not in _INTEGRITY_CSV_SKIP]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["label", "file", "complete", *names, "gap_ranges", "foreign_publisher", "verdict"])
    for c in checks:
        ranges = " ".join(f"{a}-{b}" for a, b in c.gap_ranges)
        writer.writerow([c.label, c.path.name, c.complete, *(getattr(c, n) for n in names), ranges,
                         c.foreign_publisher, c.verdict])
    return out.getvalue()


def has_actuator_records(kpis: Sequence[ActuatorKpis]) -> bool:
    """True when some run's actuator recorded its power or a damper setting (its table is worth showing)."""
    return any(k.power_modelled or k.semi_active for k in kpis)


def actuator_table_csv(kpis: Sequence[ActuatorKpis], checks: Sequence[DamperCheck], *,
                       corners: Sequence[str] | None = None) -> str:
    """The actuator KPIs and the damper check of each run (CSV, SI units)."""
    kpi_names = [f.name for f in fields(ActuatorKpis)]
    check_names = [f.name for f in fields(DamperCheck) if f.name not in ("label", "semi_active", "path")]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(([] if corners is None else ["corner"]) + kpi_names + check_names + ["damper_check"])
    for index, (k, c) in enumerate(zip(kpis, checks)):
        values = [getattr(k, n) for n in kpi_names] + [getattr(c, n) for n in check_names]
        row = [repr(v) if isinstance(v, float) else v for v in values] + [c.verdict]
        writer.writerow(row if corners is None else [corners[index], *row])
    return out.getvalue()


def damper_check_bullets(checks: Sequence[DamperCheck]) -> Bullets:
    """One item per semi-active run: the check's verdict."""
    return Bullets([f"{c.label}: {c.verdict}" for c in checks if c.semi_active],
                   empty="No semi-active run (no damper level recorded).")


def damper_check_markdown(checks: Sequence[DamperCheck]) -> str:
    """One line per semi-active run: the check's verdict."""
    return damper_check_bullets(checks).markdown()


def damper_check_text(checks: Sequence[DamperCheck]) -> str:
    """The semi-active runs' check verdicts, one line each, for a terminal."""
    return "\n".join(f"{c.label}: {c.verdict}" for c in checks if c.semi_active)


def _damper_map(damper: DamperMap | str | Path | None) -> DamperMap | None:
    return load_damper_map(damper) if isinstance(damper, (str, Path)) else damper


@dataclass
class _Result:
    """What an analysis of bags produced, whatever the car: the parts both kinds of report have."""

    output_dir: Path
    errors: list[str] = field(default_factory=list)
    files: list[Path] = field(default_factory=list)
    window_s: Window | None = None
    integrity: list[RunIntegrity] = field(default_factory=list)
    actuator_kpis: list[ActuatorKpis] = field(default_factory=list)
    damper_checks: list[DamperCheck] = field(default_factory=list)

    @property
    def incomplete(self) -> list[RunIntegrity]:
        """The streams that do not hold the whole run (see :mod:`.integrity`)."""
        return [c for c in self.integrity if not c.complete]

    @property
    def damper_failures(self) -> list[DamperCheck]:
        """The semi-active runs (or corners) with a force that is not dissipative or outside the damper's map."""
        return [c for c in self.damper_checks if not c.passed]


@dataclass
class AnalysisResult(_Result):
    """What :func:`analyze_bags` produced."""

    runs: list[RunData] = field(default_factory=list)
    kpis: list[RunKpis] = field(default_factory=list)


def _unique_labels(runs: Sequence[RunData | FullVehicleRun], paths: Sequence[str | Path]) -> None:
    # Two runs of one strategy: keep the labels apart by the file name.
    used: set[str] = set()
    for run, path in zip(runs, paths):
        if run.label in used:
            run.label = f"{run.label} ({Path(path).stem})"
        used.add(run.label)


def analyze_bags(paths: Sequence[str | Path], output_dir: str | Path, labels: Sequence[str] | None = None, *,
                 step_time_s: float | None = None, settling_fraction: float = 0.05,
                 figures: bool = True, window_s: Window | None = None,
                 expected_duration_s: float | None = None, damper: DamperMap | str | Path | None = None,
                 speed_m_s: float | None = None) -> AnalysisResult:
    """Analyze bags into ``output_dir`` (created). A bag that cannot be read is reported in
    ``errors`` and skipped; damaged bags are used as far as they are readable, with a note.

    Every run's integrity is checked (``result.integrity``, ``integrity.csv``, a section
    of ``report.md``); an incomplete run is still analysed: the caller decides what that
    means (``analyze`` exits 1). ``expected_duration_s`` [s]: a run ending earlier is
    incomplete. ``window_s = (t0, t1)`` takes the KPIs over ``t0 <= t <= t1`` only (see
    :func:`.kpis.compute_kpis`); the figures still show the whole runs.

    Every run's actuator (:mod:`.actuator`): its power and energy KPIs (``speed_m_s`` [m/s], the
    scenario's speed: the distance of the energy per km; None: no distance) and, for a
    semi-active run, the check that every force is dissipative and, with ``damper`` (the plant's
    damper map, or its file), inside the map (``result.damper_failures``: ``analyze`` exits 1).

    Raises
    ------
    OSError
        When the output cannot be written (no half-written file is left).
    ConfigError
        When ``damper`` names a file that is not a valid damper map.
    """
    output = Path(output_dir)
    if labels is not None and len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} bags")
    damper_map = _damper_map(damper)
    result = AnalysisResult(output, window_s=window_s)
    options = {"step_time_s": step_time_s, "settling_fraction": settling_fraction, "window_s": window_s}
    loaded: list[tuple[RunData, Path, RunKpis]] = []
    for index, path in enumerate(paths):
        try:
            if is_full_vehicle_bag(path):
                raise ValueError(f"{path}: a full-vehicle run (ChassisState topic): analyse it with "
                                 "analyze_full_vehicle_bags")
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # load_run keeps the notes in run.warnings
                run = load_run(path, labels[index] if labels else None)
            kpis = compute_kpis(run, **options)
        except (OSError, ValueError, RuntimeError) as exc:
            result.errors.append(f"{path}: {exc}" if str(path) not in str(exc) else str(exc))
            continue
        loaded.append((run, Path(path), kpis))
    _unique_labels([run for run, _, _ in loaded], [path for _, path, _ in loaded])
    for run, _, kpis in loaded:
        result.runs.append(run)
        result.kpis.append(kpis if kpis.label == run.label else replace(kpis, label=run.label))
        result.integrity.append(check_integrity(run, expected_duration_s=expected_duration_s))
        result.actuator_kpis.append(compute_actuator_kpis(run, speed_m_s=speed_m_s, window_s=window_s))
        result.damper_checks.append(check_damper(run, damper_map))
    if not result.runs:
        return result
    output.mkdir(parents=True, exist_ok=True)
    if figures:
        from .figures import all_figures  # matplotlib only when drawing (about 0.4 s to import)

        result.files += all_figures(result.runs, output, event_time_s=result.kpis[0].step_time_s)
    outputs = [("kpis.csv", kpi_table_csv(result.kpis)), ("kpis.md", kpi_table_markdown(result.kpis)),
               ("integrity.csv", integrity_table_csv(result.integrity))]
    _write_report(result, output, outputs, _report_blocks(result), "time_series_plot" if figures else None,
                  "Time series (interactive)")
    return result


def _write_report(result: _Result, output: Path, outputs: list[tuple[str, str]], blocks: list, plot: str | None,
                  plot_title: str) -> None:
    """Write the tables ``outputs``, actuator.csv when there are actuator records, report.md and report.html.

    ``plot`` names the :mod:`.html_report` function of the interactive figure the HTML adds (None: none).
    """
    if has_actuator_records(result.actuator_kpis):
        outputs.append(("actuator.csv", actuator_table_csv(result.actuator_kpis, result.damper_checks)))
    html_blocks = blocks
    if plot is not None:
        from . import html_report

        html_blocks = html_report.with_interactive(blocks, getattr(html_report, plot)(result.runs), plot_title)
    for name, text in (*outputs, ("report.md", markdown(blocks))):
        write_text_atomically(output / name, text)
        result.files.append(output / name)
    _write_html(output, html_blocks, result.files)


def _write_html(output: Path, blocks: Sequence[Block], files: list[Path]) -> None:
    """``report.html`` (:mod:`.html_report`): the blocks of report.md, the figures inline."""
    from .html_report import render_html

    write_text_atomically(output / "report.html", render_html(blocks, output))
    files.append(output / "report.html")


def _has_window(window_s: Window | None) -> bool:
    return window_s is not None and window_s != (None, None)


def _problem_blocks(runs: Sequence[RunData | FullVehicleRun], errors: Sequence[str]) -> list[Block]:
    notes = [f"{run.label}: {w}" for run in runs for w in run.warnings]
    if not notes and not errors:
        return []
    return [Heading(2, "Problems"), Bullets(notes + [f"not analysed: {e}" for e in errors])]


def _integrity_section(integrity: Sequence[RunIntegrity], incomplete: int, what: str) -> list[Block]:
    blocks: list[Block] = [Heading(2, "Run integrity")]
    if incomplete:
        blocks.append(Paragraph(f"{incomplete} of {len(integrity)} {what} incomplete: their KPIs are not those of "
                                "the whole run.", strong=True))
    return blocks + [*integrity_blocks(integrity),
                     Paragraph("Counts: docs/recording-analysis.md (Run integrity); every field in integrity.csv.")]


def _report_blocks(result: AnalysisResult) -> list[Block]:
    """The blocks of a quarter-car report (report.md and report.html)."""
    runs = [[run.label, run.path.name, run.strategy or "-", run.controller_file or "-", run.backend or "-",
             str(k.samples), f"{k.duration_s:.3f}", _cell(k.step_time_s, 1, "{:.3f}")]
            for run, k in zip(result.runs, result.kpis)]
    blocks: list[Block] = [
        Heading(1, "Run comparison"),
        Table("runs", ("run", "file", "strategy", "controller file", "backend", "samples", "duration [s]",
                       "step at [s]"), runs, "lllllrrr"),
        *_integrity_section(result.integrity, len(result.incomplete), "runs"),
        Heading(2, "KPIs")]
    if _has_window(result.window_s):
        blocks.append(Paragraph(f"Over the window {format_window(result.window_s)} of each run (a_w: Wk-weighted "
                                "over the whole run, RMS over the window)."))
    blocks += [kpi_table(result.kpis),
               Paragraph("Definitions: docs/recording-analysis.md. Mean actuator power (signed, W): " +
                         ", ".join(f"{k.label} {k.mean_actuator_power_w:.2f}" for k in result.kpis) +
                         " (positive: the actuator puts energy into the car).")]
    blocks += _actuator_section(result.actuator_kpis, result.damper_checks, result.window_s)
    pngs = [p for p in result.files if p.suffix == ".png"]
    if pngs:
        blocks += [Heading(2, "Figures"), Figures([(p.stem, p.name) for p in pngs])]
    return blocks + _problem_blocks(result.runs, result.errors)


def _actuator_section(kpis: Sequence[ActuatorKpis], checks: Sequence[DamperCheck],
                      window_s: Window | None) -> list[Block]:
    """The report's actuator section (none when no run's actuator recorded anything)."""
    if not has_actuator_records(kpis):
        return []
    speeds = sorted({k.speed_m_s for k in kpis if math.isfinite(k.speed_m_s)})
    distance = (f"energy per km of the distance driven at {', '.join(f'{v:g}' for v in speeds)} m/s" if speeds else
                "no energy per km (no speed given: analyze --speed)")
    where = f" over the window {format_window(window_s)}" if _has_window(window_s) else ""
    return [Heading(2, "Actuator and semi-active damper"),
            Paragraph(f"Power drawn (actuator_power_w) and energy{where}; {distance}. n/a: the ideal actuator (its "
                      "power is not modelled), or no damper level (an active actuator)."),
            kpi_table(kpis, ACTUATOR_COLUMNS, table_id="actuator"),
            Paragraph("Semi-active runs: every force applied over a step against the deflection rate that started "
                      f"it (dissipative: u v <= {DISSIPATIVE_TOLERANCE_W:g} W; inside the damper's map within "
                      f"{MAP_TOLERANCE_N:g} N). Definitions: docs/recording-analysis.md (Actuator and semi-active "
                      "damper); every field in actuator.csv."),
            damper_check_bullets(checks)]


@dataclass
class FullVehicleAnalysisResult(_Result):
    """What :func:`analyze_full_vehicle_bags` produced.

    ``corner_kpis[corner]`` lists the KPIs of that corner of each run, in the order of
    ``runs``; ``integrity`` the checks of each run's chassis and corners (labelled
    ``<run> chassis``, ``<run> front_left``, ...); ``actuator_kpis`` and ``damper_checks``
    each corner's, labelled ``<run> <corner>``, run after run.
    """

    runs: list[FullVehicleRun] = field(default_factory=list)
    chassis_kpis: list[ChassisKpis] = field(default_factory=list)
    corner_kpis: dict[str, list[RunKpis]] = field(default_factory=dict)


def _full_vehicle_integrity(run: FullVehicleRun, expected_duration_s: float | None) -> list[RunIntegrity]:
    chassis = run.chassis
    modes = {run_mode(corner) for corner in run.corners.values()}
    checks = [check_streams(chassis.recorded, mode=modes.pop() if len(modes) == 1 else "", path=run.path,
                            label=f"{run.label} chassis", sample_time_s=chassis.sample_time_s,
                            last_time_s=float(chassis.time_s[-1]) if chassis.time_s.size else float("nan"),
                            expected_duration_s=expected_duration_s)]
    for name, corner in run.corners.items():
        check = check_integrity(corner, expected_duration_s=expected_duration_s)
        checks.append(replace(check, label=f"{run.label} {name}"))
    return checks


def analyze_full_vehicle_bags(paths: Sequence[str | Path], output_dir: str | Path,
                              labels: Sequence[str] | None = None, *, step_time_s: float | None = None,
                              settling_fraction: float = 0.05, figures: bool = True, corner_figures: bool = True,
                              window_s: Window | None = None, expected_duration_s: float | None = None,
                              damper: DamperMap | str | Path | None = None,
                              speed_m_s: float | None = None) -> FullVehicleAnalysisResult:
    """Analyze full-vehicle bags into ``output_dir`` (created), as :func:`analyze_bags` does quarter cars.

    Writes ``chassis_kpis.csv`` (:class:`.kpis.ChassisKpis`, one row per run),
    ``corner_kpis.csv`` (every corner of every run, a ``corner`` column first),
    ``integrity.csv`` (the chassis and each corner of each run), ``report.md`` (the runs, the
    integrity, the chassis KPI table and one KPI table per corner), and with ``figures``
    ``chassis.png``, ``chassis_event.png``, ``seat_accel.png`` and (``corner_figures``) each
    corner's quarter-car figures in ``<corner>/``. ``step_time_s`` applies to every corner (by
    default each corner's road event is detected from its own road height). A bag that cannot
    be read, or is not a full-vehicle run, is reported in ``errors`` and skipped. Two runs of
    one label are told apart by their file names, as in :func:`analyze_bags`. Each corner's
    actuator is analysed and checked as a quarter car's (``damper``, ``speed_m_s``: as there).

    Raises
    ------
    OSError
        When the output cannot be written (no half-written file is left).
    """
    output = Path(output_dir)
    if labels is not None and len(labels) != len(paths):
        raise ValueError(f"{len(labels)} labels for {len(paths)} bags")
    damper_map = _damper_map(damper)
    result = FullVehicleAnalysisResult(output, window_s=window_s)
    options = {"step_time_s": step_time_s, "settling_fraction": settling_fraction, "window_s": window_s}
    loaded: list[tuple[FullVehicleRun, Path]] = []
    for index, path in enumerate(paths):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # the notes are in run.warnings
                run = load_full_vehicle_run(path, labels[index] if labels else None)
            for corner in run.corners.values():  # an unusable corner: the run is not analysed
                compute_kpis(corner, **options)
            compute_chassis_kpis(run.chassis, run.label, window_s=window_s)
        except (OSError, ValueError, RuntimeError) as exc:
            result.errors.append(f"{path}: {exc}" if str(path) not in str(exc) else str(exc))
            continue
        loaded.append((run, Path(path)))
    _unique_labels([run for run, _ in loaded], [path for _, path in loaded])
    for run, _ in loaded:
        for corner in run.corners.values():
            corner.label = run.label
        result.runs.append(run)
        result.chassis_kpis.append(compute_chassis_kpis(run.chassis, run.label, window_s=window_s))
        for name, corner in run.corners.items():
            result.corner_kpis.setdefault(name, []).append(compute_kpis(corner, **options))
            label = f"{run.label} {name}"
            result.actuator_kpis.append(replace(compute_actuator_kpis(corner, speed_m_s=speed_m_s, window_s=window_s),
                                                label=label))
            result.damper_checks.append(replace(check_damper(corner, damper_map), label=label))
        result.integrity += _full_vehicle_integrity(run, expected_duration_s)
    if not result.runs:
        return result
    output.mkdir(parents=True, exist_ok=True)
    if figures:
        from .figures import full_vehicle_figures  # matplotlib only when drawing

        events = {name: kpis[0].step_time_s for name, kpis in result.corner_kpis.items()}
        result.files += full_vehicle_figures(result.runs, output, event_times_s=events, corners=corner_figures)
    corner_rows = [(name, k) for name, kpis in result.corner_kpis.items() for k in kpis]
    outputs = [("chassis_kpis.csv", kpi_table_csv(result.chassis_kpis)),
               ("corner_kpis.csv", kpi_table_csv([k for _, k in corner_rows], corners=[n for n, _ in corner_rows])),
               ("integrity.csv", integrity_table_csv(result.integrity))]
    _write_report(result, output, outputs, _full_vehicle_report_blocks(result), "chassis_plot" if figures else None,
                  "Chassis motion (interactive)")
    return result


def full_vehicle_tables_text(result: FullVehicleAnalysisResult) -> str:
    """The chassis KPI table, then each corner's, for a terminal."""
    parts = ["chassis:", kpi_table_text(result.chassis_kpis, CHASSIS_COLUMNS)]
    for name, kpis in result.corner_kpis.items():
        parts += ["", f"{name}:", kpi_table_text(kpis)]
    return "\n".join(parts)


def _full_vehicle_report_blocks(result: FullVehicleAnalysisResult) -> list[Block]:
    """The blocks of a full-vehicle report (report.md and report.html)."""
    runs = []
    for run, k in zip(result.runs, result.chassis_kpis):
        controllers = ", ".join(dict.fromkeys(c.controller_file for c in run.corners.values() if c.controller_file))
        runs.append([run.label, run.path.name, run.strategy or "-", controllers or "-", run.backend or "-",
                     str(k.samples), f"{k.duration_s:.3f}"])
    blocks: list[Block] = [
        Heading(1, "Full-vehicle run comparison"),
        Table("runs", ("run", "file", "strategy", "corner controllers", "backend", "samples", "duration [s]"), runs,
              "lllllrr"),
        *_integrity_section(result.integrity, len(result.incomplete), "streams")]
    window: list[Block] = []
    if _has_window(result.window_s):
        window = [Paragraph(f"Over the window {format_window(result.window_s)} of each run (weighted accelerations: "
                            "weighted over the whole run, RMS over the window).")]
    blocks += [Heading(2, "Chassis KPIs"), *window,
               kpi_table(result.chassis_kpis, CHASSIS_COLUMNS, table_id="chassis-kpis"),
               Paragraph("a_w,z: the seat's vertical acceleration weighted by ISO 2631-1 Wk; a_w,rx and a_w,ry: the "
                         "roll and pitch accelerations weighted by We; a_v = sqrt(a_w,z^2 + (0.63 a_w,rx)^2 + "
                         "(0.40 a_w,ry)^2), the vibration total value over these three seat axes (ISO 2631-1 Table 1 "
                         "factors for comfort). Definitions: docs/recording-analysis.md (Full-vehicle runs); every "
                         "field in chassis_kpis.csv.")]
    blocks += [Heading(2, "Corner KPIs"), *window]
    for name, kpis in result.corner_kpis.items():
        blocks += [Heading(3, name), kpi_table(kpis, table_id=f"corner-kpis-{name}")]
    blocks.append(Paragraph("Each corner as a quarter car (definitions: docs/recording-analysis.md); every field in "
                            "corner_kpis.csv."))
    blocks += _actuator_section(result.actuator_kpis, result.damper_checks, result.window_s)
    pngs = [p.relative_to(result.output_dir) for p in result.files if p.suffix == ".png"]
    if pngs:
        blocks += [Heading(2, "Figures"), Figures([(str(p.with_suffix("")), p.as_posix()) for p in pngs])]
    return blocks + _problem_blocks(result.runs, result.errors)
