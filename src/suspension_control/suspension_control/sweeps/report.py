"""The sweeps' reports: DIR/report.md and its figures, from the rows of results.parquet (docs/sweeps.md).

Monte Carlo (:func:`write_monte_carlo_report`): the robustness table (per strategy: the fraction
of unstable linear loops, of runs touching an end stop or falling to fail-safe, and the median
and worst of the main KPIs), one ECDF figure per KPI with a curve per strategy, and each
strategy's worst samples with their parameters. Design (:func:`write_design_report`): ``J_v``
normalized over the sweep for both reference weightings, the optimum of each and the table of
points. A failed task (a row with an ``error``) is listed, never counted. Plain Python, numpy and
matplotlib, no ROS.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from suspension_core.cli import write_atomically, write_text_atomically

from .monte_carlo import PARAMETERS, TIME_KPIS, MonteCarloSweep

#: The KPIs the report draws (column, label); smaller is better for every one.
FIGURE_KPIS: tuple[tuple[str, str], ...] = (
    ("road_wk_rms_accel_m_s2", "ISO 8608 road: a_w [m/s^2]"),
    ("road_rms_deflection_m", "ISO 8608 road: RMS deflection [m]"),
    ("road_tire_force_std_ratio", "ISO 8608 road: tire load std / static"),
    ("step_peak_abs_deflection_m", "step: peak |deflection| [m]"),
    ("step_rms_accel_m_s2", "step: RMS chassis acceleration [m/s^2]"),
    ("step_end_stop_time_s", "step: time at an end stop [s]"),
    ("I_zs_acc_4_30", "linear: I_zs_acc_4_30"),
    ("max_pole_real_1_s", "linear: largest pole real part [1/s]"),
)
#: The worst samples are those of the largest values of these KPIs.
WORST_BY = ("road_wk_rms_accel_m_s2", "step_peak_abs_deflection_m")
WORST_COUNT = 3


def failed(row: Mapping[str, Any]) -> bool:
    """The task failed (the engine recorded its error)."""
    error = row.get("error")
    return error is not None and error == error and str(error) != ""


def _values(rows: Sequence[Mapping[str, Any]], column: str) -> np.ndarray:
    return np.array([float(r[column]) if r.get(column) is not None else math.nan for r in rows])


def _fraction(mask: np.ndarray) -> str:
    return f"{100.0 * float(np.mean(mask)):.0f} %" if mask.size else "-"


def _stat(values: np.ndarray, how: str) -> str:
    finite = values[np.isfinite(values)]
    if not finite.size:
        return "-"
    return f"{(np.median(finite) if how == 'median' else np.max(finite)):.4g}"


def by_strategy(rows: Sequence[Mapping[str, Any]], sweep: MonteCarloSweep) -> dict[str, list]:
    """The successful rows of each strategy, in the sweep's order, sorted by sample."""
    groups: dict[str, list] = {e.label: [] for e in sweep.strategies}
    for row in rows:
        if not failed(row) and row.get("strategy") in groups and int(row.get("sample", -1)) >= 0:
            groups[row["strategy"]].append(row)
    return {k: sorted(v, key=lambda r: int(r["sample"])) for k, v in groups.items()}


def robustness_table(rows: Sequence[Mapping[str, Any]], sweep: MonteCarloSweep) -> str:
    """The robustness table (Markdown): one line per strategy."""
    header = ("| strategy | tasks | unstable | end stop (step / road) | fail-safe | road a_w median / worst "
              "[m/s^2] | step peak deflection median / worst [mm] | road tire load std median / worst |")
    lines = [header, "|" + "---|" * 8]
    for label, group in by_strategy(rows, sweep).items():
        stable = np.array([bool(r["stable"]) for r in group])
        step_stop, road_stop = (_values(group, f"{s}_end_stop_time_s") > 0.0 for s in ("step", "road"))
        failsafe = (_values(group, "step_failsafe_updates") + _values(group, "road_failsafe_updates")) > 0.0
        a_w = _values(group, "road_wk_rms_accel_m_s2")
        peak_mm = 1e3 * _values(group, "step_peak_abs_deflection_m")
        tire = _values(group, "road_tire_force_std_ratio")
        lines.append(f"| {label} | {len(group)} | {_fraction(~stable)} | {_fraction(step_stop)} / "
                     f"{_fraction(road_stop)} | {_fraction(failsafe)} | {_stat(a_w, 'median')} / {_stat(a_w, 'max')} "
                     f"| {_stat(peak_mm, 'median')} / {_stat(peak_mm, 'max')} | {_stat(tire, 'median')} / "
                     f"{_stat(tire, 'max')} |")
    return "\n".join(lines)


def _ecdf_figure(path: Path, groups: dict[str, list], column: str, label: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 3.8))
    for name, group in groups.items():
        values = np.sort(_values(group, column))
        values = values[np.isfinite(values)]
        if values.size:
            ax.step(values, np.arange(1, values.size + 1) / values.size, where="post", label=f"{name} ({values.size})")
    ax.set_xlabel(label)
    ax.set_ylabel("fraction of samples <= x")
    ax.set_ylim(0.0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    try:
        write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=100, format="png"))
    finally:
        plt.close(fig)


def _parameter_text(row: Mapping[str, Any]) -> str:
    return ", ".join(f"{name} {float(row[name]):.4g}" for name in PARAMETERS if name in row)


def write_monte_carlo_report(out: Path, rows: Sequence[Mapping[str, Any]], sweep: MonteCarloSweep,
                             command: str) -> list[Path]:
    """Write ``out/report.md`` and its ECDF figures; returns the files written."""
    groups = by_strategy(rows, sweep)
    written = []
    lines = [f"# Monte Carlo sweep: {Path(sweep.source).name}", "",
             f"{sweep.samples} samples (seed {sweep.seed}) x {len(sweep.strategies)} strategies "
             f"({', '.join(groups)}), written by", "", f"    {command}", "",
             "Parameters (the others at their nominal value):", ""]
    for name, kind in PARAMETERS.items():
        where = sweep.distributions[name].describe() if name in sweep.distributions else "nominal"
        lines.append(f"- `{name}` ({kind.meaning}): {where}; nominal {sweep.nominal[name]:g}")
    lines += ["", f"Step: {sweep.step.height_m * 1e3:g} mm at {sweep.step.time_s:g} s, {sweep.step.duration_s:g} s; "
              f"road: ISO 8608 class {sweep.road.road_class} at {sweep.road.speed_m_s:g} m/s, seed "
              f"{sweep.road.seed}, {sweep.road.duration_s:g} s (docs/sweeps.md defines every column).", "",
              "## Robustness", "", robustness_table(rows, sweep), "",
              "Unstable: the linear closed loop (through the sampled actuator's lag) has a pole with a real part "
              ">= 0. End stop: the 2-DOF run spent time at a travel bound. Fail-safe: the supervisor fell back to "
              "the passive law after the start-up.", "", "## Distributions", ""]
    for column, label in FIGURE_KPIS:
        path = out / f"ecdf_{column}.png"
        _ecdf_figure(path, groups, column, label)
        written.append(path)
        lines += [f"![{label}]({path.name})", ""]
    lines += ["## Worst samples", ""]
    for column in WORST_BY:
        lines += [f"Largest `{column}`:", "", "| strategy | task | value | parameters |", "|---|---|---|---|"]
        for label, group in groups.items():
            ranked = sorted((r for r in group if math.isfinite(float(r[column]))), key=lambda r: -float(r[column]))
            for row in ranked[:WORST_COUNT]:
                lines.append(f"| {label} | {row['task_id']} | {float(row[column]):.4g} | {_parameter_text(row)} |")
        lines.append("")
    failures = [r for r in rows if failed(r)]
    lines += ["## Failed tasks", ""]
    lines += [f"- {r['task_id']}: {r['error']}" for r in failures] or ["None."]
    lines.append("")
    columns = ", ".join(f"`{c}`" for c in ("max_pole_real_1_s", "hinf_zs_acc", "hinf_zdef", *TIME_KPIS))
    lines += [f"Every row of results.parquet also has the criterion terms and {columns} per scenario.", ""]
    report = out / "report.md"
    write_text_atomically(report, "\n".join(lines))
    return [report, *written]


def write_design_report(out: Path, rows: Sequence[Mapping[str, Any]], axes: Sequence[str], command: str,
                        design_file: str) -> list[Path]:
    """Write ``out/report.md`` of a design sweep: J_v over the sweep, the optima, the points."""
    from suspension_control.design.criterion import TERM_NAMES, V_COMFORT, V_ROADHOLDING, normalized_criterion

    good = sorted((r for r in rows if not failed(r)), key=lambda r: r["task_id"])
    terms = np.array([[float(r[name]) for name in TERM_NAMES] for r in good]).reshape(-1, 4)
    lines = [f"# Design sweep: {Path(design_file).name}", "", f"{len(rows)} grid points over "
             f"{', '.join(axes)}, written by", "", f"    {command}", "",
             "J_v: docs/method.md Section 2, each term normalized by its largest value over the sweep.", ""]
    weightings = {"comfort": V_COMFORT, "roadholding": V_ROADHOLDING}
    j = {name: normalized_criterion(terms, v) if len(good) else np.zeros(0) for name, v in weightings.items()}
    names = [n for n in ("rho1", "rho2", *axes) if n in (good[0] if good else {})]
    names = list(dict.fromkeys(names))
    for name, values in j.items():
        if values.size and np.any(np.isfinite(values)):
            best = good[int(np.nanargmin(values))]
            lines.append(f"- optimum, {name} weighting: " + ", ".join(f"{n} {float(best[n]):.4g}" for n in names)
                         + f", J_v {float(np.nanmin(values)):.4f} ({best['task_id']})")
    lines += ["", "| task | " + " | ".join(names) + " | " + " | ".join(TERM_NAMES) + " | gamma | J_comfort | "
              "J_roadholding |", "|" + "---|" * (len(names) + len(TERM_NAMES) + 4)]
    for i, row in enumerate(good):
        lines.append(f"| {row['task_id']} | " + " | ".join(f"{float(row[n]):.4g}" for n in names) + " | "
                     + " | ".join(f"{float(row[n]):.5g}" for n in TERM_NAMES)
                     + f" | {float(row.get('gamma', math.nan)):.4g} | {j['comfort'][i]:.4f} | "
                     f"{j['roadholding'][i]:.4f} |")
    failures = [r for r in rows if failed(r)]
    lines += ["", "## Failed tasks", ""]
    lines += [f"- {r['task_id']}: {r['error']}" for r in failures] or ["None."]
    lines.append("")
    report = out / "report.md"
    write_text_atomically(report, "\n".join(lines))
    return [report]
