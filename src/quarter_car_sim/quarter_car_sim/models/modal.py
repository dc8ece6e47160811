"""Modal analysis: the vibration modes of the multi-body car and of the linear 2-DOF car.

:func:`small_signal_modes` linearizes the MuJoCo model about static equilibrium;
:func:`two_dof_linear_modes` gives the body and wheel-hop modes of the linear 2-DOF car
(:func:`suspension_core.linear_models.quarter_car`, `docs/method.md` Section 1), the
reference of the consistency checks (:mod:`quarter_car_sim.models.consistency`).
Plain Python + numpy + mujoco, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

import mujoco
import numpy as np

from suspension_core.linear_models import quarter_car
from suspension_core.vehicle import VehicleParameters

if TYPE_CHECKING:
    from quarter_car_sim.models.mujoco_backend import MujocoBackend


@dataclass(frozen=True)
class Mode:
    """A vibration mode: undamped natural frequency and damping ratio."""

    frequency_hz: float
    damping_ratio: float


def _mode(pole: complex) -> Mode:
    """The mode of a continuous-time pole ``s`` (|s| = 2 pi f, zeta = -Re s / |s|)."""
    return Mode(frequency_hz=float(abs(pole) / (2 * math.pi)), damping_ratio=float(-pole.real / abs(pole)))


def strut_closed_transition(model: mujoco.MjModel, data: mujoco.MjData, eps: float,
                            joints: Sequence[tuple[int, int]], strut_ctrl: Callable[[], np.ndarray]) -> np.ndarray:
    """The one-step map of a MuJoCo model about its present state with the strut law closed around it.

    ``mjd_transitionFD`` gives the map at fixed actuator controls; the strut law (spring and
    damper, read from the linkage's position and rate) is the controls' own function of the
    state, ``strut_ctrl()`` (the controls for ``data``'s present state), differentiated here by
    central differences in the position and the velocity of each of ``joints`` ((qpos address,
    dof address) of each corner's lower-arm pivot), the coordinates it depends on.

    Returns
    -------
    numpy.ndarray
        ``A + B K`` (2 nv x 2 nv): the closed loop's one-step map.
    """
    nv = model.nv
    a = np.zeros((2 * nv, 2 * nv))
    b = np.zeros((2 * nv, model.nu))
    mujoco.mjd_transitionFD(model, data, eps, True, a, b, None, None)
    gain = np.zeros((model.nu, 2 * nv))
    for qpos, dof in joints:
        for array, index, column in ((data.qpos, qpos, dof), (data.qvel, dof, nv + dof)):
            out = []
            for sign in (1.0, -1.0):
                array[index] += sign * eps
                out.append(np.array(strut_ctrl(), dtype=float))
                array[index] -= sign * eps
            gain[:, column] = (out[0] - out[1]) / (2 * eps)
    return a + b @ gain


def _sorted(modes: Iterable[Mode]) -> list[Mode]:
    return sorted(modes, key=lambda mode: mode.frequency_hz)


def small_signal_modes(backend: "MujocoBackend", eps: float = 1e-6, max_frequency_hz: float = 200.0) -> list[Mode]:
    """Modes of the model linearized about static equilibrium (finite differences).

    ``mjd_transitionFD`` gives the one-step map at fixed strut force; the strut law
    (spring, damper from the linkage position) is closed around it with its own
    finite-difference gain, and the one-step eigenvalues are mapped to continuous time.

    Parameters
    ----------
    backend : MujocoBackend
        The model (it is reset before and after).
    eps : float
        Finite-difference step.
    max_frequency_hz : float
        Modes above this are left out (the loop-closure constraint's stabilization).

    Returns
    -------
    list of Mode
        The underdamped modes, sorted by frequency (overdamped poles are left out).
    """
    m, d = backend.model, backend.data
    backend.reset()
    transition = strut_closed_transition(m, d, eps, [(backend.lower_arm_qpos_adr, backend.lower_arm_dof_adr)],
                                         lambda: [backend.strut_force_n(0.0)])
    eigenvalues = np.linalg.eigvals(transition)
    backend.reset()
    s = np.log(eigenvalues.astype(complex)) / backend.timestep_s
    return _sorted(_mode(x) for x in s if x.imag > 1e-6 and abs(x) / (2 * math.pi) < max_frequency_hz)


def two_dof_linear_modes(vehicle: VehicleParameters, damping_n_s_m: float) -> list[Mode]:
    """Body and wheel-hop modes of the linear 2-DOF car with the damper ``damping_n_s_m``.

    Parameters
    ----------
    vehicle : VehicleParameters
        Masses and stiffnesses.
    damping_n_s_m : float
        Suspension damping (0: the undamped active car).

    Returns
    -------
    list of Mode
        Body mode, then wheel hop (sorted by frequency).
    """
    poles = np.linalg.eigvals(quarter_car(vehicle, damping_n_s_m).A)
    return _sorted(_mode(x) for x in poles if x.imag > 0)
