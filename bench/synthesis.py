"""Benchmark of the offline design: LTI synthesis, 2-vertex LPV synthesis, 19 x 19 criterion grid.

Run: ``source ros2_ws/env.sh && python bench/synthesis.py [--repeats 15] [--skip-grid]``

Times are end to end (plant building, cvxpy modelling, Clarabel, controller rebuild and
the independent H-infinity verification) with the solver time reported separately.
Targets on the 2-core machine: LTI median <= 50 ms, LPV <= 150 ms, grid <= 20 s.
"""
from __future__ import annotations

import argparse
import os
import statistics
import time
from pathlib import Path

import numpy as np

from suspension_control.design.design_config import load_design
from suspension_control.design.lmi import synthesize_lti, synthesize_polytopic
from suspension_control.design.study import lti_grid
from suspension_control.design.weights import generalized_plant

REPO = Path(__file__).resolve().parents[1]


def _time(fn, repeats: int) -> tuple[list[float], list[float], list[float]]:
    total, solver, setup = [], [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        total.append(time.perf_counter() - t0)
        solver.append(result.solve_time_s)
        setup.append(result.setup_time_s)
    return total, solver, setup


def _line(label: str, samples: tuple[list[float], list[float], list[float]], target_s: float) -> None:
    total, solver, setup = samples
    med = statistics.median(total)
    print(f"{label:<38s} median {med * 1e3:7.1f} ms (min {min(total) * 1e3:6.1f}, max {max(total) * 1e3:6.1f}); "
          f"solver {statistics.median(solver) * 1e3:6.1f} ms, cvxpy modelling {statistics.median(setup) * 1e3:5.1f} ms, "
          f"rest (plant, rebuild, verification) {(med - statistics.median(solver) - statistics.median(setup)) * 1e3:5.1f} ms; "
          f"target {target_s * 1e3:.0f} ms -> {med / target_s:.2f} x target")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--skip-grid", action="store_true")
    opts = parser.parse_args()
    spec = load_design(REPO / "config" / "design" / "lti_comfort.yaml")
    v, w = spec.vehicle, spec.weights
    load = os.getloadavg()
    print(f"machine: {os.cpu_count()} cores, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} "
          "(shared with other work now: timings are noisy)")
    print(f"weights in {w.units.length_unit}/{w.units.force_unit}")
    relax = spec.gamma_relaxation
    rhos = iter(np.random.default_rng(0).uniform(0.1, 1.0, size=(10 * opts.repeats + 10, 2)))

    t0 = time.perf_counter()
    cold = synthesize_lti(generalized_plant(v, w, 0.5, 0.5))
    print(f"{'LTI, first call (cvxpy compiles)':<38s} {(time.perf_counter() - t0) * 1e3:7.1f} ms "
          f"(solver {cold.solve_time_s * 1e3:.1f} ms)")
    _line("LTI synthesis (relaxation 0)", _time(lambda: synthesize_lti(generalized_plant(v, w, *next(rhos))),
                                                 opts.repeats), 0.050)
    _line(f"LTI synthesis (relaxation {relax})", _time(
        lambda: synthesize_lti(generalized_plant(v, w, *next(rhos)), gamma_relaxation=relax), opts.repeats), 0.050)
    lpv_plants = lambda: [generalized_plant(v, w, r, 1.0 - r) for r in (0.1, 0.9)]  # noqa: E731
    synthesize_polytopic(lpv_plants())
    _line("LPV 2-vertex synthesis (relaxation 0)", _time(lambda: synthesize_polytopic(lpv_plants()), opts.repeats), 0.150)
    _line(f"LPV 2-vertex synthesis (relaxation {relax})", _time(
        lambda: synthesize_polytopic(lpv_plants(), gamma_relaxation=relax), opts.repeats), 0.150)
    if opts.skip_grid:
        return
    grid = np.linspace(0.1, 1.0, 19)
    for relax in (0.0, spec.gamma_relaxation):
        study = lti_grid(v, w, grid, grid, gamma_relaxation=relax, workers=2, progress=False)
        print(f"{f'19 x 19 criterion grid, 2 workers (relax {relax})':<38s} {study.elapsed_s:7.2f} s for 361 points "
              f"({study.elapsed_s / 361 * 1e3:.1f} ms/point wall), {len(study.errors)} failed; target 20 s -> "
              f"{study.elapsed_s / 20.0:.2f} x target")


if __name__ == "__main__":
    main()
