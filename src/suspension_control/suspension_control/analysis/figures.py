"""Figures of one or several runs on shared axes (matplotlib, Agg backend, PNG files).

- ``time_series.png``: z_s, z_s'', z_def, rho and the actuator force of all runs, one
  subplot each, shared time axis; the same five as individual PNGs.
- ``psd.png``: Welch power spectral densities of z_s'' and z_def.

Full-vehicle runs (:func:`full_vehicle_figures`): the figures above per corner, in a folder
named after the corner, and for the chassis

- ``chassis.png``: heave, pitch and roll (left) and their rates (right) against time;
  ``chassis_event.png`` the same around the first road event;
- ``seat_accel.png``: the seat's vertical acceleration against time and its Welch PSD.
"""
from __future__ import annotations

import os
import sys
from functools import partial
from pathlib import Path
from typing import Callable, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (the backend must be chosen first)
from matplotlib.mathtext import MathTextParser  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

from suspension_core.cli import write_atomically  # noqa: E402

from .run_data import FullVehicleRun, RunData  # noqa: E402

# (file stem, y label, accessor)
TIME_SERIES = (
    ("sprung_height", "z_s [m]", lambda r: (r.time_s, r.sprung_height_m)),
    ("sprung_accel", "z_s'' [m/s$^2$]", lambda r: (r.time_s, r.sprung_accel_m_s2)),
    ("deflection", "z_def [m]", lambda r: (r.time_s, r.deflection_m)),
    ("rho", "rho [-]", lambda r: (r.command_time_s, r.command_rho)),
    ("force", "applied force [N]", lambda r: (r.time_s, r.applied_force_n)),
)


def _save(fig: plt.Figure, path: Path) -> Path:
    # Written to a temporary name, then renamed: never a half-written PNG under the real name.
    try:
        return write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=110, format="png"))
    finally:
        plt.close(fig)


def _legend(ax: plt.Axes) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="best", fontsize="small")
    else:  # e.g. rho of strategies without scheduling
        ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", va="center", color="grey")


def _plot_series(ax: plt.Axes, runs: Sequence[RunData], accessor: object, ylabel: str) -> None:
    for index, run in enumerate(runs):
        t, y = accessor(run)  # type: ignore[operator]
        if len(t) and np.any(np.isfinite(y)):
            # One colour per run in every subplot, also when a run has no data in one of them.
            ax.plot(t, y, label=run.label, linewidth=1.0, color=f"C{index % 10}")
    if ylabel.startswith("z_def"):
        for run in runs[:1]:
            for bound in (run.travel_min_m, run.travel_max_m):
                if bound.size:
                    ax.axhline(float(bound[0]), color="grey", linestyle=":", linewidth=0.8)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)


def _combined_figure(runs: Sequence[RunData], path: Path, window_s: tuple[float, float] | None = None) -> Path:
    fig, axes = plt.subplots(len(TIME_SERIES), 1, sharex=True, figsize=(10, 12))
    for ax, (_, ylabel, accessor) in zip(axes, TIME_SERIES):
        _plot_series(ax, runs, accessor, ylabel)
    _legend(axes[0])
    if window_s is not None:
        axes[-1].set_xlim(*window_s)
        axes[0].set_title(f"around the road event: {window_s[0]:.2f} s to {window_s[1]:.2f} s")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    return _save(fig, path)


def _signal_figure(runs: Sequence[RunData], path: Path, accessor: object, ylabel: str) -> Path:
    fig, ax = plt.subplots(figsize=(10, 4))
    _plot_series(ax, runs, accessor, ylabel)
    ax.set_xlabel("time [s]")
    _legend(ax)
    fig.tight_layout()
    return _save(fig, path)


def _time_series_jobs(runs: Sequence[RunData], output_dir: Path, event_time_s: float | None,
                      event_window_s: tuple[float, float]) -> list[Callable[[], Path]]:
    jobs: list[Callable[[], Path]] = [partial(_combined_figure, runs, output_dir / "time_series.png")]
    if event_time_s is not None and np.isfinite(event_time_s):
        window = (event_time_s + event_window_s[0], event_time_s + event_window_s[1])
        jobs.append(partial(_combined_figure, runs, output_dir / "time_series_event.png", window))
    jobs += [partial(_signal_figure, runs, output_dir / f"{stem}.png", accessor, ylabel)
             for stem, ylabel, accessor in TIME_SERIES]
    return jobs


def time_series_figures(runs: Sequence[RunData], output_dir: Path, *,
                        event_time_s: float | None = None, event_window_s: tuple[float, float] = (-0.25, 2.5)
                        ) -> list[Path]:
    """The combined time-series figure and one PNG per signal; returns the files written.

    With ``event_time_s`` (the road step or bump), also the combined figure zoomed on
    ``event_time_s + event_window_s`` (``time_series_event.png``).
    """
    output_dir.mkdir(parents=True, exist_ok=True)
    return [job() for job in _time_series_jobs(runs, output_dir, event_time_s, event_window_s)]


def all_figures(runs: Sequence[RunData], output_dir: Path, *, event_time_s: float | None = None,
                event_window_s: tuple[float, float] = (-0.25, 2.5), processes: int = 2) -> list[Path]:
    """:func:`time_series_figures` and :func:`psd_figure`, the files in that order.

    With ``processes`` 2 (and ``os.fork``), a forked child draws the three larger figures
    while this process draws the others: the same files, in about half the time on two
    cores. Should the child fail, this process draws its figures again (so an error is
    raised here, as without the child).
    """
    output_dir.mkdir(parents=True, exist_ok=True)
    jobs = _time_series_jobs(runs, output_dir, event_time_s, event_window_s)
    jobs.append(partial(psd_figure, runs, output_dir))
    # The whole-run combined figure and the PSD cost about as much as the zoomed one and the 5 single ones.
    child_jobs = [0, len(jobs) - 1]
    if processes < 2 or not hasattr(os, "fork"):
        return [job() for job in jobs]
    # Build matplotlib's mathtext parser (the $^2$ of the labels) once, before the fork.
    MathTextParser("agg").parse("$^2$", dpi=110)
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid == 0:  # the child: draw its share, report by the exit status only
        code = 1
        try:
            for index in child_jobs:
                jobs[index]()
            code = 0
        finally:
            os._exit(code)
    written: dict[int, Path] = {}
    try:
        for index, job in enumerate(jobs):
            if index not in child_jobs:
                written[index] = job()
    finally:
        _, status = os.waitpid(pid, 0)
    for index in child_jobs:
        path = output_dir / ("psd.png" if index else "time_series.png")
        written[index] = path if status == 0 and path.exists() else jobs[index]()
    return [written[index] for index in range(len(jobs))]


def welch_psd(values: np.ndarray, fs_hz: float, segment_s: float = 4.0) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD (Hann, 50 % overlap, ``segment_s`` segments, fewer samples if shorter)."""
    values = np.asarray(values, dtype=float)
    nperseg = int(min(values.size, max(16, round(segment_s * fs_hz))))
    return signal.welch(values, fs=fs_hz, nperseg=nperseg)


def psd_figure(runs: Sequence[RunData], output_dir: Path) -> Path:
    """PSDs of z_s'' and z_def of every run, log-log."""
    output_dir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 8))
    for index, run in enumerate(runs):
        fs = 1.0 / run.sample_time_s
        for ax, values in zip(axes, (run.sprung_accel_m_s2, run.deflection_m)):
            f, p = welch_psd(values, fs)
            ax.loglog(f[1:], p[1:], label=run.label, linewidth=1.0, color=f"C{index % 10}")
    axes[0].set_ylabel("PSD z_s'' [(m/s$^2$)$^2$/Hz]")
    axes[1].set_ylabel("PSD z_def [m$^2$/Hz]")
    axes[1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    _legend(axes[0])
    fig.tight_layout()
    return _save(fig, output_dir / "psd.png")


# (y label, scale, ChassisState field): motion (left column) and rate (right column) per row.
CHASSIS_SERIES = (
    (("heave [mm]", 1e3, "heave_m"), ("heave rate [m/s]", 1.0, "heave_rate_m_s")),
    (("pitch [deg] (> 0 nose down)", float(np.degrees(1.0)), "pitch_rad"),
     ("pitch rate [deg/s]", float(np.degrees(1.0)), "pitch_rate_rad_s")),
    (("roll [deg] (> 0 left up)", float(np.degrees(1.0)), "roll_rad"),
     ("roll rate [deg/s]", float(np.degrees(1.0)), "roll_rate_rad_s")),
)


def chassis_figure(runs: Sequence[FullVehicleRun], path: Path, window_s: tuple[float, float] | None = None) -> Path:
    """Heave, pitch and roll and their rates of every run against time (a 3 x 2 grid)."""
    fig, axes = plt.subplots(len(CHASSIS_SERIES), 2, sharex=True, figsize=(12, 9))
    for row, pair in zip(axes, CHASSIS_SERIES):
        for ax, (ylabel, scale, name) in zip(row, pair):
            for index, run in enumerate(runs):
                ax.plot(run.chassis.time_s, scale * run.chassis.signals[name], label=run.label, linewidth=1.0,
                        color=f"C{index % 10}")
            ax.set_ylabel(ylabel)
            ax.grid(True, alpha=0.3)
    _legend(axes[0][0])
    if window_s is not None:
        axes[-1][0].set_xlim(*window_s)
        fig.suptitle(f"around the road event: {window_s[0]:.2f} s to {window_s[1]:.2f} s")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.tight_layout()
    return _save(fig, path)


def seat_accel_figure(runs: Sequence[FullVehicleRun], path: Path) -> Path:
    """The seat's vertical acceleration of every run against time, and its Welch PSD."""
    fig, axes = plt.subplots(2, 1, figsize=(10, 8))
    for index, run in enumerate(runs):
        chassis = run.chassis
        axes[0].plot(chassis.time_s, chassis.seat_accel_m_s2, label=run.label, linewidth=1.0, color=f"C{index % 10}")
        f, p = welch_psd(chassis.seat_accel_m_s2, 1.0 / chassis.sample_time_s)
        axes[1].loglog(f[1:], p[1:], label=run.label, linewidth=1.0, color=f"C{index % 10}")
    axes[0].set_ylabel("seat z'' [m/s$^2$]")
    axes[0].set_xlabel("time [s]")
    axes[1].set_ylabel("PSD seat z'' [(m/s$^2$)$^2$/Hz]")
    axes[1].set_xlabel("frequency [Hz]")
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    _legend(axes[0])
    fig.tight_layout()
    return _save(fig, path)


def full_vehicle_figures(runs: Sequence[FullVehicleRun], output_dir: Path, *,
                         event_times_s: dict[str, float] | None = None,
                         event_window_s: tuple[float, float] = (-0.25, 2.5), corners: bool = True,
                         processes: int = 2) -> list[Path]:
    """The chassis figures and (``corners``) each corner's :func:`all_figures` in ``output_dir/<corner>/``.

    ``event_times_s``: corner name -> time of that corner's road event [s] (each corner's figures
    zoom on its own; the chassis' on the earliest).
    """
    output_dir.mkdir(parents=True, exist_ok=True)
    events = {c: t for c, t in (event_times_s or {}).items() if t is not None and np.isfinite(t)}
    files = [chassis_figure(runs, output_dir / "chassis.png")]
    if events:
        first = min(events.values())
        files.append(chassis_figure(runs, output_dir / "chassis_event.png",
                                    (first + event_window_s[0], first + event_window_s[1])))
    files.append(seat_accel_figure(runs, output_dir / "seat_accel.png"))
    if corners:
        for corner in runs[0].corners:
            files += all_figures([run.corners[corner] for run in runs], output_dir / corner,
                                 event_time_s=events.get(corner), event_window_s=event_window_s, processes=processes)
    return files
