"""Skyhook tuning: the linear closed loop of the law and its grid-study point.

The law itself and its parameter file are :mod:`suspension_core.skyhook`; the grid study
and the criterion are docs/method.md Sections 2 and 7. Plain Python, no ROS.
"""
from __future__ import annotations

import numpy as np

from suspension_core.linear_models import quarter_car
from suspension_core.skyhook import skyhook_force
from suspension_core.state_space import StateSpace
from suspension_core.vehicle import VehicleParameters


def skyhook_loop(vehicle: VehicleParameters, alpha: float, c_sky_n_s_per_m: float) -> StateSpace:
    """Linear closed loop of the car (no damper) with the Skyhook force; input z_r."""
    car = quarter_car(vehicle, 0.0)
    # The law is linear in the state [z_s, z_s', z_us, z_us']: u = K x, K its value at each
    # unit velocity (z_s' = 1 moves the chassis and the deflection, z_us' = 1 the deflection back).
    gain = np.array([[0.0, skyhook_force(1.0, 1.0, alpha, c_sky_n_s_per_m),
                      0.0, skyhook_force(0.0, -1.0, alpha, c_sky_n_s_per_m)]])
    b_r, b_u = car.B[:, :1], car.B[:, 1:]
    return StateSpace(car.A + b_u @ gain, b_r, car.C + car.D[:, 1:] @ gain, car.D[:, :1])


def skyhook_point(alpha: float, c_sky_n_s_per_m: float, vehicle: VehicleParameters) -> tuple[np.ndarray, dict]:
    """Grid-study point function: the I terms of Skyhook (alpha, c_sky)."""
    from .criterion import criterion_terms

    loop = skyhook_loop(vehicle, alpha, c_sky_n_s_per_m)
    if not loop.is_stable():
        raise ValueError(f"Skyhook loop unstable at alpha={alpha}, c_sky={c_sky_n_s_per_m}")
    return criterion_terms(loop), {}
