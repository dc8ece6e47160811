"""Grid studies of the LTI H-infinity design and of Skyhook over the criterion.

Module-level point functions so that the grid can run on several processes. Plain
Python, no ROS.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from quarter_car_sim.vehicle import VehicleParameters

from .criterion import GridStudy, controller_terms, grid_study, passive_terms
from .lmi import synthesize_lti
from .weights import WeightParameters, generalized_plant


def lti_point(rho1: float, rho2: float, vehicle: VehicleParameters, weights: WeightParameters,
              gamma_relaxation: float = 0.0) -> tuple[np.ndarray, dict]:
    """Synthesize the LTI design at (rho1, rho2) and return its I terms and ``{gamma, ...}``."""
    result = synthesize_lti(generalized_plant(vehicle, weights, rho1, rho2), gamma_relaxation=gamma_relaxation)
    terms = controller_terms(vehicle, result.controllers[0], vehicle.damping_n_s_m)
    return terms, {"gamma": result.gamma,
                   "max_controller_pole_rad_s": result.conditioning["max_controller_pole_rad_s"]}


def lti_grid(vehicle: VehicleParameters, weights: WeightParameters, rho1_values: Sequence[float],
             rho2_values: Sequence[float], gamma_relaxation: float = 0.0, workers: int | None = None,
             progress: bool = True) -> GridStudy:
    """J_v grid of the LTI H-infinity design over (rho1, rho2) (axis 0 = rho1)."""
    return grid_study(lti_point, (vehicle, weights, gamma_relaxation), ("rho1", "rho2"), rho1_values, rho2_values,
                      passive_terms(vehicle), workers=workers, progress=progress, label="H-infinity grid")
