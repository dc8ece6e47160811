"""The sweep engine: independent tasks on dask.distributed, one Parquet record per finished task.

A sweep is a sequence of tasks, each a mapping with a unique ``task_id`` and its
parameters, and one module-level function ``function(task) -> {name: value}`` (flat:
numbers, strings, bools). :func:`run_sweep` runs every task on a Dask cluster (by default
an embedded ``LocalCluster`` of processes with one thread each: cvxpy is not
thread-safe), appends each finished task's record to a Parquet dataset as soon as the
engine receives it, and on a new start skips the tasks already recorded.
:func:`load_results` reads the records back as numpy columns. docs/sweeps.md describes
the output format and how to run against a cluster. No ROS.

Results do not depend on the engine, the number of workers or the order of completion:
a task's function sees only its own task, and randomness is seeded per task with
:func:`task_seed` (a hash of the sweep's seed and the task_id, never a position).
"""
from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import numbers
import os
import signal
import sys
import threading
import time
import uuid
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

import numpy as np

#: Columns every record has besides its parameters and results.
RESERVED_COLUMNS: tuple[str, ...] = ("task_id", "task_digest", "error", "wall_time_s")
#: Default bound on connecting to a scheduler and on waiting for its first worker [s].
DEFAULT_TIMEOUT_S = 30.0
#: Part files of the dataset; a part is written under a dot-name and renamed (readers skip dot-names).
_PART_PREFIX = "part-"
_PART_SUFFIX = ".parquet"
#: Progress lines at most this often [s] (and always at the end).
_PROGRESS_PERIOD_S = 0.2
#: The output's manifest: the sweep's fingerprint (Parquet readers skip names starting with _ or .).
MANIFEST_FILE = "_sweep.json"


class SweepError(Exception):
    """A sweep that cannot run or cannot be read; the message is one line naming the cause."""


class SweepIncomplete(SweepError):
    """A sweep that started but did not finish every task (cancelled, lost to the engine, or a write failed).

    The tasks recorded so far stay in the output; a new run on it computes the others.
    """


@dataclass
class SweepRun:
    """What one call of :func:`run_sweep` did.

    Attributes
    ----------
    total : int
        Tasks in the sweep.
    skipped : int
        Tasks already recorded in the output (resumed), not run again.
    computed : int
        Tasks run by this call.
    failed : int
        Of those, the ones whose record has an ``error``.
    elapsed_s : float
        Wall time of the call (cluster start included).
    records : list of dict
        The records of the tasks run by this call, ordered by ``task_id`` (without an
        output path: every task's).
    """

    total: int
    skipped: int
    computed: int
    failed: int
    elapsed_s: float
    records: list


def task_seed(sweep_seed: int, task_id: str) -> int:
    """The seed of a task's randomness: a stable hash of the sweep's seed and the task_id.

    The same on every machine, in every process and whatever the order the tasks run in
    (unlike ``hash()``, salted per process, or a counter over the tasks). Returns a
    non-negative 63-bit integer, fit for :func:`numpy.random.default_rng`.
    """
    digest = hashlib.sha256(f"{int(sweep_seed)}/{task_id}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python value it holds (other values unchanged)."""
    return value.item() if isinstance(value, np.generic) else value


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, (str, bool, numbers.Number))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not a number, string, bool or list of them")


def _digest(task: Mapping) -> str:
    """A stable fingerprint of a task's definition (its id and parameters): refuses resuming another sweep."""
    text = json.dumps(task, sort_keys=True, default=_json_default, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _prepare_tasks(tasks: Sequence[Mapping]) -> list[dict]:
    """The tasks as plain dicts, each with its digest; SweepError for a malformed sweep."""
    prepared, seen = [], set()
    for index, task in enumerate(tasks):
        if not isinstance(task, Mapping):
            raise SweepError(f"task {index}: expected a mapping with a 'task_id', got {type(task).__name__}")
        task_id = task.get("task_id")
        if not isinstance(task_id, str) or not task_id:
            raise SweepError(f"task {index}: 'task_id' must be a non-empty string, got {task_id!r}")
        if task_id in seen:
            raise SweepError(f"task {index}: duplicate task_id {task_id!r}")
        seen.add(task_id)
        reserved = [k for k in task if k in RESERVED_COLUMNS and k != "task_id"]
        if reserved:
            raise SweepError(f"task {task_id!r}: parameter name {reserved[0]!r} is reserved for the engine")
        plain = {str(k): _plain(v) for k, v in task.items()}
        try:
            digest = _digest(plain)
        except TypeError as exc:
            raise SweepError(f"task {task_id!r}: a parameter is not serializable: {exc}") from None
        prepared.append({"task": plain, "digest": digest})
    return prepared


#: Longest error text recorded for a task (a long exception message is cut).
_ERROR_CHARS = 500


def _one_line(exc: BaseException) -> str:
    """``Type: message`` on one line (line breaks and runs of blanks as one space)."""
    text = " ".join(str(exc).split())
    line = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    return line if len(line) <= _ERROR_CHARS else line[:_ERROR_CHARS - 3] + "..."


def _record(task: dict, digest: str, results: Mapping | None, error: str | None, wall_time_s: float) -> dict:
    """A record: the task's parameters (lists as JSON text), its results, error and wall time."""
    record: dict[str, Any] = {}
    for key, value in task.items():
        record[key] = value if _is_scalar(value) else json.dumps(value, sort_keys=True, default=_json_default)
    record["task_digest"] = digest
    if results is not None:
        record.update(results)
    record["error"] = error
    record["wall_time_s"] = wall_time_s
    return record


def _execute(function: Callable, task: dict, digest: str) -> dict:
    """Run one task (on a worker) and return its record; a failure is recorded, never raised."""
    start = time.perf_counter()
    try:
        results = function(dict(task))
        if not isinstance(results, Mapping):
            raise TypeError(f"the task function returned {type(results).__name__}, not a mapping")
        checked = {}
        for key, value in results.items():
            value = _plain(value)
            if not isinstance(key, str) or key in RESERVED_COLUMNS or key in task:
                raise ValueError(f"result name {key!r} is reserved or is a parameter name")
            if not _is_scalar(value) or isinstance(value, complex):
                raise TypeError(f"result {key!r} is {type(value).__name__}, not a number, string or bool")
            checked[key] = value
        return _record(task, digest, checked, None, time.perf_counter() - start)
    except Exception as exc:  # noqa: BLE001 - a failed task is recorded with its error, the sweep goes on
        return _record(task, digest, None, _one_line(exc), time.perf_counter() - start)


# -- the output dataset ---------------------------------------------------------------------
def _part_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob(f"{_PART_PREFIX}*{_PART_SUFFIX}") if p.is_file())


def _read_table(folder: Path):
    """Every record of the dataset (one per task_id, first occurrence kept), or None when there is none."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = []
    for part in _part_files(folder):
        try:
            tables.append(pq.read_table(part))
        except (OSError, pa.ArrowException) as exc:
            raise SweepError(f"{part}: not a readable Parquet part ({_one_line(exc)})") from None
    if not tables:
        return None
    try:
        # One schema over every part: a part of failed tasks only lacks the result columns, a column
        # may be null in one part and typed in another (a reader of the first part's schema drops them).
        schema = pa.unify_schemas([t.schema for t in tables], promote_options="permissive")
        table = pa.concat_tables(tables, promote_options="permissive").select(schema.names)
    except pa.ArrowException as exc:
        raise SweepError(f"{folder}: parts with incompatible columns ({_one_line(exc)})") from None
    if "task_id" not in table.column_names:
        raise SweepError(f"{folder}: no 'task_id' column (not a sweep's output)")
    first: dict[str, int] = {}
    for index, task_id in enumerate(table.column("task_id").to_pylist()):
        first.setdefault(task_id, index)
    return table.take([first[k] for k in sorted(first)])


def _write_part(folder: Path, records: list[dict], run_id: str, sequence: int) -> None:
    """Write records as one part file: to a dot-name first, then renamed (never half a part)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    name = f"{_PART_PREFIX}{run_id}-{sequence:06d}{_PART_SUFFIX}"
    temporary = folder / f".{name}.tmp"
    names = list(dict.fromkeys(name for record in records for name in record))  # from_pylist sees only the first
    try:
        table = pa.Table.from_pydict({name: [record.get(name) for record in records] for name in names})
        pq.write_table(table, temporary)
    except pa.ArrowException as exc:
        temporary.unlink(missing_ok=True)
        raise SweepIncomplete(f"{folder}: cannot write the records ({_one_line(exc)})") from None
    os.replace(temporary, folder / name)


def _compact(folder: Path, run_id: str) -> None:
    """Merge the parts into one (written, then the old parts removed: a crash leaves duplicates, never a loss)."""
    import pyarrow.parquet as pq

    parts = _part_files(folder)
    if len(parts) < 2:
        return
    table = _read_table(folder)
    name = f"{_PART_PREFIX}{run_id}-compact{_PART_SUFFIX}"
    temporary = folder / f".{name}.tmp"
    pq.write_table(table, temporary)
    os.replace(temporary, folder / name)
    for part in parts:
        part.unlink(missing_ok=True)


def _open_output(output_path: str | os.PathLike) -> Path:
    folder = Path(output_path)
    if folder.exists() and not folder.is_dir():
        raise SweepError(f"output {folder}: exists and is not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for stale in folder.glob(f".{_PART_PREFIX}*.tmp"):  # a part being written when a run was killed
            stale.unlink()
    except OSError as exc:
        raise SweepError(f"output {folder}: cannot create or write: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise SweepError(f"output {folder}: not writable")
    return folder


def _recorded_digests(folder: Path) -> dict[str, str]:
    table = _read_table(folder)
    if table is None:
        return {}
    if "task_digest" not in table.column_names:
        raise SweepError(f"{folder}: no 'task_digest' column (not written by this engine)")
    return dict(zip(table.column("task_id").to_pylist(), table.column("task_digest").to_pylist()))


def _check_resume(folder: Path, prepared: list[dict], recorded: dict[str, str]) -> None:
    """Refuse to resume an output that another sweep definition wrote."""
    ids = {p["task"]["task_id"] for p in prepared}
    for p in prepared:
        task_id = p["task"]["task_id"]
        if task_id in recorded and recorded[task_id] != p["digest"]:
            raise SweepError(f"output {folder}: task {task_id!r} was recorded with other parameters "
                             "(another sweep's output: use a new output path)")
    foreign = sorted(set(recorded) - ids)
    if foreign:
        raise SweepError(f"output {folder}: {len(foreign)} recorded task(s) are not in this sweep, e.g. "
                         f"{foreign[0]!r} (another sweep's output: use a new output path)")


def sweep_fingerprint(config: Any, files: Sequence[str | os.PathLike]) -> str:
    """A fingerprint of a sweep: its checked configuration and the contents of every file it reads.

    ``config`` is JSON-serializable (e.g. the sweep file's block); ``files`` are read here, so a
    change in a vehicle, controller or design file changes the fingerprint though its name does not.
    """
    hasher = hashlib.sha256(json.dumps(config, sort_keys=True, default=_json_default, allow_nan=True).encode())
    for path in sorted({str(Path(p).resolve()) for p in files}):
        hasher.update(b"\0" + path.encode() + b"\0")
        try:
            hasher.update(hashlib.sha256(Path(path).read_bytes()).digest())
        except OSError as exc:
            raise SweepError(f"{path}: cannot read: {exc.strerror or exc}") from None
    return hasher.hexdigest()[:32]


def _check_manifest(folder: Path, fingerprint: str | None, has_records: bool) -> None:
    """Refuse an output another sweep wrote (another fingerprint); write the manifest of a new one."""
    if fingerprint is None:
        return
    manifest = folder / MANIFEST_FILE
    if manifest.exists():
        try:
            recorded = json.loads(manifest.read_text()).get("fingerprint")
        except (OSError, ValueError, AttributeError):
            raise SweepError(f"output {folder}: {MANIFEST_FILE} is not a sweep manifest") from None
        if recorded != fingerprint:
            raise SweepError(f"output {folder}: written by another sweep (its configuration or a file it reads "
                             "changed since): use a new output path")
        return
    if has_records:
        raise SweepError(f"output {folder}: records without a {MANIFEST_FILE} (another sweep's output?): "
                         "use a new output path")
    temporary = folder / f".{MANIFEST_FILE}.tmp"
    try:
        temporary.write_text(json.dumps({"fingerprint": fingerprint}) + "\n")
        os.replace(temporary, manifest)
    except OSError as exc:
        raise SweepError(f"output {folder}: cannot write {MANIFEST_FILE}: {exc.strerror or exc}") from None


# -- the cluster ------------------------------------------------------------------------------
def default_workers() -> int:
    """The embedded cluster's size: the cores this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


@contextmanager
def _quiet_distributed(level: int = logging.CRITICAL) -> Iterator[None]:
    """Silence distributed's own log lines (connection retries, shutdown chatter) for a while."""
    logger = logging.getLogger("distributed")
    before = logger.level
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.setLevel(before)


@contextmanager
def _client(scheduler: str | None, workers: int, timeout_s: float) -> Iterator[Any]:
    """A dask.distributed Client: on an embedded LocalCluster, or connected to ``scheduler``."""
    from distributed import Client, LocalCluster

    if scheduler is None:
        with _quiet_distributed(logging.ERROR):
            # No dashboard; the scheduler's HTTP endpoint on a free port (not 8787, which another may hold).
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"},
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
        try:
            yield client
        finally:
            with _quiet_distributed():
                client.close()
                cluster.close()
        return
    if not isinstance(scheduler, str) or "://" not in scheduler:
        raise SweepError(f"scheduler: expected an address tcp://HOST:PORT, got {scheduler!r}")
    try:
        with _quiet_distributed():
            client = Client(scheduler, timeout=timeout_s)
    except (OSError, TimeoutError, ValueError) as exc:
        raise SweepError(f"scheduler {scheduler}: unreachable within {timeout_s:g} s "
                         f"({type(exc).__name__})") from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout_s)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"scheduler {scheduler}: no worker joined within {timeout_s:g} s "
                             f"({type(exc).__name__})") from None
        yield client
    finally:
        with _quiet_distributed():
            client.close()


@contextmanager
def _sigterm_as_exit() -> Iterator[None]:
    """SIGTERM ends the sweep as Ctrl-C does: the cluster is shut down, the recorded parts stay."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        raise SystemExit(128 + signum)

    before = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, before)


class _Progress:
    """``[label] done/total tasks, F failed, R tasks/s, T s`` on stderr, rewritten in place."""

    def __init__(self, label: str, total: int, skipped: int, enabled: bool) -> None:
        self.label, self.total, self.done, self.enabled = label, total, skipped, enabled
        self.computed = self.failed = 0
        self.start = time.perf_counter()
        self.last = -math.inf
        if enabled and skipped:
            print(f"[{label}] resuming: {skipped} of {total} tasks already recorded", file=sys.stderr, flush=True)

    def update(self, computed: int, failed: int, final: bool = False) -> None:
        self.computed += computed
        self.done += computed
        self.failed += failed
        now = time.perf_counter()
        if not self.enabled or (not final and now - self.last < _PROGRESS_PERIOD_S):
            return
        self.last = now
        elapsed = now - self.start
        rate = self.computed / elapsed if elapsed > 0 else 0.0
        print(f"\r[{self.label}] {self.done}/{self.total} tasks, {self.failed} failed, {rate:.1f} tasks/s, "
              f"{elapsed:.1f} s", end="\n" if final else "", file=sys.stderr, flush=True)


def run_sweep(tasks: Sequence[Mapping], function: Callable[[dict], Mapping], output_path: str | os.PathLike | None,
              *, scheduler: str | None = None, workers: int | None = None, progress: bool = True,
              timeout_s: float = DEFAULT_TIMEOUT_S, label: str = "sweep", fingerprint: str | None = None) -> SweepRun:
    """Run every task of a sweep on a Dask cluster, recording each result as it arrives.

    Parameters
    ----------
    tasks : sequence of mappings
        Each with a unique ``task_id`` (str) and its parameters (numbers, strings, bools, or
        lists of them, stored as JSON text); the names ``task_digest``, ``error`` and
        ``wall_time_s`` are the engine's.
    function : callable
        ``function(task) -> {name: value}``, flat results (numbers, strings, bools, None),
        names distinct from the parameters'. Module-level (it is pickled to the workers,
        which must be able to import its module). An exception it raises is recorded as
        the task's ``error`` (one line) and the sweep goes on.
    output_path : path or None
        A folder (created) holding the Parquet dataset, one part file per batch of
        finished tasks, merged into one at the end. Tasks already recorded there are
        skipped; a recorded task whose parameters differ, or one not in ``tasks``, is
        refused (:class:`SweepError`). None: nothing written, every record returned.
    scheduler : str, optional
        ``tcp://HOST:PORT`` of a running Dask scheduler (``workers`` is then unused).
        Default: an embedded LocalCluster of ``workers`` processes of one thread each.
    workers : int, optional
        Size of the embedded cluster (default: the cores available, at most one per task).
    progress : bool
        Print done/total, failures and the rate to stderr.
    timeout_s : float
        Bound on connecting to ``scheduler`` and on waiting for its first worker.
    label : str
        Name shown in the progress line.
    fingerprint : str, optional
        What defines the sweep beyond its tasks (its configuration and the files it reads,
        e.g. :func:`sweep_fingerprint`): kept in the output's manifest (``_sweep.json``), and an
        output whose manifest holds another one is refused, so that rows of two sweeps never mix.

    Returns
    -------
    SweepRun

    Raises
    ------
    SweepError
        A malformed task list, an output that cannot be written or belongs to another
        sweep, an unreachable scheduler or one without workers: one line each.
    SweepIncomplete
        (a SweepError) The sweep started but a task did not finish (cancelled, lost to the
        engine, e.g. its worker killed too often) or a record could not be written: the
        records written so far stay, a new run computes the rest.
    """
    start = time.perf_counter()
    if workers is not None and (not isinstance(workers, numbers.Integral) or workers < 1):
        raise SweepError(f"workers: must be an integer >= 1, got {workers!r}")
    if not (isinstance(timeout_s, numbers.Real) and timeout_s > 0):
        raise SweepError(f"timeout_s: must be > 0, got {timeout_s!r}")
    prepared = _prepare_tasks(tasks)
    folder = None
    skipped = 0
    pending = prepared
    if output_path is not None:
        folder = _open_output(output_path)
        recorded = _recorded_digests(folder)
        _check_manifest(folder, fingerprint, bool(recorded))
        _check_resume(folder, prepared, recorded)
        pending = [p for p in prepared if p["task"]["task_id"] not in recorded]
        skipped = len(prepared) - len(pending)
    shown = _Progress(label, len(prepared), skipped, progress)
    records: list[dict] = []
    failed = 0
    run_id = f"{time.strftime('%Y%m%dT%H%M%S')}-{uuid.uuid4().hex[:8]}"
    if pending:
        size = min(workers or default_workers(), len(pending))
        with _sigterm_as_exit(), _client(scheduler, size, float(timeout_s)) as client:
            records, failed = _run_on(client, pending, function, folder, run_id, shown)
    if folder is not None:   # also when nothing was pending: the parts a killed run left become one
        try:
            _compact(folder, run_id)
        except OSError as exc:
            raise SweepIncomplete(f"output {folder}: cannot merge the parts: {exc.strerror or exc} "
                                  "(every record is kept in its part)") from None
    shown.update(0, 0, final=True)
    records.sort(key=lambda r: r["task_id"])
    return SweepRun(total=len(prepared), skipped=skipped, computed=len(records), failed=failed,
                    elapsed_s=time.perf_counter() - start, records=records)


def _run_on(client, pending: list[dict], function: Callable, folder: Path | None, run_id: str,
            shown: _Progress) -> tuple[list[dict], int]:
    """Submit the pending tasks and record them as they finish (each task once)."""
    from distributed import as_completed

    run = functools.partial(_execute, function)
    futures = client.map(run, [p["task"] for p in pending], [p["digest"] for p in pending], pure=False)
    task_of = {f.key: p for f, p in zip(futures, pending)}
    records: list[dict] = []
    failed = 0
    sequence = 0
    unfinished: list[tuple[str, str]] = []   # (task_id, why): cancelled or lost to the engine, not recorded
    # batches(): every future finished since the last batch; each batch is one part file, so a
    # record is on disk before the engine waits again, and fast tasks do not make one file each.
    for batch in as_completed(futures, with_results=True, raise_errors=False).batches():
        fresh = []
        for future, result in batch:
            p = task_of.pop(future.key)
            # Only a finished future holds a record: a task function's exception is in it (_execute).
            # An error here is the engine's (KilledWorker, an unpicklable task), a cancelled future the
            # cluster's (a restart): left unrecorded, so that a new run on the output computes them again.
            if future.status == "finished" and isinstance(result, dict):
                fresh.append(result)
            else:
                why = _one_line(result[1]) if future.status == "error" and isinstance(result, tuple) \
                    else future.status
                unfinished.append((p["task"]["task_id"], why))
            future.release()
        if folder is not None and fresh:
            try:
                _write_part(folder, fresh, run_id, sequence)
            except OSError as exc:
                raise SweepIncomplete(f"output {folder}: cannot write the records: {exc.strerror or exc} "
                                      f"({len(records)} tasks recorded by this run)") from None
            sequence += 1
        records.extend(fresh)
        new_failures = sum(1 for r in fresh if r["error"] is not None)
        failed += new_failures
        shown.update(len(fresh), new_failures)
    if unfinished:
        unfinished.sort()
        raise SweepIncomplete(f"{len(unfinished)} task(s) did not finish, e.g. {unfinished[0][0]!r} "
                              f"({unfinished[0][1]}); {len(records)} recorded by this run: run again to compute "
                              "the others")
    return records, failed


def load_results(output_path: str | os.PathLike) -> dict[str, np.ndarray]:
    """The records of a sweep's output as numpy columns, ordered by ``task_id``.

    A dict rather than a pandas DataFrame: pandas is not among the project's dependencies
    (the engine needs only dask, distributed and pyarrow). Numeric columns are float or int
    arrays (a missing value, e.g. a failed task's result, is NaN); strings, bools with
    gaps and parameters stored as JSON text are object arrays (None where missing).
    Works on the output of a sweep still running or killed: every part written so far.

    Raises
    ------
    SweepError
        No such folder, or parts that are not a sweep's.
    """
    folder = Path(output_path)
    if not folder.is_dir():
        raise SweepError(f"{folder}: no sweep output (no such folder)")
    table = _read_table(folder)
    if table is None:
        return {"task_id": np.array([], dtype=object)}
    return {name: table.column(name).to_numpy() for name in table.column_names if name != "task_digest"}
