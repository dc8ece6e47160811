"""Closed-loop runs as real ROS graphs: plant, controllers and recorder as separate processes,
or as one composed process (``RunSpec.composed``: ``ros2 run suspension_control compose``).

A run has one plant, one recorder and one or more controller nodes: the quarter car's one
controller, the full vehicle's four corner controllers (each in its corner's namespace,
``NodeSpec.namespace``) or one node for the whole vehicle. Each process is started with
``ros2 run`` (the real ros2cli where there is one, the project's stand-in otherwise),
exactly as a user would start it by hand. A run ends when the plant reaches the scenario's
duration; the controllers are then stopped with Ctrl-C and the recorder stops by itself
once the topics fall idle. Used by ``ros2 run
suspension_control demo`` and by the closed-loop integration tests.

This module starts and watches processes; it imports nothing from ROS (progress display
is optional and lives in :mod:`suspension_control.cli.demo`).
"""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence


class RunError(RuntimeError):
    """A process of a closed-loop run failed; the message includes the tail of its log."""


# Fast DDS maps domain d to UDP ports 7400 + 250 d + ...: 232 is the last that fits.
DOMAIN_IDS = range(1, 233)
_DOMAIN_LOCK_PATTERN = "/tmp/suspension-ros-domain-{}.lock"
_claimed_domains: dict[int, Any] = {}


def claim_domain_id(domain_id: int | None = None) -> int:
    """Take a ROS domain no other run of this project on the machine holds, for this process's life.

    Each demo, test session and benchmark claims its own domain with a lock file
    (``/tmp/suspension-ros-domain-<id>.lock``, released when the process ends), so that
    two graphs on one machine never mix. ``domain_id`` claims that one domain (RunError if
    it is held); None takes a free one in :data:`DOMAIN_IDS` (0, every ROS program's
    default, is never taken).
    """
    import fcntl
    import random

    if domain_id is not None and domain_id not in DOMAIN_IDS:
        raise RunError(f"ROS domain {domain_id}: outside {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1}")
    if domain_id in _claimed_domains:
        return domain_id
    candidates = [domain_id] if domain_id is not None else random.Random(os.getpid() ^ time.time_ns()).sample(
        list(DOMAIN_IDS), len(DOMAIN_IDS))
    for candidate in candidates:
        handle = open(_DOMAIN_LOCK_PATTERN.format(candidate), "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _claimed_domains[candidate] = handle  # kept open: the lock lasts as long as the process
        return candidate
    if domain_id is not None:
        raise RunError(f"ROS domain {domain_id} is held by another run of this project on this machine")
    raise RunError(f"every ROS domain {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} is held by another run")


def _param_value(value: Any) -> str:
    """A parameter value as ``-p NAME:=VALUE`` takes it (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):  # a YAML flow sequence: ["/a", "/b"], [1.0, 2.0]
        return json.dumps(list(value))
    return str(value)


@dataclass
class NodeSpec:
    """How to start one node: ``ros2 run <package> <executable> --ros-args ...``.

    ``namespace`` (e.g. ``/front_left``) starts the node there (``-r __ns:=/front_left``):
    its relative topic names resolve under it.
    """

    package: str
    executable: str
    params_file: str | None = None
    overrides: dict[str, Any] = field(default_factory=dict)
    extra_args: list[str] = field(default_factory=list)
    namespace: str | None = None

    def ros_args(self) -> list[str]:
        """The node's own ROS arguments (what follows ``--ros-args``)."""
        args = []
        if self.namespace:
            args += ["-r", f"__ns:={self.namespace}"]
        if self.params_file:
            args += ["--params-file", str(self.params_file)]
        for name, value in self.overrides.items():
            args += ["-p", f"{name}:={_param_value(value)}"]
        return args

    def argv(self) -> list[str]:
        return ["ros2", "run", self.package, self.executable, *self.extra_args, "--ros-args", *self.ros_args()]


def compose_argv(nodes: Sequence[NodeSpec]) -> list[str]:
    """``ros2 run suspension_control compose`` with ``nodes`` (each component named as its executable)."""
    args = ["ros2", "run", "suspension_control", "compose"]
    for node in nodes:
        if node.extra_args:
            raise RunError(f"{node.executable}: arguments before --ros-args ({node.extra_args}) cannot be composed")
        args += ["--node", node.executable, *node.ros_args()]
    return args


@dataclass
class RunSpec:
    """One closed-loop run: a plant, its controller nodes and a recorder.

    ``controllers`` holds one node (the quarter car's controller, or one node for the whole
    vehicle) or several (one per corner, each in its corner's namespace); a single NodeSpec
    is taken as a list of one.
    """

    label: str
    plant: NodeSpec
    controllers: list[NodeSpec]
    recorder: NodeSpec
    bag_path: Path
    log_dir: Path
    timeout_s: float = 300.0
    recorder_idle_timeout_s: float = 20.0
    #: One process, one executor (``ros2 run suspension_control compose``; lockstep only)
    #: instead of one process per node.
    composed: bool = False

    def __post_init__(self) -> None:
        if isinstance(self.controllers, NodeSpec):
            self.controllers = [self.controllers]
        if not self.controllers:
            raise RunError(f"[{self.label}] a run needs at least one controller node")

    @property
    def controller(self) -> NodeSpec:
        """The run's one controller node (ValueError if it has several)."""
        if len(self.controllers) != 1:
            raise ValueError(f"[{self.label}] has {len(self.controllers)} controller nodes: use .controllers")
        return self.controllers[0]

    def nodes(self) -> list[NodeSpec]:
        """Every node of the run, in the order a composed graph lists them."""
        return [self.plant, *self.controllers, self.recorder]

    def log_path(self, role: str) -> Path:
        """Where the process of ``role`` logs: ``<log_dir>/<label>-<role>.log``, every space and
        ``/`` of the name a ``-`` (``controller /car2/front_left``: ``lpv-controller-car2-front_left.log``),
        so that a nested namespace names a file in ``log_dir``, not a folder under it."""
        words = [word for word in re.split(r"[\s/]+", f"{self.label} {role}") if word]
        return self.log_dir / f"{'-'.join(words)}.log"


def controller_role(node: NodeSpec) -> str:
    """How logs and errors name a controller node: ``controller``, or ``controller /front_left``."""
    return f"controller {node.namespace}" if node.namespace else "controller"


@dataclass
class RunResult:
    label: str
    bag_path: Path
    wall_time_s: float
    plant_output: str


class ManagedProcess:
    """A subprocess in a session of its own, its output in a log file, stopped like Ctrl-C.

    Used by the closed-loop runs here and by the test fixtures (``tests/conftest.py``).
    """

    def __init__(self, argv: list[str], log_path: Path, env: Mapping[str, str] | None = None,
                 name: str | None = None) -> None:
        self.name = name or Path(argv[0]).name
        self.argv = argv
        self.log_path = log_path
        self._sent: set[int] = set()
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(argv, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=None if env is None else dict(env),
                                     start_new_session=True)

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def tail(self, lines: int = 25) -> str:
        return "\n".join(self.output().splitlines()[-lines:])

    def running(self) -> bool:
        return self.proc.poll() is None

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    def interrupt(self, sig: int = signal.SIGINT) -> None:
        """Send ``sig`` to the process group without waiting (several processes stop at once).

        Once only: a second Ctrl-C would cut the node's own shutdown short.
        """
        if self.running() and sig not in self._sent:
            self._sent.add(sig)
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                pass

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` to the process group (unless :meth:`interrupt` did), wait, then SIGKILL it
        if needed; the exit code."""
        if self.running():
            self.interrupt(sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5.0)
        if not self._log.closed:
            self._log.close()
        return self.proc.returncode


def run_closed_loop(spec: RunSpec, env: Mapping[str, str] | None = None,
                    on_poll: Callable[[], None] | None = None) -> RunResult:
    """Run one closed loop to the end of its scenario and return where its bag is.

    Parameters
    ----------
    spec : RunSpec
        The nodes and where the bag and logs go (``<label>-<role>.log`` per process:
        ``lpv-plant.log``, ``lpv-controller.log`` or ``lpv-controller-front_left.log``).
    env : mapping, optional
        Environment of the processes (default: this process's).
    on_poll : callable, optional
        Called about every 50 ms while the plant runs (progress display).

    Raises
    ------
    RunError
        A process exited with an error (a controller that exits before the plant is named
        by the run's label and its namespace), or the run did not end within ``spec.timeout_s``.
    """
    env = dict(os.environ if env is None else env)
    spec.log_dir.mkdir(parents=True, exist_ok=True)
    spec.bag_path.parent.mkdir(parents=True, exist_ok=True)
    if spec.bag_path.exists():
        spec.bag_path.unlink()
    procs: list[ManagedProcess] = []

    def start(name: str, argv: list[str]) -> ManagedProcess:
        proc = ManagedProcess(argv, spec.log_path(name), env, name)
        procs.append(proc)
        return proc

    t0 = time.monotonic()
    if spec.composed:
        return _run_composed(spec, start, procs, t0, on_poll)
    try:
        recorder = start("recorder", spec.recorder.argv())
        controllers = [start(controller_role(node), node.argv()) for node in spec.controllers]
        plant = start("plant", spec.plant.argv())

        def others_alive() -> None:
            # The recorder may close its bag by itself (idle) while the plant shuts down;
            # any other exit before the plant's is a failure.
            failed = next((c for c in controllers if not c.running()), None)
            if failed is None and not recorder.running() and recorder.proc.returncode != 0:
                failed = recorder
            if failed is not None:
                raise RunError(f"[{spec.label}] the {failed.name} exited early (code "
                               f"{failed.proc.returncode}):\n{failed.tail()}")

        _watch(plant, spec, t0, on_poll, others_alive)
        if plant.proc.returncode != 0:
            raise RunError(f"[{spec.label}] the plant failed (code {plant.proc.returncode}):\n{plant.tail()}")
        for controller in controllers:  # all at once: their shutdowns overlap
            controller.interrupt(signal.SIGINT)
        for controller in controllers:
            if controller.stop(signal.SIGINT) not in (0, -signal.SIGINT):
                raise RunError(f"[{spec.label}] the {controller.name} failed (code {controller.proc.returncode}):"
                               f"\n{controller.tail()}")
        deadline = time.monotonic() + spec.recorder_idle_timeout_s
        while recorder.running() and time.monotonic() < deadline:
            time.sleep(0.05)
        if recorder.stop(signal.SIGINT) not in (0, -signal.SIGINT):
            raise RunError(f"[{spec.label}] the recorder failed (code {recorder.proc.returncode}):\n"
                           f"{recorder.tail()}")
        if not spec.bag_path.exists():
            raise RunError(f"[{spec.label}] the recorder wrote no bag at {spec.bag_path}:\n{recorder.tail()}")
        return RunResult(spec.label, spec.bag_path, time.monotonic() - t0, plant.output())
    finally:
        for proc in reversed(procs):
            proc.interrupt(signal.SIGINT)
        for proc in reversed(procs):
            proc.stop(signal.SIGINT)


def _run_composed(spec: RunSpec, start: Callable[[str, list[str]], ManagedProcess], procs: list[ManagedProcess],
                  t0: float, on_poll: Callable[[], None] | None) -> RunResult:
    """:func:`run_closed_loop` of a composed graph: one process, ended by the plant."""
    try:
        graph = start("graph", compose_argv(spec.nodes()))
        _watch(graph, spec, t0, on_poll)
        if graph.proc.returncode != 0:
            raise RunError(f"[{spec.label}] the composed graph failed (code {graph.proc.returncode}):\n"
                           f"{graph.tail()}")
        if not spec.bag_path.exists():
            raise RunError(f"[{spec.label}] the recorder wrote no bag at {spec.bag_path}:\n{graph.tail()}")
        return RunResult(spec.label, spec.bag_path, time.monotonic() - t0, graph.output())
    finally:
        for proc in reversed(procs):
            proc.stop(signal.SIGINT)


def _watch(main: ManagedProcess, spec: RunSpec, t0: float, on_poll: Callable[[], None] | None,
           check: Callable[[], None] | None = None) -> None:
    """Wait for ``main`` (the plant, or the composed graph) to exit, about every 50 ms calling
    ``check`` (RunError if another process failed) and ``on_poll``; RunError after the run's timeout."""
    while main.running():
        if check is not None:
            check()
        if time.monotonic() - t0 > spec.timeout_s:
            raise RunError(f"[{spec.label}] the run did not finish within {spec.timeout_s:.0f} s;"
                           f" {main.name} log:\n{main.tail()}")
        if on_poll is not None:
            on_poll()
        time.sleep(0.05)
