"""Shared pytest fixtures.

Every test session claims a ROS domain of its own (a lock file per domain, shared with the
demo and the benchmarks), so that two test runs on one machine (or a demo beside them)
never cross-talk. Child processes started by the tests inherit it. Discovery and sockets
stay on this machine through the environment of ros2_ws/env.sh (config/dds/loopback.xml).
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Iterator

import pytest

from suspension_control.experiment import ManagedProcess, claim_domain_id

REPO_ROOT = Path(__file__).resolve().parents[1]
CONFIG_DIR = REPO_ROOT / "config"


if "SUSPENSION_TEST_DOMAIN_ID" not in os.environ:
    os.environ["SUSPENSION_TEST_DOMAIN_ID"] = str(claim_domain_id())
os.environ["ROS_DOMAIN_ID"] = os.environ["SUSPENSION_TEST_DOMAIN_ID"]


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """The repository's ``config/`` folder."""
    return CONFIG_DIR


@pytest.fixture
def rclpy_context() -> Iterator[object]:
    """An initialized rclpy Context of its own, shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


@pytest.fixture
def start_process(tmp_path: Path) -> Iterator[Callable[..., ManagedProcess]]:
    """Start subprocesses (e.g. ``["ros2", "run", pkg, exe, ...]``); all are stopped at teardown.

    Each is a :class:`suspension_control.experiment.ManagedProcess` (output in a log file,
    ``wait``, ``stop`` like Ctrl-C), the same class the closed-loop runs use.
    """
    started: list[ManagedProcess] = []

    def _start(argv: list[str], name: str | None = None, env: dict[str, str] | None = None) -> ManagedProcess:
        label = name or Path(argv[3] if len(argv) > 3 and argv[:2] == ["ros2", "run"] else argv[0]).name
        proc = ManagedProcess(argv, tmp_path / f"{label}-{len(started)}.log", env=env, name=label)
        started.append(proc)
        return proc

    yield _start
    for proc in reversed(started):
        proc.stop()


def _lowpass_controller(gain_n_m: float, corner_hz: float, direct_n_m: float, order: int):
    """u_hinf = -(direct + gain / (s / w + 1)^order) z_def: a chain of first-order low passes."""
    import numpy as np

    from suspension_core.state_space import StateSpace

    w = 2.0 * np.pi * corner_hz
    a = -w * np.eye(order) + w * np.eye(order, k=-1)
    b = np.zeros((order, 1))
    b[0, 0] = w
    c = np.zeros((1, order))
    c[0, -1] = -gain_n_m
    return StateSpace(a, b, c, np.array([[-direct_n_m]]))


@pytest.fixture(scope="session")
def lowpass_controller() -> Callable[..., object]:
    """``f(gain_n_m, corner_hz, direct_n_m, order)``: a known stable controller of any order (see above)."""
    return _lowpass_controller


def _with_acceleration_feedback(controller, c_sky_n_s_per_m: float, time_constant_s: float = 1.0):
    """A two-input controller ``[z_def, z_s''] -> u_hinf``: ``controller`` (input z_def) minus ``c_sky v``.

    ``v' = -v / tau + z_s''`` is the leaky integral of the chassis acceleration (the chassis
    velocity estimate of the Skyhook strategy), an extra state; the direct term of the
    acceleration is 0 in continuous time.
    """
    import numpy as np

    from suspension_core.state_space import StateSpace

    n = controller.A.shape[0]
    a = np.block([[controller.A, np.zeros((n, 1))], [np.zeros((1, n)), np.full((1, 1), -1.0 / time_constant_s)]])
    b = np.block([[controller.B, np.zeros((n, 1))], [np.zeros((1, 1)), np.ones((1, 1))]])
    c = np.hstack([controller.C, np.full((1, 1), -float(c_sky_n_s_per_m))])
    d = np.hstack([controller.D, np.zeros((1, 1))])
    return StateSpace(a, b, c, d)


@pytest.fixture(scope="session")
def acceleration_feedback() -> Callable[..., object]:
    """``f(controller, c_sky_n_s_per_m, time_constant_s=1.0)``: add a leaky-integrated z_s'' input (see above)."""
    return _with_acceleration_feedback


def _controller_set(controllers, inputs=("deflection_m",), c0_n_s_per_m: float = 1500.0,
                    sample_time_s: float = 1e-3, bounds=(0.1, 0.9)):
    """A valid vertex-controller set on the nominal car from continuous ``controllers`` (Tustin here).

    One controller: an LTI set (no parameter); two: an LPV set over rho1 in ``bounds``.
    The design hash is the real one, so the set can be saved (which also checks stability).
    """
    import numpy as np

    from suspension_core.controller_file import ControllerVertex, VertexControllerSet, design_hash
    from suspension_core.discretize import discretize
    from suspension_core.state_space import StateSpace
    from suspension_core.vehicle import VehicleParameters

    controllers = [controllers] if hasattr(controllers, "A") else list(controllers)
    lpv = len(controllers) == 2
    vertices = tuple(
        ControllerVertex(np.array([bounds[i]]) if lpv else np.zeros(0), StateSpace.from_system(k),
                         StateSpace.from_system(discretize(k, sample_time_s, "tustin")))
        for i, k in enumerate(controllers))
    metadata = {"vehicle": VehicleParameters().to_dict()}
    return VertexControllerSet(
        "test_lpv" if lpv else "test_lti", ("rho1",) if lpv else (),
        np.array([list(bounds)]) if lpv else np.zeros((0, 2)), vertices, sample_time_s, "tustin", c0_n_s_per_m, 1.0,
        design_hash(metadata, sample_time_s, "tustin", c0_n_s_per_m, inputs), metadata, tuple(inputs))


@pytest.fixture(scope="session")
def controller_set_factory() -> Callable[..., object]:
    """``f(controllers, inputs=("deflection_m",), c0_n_s_per_m=1500.0)``: a valid set (see above)."""
    return _controller_set


@pytest.fixture(scope="session")
def write_controller_file() -> Callable[..., Path]:
    """``f(path, controllers, inputs=("deflection_m",))``: save a valid set (see above) and return ``path``."""
    from suspension_core.controller_file import save_vertex_controllers

    def write(path: Path, controllers, inputs=("deflection_m",), **options) -> Path:
        save_vertex_controllers(_controller_set(controllers, inputs, **options), path)
        return path

    return write
