"""Linear 2-DOF quarter-car models and the closed loops built from them (method.md Section 1).

State of every plant model here: ``x_p = [z_s, z_s', z_us, z_us']`` (SI: m, m/s),
z positive upward, deflection ``z_def = z_s - z_us``. The road height ``z_r`` enters
through the tire spring only, so no road derivative is needed.

Plain numpy, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quarter_car_sim.vehicle import VehicleParameters

#: Names of the physical outputs every closed loop here exposes, in this order.
OUTPUT_NAMES: tuple[str, ...] = ("z_s", "z_def", "z_s_acc", "z_us")


@dataclass(frozen=True)
class StateSpace:
    """A continuous-time state-space model ``x' = A x + B u``, ``y = C x + D u``."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray

    @property
    def n_states(self) -> int:
        return int(self.A.shape[0])

    def is_stable(self, margin: float = 0.0) -> bool:
        """True when every eigenvalue of A has real part below ``-margin``."""
        if self.n_states == 0:
            return True
        return bool(np.max(np.linalg.eigvals(self.A).real) < -margin)


def quarter_car(vehicle: VehicleParameters, damping_n_s_m: float | None = None) -> StateSpace:
    """Linear quarter car with a damper ``damping_n_s_m`` and a force actuator in parallel.

    Parameters
    ----------
    vehicle : VehicleParameters
        Masses and stiffnesses.
    damping_n_s_m : float, optional
        Linear damping of the suspension (default: ``vehicle.damping_n_s_m``, the passive
        car and also the c0 of the synthesis model). 0 gives the pure active car.

    Returns
    -------
    StateSpace
        Inputs ``[z_r, u]`` (m, N; u pushes the chassis up and the wheel down), outputs
        ``[z_s, z_def, z_s'', z_us]`` (m, m, m/s^2, m), state ``[z_s, z_s', z_us, z_us']``.
    """
    c = vehicle.damping_n_s_m if damping_n_s_m is None else float(damping_n_s_m)
    ms, mus = vehicle.sprung_mass_kg, vehicle.unsprung_mass_kg
    k, kt = vehicle.spring_stiffness_n_m, vehicle.tire_stiffness_n_m
    # Forces of spring and damper on the chassis: -k (z_s - z_us) - c (z_s' - z_us').
    A = np.array([
        [0.0, 1.0, 0.0, 0.0],
        [-k / ms, -c / ms, k / ms, c / ms],
        [0.0, 0.0, 0.0, 1.0],
        [k / mus, c / mus, -(k + kt) / mus, -c / mus],
    ])
    B = np.array([
        [0.0, 0.0],
        [0.0, 1.0 / ms],
        [0.0, 0.0],
        [kt / mus, -1.0 / mus],
    ])
    C = np.array([
        [1.0, 0.0, 0.0, 0.0],
        [1.0, 0.0, -1.0, 0.0],
        A[1],
        [0.0, 0.0, 1.0, 0.0],
    ])
    D = np.array([
        [0.0, 0.0],
        [0.0, 0.0],
        B[1],
        [0.0, 0.0],
    ])
    return StateSpace(A, B, C, D)


def passive_loop(vehicle: VehicleParameters) -> StateSpace:
    """The passive car (damping c), input z_r, outputs ``[z_s, z_def, z_s'', z_us]``."""
    car = quarter_car(vehicle)
    return StateSpace(car.A, car.B[:, :1], car.C, car.D[:, :1])


def controller_loop(vehicle: VehicleParameters, controller: StateSpace, c0_n_s_per_m: float) -> StateSpace:
    """Closed loop of the car with ``u = u_hinf - c0 z_def'`` and ``u_hinf = K z_def``.

    The ``-c0 z_def'`` part is exactly a damper c0, so the loop is the car with damping c0
    and the H-infinity controller from the measured deflection (no noise) to u_hinf.

    Returns
    -------
    StateSpace
        Input z_r, outputs ``[z_s, z_def, z_s'', z_us]``, state ``[x_p, x_k]``.
    """
    car = quarter_car(vehicle, c0_n_s_per_m)
    return feedback_loop(car, controller, measured_row=1)


def feedback_loop(car: StateSpace, controller: StateSpace, measured_row: int | list[int] = 1) -> StateSpace:
    """Close ``u = K y`` on a car model with inputs ``[z_r, u]``.

    Parameters
    ----------
    car : StateSpace
        Model from :func:`quarter_car`.
    controller : StateSpace
        Controller from the measured rows of the car output to the force u.
    measured_row : int or list of int
        Rows of ``car.C`` that the controller measures (1 = z_def).

    Returns
    -------
    StateSpace
        Input z_r, the car's outputs, state ``[x_p, x_k]``.
    """
    rows = [measured_row] if isinstance(measured_row, int) else list(measured_row)
    Cy, Dy = car.C[rows], car.D[rows]
    if np.any(Dy[:, 1] != 0.0):
        raise ValueError("the measured signal must not depend directly on u (algebraic loop)")
    Ak, Bk, Ck, Dk = controller.A, controller.B, controller.C, controller.D
    b_r, b_u = car.B[:, :1], car.B[:, 1:]
    d_r, d_u = car.D[:, :1], car.D[:, 1:]
    A = np.block([
        [car.A + b_u @ Dk @ Cy, b_u @ Ck],
        [Bk @ Cy, Ak],
    ])
    B = np.vstack([b_r + b_u @ Dk @ Dy[:, :1], Bk @ Dy[:, :1]])
    C = np.hstack([car.C + d_u @ Dk @ Cy, d_u @ Ck])
    D = d_r + d_u @ Dk @ Dy[:, :1]
    return StateSpace(A, B, C, D)


def static_gain_controller(gain: np.ndarray) -> StateSpace:
    """A memoryless controller ``u = gain @ y`` as a StateSpace with no state."""
    gain = np.atleast_2d(np.asarray(gain, dtype=float))
    return StateSpace(np.zeros((0, 0)), np.zeros((0, gain.shape[1])), np.zeros((gain.shape[0], 0)), gain)
