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
from typing import TYPE_CHECKING, Iterable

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
    nv = m.nv
    a = np.zeros((2 * nv, 2 * nv))
    b = np.zeros((2 * nv, m.nu))
    mujoco.mjd_transitionFD(m, d, eps, True, a, b, None, None)
    gain = np.zeros((m.nu, 2 * nv))
    qpos, dof = backend.lower_arm_qpos_adr, backend.lower_arm_dof_adr
    for index, column in ((qpos, dof), (None, nv + dof)):
        plus, minus = [], []
        for sign, out in ((1.0, plus), (-1.0, minus)):
            if index is not None:
                d.qpos[index] += sign * eps
            else:
                d.qvel[dof] += sign * eps
            out.append(backend.strut_force_n(0.0))
            if index is not None:
                d.qpos[index] -= sign * eps
            else:
                d.qvel[dof] -= sign * eps
        gain[0, column] = (plus[0] - minus[0]) / (2 * eps)
    eigenvalues = np.linalg.eigvals(a + b @ gain)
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
