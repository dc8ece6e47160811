"""``criterion``: grid study of the performance criterion J_v (docs/method.md Sections 2 and 5).

Evaluates the LTI H-infinity design on a grid of (rho1, rho2) (and optionally Skyhook on
a grid of (alpha, c_sky)), on every core with progress (the sweep engine, docs/sweeps.md;
``--scheduler tcp://HOST:PORT`` for a Dask cluster), and writes to an output folder:
``lti_grid.csv``, ``optima.yaml``, J_v contour maps for both reference weightings, and
Bode magnitude plots (passive, both optimal LTI designs, the LPV controller frozen at
several rho). Example::

    criterion --design config/design/lti_comfort.yaml --points 19 --output /tmp/criterion \\
        --lpv config/controllers/lpv.yaml --skyhook --skyhook-output config/controllers/skyhook.yaml

Exit status (src/suspension_core/suspension_core/cli.py): 0 written; 2 bad input, nothing
done (a design or LPV file missing or invalid, a bad option, an output folder or Skyhook
file that cannot be written: all found before the grid study; a ``--scheduler`` that cannot
be reached within 30 s or has no worker); 1 an output could not be
written (each file is written to a temporary name and renamed: never half a file).
"""
from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from suspension_core.cli import (EXIT_FAILURE, EXIT_OK, EXIT_USAGE, UsageError, check_output_dir, check_output_file,
                                 print_error, write_atomically, write_text_atomically)
from suspension_core.errors import ConfigError

PROG = "criterion"


def _parse_units(text: str):
    """``--units LENGTH:FORCE`` as a UnitConvention (ConfigError naming ``--units`` for an unknown unit)."""
    from suspension_control.design.weights import FORCE_UNITS_N, LENGTH_UNITS_M, UnitConvention

    length, _, force = text.partition(":")
    units = UnitConvention(length_unit=length, force_unit=force or "N")
    if units.length_unit not in LENGTH_UNITS_M or units.force_unit not in FORCE_UNITS_N:
        raise ConfigError("--units", "units", f"unknown unit convention {text!r}")
    return units


def write_grid_csv(path: Path, study, v_sets: dict) -> None:
    """One row per grid point: parameters, extras, the four I terms and J_v per weighting."""
    from suspension_control.design.criterion import TERM_NAMES

    js = {name: study.criterion(v) for name, v in v_sets.items()}
    extras = sorted(study.extra)
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow([*study.names, *extras, *TERM_NAMES, *(f"J_{n}" for n in js)])
    for i, a in enumerate(study.values[0]):
        for j, b in enumerate(study.values[1]):
            writer.writerow([f"{a:.6g}", f"{b:.6g}", *(f"{study.extra[k][i, j]:.9g}" for k in extras),
                             *(f"{t:.9g}" for t in study.terms[i, j]), *(f"{js[n][i, j]:.9g}" for n in js)])
    write_text_atomically(path, text.getvalue())


def contour_figure(path: Path, study, v: Sequence[float], title: str, labels: tuple[str, str]) -> None:
    """J_v contour map with the optimum and the passive level marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    j = study.criterion(v)
    opt = study.optimum(v)
    fig, ax = plt.subplots(figsize=(5.6, 4.6))
    cs = ax.contourf(study.values[0], study.values[1], j.T, levels=20, cmap="viridis")
    fig.colorbar(cs, ax=ax, label="J_v")
    passive_level = opt["J_v_passive"]
    inside = bool(np.nanmin(j) < passive_level < np.nanmax(j))
    if inside:
        ax.contour(study.values[0], study.values[1], j.T, levels=[passive_level], colors="w", linestyles="--")
    ax.plot(opt[study.names[0]], opt[study.names[1]], "r*", ms=14, label=f"optimum J={opt['J_v']:.3f}")
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    where = "dashed" if inside else ("every point better" if passive_level > np.nanmax(j) else "every point worse")
    ax.set_title(f"{title}\nv = {list(v)}, passive J = {passive_level:.3f} ({where})")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    _save_png(plt, fig, path)


def _save_png(plt, fig, path: Path) -> None:
    try:
        write_atomically(path, lambda temporary: fig.savefig(temporary, dpi=110, format="png"))
    finally:
        plt.close(fig)


def bode_figure(path: Path, loops: dict, f_hz: np.ndarray | None = None) -> None:
    """Magnitude of z_s/z_r, z_def/z_r, z_s''/z_r, z_us/z_r for several closed loops."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from suspension_control.design.hinf_norm import frequency_response
    from suspension_core.linear_models import OUTPUT_NAMES

    f_hz = np.logspace(-1, np.log10(40.0), 600) if f_hz is None else f_hz
    titles = {"z_s": "z_s / z_r [m/m]", "z_def": "z_def / z_r [m/m]", "z_s_acc": "z_s'' / z_r [(m/s^2)/m]",
              "z_us": "z_us / z_r [m/m]"}
    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharex=True)
    for (label, loop), style in zip(loops.items(), ["k-", "b-", "r-", "g--", "m--", "c--", "y--", "g:", "m:"]):
        g = np.abs(frequency_response(loop, 2 * np.pi * f_hz)[:, :, 0])
        for ax, name in zip(axes.flat, ("z_s", "z_def", "z_s_acc", "z_us")):
            ax.loglog(f_hz, g[:, OUTPUT_NAMES.index(name)], style, lw=1.2, label=label)
    for ax, name in zip(axes.flat, ("z_s", "z_def", "z_s_acc", "z_us")):
        ax.set_title(titles[name], fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    _save_png(plt, fig, path)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="criterion", description=__doc__.split("\n\n")[0])
    parser.add_argument("--design", required=True, help="design YAML giving the vehicle and the weights")
    parser.add_argument("--output", required=True, help="output folder (created)")
    parser.add_argument("--points", type=int, default=19, help="grid points per axis (default 19)")
    parser.add_argument("--range", type=float, nargs=2, default=(0.1, 1.0), metavar=("MIN", "MAX"),
                        help="range of rho1 and rho2 (default 0.1 1)")
    parser.add_argument("--units", default=None,
                        help="override the unit convention of the weights, LENGTH:FORCE (e.g. m:N, cm:N, m:kN)")
    parser.add_argument("--gamma-relaxation", type=float, default=None, help="override the design file's value")
    parser.add_argument("--workers", type=int, default=None, help="processes (default: every core)")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run the grid points on this Dask cluster instead (docs/sweeps.md)")
    parser.add_argument("--lpv", default=None, help="LPV vertex-controller file to add to the Bode plot, frozen at rho")
    parser.add_argument("--skyhook", action="store_true", help="also tune Skyhook on (alpha, c_sky)")
    parser.add_argument("--skyhook-c-range", type=float, nargs=2, default=(200.0, 12000.0), metavar=("MIN", "MAX"))
    parser.add_argument("--skyhook-output", default=None, help="write the comfort-optimal Skyhook parameters here")
    parser.add_argument("--quiet", action="store_true", help="no progress output")
    return parser


def main(args: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (0 ok, 2 bad input, 1 failure)."""
    opts = build_parser().parse_args(args)
    from suspension_control.design.design_config import load_design
    from suspension_core.controller_file import ControllerFileError, load_vertex_controllers

    try:
        check_options(opts)
        spec = load_design(opts.design)
        weights = spec.weights
        if opts.units:
            weights = replace(weights, units=_parse_units(opts.units))
        lpv = load_vertex_controllers(opts.lpv) if opts.lpv else None
        out = check_output_dir(opts.output)  # before the grid study, which takes minutes
        if opts.skyhook_output:
            check_output_file(opts.skyhook_output, "--skyhook-output")
    except (UsageError, ConfigError, ControllerFileError) as exc:
        print_error(PROG, exc)
        return EXIT_USAGE
    from suspension_control.sweeps.engine import SweepError

    try:
        return _study(opts, spec, weights, lpv, out)
    except SweepError as exc:  # the --scheduler cannot be reached or has no worker: nothing computed
        print_error(PROG, f"--{exc}" if str(exc).startswith("scheduler") else exc)
        return EXIT_USAGE
    except OSError as exc:  # writable at the check; e.g. the disk filled during the study
        print_error(PROG, f"output folder {out}: cannot write {Path(exc.filename or out).name}: "
                          f"{exc.strerror or exc}")
        return EXIT_FAILURE


def check_options(opts: argparse.Namespace) -> None:
    """Refuse option values the study cannot use (:class:`UsageError`), before any work."""
    if opts.points < 2:
        raise UsageError(f"--points: must be >= 2, got {opts.points}")
    if opts.workers is not None and opts.workers < 1:
        raise UsageError(f"--workers: must be >= 1, got {opts.workers}")
    for name, (low, high) in (("--range", opts.range), ("--skyhook-c-range", opts.skyhook_c_range)):
        if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low < high):
            raise UsageError(f"{name}: expected 0 < MIN < MAX, got {low:g} {high:g}")
    if opts.gamma_relaxation is not None and not 0.0 <= opts.gamma_relaxation <= 1.0:  # as in a design file
        raise UsageError(f"--gamma-relaxation: expected 0 <= value <= 1, got {opts.gamma_relaxation:g}")
    if opts.skyhook_output and not opts.skyhook:
        raise UsageError("--skyhook-output: given without --skyhook (nothing to write)")


def _study(opts: argparse.Namespace, spec, weights, lpv, out: Path) -> int:
    """The grid studies, figures and files (after every check)."""
    from suspension_control.design.criterion import TERM_NAMES, V_COMFORT, V_ROADHOLDING, grid_study
    from suspension_control.design.lmi import synthesize_lti
    from suspension_control.design.skyhook import skyhook_loop, skyhook_point
    from suspension_control.design.study import lti_grid
    from suspension_control.design.weights import generalized_plant, implemented_controller
    from suspension_core.linear_models import controller_loop, passive_loop
    from suspension_core.skyhook import save_skyhook_parameters

    relax = spec.gamma_relaxation if opts.gamma_relaxation is None else opts.gamma_relaxation
    vehicle = spec.vehicle
    grid = np.linspace(opts.range[0], opts.range[1], opts.points)
    v_sets = {"comfort": V_COMFORT, "roadholding": V_ROADHOLDING}
    sensors = spec.sensors
    study = lti_grid(vehicle, weights, grid, grid, gamma_relaxation=relax, workers=opts.workers,
                     progress=not opts.quiet, sensors=sensors, scheduler=opts.scheduler)
    write_grid_csv(out / "lti_grid.csv", study, v_sets)
    units = f"{weights.units.length_unit}:{weights.units.force_unit}"
    optima = {"units": units, "gamma_relaxation": relax, "grid_points": int(opts.points) ** 2,
              "measurement": sensors.to_dict(),
              "failed_points": study.errors, "elapsed_s": study.elapsed_s,
              "passive_terms": {n: float(t) for n, t in zip(TERM_NAMES, study.passive)}}
    for name, v in v_sets.items():
        optima[f"lti_{name}"] = study.optimum(v)
        contour_figure(out / f"jv_{name}.png", study, v, f"H-infinity LTI, {name} weighting, units {units}",
                       ("rho1", "rho2"))
    loops = {"passive": passive_loop(vehicle)}
    for name in v_sets:
        o = optima[f"lti_{name}"]
        result = synthesize_lti(generalized_plant(vehicle, weights, o["rho1"], o["rho2"], sensors=sensors),
                                gamma_relaxation=relax)
        loops[f"LTI {name} ({o['rho1']:.2f}, {o['rho2']:.2f})"] = controller_loop(
            vehicle, implemented_controller(result.controllers[0], sensors), vehicle.damping_n_s_m, sensors.inputs)
    if lpv is not None:
        low, high = lpv.bounds[0] if lpv.n_params else (0.0, 0.0)
        for rho in np.linspace(low, high, 3):
            k = lpv.blended([rho], form="continuous")
            loops[f"LPV frozen {lpv.parameter_names[0] if lpv.n_params else 'rho'}={rho:.2f}"] = controller_loop(vehicle, k, lpv.c0_n_s_per_m, lpv.inputs)
    if opts.skyhook:
        alphas = np.linspace(0.0, 1.0, opts.points)
        c_values = np.linspace(opts.skyhook_c_range[0], opts.skyhook_c_range[1], opts.points)
        sky = grid_study(skyhook_point, (vehicle,), ("alpha", "c_sky_n_s_per_m"), alphas, c_values, study.passive,
                         workers=opts.workers, progress=not opts.quiet, label="Skyhook grid",
                         scheduler=opts.scheduler)
        write_grid_csv(out / "skyhook_grid.csv", sky, v_sets)
        for name, v in v_sets.items():
            optima[f"skyhook_{name}"] = sky.optimum(v)
            contour_figure(out / f"jv_skyhook_{name}.png", sky, v, f"Skyhook, {name} weighting",
                           ("alpha", "c_sky [N s/m]"))
        best = optima["skyhook_comfort"]
        loops[f"Skyhook comfort (alpha={best['alpha']:.2f}, c={best['c_sky_n_s_per_m']:.0f})"] = skyhook_loop(
            vehicle, best["alpha"], best["c_sky_n_s_per_m"])
        if opts.skyhook_output:
            save_skyhook_parameters(opts.skyhook_output, best["alpha"], best["c_sky_n_s_per_m"], {
                "criterion": "J_v, v = {10, 10, 1, 1} (comfort), normalized over the grid",
                "grid": {"alpha": [0.0, 1.0], "c_sky_n_s_per_m": list(opts.skyhook_c_range), "points": opts.points},
                "J_v": best["J_v"], "J_v_passive": best["J_v_passive"],
                "terms_over_passive": best["terms_over_passive"],
                "roadholding_optimum": {k: optima["skyhook_roadholding"][k] for k in ("alpha", "c_sky_n_s_per_m")},
            })
    bode_figure(out / "bode.png", loops)
    write_text_atomically(out / "optima.yaml", yaml.safe_dump(optima, sort_keys=False))
    print(f"criterion: {opts.points}x{opts.points} grid, units {units}, gamma relaxation {relax}, "
          f"{study.elapsed_s:.1f} s, {len(study.errors)} failed points")
    print("passive terms: " + ", ".join(f"{n}={t:.4g}" for n, t in zip(TERM_NAMES, study.passive)))
    for key in [k for k in optima if k.startswith(("lti_", "skyhook_"))]:
        o = optima[key]
        names = [n for n in ("rho1", "rho2", "alpha", "c_sky_n_s_per_m") if n in o]
        print(f"{key}: " + ", ".join(f"{n}={o[n]:.4g}" for n in names)
              + f", J_v={o['J_v']:.4f} (passive {o['J_v_passive']:.4f}); terms/passive: "
              + ", ".join(f"{n}={r:.3f}" for n, r in o["terms_over_passive"].items()))
    print(f"written to {out}")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
