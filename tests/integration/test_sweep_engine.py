"""The sweep engine (suspension_control.sweeps.engine) on real Dask clusters.

The embedded LocalCluster with 1 and 2 workers and a cluster of ``dask scheduler`` and two
``dask worker`` processes started here give the same records; a sweep killed mid-way
resumes without running its recorded tasks again (a marker file per execution counts
them); a worker killed mid-task loses no result; a failing task is recorded with its error;
an unreachable scheduler is refused in one line within the timeout.

Run as a script (``python test_sweep_engine.py OUTPUT MARKERS``), this file is the sweep
process the interruption test kills.
"""
from __future__ import annotations

import json
import os
import socket
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from suspension_control.sweeps.engine import (MANIFEST_FILE, SweepError, SweepIncomplete, load_results, run_sweep,
                                               task_seed)

pytestmark = pytest.mark.slow

SWEEP_SEED = 16


def cheap_task(task: dict) -> dict:
    """A pure-Python task: a marker per execution, seeded noise, a refusal at x = 3."""
    Path(task["markers"], f"{task['task_id']}.{os.getpid()}.{uuid.uuid4().hex}").touch()
    if task["kind"] == "lti":
        return lti_task(task)
    if task.get("die_if") and Path(task["die_if"]).exists():
        os._exit(3)   # the worker process dies under the task: an engine-side failure (KilledWorker at last)
    if task["delay_s"]:
        time.sleep(task["delay_s"])  # stands for work: the kill tests need tasks still running
    if task["x"] == 3:
        raise ValueError("x = 3 is refused\nsecond line")
    rng = np.random.default_rng(task["seed"])
    return {"y": task["x"] ** 2 + float(rng.normal()), "label": f"x{task['x']}", "even": task["x"] % 2 == 0}


def lti_task(task: dict) -> dict:
    """A real criterion grid point: the LTI H-infinity design at (rho1, rho2) and its four terms."""
    from suspension_control.design.criterion import TERM_NAMES
    from suspension_control.design.study import lti_point
    from suspension_control.design.weights import UnitConvention, WeightParameters
    from suspension_core.vehicle import VehicleParameters

    weights = WeightParameters(units=UnitConvention("m", "kN"))
    terms, extra = lti_point(task["x"] / 10.0, 0.5, VehicleParameters(), weights, 0.02)
    return {**dict(zip(TERM_NAMES, map(float, terms))), "gamma": extra["gamma"]}


def make_tasks(markers: Path, count: int, delay_s: float = 0.0, lti: bool = True) -> list[dict]:
    tasks = [{"task_id": f"t{x:03d}", "kind": "cheap", "x": x, "seed": task_seed(SWEEP_SEED, f"t{x:03d}"),
              "delay_s": delay_s, "markers": str(markers)} for x in range(count)]
    if lti:
        tasks.append({"task_id": "lti", "kind": "lti", "x": 3, "seed": 0, "delay_s": 0.0, "markers": str(markers)})
    return tasks


def executions(markers: Path) -> dict[str, int]:
    counts: dict[str, int] = {}
    for marker in markers.iterdir():
        task_id = marker.name.split(".")[0]
        counts[task_id] = counts.get(task_id, 0) + 1
    return counts


def recorded_ids(output: Path) -> list[str]:
    return list(load_results(output)["task_id"]) if output.is_dir() else []


def wait_for(condition, timeout_s: float, what: str) -> None:
    """Poll ``condition`` until true; the deadline only bounds a failure."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(0.05)


def _importable_from() -> str:
    """The sys.path entry that makes this module importable by its name (for the dask worker processes)."""
    depth = len(__name__.split("."))
    return str(Path(__file__).resolve().parents[depth - 1])


def start_cluster(start_process, tmp_path: Path, nanny: bool = True) -> tuple[str, list]:
    """A ``dask scheduler`` on a free port and two one-thread ``dask worker`` processes; (address, processes).

    The test stops them (:func:`stop_cluster`); the fixture's teardown is the backstop.
    """
    scheduler_file = tmp_path / "scheduler.json"
    # The scheduler too unpickles the task graph: it imports the task function's module.
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([_importable_from(), os.environ.get("PYTHONPATH", "")]))
    scheduler = start_process(["dask", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                               "--scheduler-file", str(scheduler_file)], name="dask-scheduler", env=env)
    wait_for(lambda: scheduler_file.exists() and scheduler_file.stat().st_size > 0, 30, "the scheduler file")
    address = json.loads(scheduler_file.read_text())["address"]
    workers = [start_process(["dask", "worker", address, "--nthreads", "1", "--no-dashboard", "--name", f"w{k}",
                              "--nanny" if nanny else "--no-nanny"], name=f"dask-worker-{k}", env=env)
               for k in range(2)]
    from distributed import Client

    with Client(address, timeout=30) as client:
        client.wait_for_workers(2, timeout=30)
    return address, [*workers, scheduler]


def stop_cluster(processes: list) -> None:
    for process in processes:
        process.interrupt(15)
    for process in processes:
        process.stop(15, timeout=10)


def comparable(columns: dict) -> dict:
    """The columns that must agree across engines (the wall time and the marker folder differ)."""
    return {k: v for k, v in columns.items() if k not in ("wall_time_s", "markers")}


def assert_same_columns(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for name in a:
        if a[name].dtype.kind == "f":
            assert np.array_equal(a[name], b[name], equal_nan=True), name
        else:
            assert list(a[name]) == list(b[name]), name


def test_embedded_1_and_2_workers_and_a_dask_cluster_record_the_same_results(tmp_path, start_process) -> None:
    runs = {}
    for name, options in (("one", {"workers": 1}), ("two", {"workers": 2})):
        (tmp_path / name).mkdir()
        run = run_sweep(make_tasks(tmp_path / name, 8), cheap_task, tmp_path / f"{name}.parquet", progress=False,
                        **options)
        assert (run.total, run.computed, run.failed) == (9, 9, 1)
        runs[name] = comparable(load_results(tmp_path / f"{name}.parquet"))
    address, processes = start_cluster(start_process, tmp_path)
    (tmp_path / "cluster").mkdir()
    run_sweep(make_tasks(tmp_path / "cluster", 8), cheap_task, tmp_path / "cluster.parquet", scheduler=address,
              progress=False)
    stop_cluster(processes)
    runs["cluster"] = comparable(load_results(tmp_path / "cluster.parquet"))
    assert_same_columns(runs["one"], runs["two"])
    assert_same_columns(runs["one"], runs["cluster"])
    results = runs["one"]
    assert list(results["task_id"]) == sorted(results["task_id"])  # ordered by task_id
    # The failing task is recorded with its one-line error; every other task finished.
    errors = dict(zip(results["task_id"], results["error"]))
    assert errors.pop("t003") == "ValueError: x = 3 is refused second line" and set(errors.values()) == {None}
    lti = list(results["task_id"]).index("lti")
    assert results["gamma"][lti] > 0 and results["I_zs_0_5"][lti] > 0 and np.isnan(results["gamma"][lti + 1])
    # The noise is the task's own seed's: the same number, whatever ran it.
    x5 = list(results["task_id"]).index("t005")
    assert results["y"][x5] == 25 + np.random.default_rng(task_seed(SWEEP_SEED, "t005")).normal()


def test_resume_refuses_another_sweeps_output(tmp_path) -> None:
    (tmp_path / "m").mkdir()
    output = tmp_path / "out"
    run_sweep(make_tasks(tmp_path / "m", 3, lti=False), cheap_task, output, workers=1, progress=False)
    changed = make_tasks(tmp_path / "m", 3, lti=False)
    changed[1]["x"] = 7
    with pytest.raises(SweepError, match="task 't001' was recorded with other parameters") as err:
        run_sweep(changed, cheap_task, output, workers=1, progress=False)
    assert "\n" not in str(err.value)
    with pytest.raises(SweepError, match="1 recorded task"):
        run_sweep(make_tasks(tmp_path / "m", 2, lti=False), cheap_task, output, workers=1, progress=False)


def test_resume_refuses_an_output_of_another_fingerprint_in_one_line(tmp_path) -> None:
    (tmp_path / "m").mkdir()
    output = tmp_path / "out"
    tasks = make_tasks(tmp_path / "m", 2, lti=False)
    run_sweep(tasks, cheap_task, output, workers=1, progress=False, fingerprint="sweep-a")
    assert (output / MANIFEST_FILE).exists()
    again = run_sweep(tasks, cheap_task, output, workers=1, progress=False, fingerprint="sweep-a")
    assert (again.skipped, again.computed) == (2, 0)
    with pytest.raises(SweepError, match="written by another sweep") as err:
        run_sweep(tasks, cheap_task, output, workers=1, progress=False, fingerprint="sweep-b")
    assert "\n" not in str(err.value)
    (tmp_path / "plain").mkdir()
    run_sweep(tasks, cheap_task, tmp_path / "plain", workers=1, progress=False)   # records, no manifest
    with pytest.raises(SweepError, match="without a _sweep.json"):
        run_sweep(tasks, cheap_task, tmp_path / "plain", workers=1, progress=False, fingerprint="sweep-a")


def test_a_task_lost_to_the_engine_is_not_recorded_and_a_new_run_computes_it(tmp_path) -> None:
    markers, output, die = tmp_path / "markers", tmp_path / "out", tmp_path / "die"
    markers.mkdir()
    die.touch()
    tasks = make_tasks(markers, 3, lti=False)
    tasks[1]["die_if"] = str(die)   # t001 kills its worker each time: KilledWorker after the allowed retries
    with pytest.raises(SweepIncomplete, match=r"did not finish, e\.g\. 't00\d' \(KilledWorker") as err:
        run_sweep(tasks, cheap_task, output, workers=1, progress=False)
    assert "\n" not in str(err.value)
    # The task and any task queued on its dying worker are left out, never recorded as failed.
    columns = load_results(output) if output.is_dir() else {"task_id": [], "error": []}
    recorded = list(columns["task_id"])
    assert "t001" not in recorded and set(columns["error"]) <= {None}
    die.unlink()
    run = run_sweep(tasks, cheap_task, output, workers=1, progress=False)
    assert (run.skipped, run.computed, run.failed) == (len(recorded), 3 - len(recorded), 0)
    assert list(load_results(output)["task_id"]) == ["t000", "t001", "t002"]


def test_a_cluster_restart_mid_sweep_keeps_the_finished_records(tmp_path, start_process) -> None:
    address, processes = start_cluster(start_process, tmp_path)
    markers, output = tmp_path / "markers", tmp_path / "out"
    markers.mkdir()
    tasks = make_tasks(markers, 12, delay_s=0.5, lti=False)
    outcome: dict = {}

    def sweep() -> None:
        try:
            run_sweep(tasks, cheap_task, output, scheduler=address, progress=False)
        except Exception as exc:  # noqa: BLE001 - the test asserts on what the sweep raised
            outcome["error"] = exc

    thread = threading.Thread(target=sweep)
    thread.start()
    wait_for(lambda: len(recorded_ids(output)) >= 2, 30, "2 recorded tasks")
    from distributed import Client

    with Client(address, timeout=30) as other:
        other.restart()   # cancels every task of the cluster, the sweep's too
    thread.join(timeout=60)
    assert not thread.is_alive()
    error = outcome.get("error")
    assert isinstance(error, SweepIncomplete) and "did not finish" in str(error) and "\n" not in str(error), error
    recorded = recorded_ids(output)
    assert 2 <= len(recorded) < 12 and set(load_results(output)["error"]) == {None}
    run = run_sweep(tasks, cheap_task, output, scheduler=address, progress=False)
    assert run.skipped == len(recorded) and recorded_ids(output) == [t["task_id"] for t in tasks]
    stop_cluster(processes)


def test_parts_left_by_a_killed_run_are_merged_with_every_column_when_nothing_is_pending(tmp_path) -> None:
    import shutil

    import pyarrow.parquet as pq

    (tmp_path / "m").mkdir()
    tasks = make_tasks(tmp_path / "m", 5, lti=False)[3:]   # t003 fails (no result columns), t004 does not
    output, other = tmp_path / "out", tmp_path / "other"
    run_sweep(tasks[:1], cheap_task, output, workers=1, progress=False)
    run_sweep(tasks[1:], cheap_task, other, workers=1, progress=False)
    (part,) = other.glob("part-*.parquet")
    shutil.copy(part, output / "part-zzz.parquet")   # two parts, as a run killed before its merge leaves them
    run = run_sweep(tasks, cheap_task, output, workers=1, progress=False)
    assert (run.skipped, run.computed) == (2, 0)
    assert len(list(output.glob("part-*.parquet"))) == 1
    columns = load_results(output)
    assert list(columns["task_id"]) == ["t003", "t004"] and np.isnan(columns["y"][0]) and columns["y"][1] > 15
    table = pq.read_table(output)   # any Parquet reader: the one part holds every column
    assert {"y", "label", "even", "error"} <= set(table.column_names) and table.num_rows == 2


def test_a_killed_sweep_resumes_without_running_its_recorded_tasks_again(tmp_path, start_process) -> None:
    markers, output = tmp_path / "markers", tmp_path / "results.parquet"
    markers.mkdir()
    sweep = start_process([sys.executable, __file__, str(output), str(markers)], name="sweep")
    wait_for(lambda: len(recorded_ids(output)) >= 4 or not sweep.running(), 60, "4 recorded tasks")
    assert sweep.running(), sweep.tail()
    sweep.interrupt(9)  # SIGKILL to its session: the sweep and its cluster die at once, nothing flushed
    sweep.wait(timeout=10)
    before = set(recorded_ids(output))
    assert 4 <= len(before) < 16
    run = run_sweep(make_tasks(markers, 16, delay_s=0.2, lti=False), cheap_task, output, workers=2, progress=False)
    assert run.skipped == len(before) and run.computed == 16 - len(before)
    assert recorded_ids(output) == [f"t{x:03d}" for x in range(16)]
    counts = executions(markers)
    assert all(counts[task_id] == 1 for task_id in before), counts
    assert set(counts) == set(recorded_ids(output))


def test_a_worker_killed_mid_task_loses_no_result(tmp_path, start_process) -> None:
    address, processes = start_cluster(start_process, tmp_path, nanny=False)
    markers, output = tmp_path / "markers", tmp_path / "results.parquet"
    markers.mkdir()
    tasks = [t for t in make_tasks(markers, 6, delay_s=1.0, lti=False) if t["x"] != 3]
    finished: dict = {}
    thread = threading.Thread(target=lambda: finished.update(run=run_sweep(tasks, cheap_task, output,
                                                                           scheduler=address, progress=False)))
    thread.start()
    victim = processes[0]
    victim_pid = str(victim.proc.pid)
    wait_for(lambda: any(m.name.split(".")[1] == victim_pid for m in markers.iterdir()), 30,
             "a task started on the first worker")
    started = next(m.name.split(".")[0] for m in markers.iterdir() if m.name.split(".")[1] == victim_pid)
    assert started not in recorded_ids(output)
    victim.interrupt(9)
    thread.join(timeout=60)
    assert not thread.is_alive() and finished["run"].failed == 0
    results = load_results(output)
    assert list(results["task_id"]) == [t["task_id"] for t in tasks] and set(results["error"]) == {None}
    assert executions(markers)[started] == 2  # run again on the surviving worker
    stop_cluster(processes[1:])


def test_an_unreachable_scheduler_is_refused_in_one_line_within_the_timeout(tmp_path) -> None:
    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    start = time.monotonic()
    with pytest.raises(SweepError) as err:
        run_sweep(make_tasks(tmp_path, 2, lti=False), cheap_task, tmp_path / "out", scheduler=f"tcp://127.0.0.1:{port}",
                  timeout_s=2.0, progress=False)
    assert time.monotonic() - start < 10
    assert str(err.value).startswith(f"scheduler tcp://127.0.0.1:{port}: unreachable within 2 s")
    assert "\n" not in str(err.value)


if __name__ == "__main__":
    # The sweep process of the interruption test: 16 tasks of 0.2 s on two embedded workers.
    run_sweep(make_tasks(Path(sys.argv[2]), 16, delay_s=0.2, lti=False), cheap_task, sys.argv[1], workers=2,
              progress=False)
