"""`ros2 run suspension_control sweep` on the shipped small Monte Carlo config, as a user runs it.

The embedded engine with 2 workers: one Parquet row per (sample, strategy) task, the report and its
figures written; a second run on the same folder finds every task recorded and computes none (the
dataset's files are left as they were). A changed sweep file on an output another version of it
wrote is refused in one line, exit 2.
"""
from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from suspension_control.sweeps.engine import load_results
from suspension_control.sweeps.report import FIGURE_KPIS

pytestmark = pytest.mark.slow

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "sweeps" / "monte_carlo_small.yaml"
SAMPLES, STRATEGIES = 24, ("passive", "lti", "lpv", "skyhook")


def _sweep(output: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", "run", "suspension_control", "sweep", str(CONFIG), "--output", str(output),
                           "--workers", "2", "--quiet"], capture_output=True, text=True, timeout=180, cwd=REPO)


def _dataset(folder: Path) -> dict[str, tuple[int, int]]:
    return {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in sorted(folder.iterdir())}


def test_the_small_monte_carlo_sweep_writes_its_rows_and_report_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    first = _sweep(out)
    assert first.returncode == 0, first.stdout[-2000:] + first.stderr[-2000:]
    count = SAMPLES * len(STRATEGIES)
    assert f"{count} tasks ({count} computed, 0 already recorded)" in first.stdout
    columns = load_results(out / "results.parquet")
    ids = list(columns["task_id"])
    assert sorted(ids) == sorted(f"s{i:04d}-{s}" for i in range(SAMPLES) for s in STRATEGIES)
    assert all(e is None for e in columns["error"])
    for name in ("sprung_mass_kg", "actuator_bandwidth_hz", "max_pole_real_1_s", "I_zs_acc_4_30",
                 "road_wk_rms_accel_m_s2", "step_peak_abs_deflection_m", "step_end_stop_time_s"):
        assert len(columns[name]) == count and np.all(np.isfinite(columns[name].astype(float))), name
    # One car per sample, the same for every strategy.
    mass = dict(zip(ids, columns["sprung_mass_kg"]))
    assert all(mass[f"s0005-{s}"] == mass["s0005-passive"] for s in STRATEGIES)
    report = (out / "report.md").read_text()
    for word in ("## Robustness", "## Worst samples", "| lpv | 24 |", "unstable"):
        assert word in report, word
    for column, _ in FIGURE_KPIS:
        figure = out / f"ecdf_{column}.png"
        assert figure.stat().st_size > 1000 and f"({figure.name})" in report

    before = _dataset(out / "results.parquet")
    second = _sweep(out)
    assert second.returncode == 0, second.stderr[-2000:]
    assert f"{count} tasks (0 computed, {count} already recorded)" in second.stdout
    assert _dataset(out / "results.parquet") == before


def test_a_resumed_output_of_a_changed_sweep_is_refused_in_one_line(tmp_path: Path) -> None:
    import yaml

    config = tmp_path / "tiny.yaml"
    block = {"kind": "monte_carlo", "samples": 1, "seed": 3, "strategies": [{"name": "passive"}],
             "step": {"duration_s": 1.5, "time_s": 0.5}, "road": {"duration_s": 1.5}}
    config.write_text(yaml.safe_dump({"sweep": block}))
    out = tmp_path / "out"

    def run() -> subprocess.CompletedProcess:
        return subprocess.run(["ros2", "run", "suspension_control", "sweep", str(config), "--output", str(out),
                               "--workers", "1", "--quiet"], capture_output=True, text=True, timeout=120, cwd=REPO)

    first = run()
    assert first.returncode == 0, first.stderr[-2000:]
    config.write_text(yaml.safe_dump({"sweep": dict(block, force_bound_n=2000.0)}))
    second = run()
    assert second.returncode == 2
    lines = second.stderr.strip().splitlines()
    assert len(lines) == 1 and "written by another sweep" in lines[0], second.stderr
