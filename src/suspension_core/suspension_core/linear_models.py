"""Linear 2-DOF quarter-car models and the closed loops built from them (docs/method.md Section 1).

State of every plant model here: ``x_p = [z_s, z_s', z_us, z_us']`` (SI: m, m/s),
z positive upward, deflection ``z_def = z_s - z_us``. The road height ``z_r`` enters
through the tire spring only, so no road derivative is needed. A controller measures
some of the outputs (:data:`CONTROLLER_INPUTS`, :func:`measured_rows`).

Plain numpy, no ROS.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters

#: Names of the physical outputs every closed loop here exposes, in this order.
OUTPUT_NAMES: tuple[str, ...] = ("z_s", "z_def", "z_s_acc", "z_us")

@dataclass(frozen=True)
class ControllerInput:
    """A measurement a controller may take as an input.

    Attributes
    ----------
    car_output : str
        The output of :func:`quarter_car` it is (one of :data:`OUTPUT_NAMES`).
    unit : str
        Its SI unit.
    meaning : str
        What it is, in words.
    """

    car_output: str
    unit: str
    meaning: str


#: The measurements a controller may take as inputs: the vocabulary of the vertex-controller
#: file's ``inputs`` (docs/controller-file.md). The names are those of the PlantMeasurement
#: fields that carry them. Vocabulary order; a controller's own input order is its file's.
CONTROLLER_INPUTS: dict[str, ControllerInput] = {
    "deflection_m": ControllerInput("z_def", "m", "suspension deflection z_s - z_us from static equilibrium"),
    "sprung_accel_m_s2": ControllerInput("z_s_acc", "m/s^2", "chassis vertical acceleration z_s'', gravity removed"),
}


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


#: Orders of the actuator lag (:class:`ActuatorLag`).
ACTUATOR_ORDERS: tuple[int, ...] = (1, 2)


@dataclass(frozen=True)
class ActuatorLag:
    """The linear lag of a force actuator with a limited bandwidth: the force F follows the command u.

    First order: ``F / u = 1 / (s / w + 1)``; second order: ``F / u = w^2 / (s^2 + 2 zeta w s + w^2)``,
    ``w = 2 pi bandwidth_hz``; DC gain 1 either way. The actuator gives the whole suspension force:
    its command is the controller's whole request ``u_hinf - c0 z_def'`` (the fields are those of
    the plant's ``actuator:`` block).

    Attributes
    ----------
    bandwidth_hz : float
        Corner frequency [Hz], > 0.
    order : int
        1 or 2.
    damping_ratio : float
        zeta of the second-order lag (> 0; unused at order 1).
    """

    bandwidth_hz: float
    order: int = 1
    damping_ratio: float = 0.7

    def __post_init__(self) -> None:
        problem = actuator_problem(self.bandwidth_hz, self.order, self.damping_ratio)
        if problem is not None:
            raise ValueError(f"actuator.{problem[0]}: {problem[1]}")

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (controller-file metadata); the damping ratio only at order 2."""
        data = asdict(self)
        if self.order == 1:
            del data["damping_ratio"]
        return data

    @classmethod
    def from_metadata(cls, metadata: Mapping[str, Any]) -> "ActuatorLag | None":
        """The actuator a controller file was designed for (``metadata.synthesis.actuator``), None: ideal."""
        data = (metadata.get("synthesis") or {}).get("actuator")
        return None if data is None else cls(**data)

    def state_space(self) -> StateSpace:
        """The lag from the command u [N] to the force F [N].

        States: F (order 1); ``[F, F' / w]`` (order 2, both in N: a well-scaled realization).
        """
        w = 2.0 * math.pi * self.bandwidth_hz
        if self.order == 1:
            return StateSpace(np.array([[-w]]), np.array([[w]]), np.array([[1.0]]), np.zeros((1, 1)))
        A = np.array([[0.0, w], [-w, -2.0 * self.damping_ratio * w]])
        return StateSpace(A, np.array([[0.0], [w]]), np.array([[1.0, 0.0]]), np.zeros((1, 1)))


def actuator_problem(bandwidth_hz: float, order: int, damping_ratio: float) -> tuple[str, str] | None:
    """The first invalid field of an actuator lag as ``(field, explanation)``, or None."""
    if not (math.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
        return "bandwidth_hz", f"must be > 0 (leave the actuator out for no lag), got {bandwidth_hz}"
    if order not in ACTUATOR_ORDERS:
        return "order", f"expected 1 or 2, got {order}"
    if not (math.isfinite(damping_ratio) and damping_ratio > 0.0):
        return "damping_ratio", f"must be > 0, got {damping_ratio}"
    return None


def actuated_car(vehicle: VehicleParameters, c0_n_s_per_m: float | None = None,
                 actuator: ActuatorLag | None = None) -> StateSpace:
    """The car whose suspension force is ``c0``'s damping plus u, through the actuator when it has a lag.

    Without an actuator (ideal) it is :func:`quarter_car` with damping c0 exactly. With one, the
    actuator gives the whole force, ``F = Act(s) (u - c0 z_def')``, since the controller sends its
    whole request (its ``-c0 z_def'`` part included) to the actuator: the car without a damper,
    its force input from the actuator's state.

    Parameters
    ----------
    vehicle : VehicleParameters
        The car.
    c0_n_s_per_m : float, optional
        Damping of the model (default ``vehicle.damping_n_s_m``).
    actuator : ActuatorLag, optional
        The actuator's lag (None: ideal).

    Returns
    -------
    StateSpace
        Inputs ``[z_r, u]``, outputs ``[z_s, z_def, z_s'', z_us]``, state ``[z_s, z_s', z_us, z_us', x_act]``
        (``x_act``: the lag's states over k, the first F / k [m]). The outputs do not depend on u directly.
    """
    if actuator is None:
        return quarter_car(vehicle, c0_n_s_per_m)
    c0 = vehicle.damping_n_s_m if c0_n_s_per_m is None else float(c0_n_s_per_m)
    car, lag = quarter_car(vehicle, 0.0), actuator.state_space()
    # The lag's states in metres, F / k (the spring's deflection for that force): of the size
    # of the car's states, which the synthesis's numerical scalings assume (lmi.NUMERICAL_SCALINGS).
    k = vehicle.spring_stiffness_n_m
    lag = StateSpace(lag.A, lag.B / k, lag.C * k, lag.D)
    na = lag.n_states
    rate_row = np.array([[0.0, 1.0, 0.0, -1.0]])  # z_def' = z_s' - z_us'
    b_r, b_u = car.B[:, :1], car.B[:, 1:]
    A = np.block([[car.A, b_u @ lag.C], [-c0 * lag.B @ rate_row, lag.A]])
    B = np.block([[b_r, np.zeros((4, 1))], [np.zeros((na, 1)), lag.B]])
    C = np.hstack([car.C, car.D[:, 1:] @ lag.C])
    D = np.hstack([car.D[:, :1], np.zeros((car.C.shape[0], 1))])
    return StateSpace(A, B, C, D)


def passive_loop(vehicle: VehicleParameters, actuator: ActuatorLag | None = None) -> StateSpace:
    """The passive car (damping c), input z_r, outputs ``[z_s, z_def, z_s'', z_us]``.

    With ``actuator`` the passive law ``-c z_def'`` is applied through that actuator's lag.
    """
    car = actuated_car(vehicle, None, actuator)
    return StateSpace(car.A, car.B[:, :1], car.C, car.D[:, :1])


def measured_rows(inputs: Sequence[str]) -> list[int]:
    """Rows of the :func:`quarter_car` outputs that the controller inputs ``inputs`` measure.

    Parameters
    ----------
    inputs : sequence of str
        Controller input names, from :data:`CONTROLLER_INPUTS`, in the controller's input order.

    Returns
    -------
    list of int
        One row of ``OUTPUT_NAMES`` per input.

    Raises
    ------
    ValueError
        An unknown input name.
    """
    rows = []
    for name in inputs:
        if name not in CONTROLLER_INPUTS:
            raise ValueError(f"unknown controller input {name!r} (known: {', '.join(CONTROLLER_INPUTS)})")
        rows.append(OUTPUT_NAMES.index(CONTROLLER_INPUTS[name].car_output))
    return rows


def controller_loop(vehicle: VehicleParameters, controller: StateSpace, c0_n_s_per_m: float,
                    inputs: Sequence[str] = ("deflection_m",), actuator: ActuatorLag | None = None) -> StateSpace:
    """Closed loop of the car with ``u = u_hinf - c0 z_def'`` and ``u_hinf = K y``.

    The ``-c0 z_def'`` part is exactly a damper c0, so the loop is the car with damping c0
    and the H-infinity controller from the measurements y (no noise) to u_hinf.

    Parameters
    ----------
    vehicle : VehicleParameters
        The nominal car.
    controller : StateSpace
        K, one input per entry of ``inputs``, output u_hinf [N].
    c0_n_s_per_m : float
        The passive damping c0 [N s/m].
    inputs : sequence of str
        The controller's inputs, in order (:data:`CONTROLLER_INPUTS`); the default is the
        deflection alone (a version-1 controller file).
    actuator : ActuatorLag, optional
        The actuator's lag between the controller's output and the force (None: ideal;
        :func:`actuated_car`).

    Returns
    -------
    StateSpace
        Input z_r, outputs ``[z_s, z_def, z_s'', z_us]``, state ``[x_p, x_k]`` (x_p with the actuator's states).
    """
    car = actuated_car(vehicle, c0_n_s_per_m, actuator)
    return feedback_loop(car, controller, measured_row=measured_rows(inputs))


def feedback_loop(car: StateSpace, controller: StateSpace, measured_row: int | list[int] = 1) -> StateSpace:
    """Close ``u = K y`` on a car model with inputs ``[z_r, u]``.

    A measured row may depend directly on u (z_s'' does, through ``1 / m_s``): with
    ``y = C_y x_p + D_yr z_r + D_yu u`` the loop is solved for u,
    ``u = (I - D_k D_yu)^-1 (C_k x_k + D_k C_y x_p + D_k D_yr z_r)``.

    Parameters
    ----------
    car : StateSpace
        Model from :func:`quarter_car`.
    controller : StateSpace
        Controller from the measured rows of the car output to the force u.
    measured_row : int or list of int
        Rows of ``car.C`` that the controller measures, in its input order (1 = z_def,
        2 = z_s''; :func:`measured_rows`).

    Returns
    -------
    StateSpace
        Input z_r, the car's outputs, state ``[x_p, x_k]``.

    Raises
    ------
    ValueError
        The shapes do not match, or ``I - D_k D_yu`` is singular (an algebraic loop with
        no solution).
    """
    rows = [measured_row] if isinstance(measured_row, int) else list(measured_row)
    Cy, Dy = car.C[rows], car.D[rows]
    Ak, Bk, Ck, Dk = controller.A, controller.B, controller.C, controller.D
    if Bk.shape[1] != len(rows) or Dk.shape[1] != len(rows):
        raise ValueError(f"the controller has {Dk.shape[1]} inputs, {len(rows)} measured rows given")
    b_r, b_u = car.B[:, :1], car.B[:, 1:]
    d_r, d_u = car.D[:, :1], car.D[:, 1:]
    dy_r, dy_u = Dy[:, :1], Dy[:, 1:]
    n_p, n_k = car.A.shape[0], Ak.shape[0]
    # u = Ux [x_p; x_k] + Ur z_r, then y = Yx [x_p; x_k] + Yr z_r.
    Ux = np.hstack([Dk @ Cy, Ck])
    Ur = Dk @ dy_r
    loop_gain = Dk @ dy_u
    if np.any(loop_gain != 0.0):
        direct = np.eye(loop_gain.shape[0]) - loop_gain
        singular_values = np.linalg.svd(direct, compute_uv=False)
        if not singular_values.min() > 1e-12 * max(1.0, singular_values.max()):
            raise ValueError("algebraic loop: I - D_k D_yu is singular (the controller's direct feedthrough "
                             "cancels the measured signal's dependence on u)")
        Ux, Ur = np.linalg.solve(direct, Ux), np.linalg.solve(direct, Ur)
    Yx = np.hstack([Cy, np.zeros((len(rows), n_k))]) + dy_u @ Ux
    Yr = dy_r + dy_u @ Ur
    A = np.block([[car.A, np.zeros((n_p, n_k))], [np.zeros((n_k, n_p)), Ak]])
    A = A + np.vstack([b_u @ Ux, Bk @ Yx])
    B = np.vstack([b_r + b_u @ Ur, Bk @ Yr])
    C = np.hstack([car.C, np.zeros((car.C.shape[0], n_k))]) + d_u @ Ux
    D = d_r + d_u @ Ur
    return StateSpace(A, B, C, D)


def static_gain_controller(gain: np.ndarray) -> StateSpace:
    """A memoryless controller ``u = gain @ y`` as a StateSpace with no state."""
    gain = np.atleast_2d(np.asarray(gain, dtype=float))
    return StateSpace(np.zeros((0, 0)), np.zeros((0, gain.shape[1])), np.zeros((gain.shape[0], 0)), gain)
