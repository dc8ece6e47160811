"""Static stiffness of a controlled car: can it carry a payload?

A constant force F on the chassis (a payload's weight) settles at the deflection
``z_def = F / k_static``. Passive, k_static = k. With ``u = K(s) y - c0 z_def'`` it is
``k - K_zdef(0)`` when the controller reads z_def alone; every H-infinity design of the
method's plant cancels most of k (docs/design.md, "What the controller measures"). Computed here from the
closed loop itself, so it holds for any controller inputs. Plain numpy, no ROS.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.signal

from suspension_core.linear_models import feedback_loop, measured_rows, quarter_car
from suspension_core.payload import Payload
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters

#: Every shipped controller keeps at least this fraction of the spring at DC (static sag at
#: most 1.25 x the passive car's).
MIN_STATIC_STIFFNESS_FRACTION = 0.8
#: The payload of config/scenarios/payload_100kg.yaml (a passenger getting in).
REFERENCE_PAYLOAD = Payload(mass_kg=100.0, start_time_s=1.0, ramp_time_s=2.0)


def chassis_force_car(vehicle: VehicleParameters, c0_n_s_per_m: float) -> StateSpace:
    """The car with inputs ``[F, u]``: F a force on the chassis alone [N] (instead of z_r)."""
    car = quarter_car(vehicle, c0_n_s_per_m)
    force = np.array([[0.0], [1.0 / vehicle.sprung_mass_kg], [0.0], [0.0]])
    force_out = np.zeros((car.C.shape[0], 1))
    force_out[2, 0] = 1.0 / vehicle.sprung_mass_kg  # z_s'' row
    return StateSpace(car.A, np.hstack([force, car.B[:, 1:]]), car.C, np.hstack([force_out, car.D[:, 1:]]))


def _payload_loop(vehicle: VehicleParameters, controller: StateSpace | None, c0_n_s_per_m: float,
                  inputs: Sequence[str]) -> StateSpace:
    """The loop from a chassis force to the car's outputs (``controller=None``: passive, damping c0)."""
    car = chassis_force_car(vehicle, c0_n_s_per_m)
    return car if controller is None else feedback_loop(car, controller, measured_rows(inputs))


def static_stiffness_n_m(vehicle: VehicleParameters, controller: StateSpace, c0_n_s_per_m: float,
                         inputs: Sequence[str] = ("deflection_m",)) -> float:
    """``F / z_def`` at DC for a constant chassis force F, the controller in the loop [N/m].

    Returns ``inf`` when the deflection does not move at DC, and a negative value when the
    controller more than cancels the spring.
    """
    loop = _payload_loop(vehicle, controller, c0_n_s_per_m, inputs)
    row = 1  # z_def
    gain = loop.C[row] @ np.linalg.solve(-loop.A, loop.B[:, 0]) + loop.D[row, 0]
    return float("inf") if gain == 0.0 else float(1.0 / gain)


def payload_response_m(vehicle: VehicleParameters, controller: StateSpace | None, c0_n_s_per_m: float,
                       inputs: Sequence[str] = ("deflection_m",), payload: Payload = REFERENCE_PAYLOAD,
                       duration_s: float = 10.0, sample_time_s: float = 1e-3) -> tuple[float, float]:
    """Most negative and final deflection of the linear car when ``payload`` comes on [m].

    The default is the payload of ``config/scenarios/payload_100kg.yaml``; the final value is
    the mean over the last second. ``controller=None`` is the passive car (damping c0).
    """
    loop = _payload_loop(vehicle, controller, c0_n_s_per_m, inputs)
    t = np.arange(0.0, duration_s, sample_time_s)
    force = np.array([payload.force_n(float(time_s), vehicle.gravity_m_s2) for time_s in t])
    row = 1  # z_def
    system = scipy.signal.StateSpace(loop.A, loop.B[:, :1], loop.C[row:row + 1], loop.D[row:row + 1, :1])
    _, z_def, _ = scipy.signal.lsim(system, force, t)
    return float(np.min(z_def)), float(np.mean(z_def[t >= duration_s - 1.0]))
