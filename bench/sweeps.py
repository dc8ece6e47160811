"""Benchmark of the sweep engine (suspension_control.sweeps.engine): rate, overhead, the criterion grid on it.

Run: ``source ros2_ws/env.sh && python bench/sweeps.py [--workers 1 2] [--noop-tasks 50 400] [--points 19]
[--skip-grid]``

- no-op tasks (the task function returns at once) on the embedded cluster, 1 and 2 workers,
  in memory and written to Parquet: wall time and tasks/s at two sweep sizes, and from their
  difference the engine's per-task overhead (submission, scheduling, transfer, recording)
  apart from the fixed cost of starting the cluster;
- the criterion grid (``study.lti_grid`` of ``config/design/lti_comfort.yaml``, its gamma
  relaxation) of ``--points`` x ``--points`` on 1 and 2 workers, beside the figures of the
  private process pool it replaces (bench/README.md, "synthesis.py");
- a projection to a 64-worker cluster: ``T = start + w + N c / 64 + N o``, with o the per-task
  overhead and start the cluster's start of the no-op sweeps, w a worker's warm-up (its first
  point's imports and solver set-up: a 1-point grid on 1 worker, less start, o and c) and c the
  per-point cost on 1 worker, ``c = (T1 - start - w - N o) / N`` from the grid's time T1 (the
  scheduler and the recording are serial: they bound the rate at 1 / o tasks/s; the workers warm
  up in parallel, once each).
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from suspension_control.design.design_config import load_design
from suspension_control.design.study import lti_grid
from suspension_control.sweeps.engine import run_sweep

REPO = Path(__file__).resolve().parents[1]
#: The private ProcessPoolExecutor's 19 x 19 grid (bench/README.md, "synthesis.py", 2026-12-16 commit 23ea591).
POOL_19X19_S = {1: 34.63, 2: 16.88}
CLUSTER_WORKERS = 64


def noop(task: dict) -> dict:
    """A task that does nothing: what is left is the engine's own cost."""
    return {"value": task["x"]}


def _load() -> str:
    load = os.getloadavg()
    return f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"


def _noop_sweep(count: int, workers: int, output: Path | None) -> float:
    tasks = [{"task_id": f"{k:06d}", "x": k} for k in range(count)]
    start = time.perf_counter()
    run = run_sweep(tasks, noop, output, workers=workers, progress=False)
    assert run.computed == count and run.failed == 0
    return time.perf_counter() - start


def bench_noop(sizes: list[int], workers: list[int]) -> dict[int, tuple[float, float]]:
    """Per worker count: (fixed start-up s, per-task overhead s) of the Parquet-writing sweep."""
    print(f"no-op tasks on the embedded cluster, {_load()} at the start:", flush=True)
    fits = {}
    for count in workers:
        for mode in ("memory", "parquet"):
            times = []
            for size in sizes:
                with tempfile.TemporaryDirectory() as folder:
                    times.append(_noop_sweep(size, count, None if mode == "memory" else Path(folder) / "out"))
            per_task = (times[-1] - times[0]) / (sizes[-1] - sizes[0])
            fixed = times[0] - per_task * sizes[0]
            cells = ", ".join(f"{n} tasks {t:.2f} s ({n / t:.0f} tasks/s)" for n, t in zip(sizes, times))
            print(f"  {count} worker(s), {mode:7s}: {cells}; start-up {fixed:.2f} s, overhead "
                  f"{per_task * 1e3:.2f} ms/task ({1 / per_task:.0f} tasks/s at most)", flush=True)
            if mode == "parquet":
                fits[count] = (fixed, per_task)
    return fits


def _grid_s(spec, grid: np.ndarray, workers: int) -> tuple[float, int]:
    study = lti_grid(spec.vehicle, spec.weights, grid, grid, gamma_relaxation=spec.gamma_relaxation,
                     workers=workers, progress=False, sensors=spec.sensors)
    return study.elapsed_s, len(study.errors)


def bench_warmup() -> float:
    """Wall time of a 1-point grid on 1 fresh worker: the start, one task's overhead, a warm-up and one point."""
    spec = load_design(REPO / "config" / "design" / "lti_comfort.yaml")
    elapsed_s, _ = _grid_s(spec, np.array([0.5]), 1)
    print(f"criterion grid 1 x 1 on 1 worker (the warm-up): {elapsed_s:.2f} s, {_load()} after", flush=True)
    return elapsed_s


def bench_grid(points: int, workers: list[int]) -> dict[int, float]:
    spec = load_design(REPO / "config" / "design" / "lti_comfort.yaml")
    grid = np.linspace(0.1, 1.0, points)
    print(f"criterion grid {points} x {points} (study.lti_grid, relaxation {spec.gamma_relaxation:g}) on the "
          f"engine, {_load()} at the start:", flush=True)
    times = {}
    for count in workers:
        elapsed_s, errors = _grid_s(spec, grid, count)
        times[count] = elapsed_s
        before = f"; the private pool: {POOL_19X19_S[count]:.1f} s" if points == 19 and count in POOL_19X19_S else ""
        print(f"  {count} worker(s): {elapsed_s:.2f} s, {points * points / elapsed_s:.1f} points/s, "
              f"{errors} failed{before}", flush=True)
    return times


def project(points: int, grid_s: dict[int, float], one_point_s: float, fits: dict[int, tuple[float, float]]) -> None:
    count = points * points
    start_s, overhead_s = fits[min(fits)]
    # T1 = start + w + N (c + o) and T_one = start + w + c + o: c from their difference, then w.
    cost_s = (grid_s[1] - one_point_s) / (count - 1) - overhead_s if 1 in grid_s and count > 1 else float("nan")
    warmup_s = one_point_s - start_s - cost_s - overhead_s
    total = start_s + warmup_s + count * cost_s / CLUSTER_WORKERS + count * overhead_s
    print(f"projection to {CLUSTER_WORKERS} workers: per point {cost_s * 1e3:.1f} ms of work, a worker's warm-up "
          f"{warmup_s:.2f} s, engine overhead {overhead_s * 1e3:.2f} ms/task, start-up {start_s:.2f} s: "
          f"{points} x {points} in {total:.2f} s (rate bound {1 / overhead_s:.0f} tasks/s; work alone "
          f"{count * cost_s / CLUSTER_WORKERS:.2f} s)")
    for n in (10_000, 100_000):
        t = start_s + warmup_s + n * cost_s / CLUSTER_WORKERS + n * overhead_s
        print(f"  {n} such tasks: {t:.0f} s ({n / t:.0f} tasks/s)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--noop-tasks", type=int, nargs=2, default=[50, 400], metavar=("SMALL", "LARGE"))
    parser.add_argument("--points", type=int, default=19)
    parser.add_argument("--skip-grid", action="store_true")
    opts = parser.parse_args()
    fits = bench_noop(sorted(opts.noop_tasks), opts.workers)
    if not opts.skip_grid:
        one_point_s = bench_warmup()
        grid_s = bench_grid(opts.points, opts.workers)
        project(opts.points, grid_s, one_point_s, fits)


if __name__ == "__main__":
    main()
